"""Utility atoms of D1: the "direct" ones (rules over fluents and actions only) become reward
tables outside the diagrams; the others are summed in the weighted count of D1."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
from clingo.symbol import Symbol

from ..ground.program import Atom, GroundProgram, GroundRule, GroundWeightRule
from ..ground.signature import Constant, ConstantAtom, Kind, Signature, UtilityAtom
from ..model.factored import SparseEntries
from .decoder import ConstantSlots
from .programs import CompiledProgram
from .vocabulary import Action


@dataclass(frozen=True)
class DirectUtility:
    """A utility atom of D1 whose rules mention only fluents and actions."""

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
        if not isinstance(role, UtilityAtom) or atom in in_body:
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


def indirect_utilities(d1: CompiledProgram, direct: Mapping[Atom, DirectUtility]) -> tuple[dict[int, float], float]:
    """The utility atoms of D1 that stay in its diagram, as BDD level -> utility, and the sum
    of those that are true in every answer set (a fact: a constant reward)."""
    utilities: dict[int, float] = {}
    constant = 0.0
    for atom, role in d1.signature.roles.items():
        if isinstance(role, UtilityAtom) and atom not in direct:
            level = d1.level(atom)
            if level is not None:
                utilities[level] = float(role.value)
            elif d1.answer_sets.fixed.get(atom):
                constant += float(role.value)
    return utilities, constant


SPARSE_MINIMUM = 1 << 22
"""Cells from which a reward term that only single points reach is kept by its nonzero cells
(20i20p20r's delivery rewards: 8,000 cells of 129 million)."""


def direct_reward_terms(
    direct: Mapping[Atom, DirectUtility],
    signature: Signature,
    fluents: ConstantSlots,
    actions: Sequence[Action],
    sizes: Sequence[int],
    action_var: int,
    now: Sequence[int],
    nxt: Sequence[int],
    constant_reward: float = 0.0,
) -> list[tuple[tuple[int, ...], np.ndarray | SparseEntries]]:
    """Σ of the direct utility atoms (and `constant_reward`) as tables, one per set of ADD
    variables they read; `sizes` are the ADD variables' domain sizes.  A large table that
    only single points reach is given by its nonzero cells."""
    fluent_index = {c: i for i, c in enumerate(fluents.constants)}
    action_index = {a: i for i, a in enumerate(actions)}
    action_members: dict[Constant, np.ndarray] = {}
    for constant in signature.of_kind(Kind.ACTION):
        member = np.zeros(len(actions), dtype=bool)
        if constant in action_index:
            member[action_index[constant]] = True
        action_members[constant] = member
    value_members: dict[tuple[int, Symbol], np.ndarray] = {}
    value_index = {(position, value): i for position, domain in enumerate(fluents.domains)
                   for i, value in enumerate(domain)}
    terms: dict[tuple[int, ...], np.ndarray] = {}
    # single points (one body of positive literals, one value per variable) wait here per
    # support and are added with np.add.at, in the atoms' order, before anything else
    # touches their table: the same additions cell by cell as the general path below
    pending: dict[tuple[int, ...], tuple[list[tuple[int, ...]], list[float]]] = {}

    def table_of(support: tuple[int, ...]) -> np.ndarray:
        table = terms.get(support)
        if table is None:
            table = np.zeros(tuple(sizes[v] for v in support), dtype=np.float64)
            terms[support] = table
        waiting = pending.pop(support, None)
        if waiting is not None and support:
            axes = tuple(np.array(axis, dtype=np.intp) for axis in zip(*waiting[0], strict=True))
            np.add.at(table, axes, np.array(waiting[1], dtype=np.float64))
        elif waiting is not None:
            for value in waiting[1]:
                table[()] += value
        return table

    literal_points: dict[int, tuple[int, int] | None] = {}  # (variable, value); (-1, -1): never

    def literal_point(literal: int) -> tuple[int, int] | None:
        """A positive literal as (ADD variable, value); None where it needs the general path."""
        role = signature.roles[literal]
        assert isinstance(role, ConstantAtom)
        constant = role.constant
        if constant.kind == Kind.FLUENT:
            position = fluent_index.get(constant)
            if position is None:
                return -1, -1
            number = value_index.get((position, role.value))
            variable = (now if role.step == 0 else nxt)[position]
        else:
            if not (constant.by_presence or str(role.value) == "t"):
                return None
            number = action_index.get(constant)
            variable = action_var
        return (-1, -1) if number is None else (variable, number)

    def point_of(body: tuple[int, ...]) -> dict[int, int] | None:
        """The body as one value per variable, or None where it needs the general path (a
        negative literal, a false action atom); a body that never holds is {-1: -1}."""
        point: dict[int, int] = {}
        for literal in body:
            if literal < 0:
                return None
            if literal in literal_points:
                found = literal_points[literal]
            else:
                found = literal_points[literal] = literal_point(literal)
            if found is None:
                return None
            variable, number = found
            if variable < 0 or point.setdefault(variable, number) != number:
                return {-1: -1}
        return point

    for _atom, utility in sorted(direct.items()):
        if len(utility.bodies) == 1:
            point = point_of(utility.bodies[0])
            if point is not None:
                if -1 in point:
                    continue
                support = tuple(sorted(v for v in point if sizes[v] > 1))
                if support in terms:
                    table_of(support)[tuple(point[v] for v in support)] += float(utility.value)
                else:
                    points, amounts = pending.setdefault(support, ([], []))
                    points.append(tuple(point[v] for v in support))
                    amounts.append(float(utility.value))
                continue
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
                        cached = np.array([value == role.value for value in fluents.domains[position]])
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
        table = table_of(support)
        table[np.ix_(*box)] += float(utility.value) * indicator
    result: dict[tuple[int, ...], np.ndarray | SparseEntries] = dict(terms)
    for support in list(pending):
        shape = tuple(sizes[v] for v in support)
        if math.prod(shape) >= SPARSE_MINIMUM:
            result[support] = _sparse_points(shape, *pending.pop(support))
        else:
            result[support] = table_of(support)
    if constant_reward:
        constant_table = result.setdefault((), np.zeros((), dtype=np.float64))
        assert isinstance(constant_table, np.ndarray)
        constant_table += constant_reward
    return sorted(result.items())


def _sparse_points(shape: tuple[int, ...], points: Sequence[tuple[int, ...]], amounts: Sequence[float]) -> SparseEntries:
    """The cells of a term that only single points reach, each the sum of its points' rewards
    in their order (the same additions as into a zero table), zeros left out, in C order."""
    cells: dict[tuple[int, ...], float] = {}
    for point, amount in zip(points, amounts, strict=True):
        cells[point] = cells.get(point, 0.0) + amount
    kept = sorted(point for point, total in cells.items() if total != 0.0)
    coordinates = np.array(kept, dtype=np.int64).reshape(len(kept), len(shape))
    return SparseEntries(shape, coordinates, np.array([cells[p] for p in kept], dtype=np.float64))
