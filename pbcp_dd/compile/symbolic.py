"""`--method symbolic`: Definition 1 by weighted counting on decision diagrams.

D0, D_init ∪ D0 and D1 are grounded with clingo and their answer sets compiled into BDDs
(:mod:`pbcp_dd.diagrams.answer_sets`); the weights of the soft rules are attached to the
`__pbcp_unsat` atoms and summed out on the diagrams (:mod:`pbcp_dd.diagrams.counting`),
which gives ADDs over the constants:

* W(a, s, s') and V(a, s, s') for T = W / Σ_s' W and the reward of the utility atoms that
  depend on pf constants or auxiliary atoms, R = V / W;
* W'(a, s', o) for O = W' / Σ_o W';
* S, Ω and b0 from D0 and D_init ∪ D0.

Utility atoms defined only by rules over fluents and actions ("direct" ones, the usual
case) never enter a diagram: their rewards are added up as tables over the constants their
bodies mention, which is both faster and the reward terms of the factored model.  Not a
single stable model is listed.  The checks of the paper's assumptions run on the BDDs and
report the same canonical counterexamples as the enumeration.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
from clingo.symbol import Symbol
from dd import cudd
from dd.cudd import Function

from ..diagrams.add import AddManager, Node
from ..diagrams.answer_sets import (
    AnswerSetBdd,
    bdd_level,
    build_answer_sets,
    conjoin,
    threshold,
)
from ..diagrams.counting import (
    BlockWalker,
    FlatBdd,
    KeptBlock,
    add_to_bdd,
    two_assignments,
    weighted_count,
)
from ..diagrams.order import VariableOrder, choose_order
from ..errors import InputError, ModelError
from ..ground.grounder import Grounding
from ..ground.program import Atom, GroundProgram, GroundRule, GroundWeightRule
from ..ground.signature import (
    TRUE,
    Constant,
    ConstantAtom,
    Kind,
    Signature,
    SoftAtom,
    UtilityAtom,
    classify,
)
from ..lang.program import LpmlnProgram
from ..memory import guarded
from ..model.flat import FlatPomdp
from ..model.sparse import SparseTensor3
from ..progress import QUIET, Progress
from . import violations
from .canonical import concurrency_violation, lexmin, value_cubes
from .definition import weights_underflow
from .engine import (
    D0_HINT,
    D0_WITHOUT_MODELS,
    INITPF,
    O0,
    O1,
    PF,
    S0,
    S1,
    ConstantSlots,
    Decoder,
    canonical_input_error,
    require_d0_models,
    require_d1_models,
    warn_never_executable,
    without_models,
)
from .rigid import check_rigid_constants
from .room import check_flat_room
from .vocabulary import NA, Action, ValueTuple, Vocabulary, action_name, domains_of, sort_actions

# ---------------------------------------------------------------------------------------
# One grounding compiled to a BDD
# ---------------------------------------------------------------------------------------


class ActionCube(Sequence[int]):
    """The program literals of one action assignment: the no-action literals `base` with a
    few positions changed (one list per action was quadratic in the actions)."""

    __slots__ = ("base", "changes")

    def __init__(self, base: tuple[int, ...], changes: Mapping[int, int]) -> None:
        self.base = base
        self.changes = dict(changes)

    def __len__(self) -> int:
        return len(self.base)

    def __getitem__(self, index: int) -> int:  # type: ignore[override]
        if index < 0:
            index += len(self.base)
        return self.changes.get(index, self.base[index])

    def __iter__(self) -> Iterator[int]:
        changes = self.changes
        for i, literal in enumerate(self.base):
            yield changes.get(i, literal)


@dataclass
class CompiledProgram:
    """A grounding, its signature, variable order and answer-set BDD."""

    name: str
    grounding: Grounding
    signature: Signature
    order: VariableOrder
    answer_sets: AnswerSetBdd
    excluded: frozenset[Atom] = frozenset()
    _flat: FlatBdd | None = None

    @property
    def program(self) -> GroundProgram:
        return self.grounding.program

    @property
    def bdd(self) -> cudd.BDD:
        return self.answer_sets.bdd

    def flat(self) -> FlatBdd:
        if self._flat is None:
            self._flat = FlatBdd(self.answer_sets.root)
        return self._flat

    def satisfiable(self, literals: Iterable[int], within: Function | None = None) -> bool:
        """Whether some answer set (in `within`, default all) makes the literals true."""
        root = self.answer_sets.root if within is None else within
        return (root & self.answer_sets.cube(literals)) != self.bdd.false

    def level(self, atom: Atom) -> int | None:
        return self.answer_sets.level_of.get(atom)

    def soft_weights(self, source: LpmlnProgram) -> dict[int, tuple[float, float]]:
        """Level -> (false, true) weights of the `__pbcp_unsat` atoms."""
        weights = {}
        for atom, role in self.signature.roles.items():
            if isinstance(role, SoftAtom):
                level = self.level(atom)
                if level is not None:
                    rule = source.soft_rules[role.rule]
                    weights[level] = (rule.factor_satisfied(), rule.factor_violated())
        return weights

    def constant_cubes(self, constant: Constant, step: int, domain: Sequence[Symbol]) -> list[list[int]]:
        """Program literals for each value of `constant` at `step` (in `domain` order)."""
        atoms = self.signature.constant_atoms(constant, step)
        if constant.by_presence:
            return value_cubes([None, atoms.get(TRUE)], True)
        return value_cubes([atoms.get(v) for v in domain], False)

    def block(self, variable: int, literal_cubes: Sequence[Sequence[int]],
              also: Iterable[int] = ()) -> tuple[KeptBlock | None, list[bool]]:
        """The kept block of an ADD variable whose values are the given literal cubes.

        `also` are further atoms of the block, false in every value (a constant's atoms for
        values outside the vocabulary: checked absent before, they sit inside its run of levels).
        Returns the block (None if none of its atoms has a BDD variable) and, per value,
        whether the atoms fixed by the grounding allow it.
        """
        fixed = self.answer_sets.fixed
        also = tuple(also)
        if literal_cubes and not also and all(isinstance(c, ActionCube) for c in literal_cubes):
            return self._sparse_action_block(variable, literal_cubes)  # type: ignore[arg-type]
        mentioned: set[int] = set(also)
        for cube in literal_cubes:
            mentioned.update(map(abs, cube))
        encoded = self.answer_sets.encoded
        if any(a in encoded for a in mentioned):
            return self._encoded_block(variable, literal_cubes, mentioned)
        atoms = sorted((a for a in mentioned if a not in fixed), key=self.answer_sets.level_of.__getitem__)
        levels = tuple(self.answer_sets.level_of[a] for a in atoms)
        allowed = []
        cubes: list[tuple[bool, ...] | None] = []
        for cube in literal_cubes:
            truth = {abs(lit): lit > 0 for lit in cube}
            possible = all(fixed[a] == v for a, v in truth.items() if a in fixed)
            allowed.append(possible)
            cubes.append(tuple(truth.get(a, False) for a in atoms) if possible else None)
        if not levels:
            return None, allowed
        return KeptBlock.from_cubes(variable, levels, cubes), allowed

    def _encoded_block(self, variable: int, literal_cubes: Sequence[Sequence[int]],
                       mentioned: set[int]) -> tuple[KeptBlock | None, list[bool]]:
        """`block` for the values of one encoded constant: value v is the code of its
        (only) positive atom; a cube without one (every atom false) has no code and is
        impossible, as the program's existence constraint makes it."""
        answer_sets = self.answer_sets
        fixed, encoded = answer_sets.fixed, answer_sets.encoded
        widths = {encoded[a].levels for a in mentioned if a not in fixed}
        if len(widths) != 1 or any(a not in encoded for a in mentioned if a not in fixed):
            raise ValueError("the atoms of a kept block must be those of one encoded constant")
        levels = widths.pop()
        allowed: list[bool] = []
        cubes: list[tuple[bool, ...] | None] = []
        for cube in literal_cubes:
            possible = all(fixed[abs(lit)] == (lit > 0) for lit in cube if abs(lit) in fixed)
            allowed.append(possible)
            positive = [lit for lit in cube if lit > 0 and lit not in fixed]
            cubes.append(encoded[positive[0]].bits if possible and len(positive) == 1 else None)
        return KeptBlock.from_cubes(variable, levels, cubes, encoded=True), allowed

    def _sparse_action_block(self, variable: int, cubes: Sequence[ActionCube]) -> tuple[KeptBlock | None, list[bool]]:
        """`block` for action cubes, from their changes to the no-action cube they share: the
        no-action cube is the base, so each action costs its one or two changed atoms."""
        fixed = self.answer_sets.fixed
        level_of = self.answer_sets.level_of
        groups: dict[tuple[int, ...], list[int]] = {}
        for i, cube in enumerate(cubes):
            groups.setdefault(cube.base, []).append(i)
        if len(groups) > 1:
            raise ValueError("action cubes of one block share their no-action cube")
        base_literals = cubes[0].base
        truth = {abs(lit): lit > 0 for lit in base_literals}
        atoms = sorted((a for a in truth if a not in fixed), key=level_of.__getitem__)
        index = {a: i for i, a in enumerate(atoms)}
        levels = tuple(level_of[a] for a in atoms)
        base = tuple(truth[a] for a in atoms)
        wrong = {a for a, v in truth.items() if a in fixed and fixed[a] != v}
        allowed = []
        flips: list[tuple[int, ...] | None] = []
        for cube in cubes:
            changed = {abs(lit): lit > 0 for lit in cube.changes.values()}
            possible = all(fixed[a] == v for a, v in changed.items() if a in fixed) and wrong <= changed.keys()
            allowed.append(possible)
            flips.append(tuple(sorted(index[a] for a, v in changed.items() if a in index and v != truth[a]))
                         if possible else None)
        if not levels:
            return None, allowed
        return KeptBlock(variable, levels, base, tuple(flips)), allowed


