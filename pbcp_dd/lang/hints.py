"""Notes for near misses, shared by the front ends: "did you mean ...?" and the habits of
other languages (`//` comments, decimal commas, `≠`)."""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable

_CUTOFF = 0.75
"""difflib's ratio a candidate needs (Tigr: Tiger 0.89; color: door 0.67 is no suggestion)."""


def close_names(name: str, candidates: Iterable[str], limit: int = 3) -> list[str]:
    """The candidates closest to `name` (difflib's ratio, case ignored), the best first; a
    candidate equal to `name` but for case comes alone."""
    by_lower: dict[str, str] = {}
    for candidate in sorted(set(candidates)):
        if candidate != name:
            by_lower.setdefault(candidate.lower(), candidate)
    if name.lower() in by_lower:
        return [by_lower[name.lower()]]
    return [by_lower[c] for c in difflib.get_close_matches(name.lower(), list(by_lower), n=limit, cutoff=_CUTOFF)]


def did_you_mean(name: str, candidates: Iterable[str], *, quote: str = "") -> list[str]:
    """A note `did you mean X?` (or `X or Y?`) when some candidate is close to `name`."""
    close = [f"{quote}{c}{quote}" for c in close_names(name, candidates)]
    if not close:
        return []
    listed = close[0] if len(close) == 1 else ", ".join(close[:-1]) + " or " + close[-1]
    return [f"did you mean {listed}?"]


UNICODE_OPERATORS = {
    "≠": "!=", "≤": "<=", "≥": ">=", "∧": "&", "∨": "|", "¬": "not (or ~ for c = false)",
    "−": "-", "–": "-", "×": "*", "÷": "/",
}
"""Characters of mathematical or typeset text and what pBC+ writes instead."""

LPMLN_OPERATORS = {**UNICODE_OPERATORS, "∧": ",", "∨": ";", "¬": "not", "←": ":-", "“": '"', "”": '"'}
"""The same for LPMLN (clingo syntax): a body is a conjunction with `,`, a disjunction `;`."""


def character_hint(character: str, operators: dict[str, str]) -> str | None:
    """A note for a typeset character with an ASCII spelling."""
    replacement = operators.get(character)
    if replacement is None:
        return None
    return f"{character} is written {replacement}"


_DECIMAL_COMMA = re.compile(r"(?<![\w.])(\d+),(\d+)(?!\w)")


def decimal_comma_hint(line: str, column: int) -> str | None:
    """A note when the error at `column` (from 1) of `line` lies at a number written with a
    decimal comma, such as `0,85` (the comma, the digits after it, or right after them)."""
    for match in _DECIMAL_COMMA.finditer(line):
        start, end = match.start(), match.end()
        if start <= column - 1 <= end:
            return (f"decimals are written with a point: {match.group(1)}.{match.group(2)}, "
                    f"not {match.group(0)}")
    return None


_DECIMAL_POINT = re.compile(r"(?<![\w.\"])(-?\d+)\.(\d+)(?![\w\"])")


def decimal_point_hint(line: str, column: int) -> str | None:
    """A note when a clingo error at `column` lies at a decimal number such as `-0.5`:
    clingo has integers only (the LPMLN front end reads decimals in weights and strings)."""
    for match in _DECIMAL_POINT.finditer(line):
        if match.start() <= column - 1 <= match.end():
            number = match.group(0)
            return (f'clingo has no decimal numbers: write {number} as a string, e.g. utility("{number}", I+1, ...) '
                    "for a reward (a weight before a rule may be a decimal)")
    return None


def comment_hint(line: str, column: int) -> str | None:
    """A note when `line` has a `//` comment at or before the error's `column`."""
    position = line.find("//")
    if 0 <= position <= column - 1 + 1:
        return "comments start with % (to the end of the line) or %* ... *% (a block), not //"
    return None


_UNDEFINED_ATOM = re.compile(r"atom does not occur in any rule head:\s*(-?)([a-z_][A-Za-z0-9_']*)(\((.*)\))?\s*$", re.S)


def _arity(arguments: str | None) -> int:
    """The number of top-level arguments in `a, f(b, c), "x,y"`."""
    if arguments is None:
        return 0
    depth, count, quoted = 0, 1, False
    for c in arguments:
        if c == '"':
            quoted = not quoted
        elif not quoted and c in "([{":
            depth += 1
        elif not quoted and c in ")]}":
            depth -= 1
        elif not quoted and c == "," and depth == 0:
            count += 1
    return count


def undefined_atom_note(message: str, heads: Iterable[tuple[str, int]]) -> str:
    """For clingo's "atom does not occur in any rule head: p(...)", a note naming the
    predicates of the same arity that some rule does derive, if one is close (``fl_Tigr``:
    ``fl_Tiger``); empty otherwise."""
    match = _UNDEFINED_ATOM.search(message)
    if match is None or match.group(2).startswith("pbcp_"):
        return ""
    name, arity = match.group(2), _arity(match.group(4))
    notes = did_you_mean(name, [n for n, a in heads if a == arity and not n.startswith("pbcp_")])
    return "".join(f"\n  note: {note}" for note in notes)
