"""Canonical counterexamples: the first violation in the canonical order, for every method.

The searches only ask "is there a stable model in which these literals are true?", which
clingo (with assumptions) and the answer-set BDD both answer, so enumeration and the
symbolic compiler report the same counterexample in the same words.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from ..errors import AssumptionViolation
from ..ground.signature import Constant
from ..lang.program import LpmlnProgram
from . import violations
from .decoder import ConstantSlots

Satisfiable = Callable[[list[int]], bool]


def lexmin(satisfiable: Satisfiable, blocks: Sequence[Sequence[Sequence[int]]]) -> list[int] | None:
    """The smallest choice of values (one block after the other) that is satisfiable.

    `blocks[k][v]` are the literals that make block k take value v; None if no choice is.
    """
    chosen: list[int] = []
    literals: list[int] = []
    if not satisfiable([]):
        return None
    for block in blocks:
        for value, cube in enumerate(block):
            if satisfiable(literals + list(cube)):
                chosen.append(value)
                literals.extend(cube)
                break
        else:
            return None
    return chosen


def value_cubes(atoms: Sequence[int | None], by_presence: bool) -> list[list[int]]:
    """Literals for each value of a constant whose value atoms are `atoms` (None: no atom).

    A value without an atom can only be taken when every other atom is false; a
    Boolean-by-presence constant has the values false (atom false) and true.
    """
    if by_presence:
        atom = atoms[-1]
        return [[-atom], [atom]] if atom is not None else [[], []]
    present = [a for a in atoms if a is not None]
    cubes = []
    for atom in atoms:
        if atom is None:
            cubes.append([-a for a in present])
        else:
            cubes.append([atom] + [-a for a in present if a != atom])
    return cubes


def concurrency_violation(
    program: LpmlnProgram,
    actions: Sequence[tuple[Constant, int]],
    states: Sequence[tuple[int, ...]],
    state_literals: Callable[[tuple[int, ...]], list[int]],
    satisfiable_with_two: Satisfiable,
    fluents: ConstantSlots,
) -> AssumptionViolation | None:
    """Assumption 1: the first pair of actions (and first state) true together, or None.

    `satisfiable_with_two` answers for models in which at least two actions are true.
    """
    if not satisfiable_with_two([]):
        return None
    for i, (first, first_atom) in enumerate(actions):
        if not satisfiable_with_two([first_atom]):
            continue
        for second, second_atom in actions[i + 1:]:
            pair = [first_atom, second_atom]
            if not satisfiable_with_two(pair):
                continue
            state = next((s for s in states if satisfiable_with_two(pair + state_literals(s))), None)
            return violations.concurrency(program, first, second, state, fluents)
    return None