def determined_atoms(grounding: Grounding, values: Mapping[Symbol, bool]) -> dict[Atom, bool]:
    """Atoms of a grounding with the same value in all its stable models (rigid constants)."""
    if not values:
        return {}
    return {atom: values[symbol] for atom, symbol in grounding.program.symbols.items() if symbol in values}


def _compile(name: str, grounding: Grounding, source: LpmlnProgram, excluded: frozenset[Atom] = frozenset(),
             determined: Mapping[Atom, bool] | None = None, *, encode_values: bool = True) -> CompiledProgram:
    signature = classify(grounding.program, source)
    variables = [a for a in grounding.program.atoms() if a not in excluded]
    order = choose_order(grounding.program, signature, variables)
    actions = {a for a, r in signature.roles.items() if isinstance(r, ConstantAtom) and r.constant.kind == Kind.ACTION}
    # the actions, then each fluent's and observation constant's values at one step
    care = [actions, *(set(block.atoms) for block in order.blocks
                       if block.kind in (Kind.FLUENT.value, Kind.OBSERVATION.value) and len(block.atoms) > 1)]
    answer_sets = build_answer_sets(grounding.program, order, excluded=excluded, care=care,
                                    determined=determined or {}, name=name, encode=encode_values)
    return CompiledProgram(name, grounding, signature, order, answer_sets, excluded)


# ---------------------------------------------------------------------------------------
# Direct utility atoms: rewards as tables, outside the diagrams
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DirectUtility:
    """A step-1 utility atom whose rules mention only fluents and actions."""

    value: Fraction
    bodies: tuple[tuple[int, ...], ...]


def direct_utilities(program: GroundProgram, signature: Signature,
                     determined: Mapping[Atom, bool] | None = None) -> dict[Atom, DirectUtility]:
    """The utility atoms that can be left out of D1's diagram.

    An atom qualifies if it occurs in no body, every rule deriving it is a normal rule,
    and every body literal is a fluent or step-0 action atom (or a fact, or an atom with
    the same value in every stable model: a rigid constant).
    """
    determined = determined or {}
    in_body: set[Atom] = set()
    rules_of: dict[Atom, list[GroundRule | GroundWeightRule]] = {}
    for rule in program.all_rules():
        if isinstance(rule, GroundRule):
            in_body.update(abs(lit) for lit in rule.body)
        else:
            in_body.update(abs(lit) for lit, _ in rule.body)
        for head in rule.head:
            rules_of.setdefault(head, []).append(rule)
    result: dict[Atom, DirectUtility] = {}
    for atom, role in signature.roles.items():
        if not isinstance(role, UtilityAtom) or role.step != 1 or atom in in_body:
            continue
        bodies = []
        ok = True
        for rule in rules_of.get(atom, []):
            if not isinstance(rule, GroundRule) or rule.choice or len(rule.head) != 1:
                ok = False
                break
            body = []
            dead = False
            for literal in rule.body:
                a = abs(literal)
                if a in program.facts or a in determined:
                    if (literal > 0) != (a in program.facts or determined[a]):
                        dead = True
                    continue
                other = signature.roles.get(a)
                if not (isinstance(other, ConstantAtom) and (
                        other.constant.kind == Kind.FLUENT or (other.constant.kind == Kind.ACTION and other.step == 0))):
                    ok = False
                    break
                body.append(literal)
            if not ok:
                break
            if not dead:
                bodies.append(tuple(body))
        if ok:
            result[atom] = DirectUtility(role.value, tuple(bodies))
    return result


