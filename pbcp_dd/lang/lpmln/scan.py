"""Scanning LPMLN text before clingo parses it: statement boundaries, the weights that
precede rules, `#include` directives, and the characters clingo does not read.

Weights are removed from the text by replacing them with blanks (so that every line and
column stays where it was).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from fractions import Fraction

from ...errors import InputError, SourceLocation, UnsupportedError
from ..hints import LPMLN_OPERATORS, character_hint

CLINGO_INT_MAX = 2**31 - 1
"""clingo's integers are 32-bit (two's complement): literals and arithmetic beyond wrap."""

_NUMBER = re.compile(r"[+-]?(?:\d+\.\d+|\d+\.(?![.\d])|\.\d+|\d+)(?:[eE][+-]?\d+)?")
_INTEGER = re.compile(r"[+-]?\d+")
_CLINGO_BOUND_FOLLOWERS = ("{", "#", "<", ">", "=", "!", ";", ",", ")", ".", "(")


@dataclass(frozen=True)
class Weight:
    """A weight as written before a rule, and where the rule starts."""

    text: str
    expression: str | None  # the argument of @log(...), or None for a plain number
    location: SourceLocation
    rule_line: int
    rule_column: int
    probability: Fraction | None = None
    """The value of `expression` where the weight was not read but generated (pBC+)."""


@dataclass(frozen=True)
class Scan:
    """A file with its weights and #include directives blanked out, and what they were."""

    text: str  # input with weights and includes blanked out
    weights: tuple[Weight, ...]
    includes: tuple[tuple[str, SourceLocation], ...]


class Positions:
    """Offsets to clingo-style (line, byte column) positions."""

    def __init__(self, text: str, path: str) -> None:
        self.text = text
        self.path = path
        self.line_starts = [0] + [i + 1 for i, c in enumerate(text) if c == "\n"]

    def at(self, offset: int) -> tuple[int, int]:
        lo, hi = 0, len(self.line_starts) - 1
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if self.line_starts[mid] <= offset:
                lo = mid
            else:
                hi = mid - 1
        start = self.line_starts[lo]
        return lo + 1, len(self.text[start:offset].encode("utf-8")) + 1

    def location(self, offset: int) -> SourceLocation:
        line, column = self.at(offset)
        return SourceLocation(self.path, line, column)


def scan(text: str, path: str) -> Scan:
    """Find the weights and #include directives at the starts of statements."""
    positions = Positions(text, path)
    out = list(text)
    weights: list[Weight] = []
    includes: list[tuple[str, SourceLocation]] = []
    n = len(text)
    i = 0

    def blank(start: int, end: int) -> None:
        for k in range(start, end):
            if out[k] != "\n":
                out[k] = " "

    while True:
        i = skip_layout(text, i, positions)
        if i >= n:
            break
        start = i
        if text.startswith("#script", i):
            end = text.find("#end", i)
            if end < 0:
                raise InputError("#script without #end", positions.location(i),
                                 notes=["end the script with #end."])
            i = end + len("#end")
            i = skip_layout(text, i, positions)
            if i < n and text[i] == ".":
                i += 1
            continue
        if text.startswith("#include", i):
            i = _statement_end(text, i, positions)
            statement = text[start:i]
            match = re.fullmatch(r'#include\s*"((?:[^"\\]|\\.)*)"\s*\.', statement, re.S)
            if match is None:
                raise UnsupportedError(
                    "only `#include \"file\".` is supported", positions.location(start),
                    notes=["library includes such as #include <incmode>. are not part of LPMLN input"],
                )
            includes.append((match.group(1), positions.location(start)))
            blank(start, i)
            continue
        weight, rule_start = _weight_prefix(text, i, positions)
        if weight is not None:
            if rule_start >= n or text[rule_start] == ".":
                raise InputError(
                    "a weight must be followed by a rule", weight.location,
                    notes=["write `@log(0.85) head :- body.` or `2.5 head :- body.`"],
                )
            weights.append(weight)
            blank(start, rule_start)
            i = rule_start
        i = _statement_end(text, i, positions)
    return Scan("".join(out), tuple(weights), tuple(includes))


def skip_layout(text: str, i: int, positions: Positions) -> int:
    """Skip white space and comments."""
    n = len(text)
    while i < n:
        c = text[i]
        if c.isspace():
            i += 1
        elif text.startswith("%*", i):
            end = text.find("*%", i + 2)
            if end < 0:
                raise InputError("unterminated block comment %* ... *%", positions.location(i),
                                 notes=["close the comment with *%"])
            i = end + 2
        elif c == "%":
            end = text.find("\n", i)
            i = n if end < 0 else end + 1
        else:
            break
    return i


