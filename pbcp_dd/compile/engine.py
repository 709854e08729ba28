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
from dataclasses import dataclass, field
from fractions import Fraction

import clingo
import numpy as np
from clingo._internal import _ffi  # the symbol array of a model, read without wrapping each atom
from clingo.symbol import Symbol

from ..errors import InputError, PbcpError, PbcpWarning
from ..ground.executable import never_executable_notes
from ..ground.grounder import Grounding
from ..ground.signature import Constant, ConstantAtom, Kind, Signature, SoftAtom, UtilityAtom
from ..lang.program import LpmlnProgram
from ..progress import QUIET, Progress
from . import violations
from .definition import TransitionWeights
from .vocabulary import Action, ValueTuple, Vocabulary, action_name, sort_actions

S0, S1, O0, O1, ACT, PF, INITPF, UTILITY, SOFT, UNKNOWN_VALUE = range(10)
_VALUE_SLOTS = (S0, S1, O0, O1, PF, INITPF)
_SLOT_NAMES = {S0: ("fluent", 0), S1: ("fluent", 1), O0: ("observation constant", 0),
               O1: ("observation constant", 1), PF: ("pf constant", 0), INITPF: ("initpf constant", 0)}

Weight = Fraction | float
"""A model weight: exact when every soft rule is @log of a rational probability."""


def symbol_rep(symbol: Symbol) -> int:
    """clingo's integer representation of a symbol: equal symbols have equal representations.

    Decoding a model by these integers avoids creating a Python object, hashing and comparing
    through the C API for each of its atoms (several times faster on large enumerations).
    """
    return int(symbol._rep)


def model_symbols(model: clingo.Model) -> list[int]:
    """The atoms of a model as symbol representations."""
    sequence = model.symbols(atoms=True)
    pointer = getattr(sequence, "_p_symbols", None)
    if pointer is not None:
        return list(_ffi.unpack(pointer, len(sequence)))
    return [symbol_rep(symbol) for symbol in sequence]


class EnumerationTimeout(PbcpError):
    """An enumeration ran past its deadline (used by the benchmarks and `info`)."""


@dataclass(frozen=True)
class ConstantSlots:
    """Constants of one role (fluents, observation constants, pf constants) and their domains."""

    constants: tuple[Constant, ...]
    domains: tuple[tuple[Symbol, ...], ...]

    def defaults(self) -> list[int]:
        """Initial values: `false` for Boolean-by-presence constants, -1 (unset) otherwise."""
        return [0 if c.by_presence else -1 for c in self.constants]

    def describe(self, values: Sequence[int]) -> str:
        return ", ".join(
            f"{c}={d[v]}" for c, d, v in zip(self.constants, self.domains, values, strict=True) if v >= 0
        ) or "(none)"


@dataclass
class DecodedModel:
    """One stable model, projected on what Definition 1 needs."""

    s0: tuple[int, ...]
    s1: tuple[int, ...]
    o0: tuple[int, ...]
    o1: tuple[int, ...]
    pf: tuple[int, ...]
    initpf: tuple[int, ...]
    actions: tuple[Constant, ...]
    weight: Weight
    utility: Fraction

    @property
    def action(self) -> Action:
        """The action of the model (`None` when no action is true)."""
        return self.actions[0] if self.actions else None


class DecodeProblem(Exception):
    """A model breaks the uniqueness or existence of a value (turned into an InputError)."""

    def __init__(self, kind: str, slot: int = -1, position: int = -1, rep: int = 0) -> None:
        super().__init__(kind)
        self.kind = kind
        self.slot = slot
        self.position = position
        self.rep = rep