# ---------------------------------------------------------------------------------------
# The compilation
# ---------------------------------------------------------------------------------------


@dataclass
class Diagrams:
    """The ADDs of Definition 1 (see the module docstring) and their variables."""

    manager: AddManager
    action: int
    fluent_now: tuple[int, ...]
    fluent_next: tuple[int, ...]
    observation_next: tuple[int, ...]
    observation_now: tuple[int, ...]
    states: Node
    observations: Node
    initial: Node
    transition: Node
    transition_weight: Node
    indirect_reward: Node
    observation: Node
    observation_weight: Node
    reward_terms: list[tuple[tuple[int, ...], np.ndarray]] = field(default_factory=list)


class SymbolicCompilation:
    """One symbolic compilation of a program (the state of the diagrams between stages)."""

    def __init__(self, source: LpmlnProgram, *, progress: Progress = QUIET,
                 statistics: Callable[[str, int], None] | Callable[[str, float], None] | None = None,
                 encode_values: bool = True) -> None:
        """`encode_values=False` keeps every value atom its own BDD variable (one-hot), for
        comparing with the logarithmic encoding of :mod:`pbcp_dd.diagrams.encoding`."""
        self.source = source
        self._diagrams: Diagrams | None = None
        self.progress = progress
        self.statistics: Callable[[str, float], None] = statistics or (lambda _key, _value: None)  # type: ignore[assignment]
        started = time.perf_counter()
        g0 = Grounding(source, 0)
        g_init = Grounding(source, 0, with_init=True) if source.has_init else None
        g1 = Grounding(source, 1)
        rigid0 = determined_atoms(g0, check_rigid_constants(g0, "D0"))
        rigid1 = determined_atoms(g1, check_rigid_constants(g1, "D1"))
        require_d0_models(g0)
        require_d1_models(g1)
        self.statistics("ground_seconds", time.perf_counter() - started)

        started = time.perf_counter()
        self.d0 = _compile("D0", g0, source, determined=rigid0, encode_values=encode_values)
        signature0 = self.d0.signature
        self.fluents = ConstantSlots(*domains_of(signature0, Kind.FLUENT))
        self.observations_slots = ConstantSlots(*domains_of(signature0, Kind.OBSERVATION))
        self.init = (_compile("D_init ∪ D0", g_init, source, encode_values=encode_values)
                     if g_init is not None else None)
        signature1 = classify(g1.program, source)
        self.direct = direct_utilities(g1.program, signature1, rigid1)
        self.d1 = _compile("D1", g1, source, frozenset(self.direct), rigid1, encode_values=encode_values)
        self.statistics("bdd_seconds", time.perf_counter() - started)
        for name, compiled in (("d0", self.d0), ("init", self.init), ("d1", self.d1)):
            if compiled is not None:
                self.statistics(f"{name}_bdd_nodes", compiled.answer_sets.node_count)
                self.statistics(f"{name}_bdd_variables", compiled.answer_sets.variable_count)

    # --- checks shared with enumeration --------------------------------------------------

    def _decoder(self, compiled: CompiledProgram, required: set[int], utility_step: int | None = None) -> Decoder:
        return Decoder.build(compiled.name, compiled.signature, self.source, self.fluents,
                             self.observations_slots, required=required, utility_step=utility_step)

    def _check_values(self, compiled: CompiledProgram, decoder: Decoder) -> None:
        """Each constant of the required slots has exactly one value, none outside D0's."""
        bdd = compiled.bdd
        suspect = bdd.false
        for _message, atom in decoder.unknown.values():
            suspect |= compiled.answer_sets.var(atom)
        for slot in decoder.required_slots:
            slots = decoder.slots(slot)
            for position, constant in enumerate(slots.constants):
                if constant.by_presence:
                    continue
                atoms = [a for (s, p, _), a in decoder.atoms.items() if s == slot and p == position]
                functions = [compiled.answer_sets.var(a) for a in atoms]
                none = bdd.true
                for f in functions:
                    none &= ~f
                suspect |= none
                later = bdd.false  # two values at once, in a linear number of operations
                for f in reversed(functions):
                    suspect |= f & later
                    later |= f
        if (compiled.answer_sets.root & suspect) == bdd.false:
            return
        error = canonical_input_error(decoder, lambda literals: compiled.satisfiable(literals))
        if error is not None:
            raise error

    def _state_literals(self, compiled: CompiledProgram, step: int) -> Callable[[ValueTuple], list[int]]:
        cubes = [compiled.constant_cubes(c, step, d) for c, d in zip(self.fluents.constants, self.fluents.domains, strict=True)]

        def literals(state: ValueTuple) -> list[int]:
            return [lit for cube, value in zip(cubes, state, strict=True) for lit in cube[value]]

        return literals

    # --- the diagrams -------------------------------------------------------------------

    @guarded("the ADDs of S, T, O and R (weighted counting on the BDDs)")
    def diagrams(self) -> Diagrams:
        """Check the assumptions and compute all ADDs."""
        if self._diagrams is not None:
            return self._diagrams
        started = time.perf_counter()
        source = self.source
        decoder0 = self._decoder(self.d0, {S0, O0})
        self._check_values(self.d0, decoder0)
        if self.d0.answer_sets.root == self.d0.bdd.false:
            raise without_models(D0_WITHOUT_MODELS, D0_HINT, source, 0)
        init_decoder = None
        if self.init is not None:
            init_decoder = self._decoder(self.init, {S0, INITPF})
            self._check_values(self.init, init_decoder)
        decoder1 = self._decoder(self.d1, {S0, S1, O1, PF}, utility_step=1)
        self.pfs = decoder1.pfs
        self.actions = self._actions(decoder1)

        manager, action_var, now, nxt, obs_next, obs_now = self._declare_variables()
        self.manager = manager

        # S, Ω and the state weights of D0
        d0_blocks = self._fluent_blocks(self.d0, 0, now) + self._observation_blocks(self.d0, 0, obs_now)
        state_weights = self._count(self.d0, d0_blocks[: len(now)], self.d0.soft_weights(source))[0]
        states = manager.threshold(state_weights)
        self._states_add = (states, list(now))
        observations = manager.threshold(self._count(self.d0, d0_blocks[len(now):], {})[0])

        # b0 and Assumption 3
        if self.init is not None:
            assert init_decoder is not None
            initial_weight = self._initial(init_decoder, now, states)
        else:
            initial_weight = state_weights

        # D1
        self._check_values(self.d1, decoder1)
        self._check_concurrency(decoder1)
        soft = self.d1.soft_weights(source)
        utilities = self._indirect_utilities()
        action_block = self._action_block(action_var)
        trans_blocks = [action_block, *self._interleaved(self.d1, now, nxt)]
        weight, value = self._count(self.d1, trans_blocks, soft, utilities)
        self._check_transitions(now, nxt, states, observations, obs_next)
        obs_blocks = [action_block, *self._fluent_blocks(self.d1, 1, nxt), *self._observation_blocks(self.d1, 1, obs_next)]
        obs_weight = self._count(self.d1, obs_blocks, soft)[0]

        # warned after the checks, as the enumeration does, so that every method says the same
        warn_never_executable((a for a, _ in self._candidates), self.actions, self.source)
        # the ratios of Definition 1
        w_sa = manager.sum_out(weight, nxt)
        underflow = manager.multiply(states, manager.subtract(manager.one, manager.threshold(w_sa)))
        for key, _ in manager.items(underflow, [action_var, *now]):
            raise weights_underflow(action_name(self.actions[key[0]]), self.fluents.describe(tuple(key[1:])))
        transition = manager.divide(weight, w_sa)
        indirect_reward = manager.divide(value, weight)
        w_as2 = manager.sum_out(obs_weight, obs_next)
        observation = manager.divide(obs_weight, w_as2)
        diagrams = Diagrams(
            manager, action_var, tuple(now), tuple(nxt), tuple(obs_next), tuple(obs_now),
            states, observations, initial_weight, transition, weight, indirect_reward, observation, w_as2,
        )
        diagrams.reward_terms = self._direct_reward_terms(action_var, now, nxt)
        self.statistics("diagram_seconds", time.perf_counter() - started)
        self.statistics("add_nodes", manager.node_count())
        self._diagrams = diagrams
        return diagrams

    def _declare_variables(self) -> tuple[AddManager, int, list[int], list[int], list[int], list[int]]:
        """ADD variables in the order of D1's blocks (the weighted counts build nodes top down)."""
        manager = AddManager()
        wanted: list[tuple[str, int]] = []
        for block in self.d1.order.blocks:
            if block.kind == "actions":
                wanted.append(("action", max(1, len(self.actions))))
            elif block.constant is not None and block.kind in (Kind.FLUENT.value, Kind.OBSERVATION.value):
                if block.kind == Kind.OBSERVATION.value and block.step != 1:
                    continue
                slots = self.fluents if block.kind == Kind.FLUENT.value else self.observations_slots
                if block.constant in slots.constants:
                    wanted.append((_add_name(block.constant, block.step),
                                   len(slots.domains[slots.constants.index(block.constant)])))
        names = {name for name, _ in wanted}
        if "action" not in names:
            wanted.insert(0, ("action", max(1, len(self.actions))))
        for constant, domain in zip(self.fluents.constants, self.fluents.domains, strict=True):
            for step in (0, 1):
                if _add_name(constant, step) not in names:
                    wanted.append((_add_name(constant, step), len(domain)))
        for constant, domain in zip(self.observations_slots.constants, self.observations_slots.domains, strict=True):
            if _add_name(constant, 1) not in names:
                wanted.append((_add_name(constant, 1), len(domain)))
        for constant, domain in zip(self.observations_slots.constants, self.observations_slots.domains, strict=True):
            wanted.append((_add_name(constant, 0), len(domain)))
        for name, size in wanted:
            manager.declare(name, size)
        now = [manager.variable(_add_name(c, 0)) for c in self.fluents.constants]
        nxt = [manager.variable(_add_name(c, 1)) for c in self.fluents.constants]
        obs_next = [manager.variable(_add_name(c, 1)) for c in self.observations_slots.constants]
        obs_now = [manager.variable(_add_name(c, 0)) for c in self.observations_slots.constants]
        return manager, manager.variable("action"), now, nxt, obs_next, obs_now

    def _count(self, compiled: CompiledProgram, blocks: Sequence[tuple[KeptBlock | None, list[bool], int]],
               weights: Mapping[int, tuple[float, float]], utilities: Mapping[int, float] | None = None) -> tuple[Node, Node]:
        manager = self.manager
        kept = sorted((b for b, _, _ in blocks if b is not None), key=lambda b: b.levels[0])
        counted = weighted_count(compiled.flat(), manager, kept, weights, utilities,
                                 level_count=compiled.answer_sets.variable_count)
        w, v = counted.weight, counted.value  # up to 2**counted.exponent, which every ratio cancels
        for block, allowed, variable in blocks:
            if block is None or not all(allowed):
                mask = manager.projection(variable, [1.0 if a else 0.0 for a in allowed])
                w, v = manager.multiply(w, mask), manager.multiply(v, mask)
        return w, v

    def _fluent_blocks(self, compiled: CompiledProgram, step: int, variables: Sequence[int]) -> list[tuple[KeptBlock | None, list[bool], int]]:
        result = []
        for constant, domain, variable in zip(self.fluents.constants, self.fluents.domains, variables, strict=True):
            block, allowed = compiled.block(variable, compiled.constant_cubes(constant, step, domain),
                                            compiled.signature.constant_atoms(constant, step).values())
            result.append((block, allowed, variable))
        return result

    def _observation_blocks(self, compiled: CompiledProgram, step: int, variables: Sequence[int]) -> list[tuple[KeptBlock | None, list[bool], int]]:
        result = []
        slots = self.observations_slots
        for constant, domain, variable in zip(slots.constants, slots.domains, variables, strict=True):
            block, allowed = compiled.block(variable, compiled.constant_cubes(constant, step, domain),
                                            compiled.signature.constant_atoms(constant, step).values())
            result.append((block, allowed, variable))
        return result

    def _interleaved(self, compiled: CompiledProgram, now: Sequence[int], nxt: Sequence[int]) -> list[tuple[KeptBlock | None, list[bool], int]]:
        first = self._fluent_blocks(compiled, 0, now)
        second = self._fluent_blocks(compiled, 1, nxt)
        return [b for pair in zip(first, second, strict=True) for b in pair]

    # --- actions ------------------------------------------------------------------------

    def _action_cubes(self) -> list[tuple[Action, ActionCube]]:
        """Program literals of every candidate action assignment (none, then each action)."""
        atoms = self._action_atom_triples()
        none: list[int] = []
        positions: list[int] = []
        for _, true_atom, false_atom in atoms:
            positions.append(len(none))
            if true_atom is not None:
                none.append(-true_atom)
            if false_atom is not None:
                none.append(false_atom)
        base = tuple(none)
        candidates: list[tuple[Action, ActionCube]] = [(None, ActionCube(base, {}))]
        for (constant, true_atom, false_atom), position in zip(atoms, positions, strict=True):
            if true_atom is None:
                continue
            changes = {position: true_atom}
            if false_atom is not None:
                changes[position + 1] = -false_atom
            candidates.append((constant, ActionCube(base, changes)))
        return candidates

    def _actions(self, decoder: Decoder) -> tuple[Action, ...]:
        """A: the candidate assignments that have an answer set of D1."""
        del decoder
        self._candidates = self._action_cubes()
        block, allowed = self.d1.block(0, [literals for _, literals in self._candidates])
        if not any(allowed):
            # atoms fixed by the grounding (two action facts) rule out every candidate: no
            # assignment with at most one action has a model, and the walker has no base cube
            found = []
        elif block is None:
            found = [a for (a, _), ok in zip(self._candidates, allowed, strict=True) if ok and self.d1.satisfiable([])]
        elif block.levels[0] == 0:
            flat = self.d1.flat()
            ends = BlockWalker(flat, block).endpoints(flat.root)
            found = [a for (a, _), end in zip(self._candidates, ends, strict=True) if not flat.is_false(end)]
        else:
            found = [a for a, literals in self._candidates if self.d1.satisfiable(literals)]
        return sort_actions(found)

    def _action_block(self, variable: int) -> tuple[KeptBlock | None, list[bool], int]:
        by_action = dict(self._candidates)
        block, allowed = self.d1.block(variable, [by_action[a] for a in self.actions])
        return block, allowed, variable

    def _check_concurrency(self, decoder: Decoder) -> None:
        bdd = self.d1.bdd
        pairs = [(c, a) for c, a in zip(decoder.actions, decoder.action_atoms, strict=True)]
        if len(pairs) < 2:
            return
        at_least_two = threshold(bdd, [(self.d1.answer_sets.var(a), 1) for _, a in pairs], 2,
                                 bdd_level)
        within = self.d1.answer_sets.root & at_least_two
        if within == bdd.false:
            return
        states = sorted(self._state_list())
        violation = concurrency_violation(
            self.source, sorted(pairs, key=lambda p: p[0].sort_key), states, self._state_literals(self.d1, 0),
            lambda literals: self.d1.satisfiable(literals, within), self.fluents,
        )
        if violation is not None:
            raise violation

    def _state_list(self) -> list[ValueTuple]:
        """The states of D0, enumerated (used on error paths and by the flat model)."""
        states, variables = self._states_add
        return [s for s, _ in self.manager.items(states, variables)]

    # --- initial belief -------------------------------------------------------------------

    def _initial(self, decoder: Decoder, now: Sequence[int], states: Node) -> Node:
        """b0 weights from D_init ∪ D0, with Assumption 3 checked on the BDD."""
        assert self.init is not None
        manager = self.manager
        init = self.init
        blocks = self._fluent_blocks(init, 0, now)
        weight = self._count(init, blocks, init.soft_weights(self.source))[0]
        outside = manager.multiply(manager.threshold(weight), manager.subtract(manager.one, states))
        bad = add_lexmin(manager, outside, list(now))
        if bad is not None:
            raise InputError(f"the initial state {{{self.fluents.describe(bad)}}} is not a state of D0",
                             notes=["D_init ∪ D0 can only select states of D0"])
        if decoder.initpfs.constants:
            self._check_initpf(decoder)
        if manager.max_value(weight) <= 0.0:
            raise violations.no_initial_states(self.source)
        return weight

    def _check_initpf(self, decoder: Decoder) -> None:
        assert self.init is not None
        init = self.init
        bdd = init.bdd
        initpfs = decoder.initpfs
        keep_atoms = set()
        initpf_cubes = []
        for constant, domain in zip(initpfs.constants, initpfs.domains, strict=True):
            cubes = init.constant_cubes(constant, 0, domain)
            initpf_cubes.append(cubes)
            keep_atoms |= {abs(lit) for cube in cubes for lit in cube}
        state_cubes = [init.constant_cubes(c, 0, d) for c, d in zip(self.fluents.constants, self.fluents.domains, strict=True)]
        state_atoms = {abs(lit) for cubes in state_cubes for cube in cubes for lit in cube}
        relation = _project(init, keep_atoms | state_atoms)
        two = _branching(init, relation, state_atoms)
        if two != bdd.false:
            chosen = lexmin(lambda lits: init.satisfiable(lits, two), initpf_cubes)
            assert chosen is not None
            literals = [lit for cubes, v in zip(initpf_cubes, chosen, strict=True) for lit in cubes[v]]
            within = relation & init.answer_sets.cube(literals)
            first = lexmin(lambda lits: init.satisfiable(lits, within), state_cubes)
            assert first is not None
            first_literals = [lit for cubes, v in zip(state_cubes, first, strict=True) for lit in cubes[v]]
            second = lexmin(lambda lits: init.satisfiable(lits, within & ~init.answer_sets.cube(first_literals)), state_cubes)
            assert second is not None
            raise violations.two_initial_states(self.source, tuple(chosen), tuple(first), tuple(second),
                                                self.fluents, initpfs)
        valid = _exactly_one_each(init, initpf_cubes)
        covered = bdd.exist(_names(init, state_atoms), relation)
        missing = valid & ~covered
        if missing != bdd.false:
            chosen = lexmin(lambda lits: (missing & init.answer_sets.cube(lits)) != bdd.false, initpf_cubes)
            assert chosen is not None
            raise violations.no_initial_state(self.source, tuple(chosen), initpfs)

    # --- D1 checks ------------------------------------------------------------------------

    def _check_transitions(self, now: Sequence[int], nxt: Sequence[int], states: Node, observations: Node,
                           obs_next: Sequence[int]) -> None:
        """Assumption 2 and the agreement of D1 with D0's states and observations."""
        d1 = self.d1
        bdd = d1.bdd
        manager = self.manager
        fluents = self.fluents
        state0 = [d1.constant_cubes(c, 0, d) for c, d in zip(fluents.constants, fluents.domains, strict=True)]
        state1 = [d1.constant_cubes(c, 1, d) for c, d in zip(fluents.constants, fluents.domains, strict=True)]
        pf_cubes = [d1.constant_cubes(c, 0, d) for c, d in zip(self.pfs.constants, self.pfs.domains, strict=True)]
        by_action = dict(self._candidates)
        action_cubes = [by_action[a] for a in self.actions]
        atoms_of = lambda cubes: {abs(lit) for block in cubes for cube in block for lit in cube}  # noqa: E731
        x0, x1, pf = atoms_of(state0), atoms_of(state1), atoms_of(pf_cubes)
        act = {abs(lit) for lit in by_action[None]}  # every action cube has the same atoms
        relation = _project(d1, x0 | x1 | pf | act)

        # two successors (the first (s, a, pf) in canonical order)
        two = _branching(d1, relation, x1)
        if two != bdd.false:
            choice = lexmin(lambda lits: d1.satisfiable(lits, two), [*state0, action_cubes, *pf_cubes])
            assert choice is not None
            s = tuple(choice[: len(state0)])
            a = self.actions[choice[len(state0)]]
            p = tuple(choice[len(state0) + 1:])
            literals = _literals([*state0, action_cubes, *pf_cubes], choice)
            within = relation & d1.answer_sets.cube(literals)
            first = lexmin(lambda lits: d1.satisfiable(lits, within), state1)
            assert first is not None
            rest = within & ~d1.answer_sets.cube(_literals(state1, first))
            second = lexmin(lambda lits: d1.satisfiable(lits, rest), state1)
            assert second is not None
            raise violations.two_successors(self.source, s, a, p, tuple(first), tuple(second), fluents, self.pfs)
        # successors, step-0 states and observations must be those of D0
        state_bdd_0 = add_to_bdd(manager, states, bdd, self._variable_cubes(d1, now, state0))
        state_bdd_1 = add_to_bdd(manager, states, bdd, self._variable_cubes(d1, now, state1))
        successors = bdd.exist(_names(d1, x0 | pf | act), relation)
        outside = successors & ~state_bdd_1
        if outside != bdd.false:
            bad = lexmin(lambda lits: (outside & d1.answer_sets.cube(lits)) != bdd.false, state1)
            raise InputError(f"the successor {{{fluents.describe(tuple(bad or ()))}}} in D1 is not a state of D0",
                             notes=["the states are the stable models of D0; a transition must lead to a state "
                                    "(check the static laws at step 1)"])
        sources = bdd.exist(_names(d1, x1 | pf | act), relation)
        outside = sources & ~state_bdd_0
        if outside != bdd.false:
            bad = lexmin(lambda lits: (outside & d1.answer_sets.cube(lits)) != bdd.false, state0)
            raise InputError(f"the assignment {{{fluents.describe(tuple(bad or ()))}}} at step 0 of D1 is not a state of D0",
                             notes=["D1 must contain the rules of D0 at step 0"])
        obs_slots = self.observations_slots
        obs1 = [d1.constant_cubes(c, 1, d) for c, d in zip(obs_slots.constants, obs_slots.domains, strict=True)]
        o_atoms = atoms_of(obs1)
        seen_obs = _project(d1, o_atoms)
        allowed_obs = add_to_bdd(manager, observations, bdd, self._variable_cubes(d1, self._obs_now_vars(), obs1))
        outside = seen_obs & ~allowed_obs
        if outside != bdd.false:
            bad = lexmin(lambda lits: (outside & d1.answer_sets.cube(lits)) != bdd.false, obs1)
            raise InputError(f"the observation {{{obs_slots.describe(tuple(bad or ()))}}} at step 1 of D1 is not an "
                             "observation of D0",
                             notes=["Ω consists of the observation assignments of the stable models of D0"])
        # no successor: for a in A, s in S, pf assignment (in this order)
        valid = state_bdd_0 & _exactly_one_each(d1, pf_cubes)
        actions_any = self._action_set()
        has_successor = bdd.exist(_names(d1, x1), relation)
        missing = valid & actions_any & ~has_successor
        if missing != bdd.false:
            choice = lexmin(lambda lits: (missing & d1.answer_sets.cube(lits)) != bdd.false,
                            [action_cubes, *state0, *pf_cubes])
            assert choice is not None
            a = self.actions[choice[0]]
            s = tuple(choice[1: 1 + len(state0)])
            p = tuple(choice[1 + len(state0):])
            raise violations.no_successor(self.source, s, a, p, fluents, self.pfs)

    def _action_set(self) -> Function:
        """The BDD of the action assignments in A (no action or one, t and f atoms agreeing)."""
        d1 = self.d1
        bdd = d1.bdd
        pairs = self._action_atom_triples()
        var = d1.answer_sets.var
        trues = [var(t) for _, t, _ in pairs if t is not None]
        result = ~threshold(bdd, [(f, 1) for f in trues], 2, bdd_level)
        # the t and f atoms of an action disagree
        agree = [(var(t) & ~var(f)) | (~var(t) & var(f)) for _, t, f in pairs if t is not None and f is not None]
        result &= conjoin(bdd, agree)
        chosen = set(self.actions)
        if None not in chosen:
            none = bdd.true
            for f in trues:
                none &= ~f
            result &= ~none
        for constant, t, _ in pairs:
            if t is not None and constant not in chosen:
                result &= ~d1.answer_sets.var(t)
        return result

    def _action_atom_triples(self) -> list[tuple[Constant, int | None, int | None]]:
        signature = self.d1.signature
        triples: list[tuple[Constant, int | None, int | None]] = []
        for constant in signature.of_kind(Kind.ACTION):
            by_value = signature.constant_atoms(constant, 0)
            if constant.by_presence:
                triples.append((constant, by_value.get(TRUE), None))
            else:
                triples.append((constant, next((a for v, a in by_value.items() if str(v) == "t"), None),
                                next((a for v, a in by_value.items() if str(v) == "f"), None)))
        return triples

    def _obs_now_vars(self) -> list[int]:
        return [self.manager.variable(_add_name(c, 0)) for c in self.observations_slots.constants]

    def _variable_cubes(self, compiled: CompiledProgram, variables: Sequence[int],
                        cubes: Sequence[Sequence[Sequence[int]]]) -> dict[int, list[Function]]:
        return {var: [compiled.answer_sets.cube(cube) for cube in block] for var, block in zip(variables, cubes, strict=True)}

    # --- rewards ---------------------------------------------------------------------------

    def _indirect_utilities(self) -> dict[int, float]:
        utilities = {}
        for atom, role in self.d1.signature.roles.items():
            if isinstance(role, UtilityAtom) and role.step == 1 and atom not in self.direct:
                level = self.d1.level(atom)
                if level is not None:
                    utilities[level] = float(role.value)
                elif self.d1.answer_sets.fixed.get(atom):
                    self._constant_utility = getattr(self, "_constant_utility", 0.0) + float(role.value)
        return utilities

    def _direct_reward_terms(self, action_var: int, now: Sequence[int], nxt: Sequence[int]) -> list[tuple[tuple[int, ...], np.ndarray]]:
        """Σ of the direct utility atoms as tables, one per set of variables they read."""
        manager = self.manager
        signature = self.d1.signature
        fluent_index = {c: i for i, c in enumerate(self.fluents.constants)}
        action_index = {a: i for i, a in enumerate(self.actions)}
        action_members: dict[Constant, np.ndarray] = {}
        for constant in signature.of_kind(Kind.ACTION):
            member = np.zeros(len(self.actions), dtype=bool)
            if constant in action_index:
                member[action_index[constant]] = True
            action_members[constant] = member
        value_members: dict[tuple[int, Symbol], np.ndarray] = {}
        sizes = manager.sizes
        terms: dict[tuple[int, ...], np.ndarray] = {}
        constant_reward = getattr(self, "_constant_utility", 0.0)
        for _atom, utility in sorted(self.direct.items()):
            masks_per_body = []
            for body in utility.bodies:
                masks: dict[int, np.ndarray] = {}
                possible = True
                for literal in body:
                    role = signature.roles[abs(literal)]
                    assert isinstance(role, ConstantAtom)
                    constant = role.constant
                    if constant.kind == Kind.FLUENT:
                        position = fluent_index.get(constant)
                        if position is None:
                            possible = False
                            break
                        variable = (now if role.step == 0 else nxt)[position]
                        cached = value_members.get((position, role.value))
                        if cached is None:
                            cached = np.array([value == role.value for value in self.fluents.domains[position]])
                            value_members[position, role.value] = cached
                        member = cached
                    else:
                        variable = action_var
                        chosen = action_members[constant]
                        is_true_atom = constant.by_presence or str(role.value) == "t"
                        member = chosen if is_true_atom else ~chosen
                    if literal < 0:
                        member = ~member
                    masks[variable] = masks.get(variable, np.ones(sizes[variable], dtype=bool)) & member
                if possible and all(m.any() for m in masks.values()):
                    masks_per_body.append({v: m for v, m in masks.items() if not m.all()})
            if not masks_per_body:
                continue
            support = tuple(sorted({v for masks in masks_per_body for v in masks}))
            shape = tuple(sizes[v] for v in support)
            # the indicator of the bodies' union on the box of the values they mention, added
            # there (each cell gets the same addition as with a full-size indicator; one full
            # table per utility atom made 20,000 deliveries quadratic)
            boxes = [tuple(np.nonzero(masks[v])[0] if v in masks else np.arange(sizes[v]) for v in support)
                     for masks in masks_per_body]
            box = tuple(np.unique(np.concatenate([b[i] for b in boxes])) for i in range(len(support)))
            position_in_box = [np.full(size, -1) for size in shape]
            for i, values in enumerate(box):
                position_in_box[i][values] = np.arange(len(values))
            indicator = np.zeros(tuple(len(values) for values in box), dtype=bool)
            for index in boxes:
                indicator[np.ix_(*(position_in_box[i][values] for i, values in enumerate(index)))] = True
            table = terms.get(support)
            if table is None:
                table = np.zeros(shape, dtype=np.float64)
                terms[support] = table
            table[np.ix_(*box)] += float(utility.value) * indicator
        if constant_reward:
            terms.setdefault((), np.zeros((), dtype=np.float64))
            terms[()] += constant_reward
        return sorted(terms.items())

    # --- the flat model -----------------------------------------------------------------------

    @guarded("the flat POMDP (every state, observation and entry of T, O and R)")
    def flat(self, discount: float) -> FlatPomdp:
        """The flat POMDP of Definition 1 (states, observations and entries enumerated)."""
        d = self.diagrams()
        manager = d.manager
        check_flat_room(manager, d.states, d.fluent_now, self.fluents.constants)
        states = [s for s, _ in manager.items(d.states, list(d.fluent_now))]
        observations = [o for o, _ in manager.items(d.observations, list(d.observation_now))]
        vocabulary = Vocabulary.build(self.fluents.constants, self.fluents.domains,
                                      self.observations_slots.constants, self.observations_slots.domains,
                                      states, observations, self.actions)
        n_s, n_a, n_o = len(vocabulary.states), len(vocabulary.actions), len(vocabulary.observations)
        state_index = vocabulary.state_index
        k = len(d.fluent_now)
        trans_vars = sorted([d.action, *d.fluent_now, *d.fluent_next])
        at = {v: i for i, v in enumerate(trans_vars)}
        a_pos, s_pos, s2_pos = at[d.action], [at[v] for v in d.fluent_now], [at[v] for v in d.fluent_next]
        entries_t: list[tuple[int, int, int]] = []
        values_t: list[float] = []
        for key, p in manager.items(d.transition, trans_vars):
            s = tuple(key[i] for i in s_pos)
            s2 = tuple(key[i] for i in s2_pos)
            entries_t.append((key[a_pos], state_index[s], state_index[s2]))
            values_t.append(p)
        index_t = np.array(entries_t, dtype=np.int64).reshape(-1, 3)
        trans = SparseTensor3.from_arrays((n_a, n_s, n_s), index_t, np.array(values_t))
        # rewards: indirect (diagram) + direct terms, at the transitions
        reward_values = np.zeros(len(trans), dtype=np.float64)
        if manager.max_abs_difference(d.indirect_reward, manager.zero) > 0.0:
            reward_lookup = {}
            for key, r in manager.items(d.indirect_reward, trans_vars):
                s = tuple(key[i] for i in s_pos)
                s2 = tuple(key[i] for i in s2_pos)
                if s in state_index and s2 in state_index:
                    reward_lookup[key[a_pos], state_index[s], state_index[s2]] = r
            reward_values += np.array([reward_lookup.get(tuple(e), 0.0) for e in trans.index.tolist()])
        if d.reward_terms:
            state_array = np.array(vocabulary.states, dtype=np.int64).reshape(n_s, k)
            columns = {d.action: trans.index[:, 0]}
            for i in range(k):
                columns[d.fluent_now[i]] = state_array[trans.index[:, 1], i]
                columns[d.fluent_next[i]] = state_array[trans.index[:, 2], i]
            for support, table in d.reward_terms:
                if not support:
                    reward_values += float(table)
                    continue
                reward_values += table[tuple(columns[v] for v in support)]
        reward = SparseTensor3.from_arrays((n_a, n_s, n_s), trans.index, reward_values)
        # observations; undefined rows get the all-NA observation
        obs_vars = sorted([d.action, *d.fluent_next, *d.observation_next])
        at = {v: i for i, v in enumerate(obs_vars)}
        a_pos, s2_pos, o_pos = at[d.action], [at[v] for v in d.fluent_next], [at[v] for v in d.observation_next]
        entries_o: list[tuple[int, int, int]] = []
        values_o: list[float] = []
        observation_index = vocabulary.observation_index
        for key, p in manager.items(d.observation, obs_vars):
            s2 = tuple(key[i] for i in s2_pos)
            o = tuple(key[i] for i in o_pos)
            if s2 not in state_index:
                continue
            entries_o.append((key[a_pos], state_index[s2], observation_index[o]))
            values_o.append(p)
        defined = set()
        reach_vars = sorted([d.action, *d.fluent_next])
        at = {v: i for i, v in enumerate(reach_vars)}
        for key, _ in manager.items(manager.threshold(d.observation_weight), reach_vars):
            s2 = tuple(key[at[v]] for v in d.fluent_next)
            if s2 in state_index:
                defined.add((key[at[d.action]], state_index[s2]))
        filled = []
        na = vocabulary.all_na_observation()
        for a in range(n_a):
            for target in range(n_s):
                if (a, target) in defined:
                    continue
                if na is None or na not in observation_index:
                    raise ModelError(
                        f"the observation of next state {{{vocabulary.describe_state(vocabulary.states[target])}}} "
                        f"under action {action_name(vocabulary.actions[a])} is undefined (the state is not "
                        "reachable by the action), and the all-NA observation that fills such rows is not in Ω",
                        notes=["allow every observation constant to be NA at once in D0"],
                    )
                entries_o.append((a, target, observation_index[na]))
                values_o.append(1.0)
                filled.append((a, target))
        observation = SparseTensor3.from_arrays((n_a, n_s, n_o), np.array(entries_o, dtype=np.int64).reshape(-1, 3), np.array(values_o))
        initial = np.zeros(n_s, dtype=np.float64)
        total = 0.0
        for key, w in manager.items(d.initial, list(d.fluent_now)):
            if key in state_index:
                initial[state_index[key]] += w
                total += w
        initial /= total
        return FlatPomdp(
            discount=discount,
            states=tuple(vocabulary.state_assignment(i) for i in range(n_s)),
            actions=vocabulary.action_names(),
            observations=tuple(vocabulary.observation_assignment(i) for i in range(n_o)),
            initial=initial,
            trans_a_s_s2=trans,
            obs_a_s2_o=observation,
            reward_a_s_s2=reward,
            filled_observation_rows=tuple(sorted(filled)),
            state_constants=tuple(str(c) for c in vocabulary.fluents),
            observation_constants=tuple(str(c) for c in vocabulary.observation_constants),
            notes=tuple(self.d1.signature.warnings),
        )


