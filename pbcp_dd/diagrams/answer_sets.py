"""The answer sets of a ground program as a BDD (CUDD through `dd`).

The BDD is the conjunction of

* Clark's completion: for every atom a, (forcing bodies → a) and (a → some support), where
  a normal rule ``a :- B`` forces and supports a, a choice rule ``{a} :- B`` only supports
  it, and a (head-cycle-free) disjunction ``a ; b :- B`` is shifted into ``a :- B, not b``;
  bodies may be weight constraints (clingo's aggregates), built as threshold BDDs;
* the constraints ``:- B`` as ``¬B``;
* for each non-trivial strongly connected component C of the positive dependency graph
  (networkx), the condition that every true atom of C is derivable: the least fixpoint
  d = T_C(d) of the reduct's immediate consequences inside C, computed symbolically as BDDs
  over the interpretation (atoms outside C read from it), and ∧_{a ∈ C} (a → d_a).

The last part replaces loop formulas: it is exact for any number of loops (a supported model
is an answer set iff no subset of a component is unfounded) and needs at most |C| rounds.
Facts are the constant true and atoms without rules the constant false, so neither gets a
variable.
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import networkx as nx
from dd import cudd
from dd.cudd import Function

from ..errors import UnsupportedError
from ..ground.program import Atom, GroundProgram, GroundRule, GroundWeightRule
from ..memory import Growth, bdd_memory_cap, guard, quiet_cudd, stack_room
from .bdd_ops import bdd_level, conjoin, threshold
from .encoding import ValueCode, exactly_one_blocks
from .order import BlockKind, VariableOrder

Rule = GroundRule | GroundWeightRule


def variable_name(atom: Atom) -> str:
    return f"a{atom}"


@dataclass(frozen=True)
class EncodedAtom:
    """An atom of a logarithmically encoded block: true iff its bits (BDD variables `names`
    at `levels`) have the values `bits` (see :mod:`pbcp_dd.diagrams.encoding`)."""

    names: tuple[str, ...]
    levels: tuple[int, ...]
    bits: tuple[bool, ...]


@dataclass
class AnswerSetBdd:
    """A BDD manager with variables for the atoms (in `order`) and the answer-set function.

    An atom has one variable (`level_of`), or shares the bits of its block with the other
    values of its constant (`encoded`), or none (`fixed`: facts, atoms without rules)."""

    bdd: cudd.BDD
    order: VariableOrder
    root: Function
    fixed: Mapping[Atom, bool]
    level_of: dict[Atom, int] = field(default_factory=dict)
    encoded: dict[Atom, EncodedAtom] = field(default_factory=dict)
    build_seconds: float = 0.0
    components: int = 0
    _minterms: dict[Atom, Function] = field(default_factory=dict)

    def var(self, atom: Atom) -> Function:
        """The BDD of an atom (a constant for facts and atoms without rules, the minterm of
        its code for an encoded atom)."""
        value = self.fixed.get(atom)
        if value is not None:
            return self.bdd.true if value else self.bdd.false
        code = self.encoded.get(atom)
        if code is None:
            return self.bdd.var(variable_name(atom))
        minterm = self._minterms.get(atom)
        if minterm is None:
            minterm = self.bdd.cube(dict(zip(code.names, code.bits, strict=True)))
            self._minterms[atom] = minterm
        return minterm

    def literal(self, literal: int) -> Function:
        return self.var(literal) if literal > 0 else ~self.var(-literal)

    def levels(self, atom: Atom) -> tuple[int, ...]:
        """The BDD levels an atom's truth depends on (none for a fixed atom)."""
        level = self.level_of.get(atom)
        if level is not None:
            return (level,)
        code = self.encoded.get(atom)
        return code.levels if code is not None else ()

    def names(self, atom: Atom) -> tuple[str, ...]:
        """The BDD variables an atom's truth depends on."""
        if atom in self.level_of:
            return (variable_name(atom),)
        code = self.encoded.get(atom)
        return code.names if code is not None else ()

    def first_level(self, atom: Atom, default: int = -1) -> int:
        levels = self.levels(atom)
        return levels[0] if levels else default

    @property
    def variable_count(self) -> int:
        """The number of BDD variables (levels 0 .. variable_count - 1)."""
        return len(self.bdd.vars)

    def cube(self, literals: Iterable[int]) -> Function:
        """The conjunction of literals (false if they contradict each other or a fixed atom).

        A negative literal of an encoded atom whose block already has a positive literal is
        implied by it (the codes are distinct) and costs nothing, so a one-hot style value
        cube of k literals is one minterm."""
        values: dict[str, bool] = {}
        negated: list[Atom] = []
        positive_atoms: set[Atom] = set()
        encoded, fixed_atoms = self.encoded, self.fixed
        for literal in literals:
            atom = literal if literal > 0 else -literal
            fixed = fixed_atoms.get(atom)
            if fixed is not None:
                if fixed != (literal > 0):
                    return self.bdd.false
                continue
            code = encoded.get(atom)
            if code is None:
                name = variable_name(atom)
                if values.setdefault(name, literal > 0) != (literal > 0):
                    return self.bdd.false
            elif literal > 0:
                positive_atoms.add(atom)
                for name, bit in zip(code.names, code.bits, strict=True):
                    if values.setdefault(name, bit) != bit:
                        return self.bdd.false
            else:
                negated.append(atom)
        result = self.bdd.cube(values) if values else self.bdd.true
        if negated:
            settled = {encoded[a].names for a in positive_atoms}
            for atom in negated:
                if atom in positive_atoms:
                    return self.bdd.false
                if encoded[atom].names not in settled:  # else implied: another code is set
                    result &= ~self.var(atom)
        return result

    def true_atoms(self, assignment: Mapping[str, bool]) -> set[Atom]:
        """The atoms true under an assignment of every BDD variable (a model of `root`)."""
        true = {a for a, value in self.fixed.items() if value}
        true.update(a for a in self.level_of if assignment[variable_name(a)])
        true.update(a for a, code in self.encoded.items()
                    if all(assignment[n] == b for n, b in zip(code.names, code.bits, strict=True)))
        return true

    def satisfiable(self, literals: Iterable[int] = ()) -> bool:
        """Whether some answer set makes all `literals` true."""
        return (self.root & self.cube(literals)) != self.bdd.false

    def count(self) -> int:
        """The exact number of answer sets (over all atoms with a variable)."""
        from .counting import FlatBdd

        return FlatBdd(self.root).model_count(self.variable_count)

    @property
    def node_count(self) -> int:
        return len(self.root)


