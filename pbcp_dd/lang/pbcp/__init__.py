"""The pBC+ surface language: causal laws in `.pbcp` files.

A description declares sorts, objects, constants and variables, then states laws::

    :- sorts door.
    :- objects Left, Right :: door.
    :- constants TigerPosition :: inertialFluent(door);
                 Listen :: exogenousAction;  Open(door) :: exogenousAction;
                 PfListen :: pf;             Heard :: observation(door).
    :- variables d, d1 :: door.

    caused PfListen = {true: 0.85, false: 0.15}.
    observed Heard = d if TigerPosition = d after Listen & PfListen.
    reward -1 after Listen.

The stages: :mod:`.parser` (lark grammar -> the frozen nodes of :mod:`.syntax`, each with
its source span), :mod:`.translate` (checks and the paper's translation into the typed
rules of :mod:`.rules`, each with the span of its law), :mod:`.printer` (syntax back to
text).  :func:`load_pbcp` runs them and assembles clingo's AST of the rules as the LPMLN
front end assembles a file; every node is located at its law, so that errors found later
(grounding, the Assumptions) point at `.pbcp` lines.  The rules are written as LPMLN text
only for `pbcp-dd translate`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path

from clingo import ast

from ...errors import SourceLocation
from ..lpmln import Assembly, Weight
from ..program import LpmlnProgram
from .declarations import check_declarations
from .parser import load_pbcp_file, parse_pbcp
from .printer import format_program
from .rules import Rule
from .translate import Translation, translate_programs

PBCP_SUFFIXES = (".pbcp",)

__all__ = ["PBCP_SUFFIXES", "Translation", "format_program", "load_pbcp", "parse_pbcp", "translate_files"]


def translate_files(paths: Sequence[str | Path], constants: Mapping[str, str] | None = None) -> Translation:
    """Parse and translate `.pbcp` files (read together as one action description)."""
    programs = [load_pbcp_file(path) for path in paths]
    return translate_programs(programs, dict(constants or {}))


def load_pbcp(paths: Sequence[str | Path], constants: Mapping[str, str] | None = None) -> LpmlnProgram:
    """The LPMLN program of `.pbcp` files, with locations in the `.pbcp` files."""
    translation = translate_files(paths, constants)
    return program_of(translation)


def program_of(translation: Translation) -> LpmlnProgram:
    """The LPMLN program of a translation: its rules as clingo's AST, located at their laws,
    assembled as the LPMLN front end assembles a file (the pf declarations' weights
    becoming soft rules)."""
    assembly = Assembly({})
    for statement, rule in translation.statements():
        assembly.add(statement, None if rule is None or rule.probability is None else _weight(rule, statement))
    program = assembly.program((translation.label,), {})
    check_declarations(translation)
    return dataclasses.replace(program, sources=translation.sources)


def _weight(rule: Rule, statement: ast.AST) -> Weight:
    """The weight @log(p) of a pf or initpf declaration's rule, as if it had been written."""
    assert rule.weight is not None and rule.probability is not None
    location = statement.location
    return Weight(rule.weight, rule.weight[len("@log("):-1], SourceLocation(
        location.begin.filename, location.begin.line, location.begin.column, location.end.line, location.end.column),
        location.begin.line, location.begin.column, rule.probability)


def is_pbcp(path: str | Path) -> bool:
    return Path(path).suffix.lower() in PBCP_SUFFIXES
