"""`--method enumerate`: the reference oracle, Definition 1 by listing every stable model.

This is what the prototype did, done right: D0, D1 and D_init ∪ D0 are grounded and solved
with clingo's Python API, every stable model is projected and its LPMLN weight added to the
counts of :mod:`pbcp_dd.compile.definition`; T, O, R and b0 are exact ratios of those sums
(no renormalization, expectations over the pf outcomes for R, a canonical order).  It is
exponential in the number of pf constants and serves as the oracle the symbolic compiler
must match and as the baseline of the scaling studies.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import clingo

from ..errors import InputError
from ..ground.grounder import Grounding
from ..ground.signature import Kind, Signature, classify
from ..lang.program import LpmlnProgram
from ..model.flat import FlatPomdp
from ..progress import QUIET, Progress
from . import violations
from .decoder import (
    INITPF,
    O0,
    O1,
    PF,
    S0,
    S1,
    ConstantSlots,
    Decoder,
    Weight,
)
from .definition import assemble
from .engine import (
    D0_HINT,
    D0_WITHOUT_MODELS,
    D1Accumulator,
    decode_all,
    require_d1_models,
    solve_models,
    warn_never_executable,
    without_models,
)
from .rigid import check_rigid_constants
from .vocabulary import ValueTuple, domains_of


@dataclass(frozen=True)
class D0Result:
    """States and observations read off D0, with the weight of each state."""

    fluents: ConstantSlots
    observations: ConstantSlots
    states: frozenset[ValueTuple]
    observation_set: frozenset[ValueTuple]
    state_weights: dict[ValueTuple, Weight]
    model_count: int


def analyse_d0(program: LpmlnProgram, progress: Progress = QUIET, deadline: float | None = None) -> D0Result:
    """Enumerate D0 (m = 0): S, Ω and the weight of every state."""
    grounding = Grounding(program, 0)
    check_rigid_constants(grounding, "D0")
    signature = classify(grounding.program, program)
    fluents = ConstantSlots(*domains_of(signature, Kind.FLUENT))
    observations = ConstantSlots(*domains_of(signature, Kind.OBSERVATION))
    decoder = Decoder.build("D0", signature, program, fluents, observations, required={S0, O0})
    states: set[ValueTuple] = set()
    observation_set: set[ValueTuple] = set()
    weights: dict[ValueTuple, Weight] = {}
    count = 0
    for model in decode_all(decoder, grounding.control, solve_models(grounding.control, progress, "D0", deadline)):
        states.add(model.s0)
        observation_set.add(model.o0)
        weights[model.s0] = weights.get(model.s0, 0) + model.weight
        count += 1
    if not states:
        raise without_models(D0_WITHOUT_MODELS, D0_HINT, program, 0)
    return D0Result(fluents, observations, frozenset(states), frozenset(observation_set), weights, count)


def initial_weights(
    program: LpmlnProgram, d0: D0Result, progress: Progress = QUIET, deadline: float | None = None
) -> dict[ValueTuple, Weight]:
    """Weights of the states in D_init ∪ D0 (b0 before normalization); checks Assumption 3.

    Without a `#program init.` part, D_init is empty and the weights are those of D0.
    Assumption 3 (each initpf assignment determines one initial state) is checked when
    there are initpf constants; without them, several initial states share the mass.
    """
    if not program.has_init:
        return dict(d0.state_weights)
    grounding = Grounding(program, 0, with_init=True)
    signature = classify(grounding.program, program)
    decoder = Decoder.build("D_init ∪ D0", signature, program, d0.fluents, d0.observations,
                            required={S0, INITPF})
    weights: dict[ValueTuple, Weight] = {}
    chosen: dict[tuple[int, ...], set[ValueTuple]] = {}
    for model in decode_all(decoder, grounding.control, solve_models(grounding.control, progress, "D_init", deadline)):
        if model.s0 not in d0.states:
            raise InputError(f"the initial state {{{d0.fluents.describe(model.s0)}}} is not a state of D0",
                             notes=["D_init ∪ D0 can only select states of D0"])
        weights[model.s0] = weights.get(model.s0, 0) + model.weight
        chosen.setdefault(model.initpf, set()).add(model.s0)
    if decoder.initpfs.constants:
        check_initpf_successors(program, chosen, decoder.initpfs, d0.fluents)
        check_initpf_coverage(program, chosen, decoder.initpfs)
    if not weights:
        raise violations.no_initial_states(program)
    return weights


def check_initpf_successors(
    program: LpmlnProgram, chosen: dict[tuple[int, ...], set[ValueTuple]], initpfs: ConstantSlots,
    fluents: ConstantSlots,
) -> None:
    """Assumption 3: one initpf assignment, one initial state (the first violation in order)."""
    for initpf in sorted(chosen):
        states = sorted(chosen[initpf])
        if len(states) > 1:
            raise violations.two_initial_states(program, initpf, states[0], states[1], fluents, initpfs)


def check_initpf_coverage(program: LpmlnProgram, chosen: dict[tuple[int, ...], set[ValueTuple]],
                          initpfs: ConstantSlots) -> None:
    """Assumption 3: every initpf assignment has an initial state."""
    total = 1
    for domain in initpfs.domains:
        total *= len(domain)
    if len(chosen) >= total:
        return
    for values in itertools.product(*(range(len(d)) for d in initpfs.domains)):
        if values not in chosen:
            raise violations.no_initial_state(program, values, initpfs)


@dataclass(frozen=True)
class D1Setup:
    """Where both enumerating methods start: D0's states and observations, b0's weights, and
    D1 grounded (rigid constants checked, some model), classified and with its decoder."""

    d0: D0Result
    initial: dict[ValueTuple, Weight]
    grounding: Grounding
    signature: Signature
    decoder: Decoder


def prepare_d1(program: LpmlnProgram, progress: Progress = QUIET, deadline: float | None = None) -> D1Setup:
    """D0 and D_init ∪ D0 enumerated, D1 grounded and checked (see :class:`D1Setup`)."""
    d0 = analyse_d0(program, progress, deadline)
    initial = initial_weights(program, d0, progress, deadline)
    grounding = Grounding(program, 1)
    check_rigid_constants(grounding, "D1")
    require_d1_models(grounding)
    signature = classify(grounding.program, program)
    decoder = Decoder.build("D1", signature, program, d0.fluents, d0.observations,
                            required={S0, S1, O1, PF}, utilities=True)
    return D1Setup(d0, initial, grounding, signature, decoder)


def compile_enumerate(
    program: LpmlnProgram,
    discount: float,
    *,
    progress: Progress = QUIET,
    deadline: float | None = None,
    statistics: Callable[[str, int], None] | None = None,
) -> FlatPomdp:
    """Definition 1 by enumerating all stable models of D0, D1 and D_init ∪ D0."""
    setup = prepare_d1(program, progress, deadline)
    d0, initial, grounding, signature, decoder = setup.d0, setup.initial, setup.grounding, setup.signature, setup.decoder
    # Assumption 1 first, by one solver call: a program whose every model has two actions
    # (the prototype's group files read as one program) would otherwise be listed in full
    from .compositional import action_atoms, check_no_concurrency

    check_no_concurrency(grounding, action_atoms(signature), d0.fluents, decoder, sorted(d0.states))
    accumulator = D1Accumulator(program, d0.states, d0.fluents, d0.observations, decoder.pfs)
    feed(accumulator, decoder, grounding.control, solve_models(grounding.control, progress, "D1", deadline))
    if statistics is not None:
        statistics("d0_models", d0.model_count)
        statistics("d1_models", accumulator.model_count)
    vocabulary, weights = accumulator.finish(sorted(d0.observation_set))
    warn_never_executable(signature.of_kind(Kind.ACTION), vocabulary.actions, program)
    notes = tuple(signature.warnings)
    return assemble(
        vocabulary, weights, {vocabulary.state_index[s]: w for s, w in initial.items()}, discount, notes,
    )


def feed(accumulator: D1Accumulator, decoder: Decoder, control: clingo.Control, models: Iterator[list[int]]) -> None:
    """Decode and add every model; `control` holds the full program for counterexample searches."""
    add = accumulator.add
    for model in decode_all(decoder, control, models):
        add(model)