@dataclass
class Decoder:
    """Symbol -> role table for one grounding.

    `fluents` and `observations` fix the value indices (the vocabulary's domains); a symbol
    with a value outside them is reported when it occurs in a model.
    """

    program_name: str
    fluents: ConstantSlots
    observations: ConstantSlots
    pfs: ConstantSlots
    initpfs: ConstantSlots
    rep_table: dict[int, tuple[int, int, int]] = field(default_factory=dict)
    """Role of each symbol, keyed by clingo's representation of the symbol (`symbol_rep`)."""
    atoms: dict[tuple[int, int, int], int] = field(default_factory=dict)
    """Program atom of (slot, position, value index), for counterexample searches."""
    actions: list[Constant] = field(default_factory=list)
    action_atoms: list[int] = field(default_factory=list)
    utilities: list[Fraction] = field(default_factory=list)
    satisfied: list[float] = field(default_factory=list)
    violated: list[float] = field(default_factory=list)
    exact: list[tuple[Fraction, Fraction]] | None = field(default_factory=list)
    """Exact (satisfied, violated) factors when every soft rule has a rational probability."""
    weight_cache: dict[tuple[int, ...], Weight] = field(default_factory=dict)
    unknown: dict[int, tuple[str, int]] = field(default_factory=dict)
    """Symbols whose value is outside the vocabulary: message and program atom."""
    required_slots: frozenset[int] = frozenset()
    optional_pfs: frozenset[int] = frozenset()
    """pf positions a compositional run left out (their value stays -1)."""

    @staticmethod
    def build(
        program_name: str,
        signature: Signature,
        source: LpmlnProgram,
        fluents: ConstantSlots,
        observations: ConstantSlots,
        *,
        required: Iterable[int],
        utility_step: int | None = None,
    ) -> Decoder:
        """Build the table; `required` are the slots (S0, S1, O0, O1, PF, INITPF) that must
        have exactly one value per constant in every model."""
        pfs = ConstantSlots(*_constants(signature, Kind.PF))
        initpfs = ConstantSlots(*_constants(signature, Kind.INITPF))
        decoder = Decoder(program_name, fluents, observations, pfs, initpfs, required_slots=frozenset(required))
        slots_of = {S0: fluents, S1: fluents, O0: observations, O1: observations, PF: pfs, INITPF: initpfs}
        positions = {slot: {c: i for i, c in enumerate(slots.constants)} for slot, slots in slots_of.items()}
        value_index = {id(slots): [{v: i for i, v in enumerate(domain)} for domain in slots.domains]
                       for slots in slots_of.values()}  # `domain.index` was quadratic in a large domain
        action_position: dict[Constant, int] = {}
        symbols = signature.program.symbols
        for atom, role in sorted(signature.roles.items()):
            rep = symbol_rep(symbols[atom])
            if isinstance(role, UtilityAtom):
                if role.step == utility_step:
                    decoder.rep_table[rep] = (UTILITY, len(decoder.utilities), 0)
                    decoder.utilities.append(role.value)
                continue
            if isinstance(role, SoftAtom):
                soft = source.soft_rules[role.rule]
                decoder.rep_table[rep] = (SOFT, len(decoder.satisfied), 0)
                decoder.satisfied.append(soft.factor_satisfied())
                decoder.violated.append(soft.factor_violated())
                exact = soft.exact_factors()
                if exact is None or decoder.exact is None:
                    decoder.exact = None
                else:
                    decoder.exact.append(exact)
                continue
            assert isinstance(role, ConstantAtom)
            constant = role.constant
            kind = constant.kind
            if kind == Kind.ACTION:
                if constant.by_presence or str(role.value) == "t":
                    index = action_position.setdefault(constant, len(decoder.actions))
                    if index == len(decoder.actions):
                        decoder.actions.append(constant)
                        decoder.action_atoms.append(atom)
                    decoder.rep_table[rep] = (ACT, index, 0)
                continue
            slot = {Kind.FLUENT: S0 if role.step == 0 else S1,
                    Kind.OBSERVATION: O0 if role.step == 0 else O1,
                    Kind.PF: PF, Kind.INITPF: INITPF}[kind]
            position = positions[slot].get(constant)
            if position is None:
                decoder.unknown[rep] = (f"{kind.description} {constant} occurs in {program_name} but not in D0", atom)
                decoder.rep_table[rep] = (UNKNOWN_VALUE, 0, 0)
                continue
            value = value_index[id(slots_of[slot])][position].get(role.value)
            if value is None:
                decoder.unknown[rep] = (
                    f"{kind.description} {constant} has the value {role.value} at step {role.step} in "
                    f"{program_name}, which it never has in D0", atom)
                decoder.rep_table[rep] = (UNKNOWN_VALUE, 0, 0)
                continue
            decoder.rep_table[rep] = (slot, position, value)
            decoder.atoms[slot, position, value] = atom
        return decoder

    def slots(self, slot: int) -> ConstantSlots:
        return {S0: self.fluents, S1: self.fluents, O0: self.observations, O1: self.observations,
                PF: self.pfs, INITPF: self.initpfs}[slot]

    def decode(self, reps: Iterable[int]) -> DecodedModel:
        """Project one model, given as symbol representations (see :func:`model_symbols`).

        Raises :class:`DecodeProblem` if a constant has two values or none, or a value
        outside the vocabulary.
        """
        s0, s1 = self.fluents.defaults(), self.fluents.defaults()
        o0, o1 = self.observations.defaults(), self.observations.defaults()
        pf, initpf = self.pfs.defaults(), self.initpfs.defaults()
        slots = (s0, s1, o0, o1, None, pf, initpf)
        presence = self._presence
        actions: list[Constant] = []
        utility = Fraction(0)
        violated: list[int] = []
        table = self.rep_table
        for rep in reps:
            entry = table.get(rep)
            if entry is None:
                continue
            kind, position, value = entry
            if kind <= INITPF and kind != ACT:
                values = slots[kind]
                assert values is not None
                if values[position] >= 0 and (kind, position) not in presence:
                    raise DecodeProblem("two values", kind, position)
                values[position] = value
            elif kind == SOFT:
                violated.append(position)
            elif kind == ACT:
                actions.append(self.actions[position])
            elif kind == UTILITY:
                utility += self.utilities[position]
            else:
                raise DecodeProblem("unknown", rep=rep)
        for kind in self.required_slots:
            values = slots[kind]
            assert values is not None
            for position, value in enumerate(values):
                if value < 0 and not (kind == PF and position in self.optional_pfs):
                    raise DecodeProblem("no value", kind, position)
        return DecodedModel(
            tuple(s0), tuple(s1), tuple(o0), tuple(o1), tuple(pf), tuple(initpf), tuple(actions),
            self._weight(violated), utility,
        )

    @property
    def _presence(self) -> frozenset[tuple[int, int]]:
        cached: frozenset[tuple[int, int]] | None = getattr(self, "_presence_cache", None)
        if cached is None:
            cached = frozenset(
                (slot, i) for slot in _VALUE_SLOTS for i, c in enumerate(self.slots(slot).constants) if c.by_presence
            )
            self._presence_cache = cached
        return cached

    def _weight(self, violated: list[int]) -> Weight:
        """Π over the ground soft rules: the satisfied or the violated factor.

        Exact (a Fraction) when every soft rule is @log of a rational, a float otherwise;
        cached by the set of violated rules, which pf assignments repeat across models.
        """
        key = tuple(sorted(violated))
        cached = self.weight_cache.get(key)
        if cached is not None:
            return cached
        weight: Weight
        if self.exact is not None:
            exact = Fraction(1)
            marked = set(key)
            for i, (satisfied, broken) in enumerate(self.exact):
                exact *= broken if i in marked else satisfied
            weight = exact
        elif not self.satisfied:
            weight = 1.0
        else:
            factors = np.array(self.satisfied, dtype=np.float64)
            if key:
                factors[list(key)] = np.array(self.violated, dtype=np.float64)[list(key)]
            weight = float(np.prod(factors))
        self.weight_cache[key] = weight
        return weight