def build_answer_sets(
    program: GroundProgram,
    order: VariableOrder,
    *,
    excluded: Iterable[Atom] = (),
    care: Iterable[Iterable[Atom]] = (),
    determined: Mapping[Atom, bool] | None = None,
    deadline: Callable[[], None] | None = None,
    name: str | None = None,
    encode: bool = True,
) -> AnswerSetBdd:
    """The answer sets of `program` as a BDD (see :func:`_build_answer_sets`), under the memory
    guard: CUDD gets what the limit leaves as its hard bound, and an error names the program
    and its largest constants when the diagram outgrows it."""
    built: list[cudd.BDD] = []
    rules = len(program.rules) + len(program.weight_rules)
    what = name or f"the program at m = {program.horizon}"

    def growth() -> Growth:
        nodes = f"{len(built[0]):,} nodes, " if built else ""
        largest = _largest_constants(order)
        return Growth(f"its BDD had {nodes}{len(order.atoms):,} variables, from {rules:,} ground rules",
                      notes=[f"the constants with the most atoms: {largest}"] if largest else [])

    with guard(f"the BDD of the answer sets of {what}", growth=growth,
               advice=["to make it smaller: fewer constants or fewer values (each value of each instance of "
                       "a constant at each step is a BDD variable), or laws that relate fewer constants"]):
        return _build_answer_sets(program, order, excluded=excluded, care=care, determined=determined,
                                  deadline=deadline, built=built, encode=encode)


