"""`pbcp-dd info`: what a program defines, read off its diagrams without writing a model."""

from __future__ import annotations

from dataclasses import dataclass

from ..lang.constants import SIGNATURE_KINDS
from ..lang.program import LpmlnProgram
from ..progress import QUIET, Progress
from .symbolic import SymbolicCompilation


@dataclass(frozen=True)
class GroundSize:
    """Size of one grounding and of its answer-set BDD."""

    name: str
    atoms: int
    rules: int
    answer_sets: int
    bdd_variables: int
    bdd_nodes: int
    order: str


@dataclass(frozen=True)
class ProgramInfo:
    """Sizes of S, A, Ω, of the groundings and their diagrams, and the constants."""

    states: int
    actions: int
    observations: int
    constants: tuple[tuple[str, str, tuple[str, ...]], ...]  # (kind, constant, values)
    groundings: tuple[GroundSize, ...]
    soft_rules: int
    direct_utilities: int
    add_nodes: int


def describe(program: LpmlnProgram, *, progress: Progress = QUIET) -> ProgramInfo:
    """Compile `program` symbolically and report its sizes (counts are exact, from the BDDs)."""
    compilation = SymbolicCompilation(program, progress=progress)
    diagrams = compilation.diagrams()
    manager = diagrams.manager
    states = round(manager.value(manager.sum_out(diagrams.states, list(diagrams.fluent_now))))
    observations = round(manager.value(manager.sum_out(diagrams.observations, list(diagrams.observation_now))))
    sizes = []
    for compiled in (compilation.d0, compilation.init, compilation.d1):
        if compiled is None:
            continue
        ground = compiled.program
        sizes.append(GroundSize(
            compiled.name, len(ground.symbols), len(ground.rules) + len(ground.weight_rules),
            compiled.answer_sets.count(), compiled.answer_sets.variable_count, compiled.answer_sets.node_count,
            compiled.order.describe(bits={a: len(code.levels) for a, code in compiled.answer_sets.encoded.items()}),
        ))
    signature = compilation.d1.signature
    constants = []
    for kind in SIGNATURE_KINDS:
        for constant in signature.of_kind(kind):
            constants.append((kind.description, str(constant), tuple(str(v) for v in signature.domains[constant])))
    return ProgramInfo(
        states=states,
        actions=len(compilation.actions),
        observations=observations,
        constants=tuple(constants),
        groundings=tuple(sizes),
        soft_rules=len(program.soft_rules),
        direct_utilities=len(compilation.direct),
        add_nodes=manager.node_count(),
    )
