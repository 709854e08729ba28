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
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from dd.cudd import Function

from ..diagrams.add import AddManager, Node
from ..diagrams.bdd_ops import bdd_level, conjoin, threshold
from ..diagrams.counting import BlockWalker, KeptBlock, add_to_bdd, weighted_count
from ..diagrams.order import BlockKind
from ..errors import InputError
from ..ground.grounder import Grounding
from ..ground.signature import Constant, Kind, classify
from ..lang.program import LpmlnProgram
from ..memory import guarded
from ..model.factored import SparseEntries
from ..model.flat import FlatPomdp
from ..progress import QUIET, Progress
from . import violations
from .canonical import concurrency_violation, lexmin
from .decoder import (
    INITPF,
    O0,
    O1,
    PF,
    S0,
    S1,
    ConstantSlots,
    Decoder,
    canonical_input_error,
)
from .definition import weights_underflow
from .engine import (
    D0_HINT,
    D0_WITHOUT_MODELS,
    require_d0_models,
    require_d1_models,
    warn_never_executable,
    without_models,
)
from .programs import (
    ActionCube,
    CompiledProgram,
    add_lexmin,
    bdd_names,
    branching,
    chosen_literals,
    compile_program,
    determined_atoms,
    exactly_one_each,
    project,
)
from .rigid import check_rigid_constants
from .utilities import direct_reward_terms, direct_utilities, indirect_utilities
from .vocabulary import NA, Action, ValueTuple, action_name, domains_of, sort_actions


@dataclass(frozen=True)
class Diagrams:
    """The ADDs of Definition 1 (see the module docstring), their variables, and A and the pf
    constants they were counted for."""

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
    reward_terms: tuple[tuple[tuple[int, ...], np.ndarray | SparseEntries], ...]
    """Direct reward terms over ADD variables: arrays, or the nonzero cells of a large one."""
    actions: tuple[Action, ...]
    pfs: ConstantSlots


class SymbolicCompilation:
    """One symbolic compilation of a program: D0, D_init ∪ D0 and D1 grounded and compiled
    to BDDs at construction; :meth:`diagrams` counts them (once) into the ADDs of Definition 1."""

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
        with progress.stage("grounding D0 and D1"):
            g0 = Grounding(source, 0)
            g_init = Grounding(source, 0, with_init=True) if source.has_init else None
            g1 = Grounding(source, 1)
            rigid0 = determined_atoms(g0, check_rigid_constants(g0, "D0"))
            rigid1 = determined_atoms(g1, check_rigid_constants(g1, "D1"))
            require_d0_models(g0)
            require_d1_models(g1)
        self.statistics("ground_seconds", time.perf_counter() - started)

        started = time.perf_counter()
        with progress.stage("answer sets of D0 as a BDD"):
            self.d0 = compile_program("D0", g0, source, determined=rigid0, encode_values=encode_values)
            signature0 = self.d0.signature
            self.fluents = ConstantSlots(*domains_of(signature0, Kind.FLUENT))
            self.observations_slots = ConstantSlots(*domains_of(signature0, Kind.OBSERVATION))
            self.init = (compile_program("D_init ∪ D0", g_init, source, encode_values=encode_values)
                         if g_init is not None else None)
        with progress.stage("answer sets of D1 as a BDD"):
            signature1 = classify(g1.program, source)
            self.direct = direct_utilities(g1.program, signature1, rigid1)
            self.d1 = compile_program("D1", g1, source, frozenset(self.direct), rigid1,
                                      encode_values=encode_values, signature=signature1)
        self.statistics("bdd_seconds", time.perf_counter() - started)
        for name, compiled in (("d0", self.d0), ("init", self.init), ("d1", self.d1)):
            if compiled is not None:
                self.statistics(f"{name}_bdd_nodes", compiled.answer_sets.node_count)
                self.statistics(f"{name}_bdd_variables", compiled.answer_sets.variable_count)

    @property
    def actions(self) -> tuple[Action, ...]:
        """A (the diagrams are computed if they were not)."""
        return self.diagrams().actions

    @guarded("the ADDs of S, T, O and R (weighted counting on the BDDs)")
    def diagrams(self) -> Diagrams:
        """Check the assumptions and compute all ADDs (once)."""
        if self._diagrams is None:
            started = time.perf_counter()
            with self.progress.stage("weighted counts: T, O, R and b0 as ADDs"):
                builder = _DiagramBuilder(self)
                self._diagrams = builder.build()
            self.statistics("diagram_seconds", time.perf_counter() - started)
            self.statistics("add_nodes", builder.manager.node_count())
        return self._diagrams

    def flat(self, discount: float) -> FlatPomdp:
        """The flat POMDP of Definition 1 (:func:`pbcp_dd.compile.symbolic_flat.flat_model`)."""
        from .symbolic_flat import flat_model

        return flat_model(self, discount)


