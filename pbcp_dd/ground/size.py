"""How large a grounding will be, estimated from the program before clingo grounds it.

Every argument position of every predicate gets the set of values it can take (the values
themselves while there are at most :data:`EXPLICIT` of them, else only their number),
computed bottom up over the predicate dependency graph: a variable takes its values from
the intersection of the positions it occupies in positive body atoms (or from `X = term`,
or a comparison with a ground term that filters them); a head argument takes the values of
its term over the variables.  Every ground atom's arguments lie in these sets, so a rule
has at most as many ground instances as the product of its variables' set sizes, and at
most the product of the sizes of its positive body predicates: an upper bound, exact where
the variables are independent (the sorts of a pBC+ translation), larger where a comparison
between two variables (`V1 != V2`, `X < Y`) or a sparse join filters instances out (the
dialog encodings: 1.1 to 3.5 times the real number of ground rules).

:class:`~pbcp_dd.ground.grounder.Grounding` runs it before every grounding (a few
milliseconds for the bundled encodings): a program whose estimate is far beyond the memory
limit is refused before clingo starts (clingo would fill the memory for minutes, then
fail), and when the memory guard stops a grounding, the estimate names the rules that grew.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import clingo
import networkx as nx
from clingo import ast
from clingo.symbol import Symbol, SymbolType

from ..errors import MemoryLimitError, SourceLocation
from ..lang.program import BASE_PART, INIT_PART, LpmlnProgram
from ..memory import Growth, gib, limit_note

EXPLICIT = 20_000
"""The largest value set kept element by element; larger ones keep only their size."""

_PASSES = 40

Predicate = tuple[str, int]
Value = Any
"""A ground term as a Python value: an int, a name (str), ('"', text) for a string,
(name, arguments...) for a function term, ('-', term) for a classically negated one."""


@dataclass(frozen=True)
class Values:
    """The values of an argument position or a variable: `items` when known, and their number
    (an upper bound; `inf` when unbounded)."""

    items: frozenset[Value] | None
    size: float

    @staticmethod
    def of(items: Iterable[Value]) -> Values:
        found = frozenset(items)
        if len(found) > EXPLICIT:
            return Values(None, float(len(found)))
        return Values(found, float(len(found)))

    def union(self, other: Values) -> Values:
        if self.items is not None and other.items is not None:
            return Values.of(self.items | other.items)
        return Values(None, self.size + other.size)

    def intersection(self, other: Values) -> Values:
        if self.items is not None and other.items is not None:
            return Values.of(self.items & other.items)
        if self.items is not None:
            return self if self.size <= other.size else Values(None, other.size)
        if other.items is not None:
            return other if other.size <= self.size else Values(None, self.size)
        return Values(None, min(self.size, other.size))


NOTHING = Values(frozenset(), 0.0)
UNBOUNDED = Values(None, math.inf)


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
    shapes, definitions = _read(statements, with_init)
    values = _constants(definitions, constants, horizon)
    return _Fixpoint(shapes, values).run()


_cache: dict[tuple[int, bool], tuple[Sequence[ast.AST], list[_Shape], list[ast.AST]]] = {}
_cache_lock = threading.Lock()


def _read(statements: Sequence[ast.AST], with_init: bool) -> tuple[list[_Shape], list[ast.AST]]:
    """The rules of the grounded parts, read once per program (D0, D1 and D_init share them)."""
    key = (id(statements), with_init)
    with _cache_lock:
        cached = _cache.get(key)
        if cached is not None and cached[0] is statements:
            return cached[1], cached[2]
        rules, definitions = _rules_of(statements, with_init)
        shapes = [_shape(rule) for rule in rules]
        if len(_cache) >= 8:
            _cache.clear()
        _cache[key] = (statements, shapes, definitions)
        return shapes, definitions


def number(value: float) -> str:
    """1,000,000 below 10^12, then 1.0e+15; `unboundedly many` for infinity."""
    if math.isinf(value):
        return "unboundedly many"
    if value < 1e12:
        return f"{round(value):,}"
    return f"{value:.1e}"


# ---------------------------------------------------------------------------------------
# The rules and constants of the grounded parts
# ---------------------------------------------------------------------------------------


def _rules_of(statements: Sequence[ast.AST], with_init: bool) -> tuple[list[ast.AST], list[ast.AST]]:
    parts = {BASE_PART, INIT_PART} if with_init else {BASE_PART}
    current = BASE_PART
    rules: list[ast.AST] = []
    definitions: list[ast.AST] = []
    for statement in statements:
        kind = statement.ast_type
        if kind == ast.ASTType.Program:
            current = statement.name
        elif kind == ast.ASTType.Definition:
            definitions.append(statement)
        elif current not in parts:
            continue
        elif kind == ast.ASTType.External:
            rules.append(statement)
        elif kind == ast.ASTType.Rule:
            head = statement.head
            if not len(statement.body) and head.ast_type == ast.ASTType.Literal \
                    and head.atom.ast_type == ast.ASTType.SymbolicAtom and head.atom.symbol.ast_type == ast.ASTType.Pool:
                rules.append(statement)  # facts `sort(a; b; ...)`: read as they are (see _shape)
            else:
                rules.extend(statement.unpool())
    return rules, definitions


def _constants(definitions: Sequence[ast.AST], overrides: Mapping[str, str], horizon: int) -> dict[str, Value]:
    """`#const` values, overridden by `-c` ones and `m`, evaluated in order."""
    given: dict[str, Value] = {"m": horizon}
    for name, text in overrides.items():
        try:
            given[name] = _native(clingo.parse_term(text.strip()))
        except (RuntimeError, ValueError):
            given[name] = ('"', text.strip())
    values = dict(given)
    for definition in definitions:
        if definition.name in given:
            continue
        found = _Evaluator(values).values(_term(definition.value))
        if found is not None and found.items is not None and len(found.items) == 1:
            values[definition.name] = next(iter(found.items))
    return values


def _native(symbol: Symbol) -> Value:
    kind = symbol.type
    if kind == SymbolType.Number:
        return symbol.number
    if kind == SymbolType.String:
        return ('"', symbol.string)
    if kind == SymbolType.Function:
        arguments = symbol.arguments
        value: Value = (symbol.name, *(_native(a) for a in arguments)) if arguments or not symbol.name else symbol.name
        return value if symbol.positive else ("-", value)
    return ("#", str(symbol))  # #inf, #sup


# ---------------------------------------------------------------------------------------
# Terms, read once from clingo's AST into tuples (attribute access on the AST is slow)
# ---------------------------------------------------------------------------------------

_VALUE, _VAR, _FUN, _POOL, _INTERVAL, _BIN, _UN, _OTHER = range(8)

Term = tuple[Any, ...]
Atom = tuple[Predicate, tuple[Term, ...]]


def _term(node: ast.AST) -> Term:
    kind = node.ast_type
    if kind == ast.ASTType.SymbolicTerm:
        symbol = node.symbol
        if symbol.type == SymbolType.Function and symbol.arguments:
            return (_FUN, symbol.name, tuple((_VALUE, _native(a)) for a in symbol.arguments))
        return (_VALUE, _native(symbol))
    if kind == ast.ASTType.Variable:
        return (_VAR, node.name)
    if kind == ast.ASTType.Function:
        arguments = tuple(_term(a) for a in node.arguments)
        return (_FUN, node.name, arguments) if arguments or not node.name else (_VALUE, node.name)
    if kind == ast.ASTType.Pool:
        return (_POOL, tuple(_term(a) for a in node.arguments))
    if kind == ast.ASTType.Interval:
        return (_INTERVAL, _term(node.left), _term(node.right))
    if kind == ast.ASTType.BinaryOperation:
        return (_BIN, node.operator_type, _term(node.left), _term(node.right))
    if kind == ast.ASTType.UnaryOperation:
        return (_UN, node.operator_type, _term(node.argument))
    return (_OTHER,)


def _atom(term: Term) -> Atom | None:
    """The predicate and arguments of an atom's term (`-p(X)` is predicate `-p`)."""
    if term[0] == _FUN:
        return (term[1], len(term[2])), term[2]
    if term[0] == _VALUE and isinstance(term[1], str):
        return (term[1], 0), ()
    if term[0] == _UN and term[1] == ast.UnaryOperator.Minus:
        inner = _atom(term[2])
        if inner is not None:
            return ("-" + inner[0][0], inner[0][1]), inner[1]
    return None


