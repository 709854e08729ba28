"""Enumeration machinery shared by the `enumerate` and `compositional` methods.

A :class:`Decoder` turns the atoms of a stable model into value assignments (states,
actions, observations, pf assignments), its weight and its utility, checking on the way that
every constant has exactly one value.  :class:`D1Accumulator` sums the weights of the D1
models into the counts of :mod:`pbcp_dd.compile.definition` and checks Assumptions 1 and 2.

Counterexamples are canonical: the smallest violation in the canonical order of states,
actions and values, whatever order the solver finds models in.
"""

from __future__ import annotations

import itertools
import math
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass

import clingo
from clingo._internal import _ffi  # the symbol array of a model, read without wrapping each atom
from clingo.symbol import Symbol

from ..errors import InputError, PbcpError, PbcpWarning
from ..ground.executable import never_executable_notes
from ..ground.grounder import Grounding
from ..ground.signature import Constant
from ..lang.program import LpmlnProgram
from ..progress import QUIET, Progress
from . import violations
from .decoder import (
    SLOT_NAMES,
    ConstantSlots,
    DecodedModel,
    DecodeProblem,
    Decoder,
    Weight,
    canonical_input_error,
    symbol_rep,
)
from .definition import TransitionWeights
from .vocabulary import Action, ValueTuple, Vocabulary, action_name, sort_actions


def model_symbols(model: clingo.Model) -> list[int]:
    """The atoms of a model as symbol representations."""
    sequence = model.symbols(atoms=True)
    pointer = getattr(sequence, "_p_symbols", None)
    if pointer is not None:
        return list(_ffi.unpack(pointer, len(sequence)))
    return [symbol_rep(symbol) for symbol in sequence]


class EnumerationTimeout(PbcpError):
    """An enumeration ran past its deadline (used by the benchmarks and `info`)."""


def clingo_satisfiable(control: clingo.Control) -> Callable[[list[int]], bool]:
    """Whether the program of `control` has a stable model with the given literals true."""

    def satisfiable(assumptions: list[int]) -> bool:
        control.configuration.solve.models = 1  # type: ignore[union-attr]
        return bool(control.solve(assumptions=assumptions).satisfiable)

    return satisfiable


def warn_never_executable(candidates: Iterable[Action], found: Iterable[Action],
                          program: LpmlnProgram | None = None) -> None:
    """Warn about the actions no state allows: they are left out of A, which is rarely meant;
    with `program`, the warning names the laws that rule them out."""
    present = set(found)
    never = [a for a in sort_actions(a for a in candidates if a not in present) if a is not None]
    if never:
        names = ", ".join(action_name(a) for a in never[:8]) + (", ..." if len(never) > 8 else "")
        location, notes = (None, []) if program is None else \
            never_executable_notes(program, never, [action_name(a) for a in never])
        text = (f"{location}: " if location else "") + \
            f"{len(never)} action(s) can be executed in no state and are left out of A: {names}" + \
            ("" if notes else " (a nonexecutable law or a constraint that always applies)")
        warnings.warn(PbcpWarning("\n".join([text, *(f"  note: {note}" for note in notes)])), stacklevel=3)


D0_WITHOUT_MODELS = "D0 has no stable model, so there are no states"
D0_HINT = "check the static laws and constraints at step 0"


def without_models(message: str, hint: str, program: LpmlnProgram, horizon: int, *,
                   with_init: bool = False) -> InputError:
    """The error for a program without stable models, naming the laws that cannot hold together."""
    return violations.without_models(message, hint, program, horizon, with_init=with_init)


def conflict_notes(program: LpmlnProgram, horizon: int, *, with_init: bool = False) -> list[str]:
    """Notes naming a minimal set of laws without a stable model together (none if not found)."""
    return violations.conflict_notes(program, horizon, with_init=with_init)


def require_d0_models(grounding: Grounding) -> None:
    """D0 without any stable model: there are no states."""
    if not clingo_satisfiable(grounding.control)([]):
        raise without_models(D0_WITHOUT_MODELS, D0_HINT, grounding.source, grounding.horizon)


def require_d1_models(grounding: Grounding) -> None:
    """D1 without any stable model: not even doing nothing is possible in any state."""
    if not clingo_satisfiable(grounding.control)([]):
        raise without_models(
            "D1 has no stable model, so there is no transition from any state, not even without an action",
            "check the dynamic laws, the nonexecutable laws and that every pf constant has a "
            "distribution; the fluents at step 1 need a value (inertia or a law)",
            grounding.source, grounding.horizon)