def _largest_constants(order: VariableOrder, count: int = 3) -> str:
    atoms: dict[str, int] = defaultdict(int)
    for block in order.blocks:
        if block.constant is not None:
            atoms[f"{block.constant.kind.description} {block.constant.name}"] += len(block.atoms)
    ranked = sorted(atoms.items(), key=lambda item: -item[1])[:count]
    return ", ".join(f"{constant} ({n:,} atoms)" for constant, n in ranked)


def _build_answer_sets(
    program: GroundProgram,
    order: VariableOrder,
    *,
    excluded: Iterable[Atom] = (),
    care: Iterable[Iterable[Atom]] = (),
    determined: Mapping[Atom, bool] | None = None,
    deadline: Callable[[], None] | None = None,
    built: list[cudd.BDD],
    encode: bool = True,
) -> AnswerSetBdd:
    """Compile the answer sets of `program` (without the rules of `excluded` atoms).

    `care` names groups of atoms (the actions; the values of one constant at one step) whose
    own subprogram -- the rules that mention only them and the auxiliary atoms defined from
    them -- is conjoined into every rule that mentions them before the big conjunction.
    This is exact (the subprogram is part of the program) and keeps intermediate results
    small: the completion of an observation that many actions cause stays linear in the
    number of actions (their subprogram says at most one is true), and a deterministic move
    over 40 cells does not make the conjunction remember every subset of cells (each step's
    subprogram says exactly one cell holds).

    With `encode`, the blocks of values the program makes exactly one true get the
    logarithmic encoding of :mod:`pbcp_dd.diagrams.encoding` (the same answer sets, as
    ⌈log2 k⌉ bits instead of k one-hot atoms).

    `determined` gives atoms known to have the same value in every answer set (rigid
    constants, Assumption 4).  Outside positive loops they become constants: every part is
    restricted to that value, their completion stays as a constraint on the rest, and the
    result is the answer-set BDD restricted the same way -- exact, since every answer set
    agrees with them -- without a variable for each.
    """
    started = time.perf_counter()
    skip = set(excluded)
    rules = [r for r in program.all_rules() if not (r.head and all(h in skip for h in r.head))]
    heads: dict[Atom, list[Rule]] = defaultdict(list)
    for rule in rules:
        for head in rule.head:
            heads[head].append(rule)
    fixed: dict[Atom, bool] = {}
    for atom in program.atoms():
        if atom in skip:
            continue
        if atom in program.facts:
            fixed[atom] = True
        elif atom not in heads and atom not in program.free_externals:
            fixed[atom] = False
    constant_completions: list[Atom] = []
    if determined:
        in_loops = set().union(*_positive_components(rules, fixed))
        for atom, value in sorted(determined.items()):
            if atom not in fixed and atom not in skip and atom not in in_loops:
                fixed[atom] = value
                if atom in heads:
                    constant_completions.append(atom)

    quiet_cudd()
    bdd = cudd.BDD()
    bdd.configure(reordering=False, max_memory=bdd_memory_cap())
    built.append(bdd)
    variables = [a for a in order.atoms if a not in fixed and a not in skip]
    missing = {a for a in heads if a not in fixed} | set(program.free_externals)
    missing -= set(variables) | skip
    variables.extend(sorted(missing))
    value_blocks = [block.atoms for block in order.blocks if block.kind is BlockKind.CONSTANT]
    codes = exactly_one_blocks(program, value_blocks, fixed) if encode else []
    names, level_of, encoded = _declare(variables, codes)
    stack_room(len(names), "the BDD of the answer sets", f"{len(rules):,} ground rules")
    bdd.declare(*names)
    result = AnswerSetBdd(bdd, order, bdd.true, fixed, level_of, encoded)

    builder = _Builder(result, program.free_externals)
    rule_atoms = {id(rule): frozenset(a for a in _atoms_of(rule) if a not in fixed) for rule in rules}
    builder.rule_atoms = rule_atoms
    parts: list[Function] = []
    # the subprogram of each care group, conjoined first
    group_of: dict[Atom, int] = {}
    locals_: list[Function] = []
    defined_inside: set[Atom] = set()
    # which rules mention an atom, so that each group looks at its own rules only (looking at
    # all of them made the groups cost groups × rules: minutes for 900 fluents of 30 values)
    rules_with: dict[Atom, list[int]] = defaultdict(list)
    constant_rules: set[int] = set()  # no atom with a variable: part of every subprogram
    for number, rule in enumerate(rules):
        atoms = rule_atoms[id(rule)]
        if not atoms:
            constant_rules.add(number)
        for atom in atoms:
            rules_with[atom].append(number)
    position = {atom: i for i, atom in enumerate(variables)}
    for group in care:
        closure = _care_closure(set(group) - set(fixed) - set(group_of), heads, rule_atoms, rules, rules_with)
        closure -= set(group_of)
        if not closure:
            continue
        index = len(locals_)
        # atoms defined inside the group (an action's choice); the others (a fluent's next
        # value, defined from the previous step) keep their completion in the big conjunction
        inside = {atom for atom in closure if all(rule_atoms[id(r)] <= closure for r in heads.get(atom, []))}
        local_parts = [builder.completion(atom, heads.get(atom, []))
                       for atom in sorted((a for a in inside if a in position), key=position.__getitem__)]
        touching = sorted(constant_rules.union(*(rules_with.get(atom, ()) for atom in closure)))
        local_parts += [builder.rule_constraint(rules[i]) for i in touching if rule_atoms[id(rules[i])] <= closure]
        locals_.append(conjoin(bdd, local_parts, deadline))
        group_of.update((atom, index) for atom in closure)
        defined_inside.update(inside)
    builder.group_of, builder.locals = group_of, locals_
    parts.extend(locals_)
    in_group = set(group_of)
    for atom in variables:
        if atom not in defined_inside:
            parts.append(builder.completion(atom, heads.get(atom, [])))
    parts.extend(builder.completion(atom, heads[atom]) for atom in constant_completions)
    for rule in rules:
        atoms = rule_atoms[id(rule)]
        if not (atoms and atoms <= in_group and len({group_of[a] for a in atoms}) == 1):
            parts.append(builder.rule_constraint(rule))
    components = _positive_components(rules, fixed)
    _check_head_cycle_free(rules, components)
    for component in components:
        parts.append(builder.founded(component, heads))
        if deadline is not None:
            deadline()
    result.root = conjoin(bdd, parts, deadline)
    result.components = len(components)
    result.build_seconds = time.perf_counter() - started
    return result