def _statement_end(text: str, i: int, positions: Positions) -> int:
    """Return the offset just after the `.` that ends the statement starting at `i`."""
    n = len(text)
    while i < n:
        c = text[i]
        if c == '"':
            i += 1
            while i < n and text[i] != '"':
                i += 2 if text[i] == "\\" else 1
            i += 1
        elif text.startswith("%*", i) or c == "%":
            i = skip_layout(text, i, positions)
        elif c == ".":
            if text.startswith("..", i):
                i += 2
            elif i > 0 and text[i - 1].isdigit() and i + 1 < n and text[i + 1].isdigit():
                i += 1
            else:
                return i + 1
        else:
            i += 1
    return n


def _weight_prefix(text: str, i: int, positions: Positions) -> tuple[Weight | None, int]:
    """Recognize a weight at a statement start; return it and where the rule starts."""
    n = len(text)
    if text.startswith("@log", i) and not (i + 4 < n and (text[i + 4].isalnum() or text[i + 4] == "_")):
        j = i + 4
        while j < n and text[j] in " \t":
            j += 1
        if j >= n or text[j] != "(":
            raise InputError("expected `(` after @log", positions.location(j),
                             notes=["write the weight of a rule as @log(p), e.g. @log(0.85)"])
        depth, k = 0, j
        while k < n:
            if text[k] == "(":
                depth += 1
            elif text[k] == ")":
                depth -= 1
                if depth == 0:
                    break
            elif text[k] in ".\n" and text[k:k + 2] != ".." and not _decimal_point(text, k):
                break
            k += 1
        if k >= n or text[k] != ")":
            raise InputError("unbalanced parentheses in @log(...)", positions.location(i),
                             notes=["a weight reads @log(p) with p a constant expression"])
        rule_start = skip_layout(text, k + 1, positions)
        line, column = positions.at(rule_start)
        weight = Weight(text[i:k + 1], text[j + 1:k], positions.location(i), line, column)
        return weight, rule_start
    match = _NUMBER.match(text, i)
    if match is None:
        return None, i
    end = match.end()
    if end < n and (text[end].isalnum() or text[end] in "_'\""):
        return None, i  # part of a term such as 1x (clingo will complain)
    rest = skip_layout(text, end, positions)
    if rest >= n:
        return None, i
    if _INTEGER.fullmatch(match.group()) and text.startswith(_CLINGO_BOUND_FOLLOWERS, rest):
        return None, i  # clingo's lower bound: 1 { a; b } 2.
    if text.startswith("..", rest) or (text[rest] == "." and _INTEGER.fullmatch(match.group())):
        return None, i
    line, column = positions.at(rest)
    return Weight(match.group(), None, positions.location(i), line, column), rest


def _decimal_point(text: str, k: int) -> bool:
    return 0 < k < len(text) - 1 and text[k - 1].isdigit() and text[k + 1].isdigit()


def check_ascii(text: str, path: str) -> None:
    """clingo reads ASCII outside strings and comments (and aborts the process on some other
    characters): refuse them first, with the ASCII spelling of typeset operators; and
    integers beyond its 32 bits, which it would read wrapped around."""
    positions = Positions(text, path)
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "%":
            i = skip_layout(text, i, positions)
        elif c == '"':
            i += 1
            while i < n and text[i] != '"':
                i += 2 if text[i] == "\\" else 1
            i += 1
        elif c.isdigit() and not (i > 0 and (text[i - 1].isalnum() or text[i - 1] in "_'")):
            end = i
            while end < n and text[end].isdigit():
                end += 1
            if end - i >= 10 and int(text[i:end]) > CLINGO_INT_MAX:
                raise InputError(
                    f"the integer {text[i:end]} is beyond clingo's integers (at most {CLINGO_INT_MAX:,})",
                    positions.location(i),
                    notes=["clingo's integers are 32-bit and it reads larger ones wrapped around, silently",
                           'a reward may be a string, e.g. utility("3000000000", I+1, id); '
                           "or measure it in larger units"])
            i = end
        elif c.isascii():
            i += 1
        else:
            hint = character_hint(c, LPMLN_OPERATORS)
            raise InputError(f"unexpected character {c!r}", positions.location(i), notes=[
                hint or "clingo syntax is ASCII outside strings and comments: names are letters, digits, _ and '"])