def solve_models(
    control: clingo.Control,
    progress: Progress = QUIET,
    description: str = "enumerating",
    deadline: float | None = None,
    assumptions: Sequence[int] = (),
) -> Iterator[list[int]]:
    """Yield the atoms of every stable model, as symbol representations (`model_symbols`)."""
    control.configuration.solve.models = 0  # type: ignore[union-attr]
    count = 0
    with progress.counter(description) as tick, control.solve(yield_=True, assumptions=list(assumptions)) as handle:
        for model in handle:
            yield model_symbols(model)
            count += 1
            if count % 1024 == 0:
                tick(1024)
                if deadline is not None and time.monotonic() > deadline:
                    raise EnumerationTimeout(f"{description}: deadline reached after {count} models")


def decode_all(decoder: Decoder, control: clingo.Control, models: Iterator[list[int]]) -> Iterator[DecodedModel]:
    """Decode models, turning a decoding problem into its canonical InputError.

    `control` holds the full program; the search for the canonical counterexample runs on it
    once the enumeration (`models`, which may hold a solve handle) is closed.
    """
    problem: DecodeProblem | None = None
    try:
        for reps in models:
            yield decoder.decode(reps)
    except DecodeProblem as found:
        problem = found
    finally:
        close = getattr(models, "close", None)
        if close is not None:
            close()
    if problem is not None:
        error = canonical_input_error(decoder, clingo_satisfiable(control))
        if error is None:  # the full program never shows what one model did: should not happen
            what, step = SLOT_NAMES.get(problem.slot, ("constant", 0))
            error = InputError(f"a stable model of {decoder.program_name} breaks the uniqueness or "
                               f"existence of a value ({problem.kind}, {what} at step {step})")
        raise error from None


# ---------------------------------------------------------------------------------------
# D1: weights and Assumptions 1 and 2
# ---------------------------------------------------------------------------------------


def _action_key(action: Action) -> tuple[int, tuple[int, str, tuple[Symbol, ...]]]:
    return (0, (0, "", ())) if action is None else (1, action.sort_key)


@dataclass(frozen=True)
class _Concurrency:
    """Two actions true in one model (Assumption 1)."""

    first: Constant
    second: Constant
    state: ValueTuple

    @property
    def key(self) -> tuple[object, ...]:
        return (self.first.sort_key, self.second.sort_key, self.state)


