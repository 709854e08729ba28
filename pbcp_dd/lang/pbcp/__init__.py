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
its source span), :mod:`.translate` (checks and the paper's translation into LPMLN text),
:mod:`.printer` (syntax back to text).  :func:`load_pbcp` runs them and hands the LPMLN
text to the LPMLN front end, then moves every location in the result back to the law it
came from, so that errors found later (grounding, the Assumptions) point at `.pbcp` lines.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path

from clingo.ast import Location, Position

from ...errors import PbcpError, SourceLocation
from ..lpmln import parse_lpmln
from ..program import LpmlnProgram, relocated
from .declarations import check_declarations
from .parser import load_pbcp_file, parse_pbcp
from .printer import format_program
from .syntax import Span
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
    """Parse a translation with the LPMLN front end and relocate it to the laws."""
    label = translated_path(translation)
    try:
        program = parse_lpmln(translation.text, label)
    except PbcpError as error:
        error.location = _relocate_location(error.location, translation, label)
        raise
    program = _relocate_program(program, translation, label)
    check_declarations(translation)
    return program


def translated_path(translation: Translation) -> str:
    return f"<translation of {', '.join(translation.sources)}>"


def _span_location(span: Span) -> SourceLocation:
    return span.location()


def _relocate_location(location: SourceLocation | None, translation: Translation, label: str) -> SourceLocation | None:
    if location is None or location.path != label:
        return location
    span = translation.span_of(location.line)
    return _span_location(span) if span is not None else location


def _to_law(location: Location, translation: Translation, label: str) -> Location:
    """The span of the law that the line of `location` was generated from."""
    span = translation.span_of(location.begin.line) if location.begin.filename == label else None
    if span is None:
        return location
    return Location(Position(span.path, span.line, span.column), Position(span.path, span.end_line, span.end_column))


def _relocate_program(program: LpmlnProgram, translation: Translation, label: str) -> LpmlnProgram:
    statements = tuple(relocated(statement, lambda location: _to_law(location, translation, label))
                       for statement in program.statements)
    soft_rules = tuple(
        dataclasses.replace(rule, location=_relocate_location(rule.location, translation, label) or rule.location)
        for rule in program.soft_rules
    )
    head_locations = {
        signature: _relocate_location(location, translation, label) or location
        for signature, location in program.head_locations.items()
    }
    return dataclasses.replace(program, statements=statements, soft_rules=soft_rules,
                               sources=translation.sources, head_locations=head_locations)


def is_pbcp(path: str | Path) -> bool:
    return Path(path).suffix.lower() in PBCP_SUFFIXES
