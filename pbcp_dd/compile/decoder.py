"""Decoding stable models: which atom gives which constant which value at which step.

A :class:`Decoder` maps clingo's symbol representations to slots (fluents at steps 0 and 1,
observation, pf and initpf constants, actions, utility and soft atoms), so that every
method (enumeration, compositional, symbolic) reads models, and reports a constant with two
values or none (:func:`canonical_input_error`), the same way.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
from clingo.symbol import Symbol

from ..errors import InputError, SourceLocation
from ..ground.signature import (
    Constant,
    ConstantAtom,
    Kind,
    Signature,
    SoftAtom,
    UtilityAtom,
    constant_location,
)
from ..lang.program import LpmlnProgram
from .vocabulary import Action, domains_of

S0, S1, O0, O1, ACT, PF, INITPF, UTILITY, SOFT, UNKNOWN_VALUE = range(10)
_VALUE_SLOTS = (S0, S1, O0, O1, PF, INITPF)
SLOT_NAMES = {S0: ("fluent", 0), S1: ("fluent", 1), O0: ("observation constant", 0),
               O1: ("observation constant", 1), PF: ("pf constant", 0), INITPF: ("initpf constant", 0)}

Weight = Fraction | float
"""A model weight: exact when every soft rule is @log of a rational probability."""


def symbol_rep(symbol: Symbol) -> int:
    """clingo's integer representation of a symbol: equal symbols have equal representations.

    Decoding a model by these integers avoids creating a Python object, hashing and comparing
    through the C API for each of its atoms (several times faster on large enumerations).
    """
    return int(symbol._rep)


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
    locations: dict[Constant, SourceLocation] = field(default_factory=dict)
    """Where a rule deriving each constant is first written (for messages)."""
    unknown_locations: dict[int, SourceLocation] = field(default_factory=dict)
    """The same for the atoms of `unknown`."""

    @staticmethod
    def build(
        program_name: str,
        signature: Signature,
        source: LpmlnProgram,
        fluents: ConstantSlots,
        observations: ConstantSlots,
        *,
        required: Iterable[int],
        utilities: bool = False,
    ) -> Decoder:
        """Build the table; `required` are the slots (S0, S1, O0, O1, PF, INITPF) that must
        have exactly one value per constant in every model.  With `utilities` the utility atoms
        of every step count (U_{D1} of Definition 1 sums all the utility atoms of a model)."""
        pfs = ConstantSlots(*domains_of(signature, Kind.PF))
        initpfs = ConstantSlots(*domains_of(signature, Kind.INITPF))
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
                if utilities:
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
            if constant not in decoder.locations:
                where = constant_location(source, constant)
                if where is not None:
                    decoder.locations[constant] = where
            position = positions[slot].get(constant)
            if position is None:
                decoder.unknown[rep] = (f"{kind.description} {constant} occurs in {program_name} but not in D0", atom)
                if constant in decoder.locations:
                    decoder.unknown_locations[atom] = decoder.locations[constant]
                decoder.rep_table[rep] = (UNKNOWN_VALUE, 0, 0)
                continue
            value = value_index[id(slots_of[slot])][position].get(role.value)
            if value is None:
                decoder.unknown[rep] = (
                    f"{kind.description} {constant} has the value {role.value} at step {role.step} in "
                    f"{program_name}, which it never has in D0", atom)
                if constant in decoder.locations:
                    decoder.unknown_locations[atom] = decoder.locations[constant]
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


def canonical_input_error(decoder: Decoder, satisfiable: Callable[[list[int]], bool]) -> InputError | None:
    """The first problem in canonical order that some stable model shows, or None.

    First a value outside the vocabulary (by message), then, slot by slot and constant by
    constant in canonical order, two values (the first pair of values) or no value.  The
    same search answers for every method, whatever order the models come in.
    """
    name = decoder.program_name
    for message, atom in sorted(decoder.unknown.values()):
        if satisfiable([atom]):
            return InputError(message, decoder.unknown_locations.get(atom), notes=[
                "the states and observations are the assignments of the stable models of D0; "
                "every value a constant takes later must be possible at step 0"])
    for slot in sorted(decoder.required_slots):
        slots = decoder.slots(slot)
        what, step = SLOT_NAMES[slot]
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
                        decoder.locations.get(constant), notes=["every constant has exactly one value: add the uniqueness constraint, e.g. "
                               f":- {prefix}(..., X1, I), {prefix}(..., X2, I), X1 != X2."],
                    )
            if satisfiable([-a for _, a in present]):
                return InputError(
                    f"a stable model of {name} gives {what} {constant} no value at step {step}",
                    decoder.locations.get(constant), notes=["every constant has exactly one value: add the existence constraint, e.g. "
                           f":- not {prefix}(..., v1, I), ..., not {prefix}(..., vn, I), step(I)."],
                )
    return None
