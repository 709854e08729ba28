"""The estimate itself: value sets computed bottom up over the predicate dependency graph,
component by component (to a fixpoint within recursive components), and the estimated
ground instances and literals of every rule."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import networkx as nx
from clingo import ast

from ...errors import SourceLocation
from .rules import Shape, constant_values, read_rules
from .terms import BIN, FUN, UN, VAR, Atom, Evaluator, Term, variables_of
from .values import NOTHING, UNBOUNDED, Predicate, Value, Values, integers, number

_PASSES = 40


@dataclass
class RuleEstimate:
    """One rule of the program and its estimated number of ground instances."""

    location: SourceLocation | None
    statement: ast.AST = field(repr=False)
    instances: float
    size: float
    """Ground literals over all instances (an instance of `:- a(X), not b(X) : c(X).` counts
    once for `a(X)` and once for every `c`)."""
    predicates: tuple[Predicate, ...]
    """The predicates of its positive body atoms."""

    @property
    def text(self) -> str:
        return " ".join(str(self.statement).split())


@dataclass
class SizeEstimate:
    """The estimated ground size of a program at one horizon."""

    rules: list[RuleEstimate]
    atoms: dict[Predicate, float]
    columns: dict[Predicate, list[Values]] = field(repr=False)

    @property
    def ground_rules(self) -> float:
        return sum(rule.instances for rule in self.rules)

    @property
    def ground_literals(self) -> float:
        return sum(rule.size for rule in self.rules)

    @property
    def ground_atoms(self) -> float:
        return sum(self.atoms.values())

    def largest(self, count: int = 3) -> list[RuleEstimate]:
        """The rules with the most ground literals, largest first."""
        ranked = sorted((r for r in self.rules if r.size > 0), key=lambda r: -r.size)
        return ranked[:count]

    def shape(self, predicate: Predicate) -> str:
        """`1,000 × 1,000 × 1,000 × 2`: the number of values of each argument."""
        return " × ".join(number(c.size) for c in self.columns.get(predicate, []))


def estimate(statements: Sequence[ast.AST], constants: Mapping[str, str], horizon: int, *,
             with_init: bool = False) -> SizeEstimate:
    """The estimated ground size of `statements` with `m = horizon` (see the module docstring)."""
    shapes, definitions = read_rules(statements, with_init)
    values = constant_values(definitions, constants, horizon)
    return Fixpoint(shapes, values).run()


_RELATIONS = {
    ast.ComparisonOperator.Equal: lambda a, b: a == b,
    ast.ComparisonOperator.NotEqual: lambda a, b: a != b,
    ast.ComparisonOperator.LessThan: lambda a, b: a < b,
    ast.ComparisonOperator.LessEqual: lambda a, b: a <= b,
    ast.ComparisonOperator.GreaterThan: lambda a, b: a > b,
    ast.ComparisonOperator.GreaterEqual: lambda a, b: a >= b,
}


class Fixpoint:
    """The value sets, computed component by component of the predicate dependency graph."""

    def __init__(self, shapes: Sequence[Shape], constants: Mapping[str, Value]) -> None:
        self.shapes = shapes
        self.constants = constants
        self.columns: dict[Predicate, list[Values]] = {}
        self.atoms: dict[Predicate, float] = {}
        defined: dict[Predicate, bool] = {}
        for shape in shapes:
            for (predicate, _), _ in shape.heads:
                defined[predicate] = defined.get(predicate, True) and shape.fact
        self.facts = {p for p, fact in defined.items() if fact}

    def run(self) -> SizeEstimate:
        graph: nx.DiGraph = nx.DiGraph()
        defining: dict[Predicate, list[int]] = {}
        for index, shape in enumerate(self.shapes):
            heads = list(dict.fromkeys(p for (p, _), _ in shape.heads))
            depends = shape.depends_on()
            for predicate in heads:
                graph.add_node(predicate)
                defining.setdefault(predicate, []).append(index)
                graph.add_edges_from((d, predicate) for d in depends)
            graph.add_edges_from((a, b) for a in heads for b in heads if a != b)  # `a ; b :- ...`
        estimates: dict[int, RuleEstimate] = {}
        condensed = nx.condensation(graph)
        for component in nx.topological_sort(condensed):
            members = condensed.nodes[component]["members"]
            rules = sorted({i for p in members for i in defining.get(p, [])})
            recursive = len(members) > 1 or any(graph.has_edge(p, p) for p in members)
            estimates.update(self._component(members, rules, recursive))
        for index, shape in enumerate(self.shapes):
            if index not in estimates:  # constraints
                estimates[index] = self._rule(shape, {}, {})
        return SizeEstimate([estimates[i] for i in range(len(self.shapes))], dict(self.atoms), dict(self.columns))

    def _component(self, members: set[Predicate], rules: Sequence[int], recursive: bool) -> dict[int, RuleEstimate]:
        pinned: dict[Predicate, set[int]] = {}  # the arguments that grow without a bound
        estimates: dict[int, RuleEstimate] = {}
        for _ in range(3):
            for _ in range(_PASSES if recursive else 1):
                columns: dict[Predicate, list[Values]] = {}
                atoms: dict[Predicate, float] = {}
                estimates = {i: self._rule(self.shapes[i], columns, atoms) for i in rules}
                for predicate, values in columns.items():
                    grown = pinned.get(predicate)
                    if grown:
                        columns[predicate] = values = [UNBOUNDED if i in grown else v for i, v in enumerate(values)]
                    product = math.prod(v.size for v in values)
                    atoms[predicate] = product if predicate in pinned else min(atoms.get(predicate, 0.0), product)
                previous = {p: (self.columns.get(p), self.atoms.get(p)) for p in members}
                self.columns.update(columns)
                self.atoms.update(atoms)
                if not recursive or all(previous[p] == (columns.get(p), atoms.get(p)) for p in members):
                    return estimates
            # still growing: an unbounded recursion (`p(X+1) :- p(X).`) grows its values
            # forever; a recursion over fixed values only approaches their product
            for predicate in members:
                before, now = previous[predicate][0], columns.get(predicate)
                if now is None:
                    continue
                changed = {i for i, v in enumerate(now) if before is None or before[i] != v}
                pinned.setdefault(predicate, set()).update(changed)
        return estimates

    def _bind(self, atoms: Iterable[Atom], variables: dict[str, Values], wanted: set[str] | None = None) -> float:
        """Narrow `variables` by positive atoms; returns the product of the atoms' sizes (0 when
        one of them has no atoms)."""
        bound = 1.0
        for predicate, arguments in atoms:
            bound *= self.atoms.get(predicate, 0.0)
            columns = self.columns.get(predicate)
            if columns is None:
                continue
            for argument, values in zip(arguments, columns, strict=False):
                self._narrow(argument, values, variables, wanted)
        return bound

    def _narrow(self, argument: Term, values: Values, variables: dict[str, Values], wanted: set[str] | None) -> None:
        kind = argument[0]
        if kind == VAR:
            name = argument[1]
            if name == "_" or (wanted is not None and name not in wanted):
                return
            known = variables.get(name)
            variables[name] = values if known is None else known.intersection(values)
        elif kind == FUN:
            name, inner = argument[1], argument[2]
            if values.items is not None:
                matching = [v for v in values.items
                            if isinstance(v, tuple) and v[0] == name and len(v) == len(inner) + 1]
                for position, term in enumerate(inner):
                    self._narrow(term, Values.of(v[position + 1] for v in matching), variables, wanted)
            else:
                for term in inner:
                    self._narrow(term, Values(None, values.size), variables, wanted)
        elif kind in (BIN, UN):
            self._invert(argument, values, variables, wanted)

    def _invert(self, argument: Term, values: Values, variables: dict[str, Values], wanted: set[str] | None) -> None:
        """`p(I-1)` binds I to the values plus one (clingo solves such terms for I)."""
        names = set(variables_of(argument))
        if len(names) != 1:
            return
        name = next(iter(names))
        inverse = None
        if argument[0] == BIN and argument[1] in (ast.BinaryOperator.Plus, ast.BinaryOperator.Minus) \
                and values.items is not None:
            operator, left, right = argument[1], argument[2], argument[3]
            variable_left = left[0] == VAR
            constant = Evaluator(self.constants).values(right if variable_left else left)
            if (left if variable_left else right)[0] == VAR and constant is not None and constant.items is not None \
                    and len(constant.items) == 1 and isinstance(c := next(iter(constant.items)), int):
                numbers = integers(values)
                if operator == ast.BinaryOperator.Plus:
                    inverse = Values.of(v - c for v in numbers)
                elif variable_left:
                    inverse = Values.of(v + c for v in numbers)
                else:
                    inverse = Values.of(c - v for v in numbers)
        if inverse is None:
            inverse = Values(None, values.size)
        self._narrow((VAR, name), inverse, variables, wanted)

    def _compare(self, comparisons: Sequence[tuple[Term, ast.ComparisonOperator, Term]],
                 variables: dict[str, Values], aliases: dict[str, str]) -> None:
        """`X = term` binds X; a comparison of one variable with ground terms filters it;
        `X = Y` makes one variable of two."""
        for _ in range(2):
            for left, relation, right in comparisons:
                if relation == ast.ComparisonOperator.Equal:
                    for a, b in ((left, right), (right, left)):
                        if a[0] != VAR or a[1] in aliases:
                            continue
                        name = a[1]
                        if b[0] == VAR and b[1] != name and b[1] not in aliases and name in variables \
                                and b[1] in variables:
                            variables[b[1]] = variables[b[1]].intersection(variables[name])
                            aliases[name] = b[1]
                            break
                        found = Evaluator(self.constants, variables).values(b)
                        if found is not None:
                            known = variables.get(name)
                            variables[name] = found if known is None else known.intersection(found)
                self._filter(left, right, relation, variables)

    def _filter(self, left: Term, right: Term, relation: ast.ComparisonOperator, variables: dict[str, Values]) -> None:
        names = set(variables_of(left)) | set(variables_of(right))
        if len(names) != 1:
            return
        name = next(iter(names))
        values = variables.get(name)
        test = _RELATIONS[relation]
        if values is None or values.items is None:
            return
        kept = []
        for value in values.items:
            one = Evaluator(self.constants, {name: Values.of([value])})
            a, b = one.values(left), one.values(right)
            if a is None or b is None or a.items is None or b.items is None:
                return
            try:
                if any(test(x, y) for x in a.items for y in b.items):
                    kept.append(value)
            except TypeError:  # a number against a name: clingo orders them, we keep the value
                kept.append(value)
        variables[name] = Values.of(kept)

    def _local(self, condition: Sequence[Atom], variables: Mapping[str, Values]) -> tuple[dict[str, Values], float]:
        """The variables of an element's condition, and how many ground elements it has."""
        local = dict(variables)
        if not condition:
            return local, 1.0
        bound = self._bind(condition, local)
        size = math.prod(v.size for k, v in local.items() if k not in variables)
        return local, min(size, bound)

    def _rule(self, shape: Shape, columns: dict[Predicate, list[Values]], atoms: dict[Predicate, float]) -> RuleEstimate:
        variables: dict[str, Values] = {}
        aliases: dict[str, str] = {}
        body_bound = self._bind(shape.positive, variables, set(shape.globals_))
        self._compare(shape.comparisons, variables, aliases)
        counted = [n for n in shape.globals_ if n not in aliases]
        for name in counted:  # `X = #count{...}`: a few values; else a binding the estimate misses
            variables.setdefault(name, Values(None, 1.0) if name in shape.aggregated else UNBOUNDED)
        instances = math.prod(variables[n].size for n in counted)
        if shape.positive:
            in_atoms = {name for _, arguments in shape.positive for term in arguments for name in variables_of(term)}
            if all(n in in_atoms for n in counted):
                instances = min(instances, body_bound)
        # ground literals: clingo drops the facts from the bodies
        elements = float(sum(p not in self.facts for p in shape.body_atoms) + (1 if shape.copies else len(shape.heads)))
        for condition in shape.expansions:
            elements += self._local(condition, variables)[1] - 1.0
        spreads = [1.0]
        for (predicate, arguments), condition in shape.heads:
            local, count = self._local(condition, variables)
            evaluator = Evaluator(self.constants, local)
            values = [(evaluator.values(a), next(variables_of(a), None) is not None) for a in arguments]
            # `step(0..m)`: one atom for each value of a ground argument
            spread = math.prod(v.size for v, has_variables in values if v is not None and not has_variables)
            if shape.literal_head:
                spreads.append(spread)
            else:
                elements += count * spread - 1.0
            current = columns.setdefault(predicate, [NOTHING] * predicate[1])
            derived = instances * count * spread
            atoms[predicate] = atoms.get(predicate, 0.0) + derived
            if derived > 0.0:
                for position, (found, _) in enumerate(values):
                    current[position] = current[position].union(found if found is not None else UNBOUNDED)
        instances *= max(shape.copies, 1) * max(spreads)
        predicates = tuple(dict.fromkeys(p for p, _ in shape.positive))
        return RuleEstimate(shape.location, shape.statement, instances, instances * max(elements, 1.0), predicates)