def _declare(variables: Sequence[Atom], codes: Sequence[ValueCode]) -> tuple[
        list[str], dict[Atom, int], dict[Atom, EncodedAtom]]:
    """BDD variable names top down: one per atom, or the bits of an encoded block where its
    first atom stands (its other atoms, contiguous in the order, get no variable)."""
    code_of = {a: code for code in codes for a in code.atoms}
    names: list[str] = []
    level_of: dict[Atom, int] = {}
    encoded: dict[Atom, EncodedAtom] = {}
    for atom in variables:
        code = code_of.get(atom)
        if code is None:
            level_of[atom] = len(names)
            names.append(variable_name(atom))
        elif atom not in encoded:
            first = len(names)
            bit_names = tuple(f"b{code.atoms[0]}_{i}" for i in range(code.width))
            names.extend(bit_names)
            levels = tuple(range(first, first + code.width))
            for i, member in enumerate(code.atoms):
                encoded[member] = EncodedAtom(bit_names, levels, code.bits(i))
    return names, level_of, encoded


def _atoms_of(rule: Rule) -> set[Atom]:
    if isinstance(rule, GroundRule):
        return {*rule.head, *(abs(lit) for lit in rule.body)}
    return {*rule.head, *(abs(lit) for lit, _ in rule.body)}


