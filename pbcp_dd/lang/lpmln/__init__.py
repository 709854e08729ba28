"""Front end for LPMLN programs in the style of the prototype (lpmln2asp).

The input is clingo syntax in which a rule may be preceded by a weight:

* ``@log(p) rule``  -- weight ln(p), where p is a constant expression (``0.85``, ``4/30``,
  ``(1-acc)/3`` with ``acc`` a ``#const`` or ``-c`` constant);
* ``W rule``        -- a real weight W written as a number (``2.5``, ``-1``, ``1e-3``);
* ``rule``          -- a hard rule.

An integer directly followed by ``{``, ``#``, a comparison, ``;``, ``,`` or ``)`` is clingo's
lower bound of a choice or aggregate (``1 { a; b } 2.``), not a weight; write ``1.0`` for a
weight on such a rule.

The stages: :mod:`.scan` finds the weights and blanks them out (every line and column stays
where it was), :mod:`.statements` parses the text with clingo's parser and checks it,
:mod:`.weights` evaluates the weights, and :mod:`.soft_rules` rewrites each soft rule as
described in :mod:`pbcp_dd.lang.program`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path

from clingo import ast
from clingo.ast import Location, Position

from ...errors import InputError, SourceLocation, UsageError
from ..constants import parse_constant_assignment
from ..program import INIT_PART, LpmlnProgram
from ..source import read_source
from .assembly import Assembly
from .scan import Scan, Weight, scan
from .statements import clingo_parse
from .weights import numeric_constants

__all__ = ["Assembly", "Weight", "load_lpmln", "parse_lpmln"]


def load_lpmln(
    paths: Sequence[str | Path],
    constants: Mapping[str, str] | None = None,
    *,
    init: Sequence[str | Path] = (),
    at_most_one_action: bool = False,
) -> LpmlnProgram:
    """Read and parse LPMLN files (together one program), with `-c` style constants.

    `init` files hold D_init, as if they began with `#program init.` (the prototype's
    fourth argument); `at_most_one_action` adds the paper's C(m) to every grounding.
    """
    sources: list[tuple[str, str]] = []
    seen: set[Path] = set()
    for path in paths:
        _read_with_includes(Path(path), sources, seen, including=None)
    init_sources: list[tuple[str, str]] = []
    for path in init:
        if Path(path).resolve() in seen:
            raise UsageError(f"{path} is given both as a program file and as the D_init file",
                             notes=["give the D_init file once, after --init"])
        _read_with_includes(Path(path), init_sources, seen, including=None)
    program = _build([*sources, *init_sources], dict(constants or {}),
                     init_paths=frozenset(path for path, _ in init_sources))
    if at_most_one_action:
        program = dataclasses.replace(program, at_most_one_action=True)
    return program


def parse_lpmln(
    text: str, path: str = "<input>", constants: Mapping[str, str] | None = None
) -> LpmlnProgram:
    """Parse LPMLN program text; `path` names it in messages and anchors `#include`."""
    sources: list[tuple[str, str]] = [(path, text)]
    seen: set[Path] = set()
    for include, location in scan(text, path).includes:
        target = Path(include)
        if not target.is_absolute():
            target = Path(path).parent / target
        _read_with_includes(target, sources, seen, location)
    return _build(sources, dict(constants or {}))


# ---------------------------------------------------------------------------------------
# Reading files and #include
# ---------------------------------------------------------------------------------------


def _read_with_includes(
    path: Path,
    sources: list[tuple[str, str]],
    seen: set[Path],
    including: SourceLocation | None,
) -> None:
    resolved = path.resolve()
    text = read_source(path, including)
    if resolved in seen:
        return
    seen.add(resolved)
    name = str(path)
    sources.append((name, text))
    for include, location in scan(text, name).includes:
        target = Path(include)
        if not target.is_absolute():
            target = path.parent / target
        _read_with_includes(target, sources, seen, location)


def _build(sources: Sequence[tuple[str, str]], constants: dict[str, str],
           init_paths: frozenset[str] = frozenset()) -> LpmlnProgram:
    for name in constants:
        parse_constant_assignment(f"{name}={constants[name]}")
    scanned: list[tuple[str, Scan, list[ast.AST]]] = []
    for path, text in sources:
        scanned_text = scan(text, path)
        statements = clingo_parse(scanned_text.text, path)
        if path in init_paths:  # a D_init file: its statements belong to the init part
            start = Position(path, 1, 1)
            statements.insert(1 if statements else 0, ast.Program(Location(start, start), INIT_PART, []))
        scanned.append((path, scanned_text, statements))

    all_statements = [s for _, _, stmts in scanned for s in stmts]
    numeric = numeric_constants(all_statements, constants)

    assembly = Assembly(numeric)
    for _path, scanned_text, statements in scanned:
        by_position = {(w.rule_line, w.rule_column): w for w in scanned_text.weights}
        matched: set[tuple[int, int]] = set()
        assembly.start_file()
        for statement in statements:
            key = (statement.location.begin.line, statement.location.begin.column)
            weight = by_position.get(key)
            if weight is not None:
                matched.add(key)
            assembly.add(statement, weight)
        for key, weight in by_position.items():
            if key not in matched:
                raise InputError(
                    "a weight must be followed by a rule", weight.location,
                    notes=["write `@log(0.85) head :- body.` or `2.5 head :- body.`"],
                )
    return assembly.program(tuple(path for path, _ in sources), constants)


