"""`--method compositional`: enumeration per group of actions, with only the pf constants that matter.

The paper's compositional mode asked the user to split the program by hand.  Here D1 is
grounded once and, for each action a, the ground program is simplified under "a is the only
action" (rules whose body the action assignment falsifies are dropped).  The remaining
rules split into connected components; a component that contains no fluent, no step-1
observation, no step-1 utility atom and no action atom is a *nuisance module*: its pf
constants (and D1's step-0 observations) are independent of everything Definition 1 asks
about, and their total weight is a common factor of every count for that action.  Actions
with the same relevant pf constants form a group; each group is solved once, on a ground
program rebuilt through clingo's backend without its nuisance modules.

A nuisance module is still solved on its own, to check Assumption 2 for its pf constants
(every assignment of them must be possible).  Assumption 1 is checked on the full D1 by
one call that looks for two simultaneous actions.

A constraint over all actions needs nothing special.  pBC+'s `exactly one action` gives
``pbcp_some_action(0) ← 0:a=t`` for every action and ``⊥ ← not pbcp_some_action(0)``: in
the group of `none` alone every action is fixed false, the auxiliary atom has no live rule
and its constraint forms a nuisance module without models, so `none` gets no transitions;
when `none` shares a group with other actions, their live rules tie the constraint to those
actions and the group's enumeration leaves out the models without an action.  A
hand-written ``⊥ ← not 0:a1=t ∧ ... ∧ not 0:an=t`` (tiger.pbcp) becomes a rule without
free atoms, kept in the core program, with the same effect.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import clingo

from ..ground.grounder import Grounding
from ..ground.program import Atom, GroundProgram, GroundRule, GroundWeightRule
from ..ground.signature import (
    Constant,
    ConstantAtom,
    Kind,
    Signature,
    SoftAtom,
    UtilityAtom,
)
from ..lang.program import LpmlnProgram
from ..model.flat import FlatPomdp
from ..progress import QUIET, Progress
from ..union_find import UnionFind
from .canonical import concurrency_violation
from .decoder import (
    S0,
    ConstantSlots,
    Decoder,
    symbol_rep,
)
from .definition import assemble
from .engine import (
    D1Accumulator,
    solve_models,
    warn_never_executable,
)
from .enumerate import feed, prepare_d1
from .vocabulary import Action, ValueTuple, action_name, sort_actions


@dataclass(frozen=True)
class ActionAtoms:
    """The atoms of one action constant at step 0: `true` (t or presence) and `false` (f)."""

    constant: Constant
    true: Atom | None
    false: Atom | None


@dataclass(frozen=True)
class ActionGroup:
    """Actions solved together, and the pf constants (positions) each of them depends on."""

    actions: tuple[Action, ...]
    relevant_pfs: tuple[int, ...]


def action_atoms(signature: Signature) -> list[ActionAtoms]:
    """The step-0 atoms of every action constant, in canonical order."""
    result = []
    for constant in signature.of_kind(Kind.ACTION):
        result.append(ActionAtoms(constant, *signature.action_atoms(constant)))
    return result


def fixed_literals(actions: Sequence[ActionAtoms], free: Iterable[Constant]) -> dict[Atom, bool]:
    """Truth values of the atoms of the actions outside `free`: all of them false."""
    free_set = set(free)
    fixed: dict[Atom, bool] = {}
    for action in actions:
        if action.constant in free_set:
            continue
        if action.true is not None:
            fixed[action.true] = False
        if action.false is not None:
            fixed[action.false] = True
    return fixed


def _rule_atoms(rule: GroundRule | GroundWeightRule) -> list[int]:
    if isinstance(rule, GroundRule):
        return [*rule.head, *(abs(literal) for literal in rule.body)]
    return [*rule.head, *(abs(literal) for literal, _ in rule.body)]


def _alive(rule: GroundRule | GroundWeightRule, fixed: dict[Atom, bool]) -> bool:
    """False if the fixed atoms make the body false (then the rule can be dropped)."""
    if isinstance(rule, GroundRule):
        for literal in rule.body:
            value = fixed.get(abs(literal))
            if value is not None and value != (literal > 0):
                return False
        return True
    reachable = 0
    for literal, weight in rule.body:
        value = fixed.get(abs(literal))
        if value is None or value == (literal > 0):
            reachable += weight
    return reachable >= rule.lower_bound


class _Structure:
    """Components of D1's ground program under fixed action assignments."""

    def __init__(self, program: GroundProgram, signature: Signature, actions: Sequence[ActionAtoms]) -> None:
        self.program = program
        self.signature = signature
        self.actions = actions
        self.action_atom_set = {a for x in actions for a in (x.true, x.false) if a is not None}
        self.rules: list[GroundRule | GroundWeightRule] = [r for r in program.all_rules()]
        self.with_actions: list[int] = []
        base = UnionFind(program.atom_count + 1)
        facts = program.facts
        for index, rule in enumerate(self.rules):
            atoms = _rule_atoms(rule)
            if any(a in self.action_atom_set for a in atoms):
                self.with_actions.append(index)
            elif not (isinstance(rule, GroundRule) and not rule.body and not rule.choice and len(rule.head) == 1):
                base.union(a for a in atoms if a not in facts)
        self.base = base
        self.interesting_static: set[int] = set()
        self.pf_atoms: dict[int, int] = {}  # atom -> pf position
        pfs = signature.of_kind(Kind.PF)
        pf_position = {c: i for i, c in enumerate(pfs)}
        for atom, role in signature.roles.items():
            if isinstance(role, ConstantAtom):
                kind = role.constant.kind
                if kind == Kind.FLUENT or (kind == Kind.OBSERVATION and role.step == 1):
                    self.interesting_static.add(atom)
                elif kind == Kind.PF:
                    self.pf_atoms[atom] = pf_position[role.constant]
            elif isinstance(role, UtilityAtom):
                self.interesting_static.add(atom)

    def analyse(
        self, free: Sequence[Constant], *, exactly_one: bool
    ) -> tuple[UnionFind, dict[Atom, bool], list[int], set[int]]:
        """Components with the actions outside `free` fixed false; with `exactly_one` and a
        single free action, that action is fixed true."""
        fixed = fixed_literals(self.actions, free)
        if exactly_one and len(free) == 1:
            action = next(x for x in self.actions if x.constant == free[0])
            if action.true is not None:
                fixed[action.true] = True
            if action.false is not None:
                fixed[action.false] = False
        components = self.base.copy()
        alive_action_rules = []
        facts = self.program.facts
        for index in self.with_actions:
            rule = self.rules[index]
            if _alive(rule, fixed):
                alive_action_rules.append(index)
                components.union(a for a in _rule_atoms(rule) if a not in fixed and a not in facts)
        interesting = {components.find(a) for a in self.interesting_static}
        interesting |= {components.find(a) for x in self.actions if x.constant in free
                        for a in (x.true, x.false) if a is not None and a not in fixed}
        return components, fixed, alive_action_rules, interesting

    def relevant_pfs(self, action: Action) -> tuple[int, ...]:
        """Positions of the pf constants that matter when `action` is the only action."""
        free = [] if action is None else [action]
        components, _, _, interesting = self.analyse(free, exactly_one=True)
        return tuple(sorted({p for a, p in self.pf_atoms.items() if components.find(a) in interesting}))