def _care_closure(care: set[Atom], heads: Mapping[Atom, Sequence[Rule]], rule_atoms: Mapping[int, frozenset[Atom]],
                  rules: Sequence[Rule], rules_with: Mapping[Atom, Sequence[int]]) -> set[Atom]:
    """The care atoms and the atoms all of whose rules mention only care (or closure) atoms.

    An atom joins when its last missing atom does: it is looked at when an atom of its
    rules joins, and then waits for the first atom of its rules still outside (its
    blocker), so that an observation caused by thousands of actions is not checked again
    for every action that joins."""
    if not care:
        return set()
    closure = set(care)
    frontier = list(care)
    blocked_by: dict[Atom, Atom] = {}  # a candidate -> the atom outside the closure it waits for
    waiting: dict[Atom, list[Atom]] = defaultdict(list)
    never: set[Atom] = set()

    def blocker(atom: Atom) -> Atom | bool | None:
        """None: every rule of `atom` mentions the closure only; False: it never will; else
        an atom outside the closure that one of its rules mentions."""
        own = heads.get(atom)
        if not own or not any(atom in rule_atoms[id(rule)] for rule in own):
            return False
        for rule in own:
            rest = rule_atoms[id(rule)] - {atom}
            if not rest:  # defined from the group only: every rule mentions something else
                return False
            for other in rest:
                if other not in closure:
                    return other
        return None

    while frontier:
        member = frontier.pop()
        candidates = [atom for number in rules_with.get(member, ()) for atom in rules[number].head]
        candidates += waiting.pop(member, [])
        for atom in candidates:
            if atom in closure or atom in never:
                continue
            pending = blocked_by.get(atom)
            if pending is not None and pending not in closure:
                continue
            found = blocker(atom)
            if found is None:
                closure.add(atom)
                frontier.append(atom)
                blocked_by.pop(atom, None)
            elif found is False:
                never.add(atom)
            else:
                blocked_by[atom] = found
                waiting[found].append(atom)
    return closure


def _forces(rule: Rule) -> bool:
    """Whether a rule's body forces its head (a normal rule, not a choice or a disjunction)."""
    return not rule.choice and len(rule.head) == 1


CHAIN_MINIMUM = 8
"""Rules with one care below which a completion conjoins the care into each body (the chain
of :meth:`_Builder._cared_disjunctions` pays for its exclusivity check from about here)."""


