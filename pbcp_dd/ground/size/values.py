"""Value sets of argument positions and variables, and arithmetic on them.

A :class:`Values` keeps its elements while there are at most :data:`EXPLICIT` of them, else
only their number (an upper bound): what the estimate of :mod:`pbcp_dd.ground.size` knows
of the values a position or a variable can take.  The operations follow clingo's integer
arithmetic (C division, 32-bit range) where the elements are known.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from clingo import ast

EXPLICIT = 200_000
"""The largest value set kept element by element; larger ones keep only their size.  Above
the 100,000 objects one interval of a pBC+ declaration may give, so that the values of a
sort that large are followed exactly (with sizes only, the fixpoint adds them up and a
100,000-cell corridor looked unbounded)."""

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


def number(value: float) -> str:
    """1,000,000 below 10^12, then 1.0e+15; `unboundedly many` for infinity."""
    if math.isinf(value):
        return "unboundedly many"
    if value < 1e12:
        return f"{round(value):,}"
    return f"{value:.1e}"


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


def unary(operator: ast.UnaryOperator, value: Value) -> Value:
    if isinstance(value, int):
        if operator == ast.UnaryOperator.Minus:
            return -value
        if operator == ast.UnaryOperator.Absolute:
            return abs(value)
        return ~value
    if operator == ast.UnaryOperator.Minus:
        return value[1] if isinstance(value, tuple) and value[0] == "-" else ("-", value)
    return value


def product(name: str, arguments: Sequence[Values]) -> Values:
    size = math.prod(a.size for a in arguments)
    if size > EXPLICIT or any(a.items is None for a in arguments):
        return Values(None, size)
    combinations: list[tuple[Value, ...]] = [(name,)]
    for argument in arguments:
        assert argument.items is not None
        combinations = [(*c, v) for c in combinations for v in argument.items]
    return Values.of(combinations)


def integers(values: Values) -> list[int]:
    assert values.items is not None
    return [v for v in values.items if isinstance(v, int)]


def interval(low: Values, high: Values) -> Values:
    if low.items is None or high.items is None:
        return UNBOUNDED
    lows, highs = integers(low), integers(high)
    if not lows or not highs or max(highs) < min(lows):
        return NOTHING
    first, last = min(lows), max(highs)
    if last - first + 1 > EXPLICIT:
        return Values(None, float(last - first + 1))
    return Values.of(range(first, last + 1))


def binary(operator: ast.BinaryOperator, left: Values, right: Values) -> Values:
    function = _OPERATORS.get(operator)
    if left.items is None or right.items is None or left.size * right.size > EXPLICIT or function is None:
        return Values(None, left.size * right.size)
    result = []
    for a in integers(left):
        for b in integers(right):
            value = function(a, b)
            if value is not None and -2**31 <= value < 2**31:
                result.append(value)
    return Values.of(result)