def _variables(term: Term) -> Iterator[str]:
    kind = term[0]
    if kind == _VAR:
        if term[1] != "_":
            yield term[1]
    elif kind in (_FUN, _POOL):
        for argument in term[-1]:
            yield from _variables(argument)
    elif kind == _INTERVAL:
        yield from _variables(term[1])
        yield from _variables(term[2])
    elif kind in (_BIN, _UN):
        for part in term[2:]:
            yield from _variables(part)


def _c_division(a: int, b: int) -> int | None:
    if not b:
        return None
    quotient = abs(a) // abs(b)
    return quotient if (a >= 0) == (b >= 0) else -quotient


_OPERATORS = {
    ast.BinaryOperator.Plus: lambda a, b: a + b,
    ast.BinaryOperator.Minus: lambda a, b: a - b,
    ast.BinaryOperator.Multiplication: lambda a, b: a * b,
    ast.BinaryOperator.Division: _c_division,
    ast.BinaryOperator.Modulo: lambda a, b: None if not b else a - b * (_c_division(a, b) or 0),
    ast.BinaryOperator.Power: lambda a, b: a ** b if 0 <= b < 64 else None,
    ast.BinaryOperator.And: lambda a, b: a & b,
    ast.BinaryOperator.Or: lambda a, b: a | b,
    ast.BinaryOperator.XOr: lambda a, b: a ^ b,
}


