"""Which laws of a program without stable models cannot hold together.

When D0 (or D1, or D_init ∪ D0) has no stable model, "check the static laws" is little
help in a long description.  Every rule written at one source location (a law of a .pbcp
file, a rule of an .lpmln file, both halves of a rewritten soft rule) gets a guard atom in
its body; the guards are free choices, assumed true, and clingo's unsatisfiable core names
a set of locations whose rules cannot all hold, *whatever the other rules do* (each of
them may be switched off).  The core is then shrunk one location at a time until no
location can be dropped, so every location listed is needed for the contradiction.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from collections.abc import Sequence
from pathlib import Path

import clingo
from clingo import ast

from ..errors import PbcpWarning, SourceLocation
from ..lang.program import LpmlnProgram
from .grounder import Grounding

GUARD_PREDICATE = "__pbcp_law_on"
_TIME_BUDGET = 20.0
_SOLVE_BUDGET = 200


def conflicting_laws(
    program: LpmlnProgram, horizon: int, *, with_init: bool = False
) -> tuple[SourceLocation, ...] | None:
    """A minimal set of source locations whose rules have no stable model together, or None
    when the program has a stable model after all (or the search ran out of its budget)."""
    guarded, locations = _guarded(program)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PbcpWarning)  # already shown by the real grounding
        grounding = Grounding(guarded, horizon, with_init=with_init)
    control = grounding.control
    literal_of: dict[int, int] = {}
    for index in range(len(locations)):
        atom = control.symbolic_atoms[clingo.Function(GUARD_PREDICATE, [clingo.Number(index)])]
        if atom is not None:
            literal_of[index] = atom.literal
    index_of = {literal: index for index, literal in literal_of.items()}
    control.configuration.solve.models = 1  # type: ignore[union-attr]
    deadline = time.monotonic() + _TIME_BUDGET
    solves = 0

    def core_of(indices: Sequence[int]) -> list[int] | None:
        nonlocal solves
        solves += 1
        found: list[int] = []
        result = control.solve(assumptions=[literal_of[i] for i in indices], on_core=found.extend)
        if result.satisfiable:
            return None
        return sorted({index_of[lit] for lit in found if lit in index_of})

    core = core_of(sorted(literal_of))
    if core is None:
        return None
    position = 0
    while position < len(core):
        if time.monotonic() > deadline or solves >= _SOLVE_BUDGET:
            break
        trial = core[:position] + core[position + 1:]
        smaller = core_of(trial)
        if smaller is None:
            position += 1
        else:
            core = [i for i in trial if i in set(smaller)] or trial
            position = min(position, len(core))
    return tuple(sorted(locations[i] for i in core))


def describe_laws(locations: Sequence[SourceLocation], limit: int = 12) -> list[str]:
    """One note per law: its location and its first source line."""
    notes = []
    cache: dict[str, list[str]] = {}
    for location in locations[:limit]:
        lines = cache.get(location.path)
        if lines is None:
            try:
                lines = Path(location.path).read_text(encoding="utf-8", errors="replace").splitlines()
            except OSError:
                lines = []
            cache[location.path] = lines
        text = lines[location.line - 1][location.column - 1:].strip() if 0 < location.line <= len(lines) else ""
        if len(text) > 100:
            text = text[:97] + "..."
        notes.append(f"{location}: {text}" if text else str(location))
    if len(locations) > limit:
        notes.append(f"... and {len(locations) - limit} more")
    return notes


def _guarded(program: LpmlnProgram) -> tuple[LpmlnProgram, list[SourceLocation]]:
    """The program with a guard atom in the body of every rule written in an input file, one
    guard per location."""
    locations: list[SourceLocation] = []
    index_of: dict[tuple[str, int, int], int] = {}
    statements: list[ast.AST] = []
    sources = set(program.sources)
    for statement in program.statements:
        begin = statement.location.begin
        if statement.ast_type != ast.ASTType.Rule or begin.filename not in sources:
            statements.append(statement)  # directives, and rules a front end added, always hold
            continue
        key = (begin.filename, begin.line, begin.column)
        if key not in index_of:
            index_of[key] = len(locations)
            locations.append(SourceLocation(begin.filename, begin.line, begin.column))
        loc = statement.location
        guard = ast.Literal(loc, ast.Sign.NoSign, ast.SymbolicAtom(ast.Function(
            loc, GUARD_PREDICATE, [ast.SymbolicTerm(loc, clingo.Number(index_of[key]))], False)))
        statements.append(statement.update(body=[*statement.body, guard]))
    if locations:
        choices: list[ast.AST] = []
        ast.parse_string(f"#program base. {{ {GUARD_PREDICATE}(0..{len(locations) - 1}) }}.", choices.append)
        statements.extend(choices)
    return dataclasses.replace(program, statements=tuple(statements)), locations