class D1Accumulator:
    """Sums D1 model weights by (s, a, s2, o) and checks Assumptions 1-2 on the way.

    `states` are the states of D0 (value tuples).  For Assumption 2 every (s, a, pf) must
    have exactly one successor; pf constants a compositional run left out are -1 in the
    pf tuples (they are independent of everything else, so that their first value stands
    for them in the messages), and the assignments of them that a compositional run found
    impossible are given by :meth:`exclude`.
    """

    def __init__(self, program: LpmlnProgram, vocabulary_states: Iterable[ValueTuple], fluents: ConstantSlots,
                 observations: ConstantSlots, pfs: ConstantSlots) -> None:
        self.program = program
        self.states = sorted(set(vocabulary_states))
        self.state_set = set(self.states)
        self.fluents = fluents
        self.observations = observations
        self.pfs = pfs
        self.actions: set[Action] = set()
        self.raw: dict[tuple[ValueTuple, Action, ValueTuple, ValueTuple], list[Weight]] = {}
        self.successor: dict[tuple[ValueTuple, Action, tuple[int, ...]], ValueTuple] = {}
        self.model_count = 0
        self.concurrent: _Concurrency | None = None
        self.branches: dict[tuple[ValueTuple, Action, tuple[int, ...]], list[ValueTuple]] = {}
        """The two smallest successors of each (s, a, pf) seen with more than one."""
        self.excluded: dict[Action, list[tuple[tuple[int, ...], set[tuple[int, ...]]]]] = {}

    def add(self, model: DecodedModel) -> None:
        self.model_count += 1
        if len(model.actions) > 1:
            first, second = sorted(model.actions, key=lambda c: c.sort_key)[:2]
            found = _Concurrency(first, second, model.s0)
            if self.concurrent is None or found.key < self.concurrent.key:
                self.concurrent = found
            return
        s, a, s2, o = model.s0, model.action, model.s1, model.o1
        self.actions.add(a)
        key4 = (s, a, s2, o)
        entry = self.raw.get(key4)
        weighted_utility = model.weight * model.utility if model.utility else 0
        if entry is None:
            self.raw[key4] = [model.weight, weighted_utility]
        else:
            entry[0] += model.weight
            entry[1] += weighted_utility
        triple = (s, a, model.pf)
        previous = self.successor.setdefault(triple, s2)
        if previous != s2:
            pair = self.branches.setdefault(triple, [previous])
            if s2 not in pair:
                self.branches[triple] = sorted([*pair, s2])[:2]

    def exclude(self, action: Action, positions: tuple[int, ...], assignments: set[tuple[int, ...]]) -> None:
        """A compositional run found these assignments of the pf constants at `positions`
        impossible under `action` (whatever the state)."""
        self.excluded.setdefault(action, []).append((positions, assignments))

    def raise_violations(self) -> None:
        """Raise the canonical violation of Assumption 1 or 2 seen so far, if any."""
        if self.concurrent is not None:
            c = self.concurrent
            raise violations.concurrency(self.program, c.first, c.second, c.state, self.fluents)
        if self.branches:
            (s, a, pf), (first, second) = min(self.branches.items(), key=lambda item: _branch_key(*item))
            raise violations.two_successors(self.program, s, a, _filled(pf), first, second, self.fluents,
                                            self.pfs)

    def finish(
        self, observations: Sequence[ValueTuple], relevant_pfs: dict[Action, tuple[int, ...]] | None = None
    ) -> tuple[Vocabulary, TransitionWeights]:
        """Check Assumptions 1-2 and return the vocabulary and weights.

        `relevant_pfs` gives, per action, the positions of the pf constants its models
        assign (default: all).
        """
        self.raise_violations()
        all_positions = tuple(range(len(self.pfs.constants)))
        seen: dict[tuple[ValueTuple, Action], set[tuple[int, ...]]] = {}
        for (s, a, pf) in self.successor:
            seen.setdefault((s, a), set()).add(pf)
        for s2 in sorted({k[2] for k in self.raw}):
            if s2 not in self.state_set:
                raise InputError(
                    f"the successor {{{self.fluents.describe(s2)}}} in D1 is not a state of D0",
                    notes=["the states are the stable models of D0; a transition must lead to a state "
                           "(check the static laws at step 1)"],
                )
        for s in sorted({k[0] for k in self.raw}):
            if s not in self.state_set:
                raise InputError(
                    f"the assignment {{{self.fluents.describe(s)}}} at step 0 of D1 is not a state of D0",
                    notes=["D1 must contain the rules of D0 at step 0"],
                )
        known_observations = set(observations)
        for o in sorted({k[3] for k in self.raw}):
            if o not in known_observations:
                raise InputError(
                    f"the observation {{{self.observations.describe(o)}}} at step 1 of D1 is not an "
                    "observation of D0",
                    notes=["Ω consists of the observation assignments of the stable models of D0"],
                )
        for a in sort_actions(self.actions):
            positions = all_positions if relevant_pfs is None else relevant_pfs.get(a, all_positions)
            excluded = [_excluded_first(self.pfs, where, values) for where, values in self.excluded.get(a, ())]
            for s in self.states:
                got = seen.get((s, a), set())
                candidates = [*excluded, _first_missing(got, self.pfs, positions)]
                missing = min((c for c in candidates if c is not None), default=None)
                if missing is not None:
                    raise violations.no_successor(self.program, s, a, missing, self.fluents, self.pfs)
        vocabulary = Vocabulary.build(
            self.fluents.constants, self.fluents.domains, self.observations.constants,
            self.observations.domains, self.states, observations, self.actions,
        )
        weights = TransitionWeights()
        for (s, a, s2, o), (w, wu) in self.raw.items():
            weights.add(vocabulary.state_index[s], vocabulary.action_index[a], vocabulary.state_index[s2],
                        vocabulary.observation_index[o], w, wu)
        return vocabulary, weights


def _branch_key(triple: tuple[ValueTuple, Action, tuple[int, ...]],
                pair: list[ValueTuple]) -> tuple[object, ...]:
    s, a, pf = triple
    return (s, _action_key(a), pf, pair[0], pair[1])


def _filled(pf: tuple[int, ...]) -> tuple[int, ...]:
    """A pf assignment with the constants a compositional run left out at their first value
    (they are independent of the rest: every value of theirs gives the same)."""
    return tuple(max(v, 0) for v in pf)


def _first_missing(seen: set[tuple[int, ...]], pfs: ConstantSlots, positions: tuple[int, ...]) -> tuple[int, ...] | None:
    """The first full pf assignment whose values at `positions` are not seen (the others at
    their first value), None if every one is."""
    projected = {tuple(pf[p] for p in positions) for pf in seen}
    if len(projected) >= math.prod(len(pfs.domains[p]) for p in positions):
        return None
    for values in itertools.product(*(range(len(pfs.domains[p])) for p in positions)):
        if values not in projected:
            full = [0] * len(pfs.constants)
            for p, v in zip(positions, values, strict=True):
                full[p] = v
            return tuple(full)
    return None


def _excluded_first(pfs: ConstantSlots, positions: tuple[int, ...], assignments: set[tuple[int, ...]]) -> tuple[int, ...] | None:
    """The first full pf assignment whose values at `positions` are one of `assignments`."""
    if not assignments:
        return None
    first = min(tuple(values[p] for p in positions) for values in assignments)
    full = [0] * len(pfs.constants)
    for p, v in zip(positions, first, strict=True):
        full[p] = v
    return tuple(full)