class _Evaluator:
    """The values of a term when its variables range over given value sets."""

    def __init__(self, constants: Mapping[str, Value], variables: Mapping[str, Values] | None = None) -> None:
        self.constants = constants
        self.variables = variables or {}

    def values(self, term: Term) -> Values | None:
        """The term's values (None: a variable without values)."""
        kind = term[0]
        if kind == _VALUE:
            value = term[1]
            return Values.of([self.constants.get(value, value) if isinstance(value, str) else value])
        if kind == _VAR:
            return UNBOUNDED if term[1] == "_" else self.variables.get(term[1])
        if kind == _FUN:
            arguments = [self.values(a) for a in term[2]]
            if any(a is None for a in arguments):
                return None
            return _product(term[1], [a for a in arguments if a is not None])
        if kind == _POOL:
            result = NOTHING
            for argument in term[1]:
                found = self.values(argument)
                if found is None:
                    return None
                result = result.union(found)
            return result
        if kind == _INTERVAL:
            low, high = self.values(term[1]), self.values(term[2])
            return None if low is None or high is None else _interval(low, high)
        if kind == _BIN:
            left, right = self.values(term[2]), self.values(term[3])
            return None if left is None or right is None else _binary(term[1], left, right)
        if kind == _UN:
            argument = self.values(term[2])
            if argument is None or argument.items is None:
                return argument
            return Values.of(_unary(term[1], value) for value in argument.items)
        return UNBOUNDED


def _unary(operator: ast.UnaryOperator, value: Value) -> Value:
    if isinstance(value, int):
        if operator == ast.UnaryOperator.Minus:
            return -value
        if operator == ast.UnaryOperator.Absolute:
            return abs(value)
        return ~value
    if operator == ast.UnaryOperator.Minus:
        return value[1] if isinstance(value, tuple) and value[0] == "-" else ("-", value)
    return value