def _constants(signature: Signature, kind: Kind) -> tuple[tuple[Constant, ...], tuple[tuple[Symbol, ...], ...]]:
    constants = signature.of_kind(kind)
    return constants, tuple(signature.domains[c] for c in constants)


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


def canonical_input_error(decoder: Decoder, satisfiable: Callable[[list[int]], bool]) -> InputError | None:
    """The first problem in canonical order that some stable model shows, or None.

    First a value outside the vocabulary (by message), then, slot by slot and constant by
    constant in canonical order, two values (the first pair of values) or no value.  The
    same search answers for every method, whatever order the models come in.
    """
    name = decoder.program_name
    for message, atom in sorted(decoder.unknown.values()):
        if satisfiable([atom]):
            return InputError(message, notes=[
                "the states and observations are the assignments of the stable models of D0; "
                "every value a constant takes later must be possible at step 0"])
    for slot in sorted(decoder.required_slots):
        slots = decoder.slots(slot)
        what, step = _SLOT_NAMES[slot]
        for position, constant in enumerate(slots.constants):
            if constant.by_presence or (slot == PF and position in decoder.optional_pfs):
                continue
            atoms = [decoder.atoms.get((slot, position, v)) for v in range(len(slots.domains[position]))]
            prefix = f"{constant.kind.prefix}{constant.name}"
            present = [(i, a) for i, a in enumerate(atoms) if a is not None]
            for (i, a), (j, b) in itertools.combinations(present, 2):
                if satisfiable([a, b]):
                    return InputError(
                        f"a stable model of {name} gives {what} {constant} two values at step {step}: "
                        f"{slots.domains[position][i]} and {slots.domains[position][j]}",
                        notes=["every constant has exactly one value: add the uniqueness constraint, e.g. "
                               f":- {prefix}(..., X1, I), {prefix}(..., X2, I), X1 != X2."],
                    )
            if satisfiable([-a for _, a in present]):
                return InputError(
                    f"a stable model of {name} gives {what} {constant} no value at step {step}",
                    notes=["every constant has exactly one value: add the existence constraint, e.g. "
                           f":- not {prefix}(..., v1, I), ..., not {prefix}(..., vn, I), step(I)."],
                )
    return None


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
            what, step = _SLOT_NAMES.get(problem.slot, ("constant", 0))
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
