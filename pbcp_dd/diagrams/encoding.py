"""Logarithmic encoding of value blocks: k atoms of which exactly one is true, as ⌈log2 k⌉ bits.

A constant with k values has k atoms at each step, and in the one-hot BDD every function
of its value needs chains of k levels: "the next cell is the neighbour" costs k nodes per
cell, so a deterministic move over k cells is a BDD of k² nodes, and every pass over it is
quadratic.  When the program itself says that exactly one of the atoms is true in every
answer set, the atoms can share ⌈log2 k⌉ BDD variables instead: atom i is the minterm of
the code i, "two true at once" cannot be written down any more, and "none true" is the set
of unused codes, which the program's own existence constraint rules out.  The answer sets
then correspond one to one to the satisfying assignments, so every count, projection and
check computed on the BDD is the same as on the one-hot one.

Exactly-one is read off the ground program, never assumed: a block is encoded only where

* some constraint forbids every pair of its atoms (pairwise constraints ``:- a, b``, or one
  weight constraint ``:- 2 {a1; ...; ak}``, also through an atom that a constraint forbids,
  which is how clingo grounds ``#count{...} >= 2`` in a body), and
* some constraint forbids all of its atoms being false (``:- not a1, ..., not ak``, also
  through a forbidden or required auxiliary atom).

Other blocks stay one-hot (the result is the same, only larger), so the encoding never
changes a model: a program that lets a constant take two values or none keeps the one-hot
atoms and gets the usual error about it.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from ..ground.program import Atom, GroundProgram, GroundRule, GroundWeightRule

MINIMUM_VALUES = 3
"""The smallest block worth encoding: two atoms would need one bit instead of two, which
saves little and changes the BDDs of every Boolean fluent."""


@dataclass(frozen=True)
class ValueCode:
    """A block of atoms encoded in `width` bits: atom `atoms[i]` is the code i, most
    significant bit first."""

    atoms: tuple[Atom, ...]
    width: int

    @staticmethod
    def of(atoms: Sequence[Atom]) -> ValueCode:
        return ValueCode(tuple(atoms), max(1, (len(atoms) - 1).bit_length()))

    def code(self, atom: Atom) -> int:
        return self.atoms.index(atom)

    def bits(self, code: int) -> tuple[bool, ...]:
        """The bit values of `code`, most significant first."""
        return tuple(bool((code >> (self.width - 1 - i)) & 1) for i in range(self.width))


@dataclass(frozen=True)
class _Body:
    """A rule body with the literals known true dropped (`_simplify` gives None for a body with
    a literal known false: it never holds)."""

    positive: frozenset[Atom]
    negative: frozenset[Atom]


def exactly_one_blocks(
    program: GroundProgram,
    blocks: Iterable[Sequence[Atom]],
    fixed: Mapping[Atom, bool],
    *,
    minimum: int = MINIMUM_VALUES,
) -> list[ValueCode]:
    """The blocks (atoms not fixed, at least `minimum`) whose atoms the program's own
    constraints make exactly one true in every answer set (see the module docstring)."""
    candidates = []
    for block in blocks:
        if any(fixed.get(a) is True for a in block):
            continue
        atoms = tuple(a for a in block if a not in fixed)
        if len(atoms) >= minimum:
            candidates.append(atoms)
    if not candidates:
        return []
    block_of = {a: i for i, atoms in enumerate(candidates) for a in atoms}
    forbidden_normal, forbidden_weight, required = _forbidden(program, fixed)

    pairs: dict[int, set[tuple[Atom, Atom]]] = defaultdict(set)
    at_most_one: set[int] = set()
    at_least_one: set[int] = set()
    for body in forbidden_normal:
        if not body.negative and len(body.positive) == 2:
            a, b = sorted(body.positive)
            i = block_of.get(a)
            if i is not None and block_of.get(b) == i:
                pairs[i].add((a, b))
        if not body.positive and body.negative:
            owners = {block_of.get(a) for a in body.negative}
            if len(owners) == 1 and None not in owners:
                at_least_one.add(owners.pop())  # type: ignore[arg-type]
    for bound, terms in forbidden_weight:
        if any(weight < 0 for _, weight in terms):
            continue  # clingo hands over non-negative weights; anything else is not read here
        weights: dict[Atom, int] = {}
        for literal, weight in terms:
            if literal > 0:
                weights[literal] = weights.get(literal, 0) + weight
        for i in {block_of[a] for a in weights if a in block_of}:
            block = candidates[i]
            if all(a in weights for a in block):
                smallest = sorted(weights[a] for a in block)[:2]
                if sum(smallest) >= bound:
                    at_most_one.add(i)
    for i, atoms in enumerate(candidates):
        if len(pairs[i]) == len(atoms) * (len(atoms) - 1) // 2:
            at_most_one.add(i)
    for rules in required.values():
        owners = {_existence_owner(rule, block_of, fixed) for rule in rules}
        if len(owners) == 1 and None not in owners:
            at_least_one.add(owners.pop())  # type: ignore[arg-type]
    return [ValueCode.of(candidates[i]) for i in sorted(at_most_one & at_least_one)]


def _simplify(literals: Iterable[int], facts: frozenset[Atom], fixed: Mapping[Atom, bool]) -> _Body | None:
    positive: set[Atom] = set()
    negative: set[Atom] = set()
    for literal in literals:
        atom = abs(literal)
        value = True if atom in facts else fixed.get(atom)
        if value is not None:
            if value != (literal > 0):
                return None
            continue
        (positive if literal > 0 else negative).add(atom)
    return _Body(frozenset(positive), frozenset(negative))


def _forbidden(program: GroundProgram, fixed: Mapping[Atom, bool]) -> tuple[
        list[_Body], list[tuple[int, tuple[tuple[int, int], ...]]], dict[Atom, list[GroundRule | GroundWeightRule]]]:
    """Bodies that no answer set satisfies, and the atoms every answer set makes true.

    A constraint's body is forbidden; so is the body of a normal rule whose head a
    constraint ``:- h`` forbids (the rule would make h true).  A constraint ``:- not h``
    makes h required; its rules are returned (an answer set supports h by one of them)."""
    facts = program.facts
    heads: dict[Atom, list[GroundRule | GroundWeightRule]] = defaultdict(list)
    for rule in program.all_rules():
        for head in rule.head:
            heads[head].append(rule)
    normal: list[_Body] = []
    weight: list[tuple[int, tuple[tuple[int, int], ...]]] = []
    forbidden_atoms: set[Atom] = set()
    required: dict[Atom, list[GroundRule | GroundWeightRule]] = {}

    free = program.free_externals

    def definition(atom: Atom) -> tuple[int, ...] | None:
        """The body of an atom's only rule, if that is a normal rule (then the atom is true
        exactly when the body is, in every answer set)."""
        own = heads.get(atom, [])
        if len(own) != 1 or atom in facts or atom in free:
            return None
        rule = own[0]
        if not isinstance(rule, GroundRule) or rule.choice or rule.head != (atom,):
            return None
        return rule.body

    def unfolded(literals: tuple[int, ...]) -> tuple[int, ...]:
        """`literals` with each positive auxiliary atom replaced by its definition (clingo
        grounds `:- not a, not b : p(...)` as `:- not a, x.` and `x :- not b1, not b2.`)."""
        result: list[int] = []
        for literal in literals:
            inner = definition(literal) if literal > 0 and literal not in program.symbols else None
            result.extend(inner if inner is not None else (literal,))
        return tuple(result)

    def add(rule: GroundRule | GroundWeightRule) -> None:
        if isinstance(rule, GroundRule):
            body = _simplify(unfolded(rule.body), facts, fixed)
            if body is not None:
                normal.append(body)
        else:
            bound = rule.lower_bound
            terms = []
            for literal, w in rule.body:
                atom = abs(literal)
                value = True if atom in facts else fixed.get(atom)
                if value is None:
                    terms.append((literal, w))
                elif value == (literal > 0):
                    bound -= w
            weight.append((bound, tuple(terms)))

    for rule in program.all_rules():
        if rule.head or rule.choice:
            continue
        add(rule)
        if isinstance(rule, GroundRule):
            body = _simplify(rule.body, facts, fixed)
            if body is not None and len(body.positive) + len(body.negative) == 1:
                if body.positive:
                    forbidden_atoms.add(next(iter(body.positive)))
                else:
                    atom = next(iter(body.negative))
                    if atom not in facts and atom not in program.free_externals:
                        required[atom] = heads.get(atom, [])
    for atom in forbidden_atoms:
        for rule in heads.get(atom, []):
            if not rule.choice and rule.head == (atom,):
                add(rule)
    return normal, weight, required


def _existence_owner(rule: GroundRule | GroundWeightRule, block_of: Mapping[Atom, int],
                     fixed: Mapping[Atom, bool]) -> int | None:
    """The block of which `rule`'s body needs an atom true (None: none, or not only one)."""
    if isinstance(rule, GroundRule):
        owners = {block_of.get(lit) for lit in rule.body if lit > 0 and lit not in fixed}
        owners.discard(None)
        return owners.pop() if len(owners) == 1 else None
    if rule.lower_bound < 1:
        return None
    owners = set()
    for literal, weight in rule.body:
        if weight <= 0:
            continue
        if literal < 0 or literal not in block_of:
            return None
        owners.add(block_of[literal])
    return owners.pop() if len(owners) == 1 else None