def _product(name: str, arguments: Sequence[Values]) -> Values:
    size = math.prod(a.size for a in arguments)
    if size > EXPLICIT or any(a.items is None for a in arguments):
        return Values(None, size)
    combinations: list[tuple[Value, ...]] = [(name,)]
    for argument in arguments:
        assert argument.items is not None
        combinations = [(*c, v) for c in combinations for v in argument.items]
    return Values.of(combinations)


def _numbers(values: Values) -> list[int]:
    assert values.items is not None
    return [v for v in values.items if isinstance(v, int)]


def _interval(low: Values, high: Values) -> Values:
    if low.items is None or high.items is None:
        return UNBOUNDED
    lows, highs = _numbers(low), _numbers(high)
    if not lows or not highs or max(highs) < min(lows):
        return NOTHING
    first, last = min(lows), max(highs)
    if last - first + 1 > EXPLICIT:
        return Values(None, float(last - first + 1))
    return Values.of(range(first, last + 1))


def _binary(operator: ast.BinaryOperator, left: Values, right: Values) -> Values:
    function = _OPERATORS.get(operator)
    if left.items is None or right.items is None or left.size * right.size > EXPLICIT or function is None:
        return Values(None, left.size * right.size)
    result = []
    for a in _numbers(left):
        for b in _numbers(right):
            value = function(a, b)
            if value is not None and -2**31 <= value < 2**31:
                result.append(value)
    return Values.of(result)


# ---------------------------------------------------------------------------------------
# Rules
# ---------------------------------------------------------------------------------------


@dataclass
class _Shape:
    """What a rule binds and derives, read once from its AST."""

    statement: ast.AST
    location: SourceLocation | None
    positive: list[Atom]
    """The positive body atoms outside conditions."""
    comparisons: list[tuple[Term, ast.ComparisonOperator, Term]]
    expansions: list[list[Atom]]
    """The positive condition atoms of each body conditional literal and aggregate element."""
    heads: list[tuple[Atom, list[Atom]]]
    """Head atoms with the positive condition atoms of their element (for local variables)."""
    globals_: list[str]
    body_atoms: list[Predicate]
    """The predicates of the body's atoms (positive or negative) outside conditions."""
    copies: int
    """Alternatives of a pooled fact `sort(a; b; c).` (one ground rule each)."""
    literal_head: bool
    fact: bool
    aggregated: set[str]
    """Variables an aggregate's guard assigns (`X = #count{...}`)."""

    def depends_on(self) -> set[Predicate]:
        """The predicates whose atoms bind this rule's variables."""
        found = {p for p, _ in self.positive}
        for condition in self.expansions:
            found.update(p for p, _ in condition)
        for _, condition in self.heads:
            found.update(p for p, _ in condition)
        return found