def plan_groups(structure: _Structure, candidates: Sequence[Action]) -> list[ActionGroup]:
    """Group the actions by the pf constants that matter for them (`none` included)."""
    by_pfs: dict[tuple[int, ...], list[Action]] = {}
    for action in candidates:
        by_pfs.setdefault(structure.relevant_pfs(action), []).append(action)
    groups = [ActionGroup(sort_actions(actions), pfs) for pfs, actions in by_pfs.items()]
    return sorted(groups, key=lambda g: [action_name(a) for a in g.actions])


def _rebuild(
    program: GroundProgram,
    rules: Iterable[GroundRule | GroundWeightRule],
    named: set[int],
    extra: Callable[[clingo.Backend, Callable[[int], int]], None] | None = None,
    true_atoms: Iterable[int] = (),
) -> clingo.Control:
    """A clingo control holding exactly `rules` plus the facts (and `true_atoms` as facts);
    atoms in `named` keep their symbols."""
    control = clingo.Control(["--warn=none"])
    mapping: dict[int, int] = {}
    with control.backend() as backend:

        def atom(a: int) -> int:
            new = mapping.get(a)
            if new is None:
                symbol = program.symbols.get(a) if a in named else None
                new = backend.add_atom(symbol)
                mapping[a] = new
            return new

        def literal(lit: int) -> int:
            return atom(lit) if lit > 0 else -atom(-lit)

        for fact in sorted({*program.facts, *true_atoms}):
            backend.add_rule([atom(fact)])
        for rule in rules:
            if isinstance(rule, GroundRule):
                backend.add_rule([atom(h) for h in rule.head], [literal(lit) for lit in rule.body], rule.choice)
            else:
                backend.add_weight_rule([atom(h) for h in rule.head], rule.lower_bound,
                                        [(literal(lit), w) for lit, w in rule.body], rule.choice)
        for external in sorted(program.free_externals):
            if external in mapping:
                backend.add_external(mapping[external], clingo.TruthValue.Free)
        if extra is not None:
            extra(backend, atom)
    return control