class _DiagramBuilder:
    """The weighted counts of one compilation, checked as the enumeration checks its models.

    Construction runs the checks of D0 and D_init and everything later stages read (the
    decoders, A, the ADD variables, S and Ω), in the order the enumeration reports errors;
    :meth:`build` checks D1 and counts it."""

    def __init__(self, compilation: SymbolicCompilation) -> None:
        c = compilation
        self.source, self.d0, self.init, self.d1 = c.source, c.d0, c.init, c.d1
        self.fluents, self.observations_slots, self.direct = c.fluents, c.observations_slots, c.direct
        decoder0 = self._decoder(self.d0, {S0, O0})
        self._check_values(self.d0, decoder0)
        if self.d0.answer_sets.root == self.d0.bdd.false:
            raise without_models(D0_WITHOUT_MODELS, D0_HINT, self.source, 0)
        self.init_decoder = None
        if self.init is not None:
            self.init_decoder = self._decoder(self.init, {S0, INITPF})
            self._check_values(self.init, self.init_decoder)
        self.decoder1 = self._decoder(self.d1, {S0, S1, O1, PF}, utilities=True)
        self.pfs = self.decoder1.pfs
        self.candidates = self._action_cubes()
        self.actions = self._actions()
        self.manager, self.action_var, self.now, self.nxt, self.obs_next, self.obs_now = self._declare_variables()
        # S, Ω and the state weights of D0
        d0_blocks = (self._fluent_blocks(self.d0, 0, self.now)
                     + self._observation_blocks(self.d0, 0, self.obs_now))
        self.state_weights = self._count(self.d0, d0_blocks[: len(self.now)], self.d0.soft_weights(self.source))[0]
        self.states = self.manager.threshold(self.state_weights)
        self.observations = self.manager.threshold(self._count(self.d0, d0_blocks[len(self.now):], {})[0])

    def build(self) -> Diagrams:
        manager, action_var, now, nxt, obs_next = self.manager, self.action_var, self.now, self.nxt, self.obs_next
        states, observations = self.states, self.observations
        # b0 and Assumption 3
        if self.init is not None:
            assert self.init_decoder is not None
            initial_weight = self._initial(self.init_decoder, now, states)
        else:
            initial_weight = self.state_weights

        # D1
        self._check_values(self.d1, self.decoder1)
        self._check_concurrency(self.decoder1)
        soft = self.d1.soft_weights(self.source)
        utilities, constant_reward = indirect_utilities(self.d1, self.direct)
        action_block = self._action_block(action_var)
        trans_blocks = [action_block, *self._interleaved(self.d1, now, nxt)]
        weight, value = self._count(self.d1, trans_blocks, soft, utilities)
        self._check_transitions(now, nxt, states, observations, obs_next)
        obs_blocks = [action_block, *self._fluent_blocks(self.d1, 1, nxt), *self._observation_blocks(self.d1, 1, obs_next)]
        obs_weight = self._count(self.d1, obs_blocks, soft)[0]

        # warned after the checks, as the enumeration does, so that every method says the same
        warn_never_executable((a for a, _ in self.candidates), self.actions, self.source)
        # the ratios of Definition 1
        w_sa = manager.sum_out(weight, nxt)
        underflow = manager.multiply(states, manager.subtract(manager.one, manager.threshold(w_sa)))
        for key, _ in manager.items(underflow, [action_var, *now]):
            raise weights_underflow(action_name(self.actions[key[0]]), self.fluents.describe(tuple(key[1:])))
        transition = snap_probabilities(manager, manager.divide(weight, w_sa))
        indirect_reward = manager.divide(value, weight)
        w_as2 = manager.sum_out(obs_weight, obs_next)
        observation = snap_probabilities(manager, manager.divide(obs_weight, w_as2))
        reward_terms = direct_reward_terms(self.direct, self.d1.signature, self.fluents, self.actions, manager.sizes,
                                           action_var, now, nxt, constant_reward)
        return Diagrams(
            manager, action_var, tuple(now), tuple(nxt), tuple(obs_next), tuple(self.obs_now),
            states, observations, initial_weight, transition, weight, indirect_reward, observation, w_as2,
            tuple(reward_terms), self.actions, self.pfs,
        )

    # --- checks shared with enumeration --------------------------------------------------

    def _decoder(self, compiled: CompiledProgram, required: set[int], utilities: bool = False) -> Decoder:
        return Decoder.build(compiled.name, compiled.signature, self.source, self.fluents,
                             self.observations_slots, required=required, utilities=utilities)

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

    def _declare_variables(self) -> tuple[AddManager, int, list[int], list[int], list[int], list[int]]:
        """ADD variables in the order of D1's blocks (the weighted counts build nodes top down)."""
        manager = AddManager()
        wanted: list[tuple[str, int]] = []
        for block in self.d1.order.blocks:
            if block.kind is BlockKind.ACTIONS:
                wanted.append(("action", max(1, len(self.actions))))
            elif block.constant is not None and block.holds(Kind.FLUENT, Kind.OBSERVATION):
                if block.holds(Kind.OBSERVATION) and block.step != 1:
                    continue
                slots = self.fluents if block.holds(Kind.FLUENT) else self.observations_slots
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

    def _actions(self) -> tuple[Action, ...]:
        """A: the candidate assignments that have an answer set of D1."""
        block, allowed = self.d1.block(0, [literals for _, literals in self.candidates])
        if not any(allowed):
            # atoms fixed by the grounding (two action facts) rule out every candidate: no
            # assignment with at most one action has a model, and the walker has no base cube
            found = []
        elif block is None:
            found = [a for (a, _), ok in zip(self.candidates, allowed, strict=True) if ok and self.d1.satisfiable([])]
        elif block.levels[0] == 0:
            flat = self.d1.flat()
            ends = BlockWalker(flat, block).endpoints(flat.root)
            found = [a for (a, _), end in zip(self.candidates, ends, strict=True) if not flat.is_false(end)]
        else:
            found = [a for a, literals in self.candidates if self.d1.satisfiable(literals)]
        return sort_actions(found)

    def _action_block(self, variable: int) -> tuple[KeptBlock | None, list[bool], int]:
        by_action = dict(self.candidates)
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
        return [s for s, _ in self.manager.items(self.states, list(self.now))]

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
        relation = project(init, keep_atoms | state_atoms)
        two = branching(init, relation, state_atoms)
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
        valid = exactly_one_each(init, initpf_cubes)
        covered = bdd.exist(bdd_names(init, state_atoms), relation)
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
        by_action = dict(self.candidates)
        action_cubes = [by_action[a] for a in self.actions]
        atoms_of = lambda cubes: {abs(lit) for block in cubes for cube in block for lit in cube}  # noqa: E731
        x0, x1, pf = atoms_of(state0), atoms_of(state1), atoms_of(pf_cubes)
        act = {abs(lit) for lit in by_action[None]}  # every action cube has the same atoms
        relation = project(d1, x0 | x1 | pf | act)

        # two successors (the first (s, a, pf) in canonical order)
        two = branching(d1, relation, x1)
        if two != bdd.false:
            choice = lexmin(lambda lits: d1.satisfiable(lits, two), [*state0, action_cubes, *pf_cubes])
            assert choice is not None
            s = tuple(choice[: len(state0)])
            a = self.actions[choice[len(state0)]]
            p = tuple(choice[len(state0) + 1:])
            literals = chosen_literals([*state0, action_cubes, *pf_cubes], choice)
            within = relation & d1.answer_sets.cube(literals)
            first = lexmin(lambda lits: d1.satisfiable(lits, within), state1)
            assert first is not None
            rest = within & ~d1.answer_sets.cube(chosen_literals(state1, first))
            second = lexmin(lambda lits: d1.satisfiable(lits, rest), state1)
            assert second is not None
            raise violations.two_successors(self.source, s, a, p, tuple(first), tuple(second), fluents, self.pfs)
        # successors, step-0 states and observations must be those of D0
        state_bdd_0 = add_to_bdd(manager, states, bdd, self._variable_cubes(d1, now, state0))
        state_bdd_1 = add_to_bdd(manager, states, bdd, self._variable_cubes(d1, now, state1))
        successors = bdd.exist(bdd_names(d1, x0 | pf | act), relation)
        outside = successors & ~state_bdd_1
        if outside != bdd.false:
            bad = lexmin(lambda lits: (outside & d1.answer_sets.cube(lits)) != bdd.false, state1)
            raise InputError(f"the successor {{{fluents.describe(tuple(bad or ()))}}} in D1 is not a state of D0",
                             notes=["the states are the stable models of D0; a transition must lead to a state "
                                    "(check the static laws at step 1)"])
        sources = bdd.exist(bdd_names(d1, x1 | pf | act), relation)
        outside = sources & ~state_bdd_0
        if outside != bdd.false:
            bad = lexmin(lambda lits: (outside & d1.answer_sets.cube(lits)) != bdd.false, state0)
            raise InputError(f"the assignment {{{fluents.describe(tuple(bad or ()))}}} at step 0 of D1 is not a state of D0",
                             notes=["D1 must contain the rules of D0 at step 0"])
        obs_slots = self.observations_slots
        obs1 = [d1.constant_cubes(c, 1, d) for c, d in zip(obs_slots.constants, obs_slots.domains, strict=True)]
        o_atoms = atoms_of(obs1)
        seen_obs = project(d1, o_atoms)
        allowed_obs = add_to_bdd(manager, observations, bdd, self._variable_cubes(d1, self._obs_now_vars(), obs1))
        outside = seen_obs & ~allowed_obs
        if outside != bdd.false:
            bad = lexmin(lambda lits: (outside & d1.answer_sets.cube(lits)) != bdd.false, obs1)
            raise InputError(f"the observation {{{obs_slots.describe(tuple(bad or ()))}}} at step 1 of D1 is not an "
                             "observation of D0",
                             notes=["Ω consists of the observation assignments of the stable models of D0"])
        # no successor: for a in A, s in S, pf assignment (in this order)
        valid = state_bdd_0 & exactly_one_each(d1, pf_cubes)
        actions_any = self._action_set()
        has_successor = bdd.exist(bdd_names(d1, x1), relation)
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
            triples.append((constant, *signature.action_atoms(constant)))
        return triples

    def _obs_now_vars(self) -> list[int]:
        return [self.manager.variable(_add_name(c, 0)) for c in self.observations_slots.constants]

    def _variable_cubes(self, compiled: CompiledProgram, variables: Sequence[int],
                        cubes: Sequence[Sequence[Sequence[int]]]) -> dict[int, list[Function]]:
        return {var: [compiled.answer_sets.cube(cube) for cube in block] for var, block in zip(variables, cubes, strict=True)}

    # --- rewards ---------------------------------------------------------------------------