def _shape(statement: ast.AST) -> _Shape:
    positive: list[Atom] = []
    comparisons: list[tuple[Term, ast.ComparisonOperator, Term]] = []
    expansions: list[list[Atom]] = []
    heads: list[tuple[Atom, list[Atom]]] = []
    global_terms: list[Term] = []
    body_atoms: list[Predicate] = []
    copies = 0
    literal_head = False
    aggregated: set[str] = set()

    def add_head(node: ast.AST, condition: list[Atom]) -> Term:
        term = _term(node)
        atom = _atom(term)
        if atom is not None:
            heads.append((atom, condition))
        return term

    if statement.ast_type == ast.ASTType.External:
        global_terms.append(add_head(statement.atom.symbol, []))
        body = statement.body
    else:
        body = statement.body
        head = statement.head
        if head.ast_type == ast.ASTType.Literal:
            literal_head = True
            if head.atom.ast_type == ast.ASTType.SymbolicAtom:
                symbol = head.atom.symbol
                alternatives = list(symbol.arguments) if symbol.ast_type == ast.ASTType.Pool else [symbol]
                for alternative in alternatives:
                    global_terms.append(add_head(alternative, []))
                copies = len(alternatives)
            elif head.atom.ast_type == ast.ASTType.Comparison:
                global_terms.append(_term(head.atom.term))
                global_terms.extend(_term(g.term) for g in head.atom.guards)
        elif head.ast_type in (ast.ASTType.Disjunction, ast.ASTType.Aggregate):
            for element in head.elements:
                if element.literal.atom.ast_type == ast.ASTType.SymbolicAtom:
                    add_head(element.literal.atom.symbol, _positive_atoms(element.condition))
            if head.ast_type == ast.ASTType.Aggregate:
                global_terms.extend(_term(g.term) for g in (head.left_guard, head.right_guard) if g is not None)
        elif head.ast_type == ast.ASTType.HeadAggregate:
            for element in head.elements:
                literal = element.condition.literal
                if literal.atom.ast_type == ast.ASTType.SymbolicAtom:
                    add_head(literal.atom.symbol, _positive_atoms(element.condition.condition))
            global_terms.extend(_term(g.term) for g in (head.left_guard, head.right_guard) if g is not None)
    for literal in body:
        if literal.ast_type == ast.ASTType.ConditionalLiteral:
            expansions.append(_positive_atoms(literal.condition))
            continue
        atom = literal.atom
        kind = atom.ast_type
        if kind == ast.ASTType.SymbolicAtom:
            term = _term(atom.symbol)
            global_terms.append(term)
            found = _atom(term)
            if found is not None:
                body_atoms.append(found[0])
                if literal.sign == ast.Sign.NoSign:
                    positive.append(found)
        elif kind == ast.ASTType.Comparison:
            terms = [_term(atom.term), *(_term(g.term) for g in atom.guards)]
            global_terms.extend(terms)
            if literal.sign == ast.Sign.NoSign:
                comparisons.extend((terms[i], g.comparison, terms[i + 1]) for i, g in enumerate(atom.guards))
        elif kind in (ast.ASTType.BodyAggregate, ast.ASTType.Aggregate):
            for g in (atom.left_guard, atom.right_guard):
                if g is not None:
                    term = _term(g.term)
                    global_terms.append(term)
                    if g.comparison == ast.ComparisonOperator.Equal and term[0] == _VAR:
                        aggregated.add(term[1])
            for element in atom.elements:
                expansions.append(_positive_atoms(element.condition))
    names = list(dict.fromkeys(name for term in global_terms for name in _variables(term)))
    fact = statement.ast_type == ast.ASTType.Rule and literal_head and not len(body)
    return _Shape(statement, _location(statement), positive, comparisons, expansions, heads, names, body_atoms,
                  copies, literal_head, fact, aggregated)


def _positive_atoms(condition: Iterable[ast.AST]) -> list[Atom]:
    found = []
    for literal in condition:
        if literal.ast_type == ast.ASTType.Literal and literal.sign == ast.Sign.NoSign \
                and literal.atom.ast_type == ast.ASTType.SymbolicAtom:
            atom = _atom(_term(literal.atom.symbol))
            if atom is not None:
                found.append(atom)
    return found


_RELATIONS = {
    ast.ComparisonOperator.Equal: lambda a, b: a == b,
    ast.ComparisonOperator.NotEqual: lambda a, b: a != b,
    ast.ComparisonOperator.LessThan: lambda a, b: a < b,
    ast.ComparisonOperator.LessEqual: lambda a, b: a <= b,
    ast.ComparisonOperator.GreaterThan: lambda a, b: a > b,
    ast.ComparisonOperator.GreaterEqual: lambda a, b: a >= b,
}