def check_no_concurrency(grounding: Grounding, actions: Sequence[ActionAtoms], fluents: ConstantSlots,
                         decoder: Decoder, states: Sequence[ValueTuple]) -> None:
    """Assumption 1 on the full D1: is there a stable model with two actions true?

    One solver call answers; if there is one, the canonical pair is searched for (see
    :func:`pbcp_dd.compile.canonical.concurrency_violation`).
    """
    true_atoms = [(x.constant, x.true) for x in actions if x.true is not None]
    if len(true_atoms) < 2:
        return
    program = grounding.program
    mapping: dict[int, int] = {}
    state_atoms = [a for (slot, _, _), a in decoder.atoms.items() if slot == S0]

    def at_least_two(backend: clingo.Backend, atom: Callable[[int], int]) -> None:
        auxiliary = backend.add_atom()
        backend.add_weight_rule([auxiliary], 2, [(atom(a), 1) for _, a in true_atoms])
        backend.add_rule([], [-auxiliary])
        for a in [*(a for _, a in true_atoms), *state_atoms]:
            mapping[a] = atom(a)

    control = _rebuild(program, program.all_rules(), set(program.symbols), at_least_two)

    def satisfiable_with_two(literals: list[int]) -> bool:
        control.configuration.solve.models = 1  # type: ignore[union-attr]
        mapped = [mapping[lit] if lit > 0 else -mapping[-lit] for lit in literals]
        return bool(control.solve(assumptions=mapped).satisfiable)

    violation = concurrency_violation(grounding.source, true_atoms, states, lambda s: _state_assumptions(s, decoder),
                                      satisfiable_with_two, fluents)
    if violation is not None:
        raise violation


def _state_assumptions(state: ValueTuple, decoder: Decoder) -> list[int]:
    """Program literals that fix the step-0 fluents to `state`."""
    literals = []
    for position, value in enumerate(state):
        for v in range(len(decoder.fluents.domains[position])):
            program_atom = decoder.atoms.get((S0, position, v))
            if program_atom is not None:
                literals.append(program_atom if v == value else -program_atom)
    return literals


def compile_compositional(
    program: LpmlnProgram,
    discount: float,
    *,
    progress: Progress = QUIET,
    deadline: float | None = None,
    statistics: Callable[[str, int], None] | None = None,
) -> FlatPomdp:
    """Definition 1 by enumerating D1 per group of actions (see the module docstring)."""
    setup = prepare_d1(program, progress, deadline)
    d0, initial, grounding, signature, decoder = setup.d0, setup.initial, setup.grounding, setup.signature, setup.decoder
    ground = grounding.program
    actions = action_atoms(signature)
    check_no_concurrency(grounding, actions, d0.fluents, decoder, sorted(d0.states))
    structure = _Structure(ground, signature, actions)
    groups = plan_groups(structure, [None, *(x.constant for x in actions)])
    named = {a for a, r in signature.roles.items() if isinstance(r, (ConstantAtom, UtilityAtom, SoftAtom))}
    accumulator = D1Accumulator(program, d0.states, d0.fluents, d0.observations, decoder.pfs)
    relevant: dict[Action, tuple[int, ...]] = {}
    solved_groups = 0
    for group in groups:
        free = [a for a in group.actions if a is not None]
        components, fixed, alive_action_rules, interesting = structure.analyse(
            free, exactly_one=None not in group.actions)
        # the group's own analysis decides (the free actions may connect more pf constants)
        relevant_pfs = tuple(sorted({p for a, p in structure.pf_atoms.items() if components.find(a) in interesting}))
        core_rules, nuisance = _split(structure, components, fixed, alive_action_rules, interesting)
        exclusions = _nuisance_exclusions(ground, nuisance, fixed, structure, decoder.pfs, named, deadline)
        if exclusions is None:
            continue  # a nuisance module without models: these actions have no transitions
        for action in group.actions:
            for positions, excluded in exclusions:
                accumulator.exclude(action, positions, excluded)
        group_atoms = [x for x in actions if x.constant in set(free)]

        def group_constraints(backend: clingo.Backend, atom: Callable[[int], int],
                              fixed: dict[Atom, bool] = fixed, group_atoms: list[ActionAtoms] = group_atoms,
                              allow_none: bool = None in group.actions) -> None:
            for fixed_atom, value in fixed.items():
                backend.add_rule([], [-atom(fixed_atom)] if value else [atom(fixed_atom)])
            if not allow_none:
                backend.add_rule([], [-atom(x.true) for x in group_atoms if x.true is not None])

        control = _rebuild(ground, core_rules, named, group_constraints)
        decoder.optional_pfs = frozenset(set(range(len(decoder.pfs.constants))) - set(relevant_pfs))
        feed(accumulator, decoder, grounding.control,
             solve_models(control, progress, "D1 " + action_name(group.actions[0]), deadline))
        for action in group.actions:
            relevant[action] = relevant_pfs
        solved_groups += 1
    decoder.optional_pfs = frozenset()
    if statistics is not None:
        statistics("d0_models", d0.model_count)
        statistics("d1_models", accumulator.model_count)
        statistics("groups", solved_groups)
    vocabulary, weights = accumulator.finish(sorted(d0.observation_set), relevant)
    warn_never_executable(signature.of_kind(Kind.ACTION), vocabulary.actions, program)
    return assemble(vocabulary, weights, {vocabulary.state_index[s]: w for s, w in initial.items()},
                    discount, tuple(signature.warnings))