SNAP_DIGITS = 14
"""Significant digits the probabilities of D1's ratios keep (see :func:`snap_probabilities`)."""


def snap_probabilities(manager: AddManager, f: Node) -> Node:
    """`f` with each terminal rounded to :data:`SNAP_DIGITS` significant digits.

    The ratios of Definition 1 are products and quotients of pf weights taken in the order
    the counting meets them, so one probability comes out as several floats a few ulps apart
    (0.1^5 * 0.9 as 9.000000000000002e-06 and 9.000000000000004e-06).  Leaves that differ
    keep equal sub-diagrams apart: with n independent noisy sensors the observation diagram
    grew as 2.4^n (88,170 nodes for 10 sensors, 727 after rounding).  The rounding
    moves a value by at most 5e-15 of itself, far inside every tolerance downstream (rows
    sum to 1 within 1e-9); it never renormalizes a distribution."""
    return manager.map_terminals(f, lambda v: float(f"{v:.{SNAP_DIGITS}g}"), f"snap{SNAP_DIGITS}")


def _add_name(constant: Constant, step: int) -> str:
    """The ADD variable of a constant at a step; the kind keeps a fluent Q and an observation
    constant Q apart."""
    return f"{constant.kind.prefix}{constant}@{step}"


__all__ = ["NA", "O1", "PF", "S1", "CompiledProgram", "Diagrams", "SymbolicCompilation"]
