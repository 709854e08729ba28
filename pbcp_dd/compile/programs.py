"""One grounding compiled to a BDD: its answer sets, variable order and the value cubes of
its constants, with the BDD operations the checks and counts share (projections, the
two-successor test, canonical smallest assignments)."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass

from clingo.symbol import Symbol
from dd import cudd
from dd.cudd import Function

from ..diagrams.add import AddManager, Node
from ..diagrams.answer_sets import AnswerSetBdd, build_answer_sets
from ..diagrams.counting import FlatBdd, KeptBlock, two_assignments
from ..diagrams.order import VariableOrder, choose_order
from ..ground.grounder import Grounding
from ..ground.program import Atom, GroundProgram
from ..ground.signature import TRUE, Constant, ConstantAtom, Kind, Signature, SoftAtom, classify
from ..lang.program import LpmlnProgram
from .canonical import value_cubes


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
        value_atoms = [atoms.get(v) for v in domain]
        encoded = self.answer_sets.encoded
        if all(a is not None and a in encoded for a in value_atoms):
            # the atom alone: its code rules out every other value (k literals per value
            # made the cubes of a large constant quadratic)
            return [[a] for a in value_atoms]  # type: ignore[list-item]
        return value_cubes(value_atoms, False)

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


def compile_program(name: str, grounding: Grounding, source: LpmlnProgram, excluded: frozenset[Atom] = frozenset(),
             determined: Mapping[Atom, bool] | None = None, *, encode_values: bool = True,
             signature: Signature | None = None) -> CompiledProgram:
    """Classify (unless `signature`, the grounding's classification, is given), order and
    compile the answer sets of one ground program."""
    if signature is None:
        signature = classify(grounding.program, source)
    variables = [a for a in grounding.program.atoms() if a not in excluded]
    order = choose_order(grounding.program, signature, variables)
    actions = {a for a, r in signature.roles.items() if isinstance(r, ConstantAtom) and r.constant.kind == Kind.ACTION}
    # the actions, then each fluent's and observation constant's values at one step
    care = [actions, *(set(block.atoms) for block in order.blocks
                       if block.holds(Kind.FLUENT, Kind.OBSERVATION) and len(block.atoms) > 1)]
    answer_sets = build_answer_sets(grounding.program, order, excluded=excluded, care=care,
                                    determined=determined or {}, name=name, encode=encode_values)
    return CompiledProgram(name, grounding, signature, order, answer_sets, excluded)


def bdd_names(compiled: CompiledProgram, atoms: Iterable[Atom]) -> list[str]:
    """The BDD variables of `atoms` (an encoded block's bits once)."""
    return list(dict.fromkeys(name for a in atoms for name in compiled.answer_sets.names(a)))


def project(compiled: CompiledProgram, keep: set[Atom]) -> Function:
    """∃ (all other atoms) of the answer sets: every variable that no kept atom reads."""
    answer_sets = compiled.answer_sets
    kept = set(bdd_names(compiled, keep))
    others = [name for name in bdd_names(compiled, [*answer_sets.level_of, *answer_sets.encoded]) if name not in kept]
    return compiled.bdd.exist(others, answer_sets.root)


def branching(compiled: CompiledProgram, relation: Function, successor_atoms: set[Atom]) -> Function:
    """The assignments of the other atoms of `relation` that have two successors."""
    levels = sorted({level for a in successor_atoms for level in compiled.answer_sets.levels(a)})
    return two_assignments(compiled.bdd, relation, levels)


def exactly_one_each(compiled: CompiledProgram, cubes: Sequence[Sequence[Sequence[int]]]) -> Function:
    result = compiled.bdd.true
    for block in cubes:
        one = compiled.bdd.false
        for cube in block:
            one |= compiled.answer_sets.cube(cube)
        result &= one
    return result


def chosen_literals(blocks: Sequence[Sequence[Sequence[int]]], values: Sequence[int]) -> list[int]:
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