class _Builder:
    def __init__(self, target: AnswerSetBdd, free: Iterable[Atom]) -> None:
        self.t = target
        self.bdd = target.bdd
        self.free = frozenset(free)
        self._bodies: dict[int, Function] = {}
        self.group_of: Mapping[Atom, int] = {}
        self.locals: Sequence[Function] = ()
        self.rule_atoms: Mapping[int, frozenset[Atom]] = {}
        self._care_cache: dict[frozenset[int], Function] = {}
        self._exclusive: dict[tuple[int, frozenset[Atom]], bool] = {}

    def care_of(self, rule: Rule) -> Function | None:
        """The conjoined subprograms of the care groups `rule` mentions (None: none)."""
        groups = frozenset(self.group_of[a] for a in self.rule_atoms[id(rule)] if a in self.group_of)
        if not groups:
            return None
        cached = self._care_cache.get(groups)
        if cached is None:
            cached = self.bdd.true
            for index in sorted(groups):
                cached &= self.locals[index]
            self._care_cache[groups] = cached
        return cached

    def rule_constraint(self, rule: Rule) -> Function:
        """What a rule says besides the completion: `¬B` for a constraint, `B → ∨ heads` for a
        disjunction; true otherwise."""
        if not rule.head and not rule.choice:
            care = self.care_of(rule)
            return ~self.body(rule) if care is None else care & ~self.body(rule)
        if not rule.choice and len(rule.head) > 1:
            return ~self.body(rule) | self.disjunction(rule.head)
        return self.bdd.true

    def body(self, rule: Rule, replace: Mapping[Atom, Function] | None = None) -> Function:
        """The body as a BDD; positive atoms in `replace` are read from there instead."""
        if replace is None:
            key = id(rule)
            cached = self._bodies.get(key)
            if cached is not None:
                return cached
        if isinstance(rule, GroundRule):
            result = self.bdd.true
            for literal in sorted(rule.body, key=self._rank, reverse=True):
                if literal > 0 and replace is not None and literal in replace:
                    result &= replace[literal]
                else:
                    result &= self.t.literal(literal)
        else:
            terms = [(replace[lit] if lit > 0 and replace is not None and lit in replace else self.t.literal(lit), w)
                     for lit, w in rule.body]
            result = threshold(self.bdd, terms, rule.lower_bound, self._level_key)
        if replace is None:
            self._bodies[id(rule)] = result
        return result

    def _rank(self, literal: int) -> int:
        return self.t.first_level(abs(literal))

    def _level_key(self, function: Function) -> int:
        return bdd_level(function)

    def disjunction(self, atoms: Sequence[Atom]) -> Function:
        result = self.bdd.false
        for atom in atoms:
            result |= self.t.var(atom)
        return result

    def support(self, atom: Atom, rule: Rule, replace: Mapping[Atom, Function] | None = None) -> Function:
        """When `rule` supports `atom`: its body, and for a disjunction the other heads false."""
        body = self.body(rule, replace)
        if not rule.choice and len(rule.head) > 1:
            for other in rule.head:
                if other != atom:
                    body &= ~self.t.var(other)
        return body

    def completion(self, atom: Atom, rules: Sequence[Rule]) -> Function:
        """(forcing bodies → atom) ∧ (atom → some support)."""
        a = self.t.var(atom)
        supports = self.bdd.true if atom in self.free else self.bdd.false
        forcing = self.bdd.false
        by_care: dict[int, tuple[Function, list[tuple[Rule, Function]]]] = {}
        for rule in rules:
            body = self.support(atom, rule)
            care = self.care_of(rule)
            if care is None:
                supports |= body
                if _forces(rule):
                    forcing |= body
                continue
            by_care.setdefault(int(care), (care, []))[1].append((rule, body))
        for care, bodies in by_care.values():
            care_supports, care_forcing = self._cared_disjunctions(care, bodies)
            supports |= care_supports
            forcing |= care_forcing
        part = (~forcing | a) & (~a | supports)
        for care, _ in by_care.values():
            part &= care
        return part

    def _cared_disjunctions(self, care: Function, bodies: Sequence[tuple[Rule, Function]]) -> tuple[Function, Function]:
        """care ∧ ∨ bodies, and the same over the forcing rules (normal, one head).

        Conjoining the care into every body costs rules × |care|: quadratic in the actions when
        each action causes the atom.  Where every body has a positive atom with its own BDD
        variable (the action, usually) and the care makes those atoms mutually exclusive
        (checked here: care ∧ "two of them" is false), ∨ (p_i ∧ x_i) equals the chain
        ITE(p_1, x_1, ITE(p_2, x_2, ...)) under the care, and the chain costs one node per atom
        when the atoms sit above the rest of the bodies.  Both give the same BDD."""
        conditions = [self._condition(rule) for rule, _ in bodies]
        levels = {c: self.t.level_of[c] for c in conditions if c is not None}
        if len(bodies) >= CHAIN_MINIMUM and None not in conditions and self._exclusive_under(care, levels):
            rest_all: dict[Atom, Function] = {}
            rest_forcing: dict[Atom, Function] = {}
            for (rule, body), condition in zip(bodies, conditions, strict=True):
                assert condition is not None
                rest = self.bdd.let({variable_name(condition): self.bdd.true}, body)
                rest_all[condition] = rest_all.get(condition, self.bdd.false) | rest
                if _forces(rule):
                    rest_forcing[condition] = rest_forcing.get(condition, self.bdd.false) | rest
            return care & self._chain(rest_all, levels), care & self._chain(rest_forcing, levels)
        supports, forcing = self.bdd.false, self.bdd.false
        for rule, body in bodies:
            body &= care
            supports |= body
            if _forces(rule):
                forcing |= body
        return supports, forcing

    def _exclusive_under(self, care: Function, levels: Mapping[Atom, int]) -> bool:
        """Whether `care` allows at most one of the atoms (keys of `levels`) true, cached."""
        key = (int(care), frozenset(levels))
        exclusive = self._exclusive.get(key)
        if exclusive is None:
            exclusive = self._mutually_exclusive(care, sorted(levels, key=levels.__getitem__, reverse=True))
            self._exclusive[key] = exclusive
        return exclusive

    def _condition(self, rule: Rule) -> Atom | None:
        """The topmost positive body atom of `rule` with a BDD variable of its own in a care group."""
        best: Atom | None = None
        level_of = self.t.level_of
        literals = rule.body if isinstance(rule, GroundRule) else [lit for lit, _ in rule.body]
        if not isinstance(rule, GroundRule) and (rule.lower_bound < sum(w for _, w in rule.body)
                                                  or any(w <= 0 for _, w in rule.body)):
            return None  # a weight rule that some literal may miss: none is surely a conjunct
        for literal in literals:
            if literal > 0 and literal in self.group_of and literal in level_of and (
                    best is None or level_of[literal] < level_of[best]):
                best = literal
        return best

    def _chain(self, rests: Mapping[Atom, Function], levels: Mapping[Atom, int]) -> Function:
        result = self.bdd.false
        for condition in sorted(rests, key=levels.__getitem__, reverse=True):
            result = self.bdd.ite(self.bdd.var(variable_name(condition)), rests[condition], result)
        return result

    def _mutually_exclusive(self, care: Function, bottom_up: Sequence[Atom]) -> bool:
        """Whether `care` allows at most one of the atoms true (given bottom level first)."""
        one, two = self.bdd.false, self.bdd.false
        for atom in bottom_up:
            p = self.bdd.var(variable_name(atom))
            one, two = self.bdd.ite(p, self.bdd.true, one), self.bdd.ite(p, one, two)
        return (care & two) == self.bdd.false

    def founded(self, component: frozenset[Atom], heads: Mapping[Atom, Sequence[Rule]]) -> Function:
        """∧_{a ∈ C} (a → d_a), d the least fixpoint of derivations inside the component."""
        derived = {a: self.bdd.false for a in component}
        for _ in range(len(component) + 1):
            updated = {}
            for atom in component:
                reachable = self.bdd.false
                for rule in heads.get(atom, []):
                    reachable |= self.support(atom, rule, derived)
                updated[atom] = self.t.var(atom) & reachable
            if all(updated[a] == derived[a] for a in component):
                break
            derived = updated
        result = self.bdd.true
        for atom in component:
            result &= ~self.t.var(atom) | derived[atom]
        return result