class _Fixpoint:
    """The value sets, computed component by component of the predicate dependency graph."""

    def __init__(self, shapes: Sequence[_Shape], constants: Mapping[str, Value]) -> None:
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
        if kind == _VAR:
            name = argument[1]
            if name == "_" or (wanted is not None and name not in wanted):
                return
            known = variables.get(name)
            variables[name] = values if known is None else known.intersection(values)
        elif kind == _FUN:
            name, inner = argument[1], argument[2]
            if values.items is not None:
                matching = [v for v in values.items
                            if isinstance(v, tuple) and v[0] == name and len(v) == len(inner) + 1]
                for position, term in enumerate(inner):
                    self._narrow(term, Values.of(v[position + 1] for v in matching), variables, wanted)
            else:
                for term in inner:
                    self._narrow(term, Values(None, values.size), variables, wanted)
        elif kind in (_BIN, _UN):
            self._invert(argument, values, variables, wanted)

    def _invert(self, argument: Term, values: Values, variables: dict[str, Values], wanted: set[str] | None) -> None:
        """`p(I-1)` binds I to the values plus one (clingo solves such terms for I)."""
        names = set(_variables(argument))
        if len(names) != 1:
            return
        name = next(iter(names))
        inverse = None
        if argument[0] == _BIN and argument[1] in (ast.BinaryOperator.Plus, ast.BinaryOperator.Minus) \
                and values.items is not None:
            operator, left, right = argument[1], argument[2], argument[3]
            variable_left = left[0] == _VAR
            constant = _Evaluator(self.constants).values(right if variable_left else left)
            if (left if variable_left else right)[0] == _VAR and constant is not None and constant.items is not None \
                    and len(constant.items) == 1 and isinstance(c := next(iter(constant.items)), int):
                numbers = _numbers(values)
                if operator == ast.BinaryOperator.Plus:
                    inverse = Values.of(v - c for v in numbers)
                elif variable_left:
                    inverse = Values.of(v + c for v in numbers)
                else:
                    inverse = Values.of(c - v for v in numbers)
        if inverse is None:
            inverse = Values(None, values.size)
        self._narrow((_VAR, name), inverse, variables, wanted)

    def _compare(self, comparisons: Sequence[tuple[Term, ast.ComparisonOperator, Term]],
                 variables: dict[str, Values], aliases: dict[str, str]) -> None:
        """`X = term` binds X; a comparison of one variable with ground terms filters it;
        `X = Y` makes one variable of two."""
        for _ in range(2):
            for left, relation, right in comparisons:
                if relation == ast.ComparisonOperator.Equal:
                    for a, b in ((left, right), (right, left)):
                        if a[0] != _VAR or a[1] in aliases:
                            continue
                        name = a[1]
                        if b[0] == _VAR and b[1] != name and b[1] not in aliases and name in variables \
                                and b[1] in variables:
                            variables[b[1]] = variables[b[1]].intersection(variables[name])
                            aliases[name] = b[1]
                            break
                        found = _Evaluator(self.constants, variables).values(b)
                        if found is not None:
                            known = variables.get(name)
                            variables[name] = found if known is None else known.intersection(found)
                self._filter(left, right, relation, variables)

    def _filter(self, left: Term, right: Term, relation: ast.ComparisonOperator, variables: dict[str, Values]) -> None:
        names = set(_variables(left)) | set(_variables(right))
        if len(names) != 1:
            return
        name = next(iter(names))
        values = variables.get(name)
        test = _RELATIONS[relation]
        if values is None or values.items is None:
            return
        kept = []
        for value in values.items:
            one = _Evaluator(self.constants, {name: Values.of([value])})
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

    def _rule(self, shape: _Shape, columns: dict[Predicate, list[Values]], atoms: dict[Predicate, float]) -> RuleEstimate:
        variables: dict[str, Values] = {}
        aliases: dict[str, str] = {}
        body_bound = self._bind(shape.positive, variables, set(shape.globals_))
        self._compare(shape.comparisons, variables, aliases)
        counted = [n for n in shape.globals_ if n not in aliases]
        for name in counted:  # `X = #count{...}`: a few values; else a binding the estimate misses
            variables.setdefault(name, Values(None, 1.0) if name in shape.aggregated else UNBOUNDED)
        instances = math.prod(variables[n].size for n in counted)
        if shape.positive:
            in_atoms = {name for _, arguments in shape.positive for term in arguments for name in _variables(term)}
            if all(n in in_atoms for n in counted):
                instances = min(instances, body_bound)
        # ground literals: clingo drops the facts from the bodies
        elements = float(sum(p not in self.facts for p in shape.body_atoms) + (1 if shape.copies else len(shape.heads)))
        for condition in shape.expansions:
            elements += self._local(condition, variables)[1] - 1.0
        spreads = [1.0]
        for (predicate, arguments), condition in shape.heads:
            local, count = self._local(condition, variables)
            evaluator = _Evaluator(self.constants, local)
            values = [(evaluator.values(a), next(_variables(a), None) is not None) for a in arguments]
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