def _add_name(constant: Constant, step: int) -> str:
    """The ADD variable of a constant at a step; the kind keeps a fluent Q and an observation
    constant Q apart."""
    return f"{constant.kind.prefix}{constant}@{step}"


# ---------------------------------------------------------------------------------------
# BDD helpers
# ---------------------------------------------------------------------------------------


def _names(compiled: CompiledProgram, atoms: Iterable[Atom]) -> list[str]:
    """The BDD variables of `atoms` (an encoded block's bits once)."""
    return list(dict.fromkeys(name for a in atoms for name in compiled.answer_sets.names(a)))


def _project(compiled: CompiledProgram, keep: set[Atom]) -> Function:
    """∃ (all other atoms) of the answer sets: every variable that no kept atom reads."""
    answer_sets = compiled.answer_sets
    kept = set(_names(compiled, keep))
    others = [name for name in _names(compiled, [*answer_sets.level_of, *answer_sets.encoded]) if name not in kept]
    return compiled.bdd.exist(others, answer_sets.root)


def _branching(compiled: CompiledProgram, relation: Function, successor_atoms: set[Atom]) -> Function:
    """The assignments of the other atoms of `relation` that have two successors."""
    levels = sorted({level for a in successor_atoms for level in compiled.answer_sets.levels(a)})
    return two_assignments(compiled.bdd, relation, levels)