def _split(
    structure: _Structure,
    components: UnionFind,
    fixed: dict[Atom, bool],
    alive_action_rules: list[int],
    interesting: set[int],
) -> tuple[list[GroundRule | GroundWeightRule], dict[int, list[GroundRule | GroundWeightRule]]]:
    """Alive rules of interesting components, and the nuisance modules by component."""
    alive = set(alive_action_rules)
    core: list[GroundRule | GroundWeightRule] = []
    nuisance: dict[int, list[GroundRule | GroundWeightRule]] = {}
    facts = structure.program.facts
    action_indices = set(structure.with_actions)
    for index, rule in enumerate(structure.rules):
        if index in action_indices and index not in alive:
            continue
        atoms = [a for a in _rule_atoms(rule) if a not in fixed and a not in facts]
        if not atoms:
            if rule.head or isinstance(rule, GroundWeightRule) or (isinstance(rule, GroundRule) and rule.body):
                core.append(rule)
            continue
        root = components.find(atoms[0])
        if root in interesting:
            core.append(rule)
        else:
            nuisance.setdefault(root, []).append(rule)
    return core, nuisance


def _nuisance_exclusions(
    ground: GroundProgram,
    nuisance: dict[int, list[GroundRule | GroundWeightRule]],
    fixed: dict[Atom, bool],
    structure: _Structure,
    pfs: ConstantSlots,
    named: set[int],
    deadline: float | None,
) -> list[tuple[tuple[int, ...], set[tuple[int, ...]]]] | None:
    """Solve each nuisance module (the fixed actions as facts or absent): None if one has no
    model; else, per module, its pf positions and the assignments of them it excludes (no
    state has a successor under those: Assumption 2, reported with the others by
    :meth:`D1Accumulator.finish`)."""
    exclusions: list[tuple[tuple[int, ...], set[tuple[int, ...]]]] = []
    for rules in nuisance.values():
        positions = sorted({structure.pf_atoms[a] for r in rules for a in _rule_atoms(r) if a in structure.pf_atoms})
        control = _rebuild(ground, rules, named, true_atoms=[a for a, v in fixed.items() if v])
        pf_symbols: dict[int, tuple[int, int]] = {}
        for atom, position in structure.pf_atoms.items():
            if position in positions:
                role = structure.signature.roles[atom]
                assert isinstance(role, ConstantAtom)
                pf_symbols[symbol_rep(ground.symbols[atom])] = (position, pfs.domains[position].index(role.value))
        seen: set[tuple[int, ...]] = set()
        any_model = False
        for reps in solve_models(control, deadline=deadline):
            any_model = True
            values = [-1] * len(pfs.constants)
            for rep in reps:
                entry = pf_symbols.get(rep)
                if entry is not None:
                    values[entry[0]] = entry[1]
            for position in positions:
                if pfs.constants[position].by_presence and values[position] < 0:
                    values[position] = 0
            seen.add(tuple(values))
        if not any_model:
            return None
        excluded: set[tuple[int, ...]] = set()
        for combination in itertools.product(*(range(len(pfs.domains[p])) for p in positions)):
            values = [-1] * len(pfs.constants)
            for p, v in zip(positions, combination, strict=True):
                values[p] = v
            if tuple(values) not in seen:
                excluded.add(tuple(values))
        if excluded:
            exclusions.append((tuple(positions), excluded))
    return exclusions