def _location(statement: ast.AST) -> SourceLocation | None:
    begin = statement.location.begin
    if not begin.filename or begin.filename.startswith("<"):
        return None
    return SourceLocation(begin.filename, begin.line, begin.column)


# ---------------------------------------------------------------------------------------
# What the memory guard says about a grounding
# ---------------------------------------------------------------------------------------

RULE_BYTES = 250
"""Memory per ground rule (clingo's and the Python ground program), with"""
LITERAL_BYTES = 40
"""memory per ground literal and"""
ATOM_BYTES = 120
"""memory per ground atom: measured on the grounding of `Pos(cell, cell) :: inertialFluent(cell)`
(1 to 30 cells: 340 bytes per rule of two literals)."""

REFUSE_FACTOR = 4.0
"""A grounding is refused in advance when its estimate needs this many times the memory the
limit leaves (the estimate is an upper bound, up to 3.5 times the real size for the dialog
encodings); below that, the limit decides."""

_KINDS = {"fl_": "fluent", "act_": "action", "obs_": "observation constant", "pf_": "pf constant",
          "initpf_": "initpf constant", "rigid_": "rigid constant"}
_SORT = "pbcp_sort_"


class GroundSize:
    """The estimate of one grounding, computed when first asked (by the guard's precheck in
    the watchdog's thread, or for the error), and what the guard says with it."""

    def __init__(self, program: LpmlnProgram, horizon: int, *, with_init: bool = False) -> None:
        self.program = program
        self.horizon = horizon
        self.with_init = with_init
        self._estimate: SizeEstimate | None = None
        self._lock = threading.Lock()

    def get(self) -> SizeEstimate:
        with self._lock:
            if self._estimate is None:
                self._estimate = estimate(self.program.statements, self.program.constants, self.horizon,
                                          with_init=self.with_init)
            return self._estimate

    def bytes(self) -> float:
        """The memory the grounding needs, by the estimate (of the parts it can bound)."""
        found = self.get()
        rules = [r for r in found.rules if math.isfinite(r.size)]
        atoms = [a for a in found.atoms.values() if math.isfinite(a)]
        return (RULE_BYTES * sum(r.instances for r in rules) + LITERAL_BYTES * sum(r.size for r in rules)
                + ATOM_BYTES * sum(atoms))

    def refusal(self, stage: str, allowance: int, limit: int) -> MemoryLimitError | None:
        """The error for a grounding that certainly does not fit (None: let the limit decide)."""
        need = self.bytes()
        if need <= REFUSE_FACTOR * allowance:
            return None
        growth = self.growth()
        what = f": {growth.what}" if growth is not None else ""
        notes = list(growth.notes) if growth is not None else []
        rules = sum(r.instances for r in self.get().rules if math.isfinite(r.instances))
        atoms = sum(a for a in self.get().atoms.values() if math.isfinite(a))
        notes.append(f"the estimate: about {number(rules)} ground rules and {number(atoms)} atoms, at about "
                     f"{RULE_BYTES} bytes a rule")
        notes.append(limit_note(limit, need))
        return MemoryLimitError(f"{stage} would need about {gib(need)} of memory, far more than the limit "
                                f"leaves ({gib(allowance)} of {gib(limit)}){what}",
                                growth.location if growth is not None else None, notes)

    def growth(self) -> Growth | None:
        """The rules that grow most, with the constants and sorts that make them large."""
        found = self.get()
        largest = found.largest(3)
        if not largest or largest[0].instances < 1:
            return None
        first = largest[0]
        pbcp = first.location is not None and first.location.path.endswith(".pbcp")
        subject = "an LPMLN rule generated here" if pbcp else "this rule"
        if math.isinf(first.instances):
            what = f"{subject} has unboundedly many ground instances by the estimate"
        else:
            what = f"{subject} has about {number(first.instances)} ground instances"
        if first.size > 2 * first.instances:
            what += f" ({number(first.size)} literals)"
        notes = [f"the rule: `{_shorten(first.text)}`"]
        sorts = []
        for predicate in first.predicates:
            if predicate[0].startswith(_SORT) and predicate[1] == 1:
                sorts.append(f"{predicate[0][len(_SORT):]} ({number(found.atoms.get(predicate, 0))} objects)")
            elif found.atoms.get(predicate, 0) >= 1000:
                notes.append(self._describe(predicate, found))
        for other in largest[1:]:
            if other.instances >= max(1000.0, first.instances / 1000):
                where = f"{other.location}: " if other.location is not None else ""
                notes.append(f"also large: {where}about {number(other.instances)} instances of "
                             f"`{_shorten(other.text, 80)}`")
        if sorts:
            notes.append(f"it ranges over the sorts {', '.join(sorts)}" if len(sorts) > 1 else
                         f"it ranges over the sort {sorts[0]}")
        if math.isinf(first.instances):
            notes.append("the program may have no finite grounding: every rule that derives an atom at a later "
                         "step must bound the step, e.g. `fl_c(V, I+1) :- ..., I < m` or `step(I)` in the body")
        else:
            notes.append("to make it smaller: fewer objects in the sorts it ranges over, fewer arguments or values "
                         "for its constants (the implicit rules of a constant pair its values: values × values "
                         "rules for each instance), or fewer variables in the law")
        return Growth(what, first.location, notes)

    @staticmethod
    def _describe(predicate: Predicate, found: SizeEstimate) -> str:
        name, arity = predicate
        columns = found.columns.get(predicate, [])
        atoms = number(found.atoms.get(predicate, 0.0))
        grown = [i + 1 for i, c in enumerate(columns) if math.isinf(c.size)]
        if grown:
            which = ", ".join(map(str, grown))
            return (f"{name}/{arity} has unboundedly many atoms: its argument{'s' if len(grown) > 1 else ''} "
                    f"{which} grow{'' if len(grown) > 1 else 's'} without a bound")
        for prefix, kind in _KINDS.items():
            if name.startswith(prefix) and arity >= 2 and len(columns) == arity:
                constant = name[len(prefix):]
                arguments = columns[:-2]
                instances = math.prod(c.size for c in arguments)
                shape = " × ".join(number(c.size) for c in arguments)
                steps = columns[-1].size
                per_step = number(found.atoms.get(predicate, 0.0) / max(steps, 1.0))
                return (f"the {kind} {constant} has {number(instances)} instances" +
                        (f" ({shape} argument values)" if len(arguments) > 1 else "") +
                        f" with {number(columns[-2].size)} values each: {per_step} atoms ({name}/{arity}) "
                        f"at each of {number(steps)} time step{'s' if steps != 1 else ''}")
        return f"{name}/{arity} has {atoms} atoms ({found.shape(predicate)} argument values)"


def _shorten(text: str, width: int = 160) -> str:
    return text if len(text) <= width else text[:width - 3] + "..."