def _exactly_one_each(compiled: CompiledProgram, cubes: Sequence[Sequence[Sequence[int]]]) -> Function:
    result = compiled.bdd.true
    for block in cubes:
        one = compiled.bdd.false
        for cube in block:
            one |= compiled.answer_sets.cube(cube)
        result &= one
    return result


def _literals(blocks: Sequence[Sequence[Sequence[int]]], values: Sequence[int]) -> list[int]:
    return [lit for block, v in zip(blocks, values, strict=True) for lit in block[v]]


def add_lexmin(manager: AddManager, f: Node, variables: Sequence[int]) -> tuple[int, ...] | None:
    """The lexicographically smallest assignment (in the order of `variables`) where f ≠ 0."""
    if f == manager.zero:
        return None
    chosen = []
    for variable in variables:
        for value in range(manager.sizes[variable]):
            restricted = manager.restrict(f, {variable: value})
            if restricted != manager.zero:
                chosen.append(value)
                f = restricted
                break
    return tuple(chosen)


def compile_symbolic(
    program: LpmlnProgram,
    discount: float,
    *,
    progress: Progress = QUIET,
    statistics: Callable[[str, int], None] | Callable[[str, float], None] | None = None,
) -> FlatPomdp:
    """Definition 1 by weighted counting on diagrams (the flat model)."""
    compilation = SymbolicCompilation(program, progress=progress, statistics=statistics)
    return compilation.flat(discount)


__all__ = ["NA", "O1", "PF", "S1", "SymbolicCompilation", "compile_symbolic"]