def _positive_components(rules: Sequence[Rule], fixed: Mapping[Atom, bool]) -> list[frozenset[Atom]]:
    """Non-trivial strongly connected components of the positive dependency graph."""
    graph = nx.DiGraph()
    for rule in rules:
        if isinstance(rule, GroundRule):
            positives = [lit for lit in rule.body if lit > 0 and lit not in fixed]
        else:
            positives = [lit for lit, _ in rule.body if lit > 0 and lit not in fixed]
        for head in rule.head:
            if head in fixed:
                continue
            for atom in positives:
                graph.add_edge(head, atom)
    components = []
    for component in nx.strongly_connected_components(graph):
        if len(component) > 1 or any(graph.has_edge(a, a) for a in component):
            components.append(frozenset(component))
    return sorted(components, key=min)


def _check_head_cycle_free(rules: Sequence[Rule], components: Sequence[frozenset[Atom]]) -> None:
    member = {a: i for i, c in enumerate(components) for a in c}
    for rule in rules:
        if rule.choice or len(rule.head) < 2:
            continue
        seen: dict[int, Atom] = {}
        for head in rule.head:
            index = member.get(head)
            if index is None:
                continue
            if index in seen:
                raise UnsupportedError(
                    "the program has a disjunctive rule whose head atoms depend positively on each other "
                    "(it is not head-cycle-free)",
                    notes=["pbcp-dd compiles head-cycle-free disjunction; use the enumerate method for this "
                           "program or rewrite the disjunction as a choice with a constraint"],
                )
            seen[index] = head
