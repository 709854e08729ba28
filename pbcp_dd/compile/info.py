"""`pbcp-dd info`: what a program defines, without writing a model."""

from __future__ import annotations

import time
from dataclasses import dataclass

from ..ground.grounder import Grounding
from ..ground.signature import Kind, classify
from ..lang.program import LpmlnProgram
from ..progress import QUIET, Progress
from .engine import EnumerationTimeout, solve_models
from .enumerate import analyse_d0


@dataclass(frozen=True)
class GroundSize:
    """Size of one grounding."""

    name: str
    atoms: int
    rules: int


@dataclass(frozen=True)
class ProgramInfo:
    """Sizes of S, A, Ω, the groundings, and the number of answer sets of D1."""

    states: int
    actions: int
    observations: int
    constants: tuple[tuple[str, str, tuple[str, ...]], ...]  # (kind, constant, values)
    groundings: tuple[GroundSize, ...]
    d1_answer_sets: int
    d1_count_complete: bool
    soft_rules: int


def describe(program: LpmlnProgram, *, count_seconds: float = 10.0, progress: Progress = QUIET) -> ProgramInfo:
    """Ground and solve enough of `program` to report its sizes.

    The answer sets of D1 are counted by enumeration for at most `count_seconds`; the
    count is then a lower bound (`d1_count_complete` is False).
    """
    d0 = analyse_d0(program, progress)
    groundings = [Grounding(program, 0)]
    if program.has_init:
        groundings.append(Grounding(program, 0, with_init=True))
    d1 = Grounding(program, 1)
    groundings.append(d1)
    names = ["D0", "D_init ∪ D0", "D1"] if program.has_init else ["D0", "D1"]
    sizes = tuple(
        GroundSize(name, len(g.program.symbols), len(g.program.rules) + len(g.program.weight_rules))
        for name, g in zip(names, groundings, strict=True)
    )
    signature = classify(d1.program, program)
    constants = []
    for kind in Kind:
        for constant in signature.of_kind(kind):
            constants.append((kind.description, str(constant), tuple(str(v) for v in signature.domains[constant])))
    action_count = _count_actions(d1, signature)
    count, complete = 0, True
    try:
        for _ in solve_models(d1.control, progress, "counting D1", time.monotonic() + count_seconds):
            count += 1
    except EnumerationTimeout:
        complete = False
    return ProgramInfo(
        states=len(d0.states),
        actions=action_count,
        observations=len(d0.observation_set),
        constants=tuple(constants),
        groundings=sizes,
        d1_answer_sets=count,
        d1_count_complete=complete,
        soft_rules=len(program.soft_rules),
    )


def _count_actions(d1: Grounding, signature: object) -> int:
    """|A|: the action assignments (none or one action) that have a stable model of D1."""
    from .compositional import action_atoms

    assert hasattr(signature, "of_kind")
    actions = action_atoms(signature)  # type: ignore[arg-type]
    count = 0
    symbols = d1.program.symbols
    for chosen in [None, *actions]:
        assumptions: list[int] = []
        for action in actions:
            is_chosen = action is chosen
            if action.true is not None:
                assumptions.append(action.true if is_chosen else -action.true)
            if action.false is not None:
                assumptions.append(-action.false if is_chosen else action.false)
        d1.control.configuration.solve.models = 1  # type: ignore[union-attr]
        result = d1.control.solve(assumptions=assumptions)
        if result.satisfiable:
            count += 1
    del symbols
    return count
