"""Arithmetic expressions of both front ends: the nodes, the one evaluator, and the one walk
over the expressions inside an expression.

pBC+ writes expressions in probabilities, rewards, conditions and parameters; an LPMLN weight
``@log(p)`` writes one as p.  Both are evaluated by :func:`evaluate`, exactly (fractions),
or as a float once ``sqrt`` or a fractional power made the value irrational.  What a name
or a function means, and what a division by zero says, belong to the front end: it passes a
:class:`Scope`.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Protocol

from .source import NO_SPAN, Span, located_error


@dataclass(frozen=True)
class Number:
    value: Fraction
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class Reference:
    """A name in an arithmetic expression (parameter, variable, object, constant)."""

    name: str
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class Call:
    """`size(sort)` (the number of objects of a sort) or another function term."""

    name: str
    arguments: tuple[Expression, ...]
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class Arithmetic:
    operator: str
    left: Expression
    right: Expression
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class Minus:
    operand: Expression
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


Expression = Number | Reference | Call | Arithmetic | Minus

Numeric = Fraction | float
"""The value of an expression: exact, or a float once `sqrt` or a fractional power made it
irrational (`round(x, d)` makes it exact again)."""

POWER_LIMIT = 10_000
"""The largest integer exponent evaluated exactly (a bigger one is almost surely a typo)."""

SIZE_LIMIT_BITS = 10_000
"""The most bits of the numerator or denominator of an exact value (about 3,000 digits):
bigger numbers are almost surely a typo, and Python cannot print them (4,300 digits)."""


class Scope(Protocol):
    """What the names, functions and divisions by zero of one front end mean."""

    def reference(self, expression: Reference) -> Numeric: ...

    def call(self, expression: Call) -> Numeric: ...

    def division_by_zero(self, expression: Arithmetic) -> Exception: ...


def evaluate(expression: Expression, scope: Scope) -> Numeric:
    """The value of an expression in a scope."""
    value = _evaluate(expression, scope)
    if isinstance(value, Fraction) and max(value.numerator.bit_length(), value.denominator.bit_length()) > SIZE_LIMIT_BITS:
        raise located_error(f"the value of this expression has more than {SIZE_LIMIT_BITS * 3 // 10:,} digits",
                            getattr(expression, "span", NO_SPAN), "check the parameters and exponents it is computed from")
    return value


def _evaluate(expression: Expression, scope: Scope) -> Numeric:
    if isinstance(expression, Number):
        return expression.value
    if isinstance(expression, Reference):
        return scope.reference(expression)
    if isinstance(expression, Call):
        return scope.call(expression)
    if isinstance(expression, Minus):
        return -evaluate(expression.operand, scope)
    left = evaluate(expression.left, scope)
    right = evaluate(expression.right, scope)
    if expression.operator == "+":
        return left + right
    if expression.operator == "-":
        return left - right
    if expression.operator == "*":
        return left * right
    if expression.operator == "**":
        return power(left, right, expression)
    if right == 0:
        raise scope.division_by_zero(expression)
    return left / right


def power(base: Numeric, exponent: Numeric, expression: Arithmetic | Call) -> Numeric:
    """base ** exponent: exact for an integer exponent, a float for a fractional one."""
    if base == 0 and exponent < 0:
        raise located_error("0 to a negative power (a division by zero)", expression.span)
    if isinstance(exponent, Fraction) and exponent.denominator == 1 and isinstance(base, Fraction):
        if abs(exponent) > POWER_LIMIT:
            raise located_error(f"the exponent {exponent} is larger than {POWER_LIMIT:,}", expression.span,
                                "exact powers are computed digit by digit; use a smaller exponent")
        return base ** int(exponent)
    if base < 0:
        raise located_error(f"a negative number ({float(base)}) to the fractional power {float(exponent)}",
                            expression.span, "fractional powers are defined for non-negative bases only")
    return float(base) ** float(exponent)


def subexpressions(expression: Expression) -> Iterator[Expression]:
    """The expression and every expression inside it, in the order written; the argument of
    `size(SORT)` names a sort and is not an expression inside."""
    yield expression
    if isinstance(expression, Minus):
        yield from subexpressions(expression.operand)
    elif isinstance(expression, Arithmetic):
        yield from subexpressions(expression.left)
        yield from subexpressions(expression.right)
    elif isinstance(expression, Call) and expression.name != "size":
        for argument in expression.arguments:
            yield from subexpressions(argument)


def references(expression: Expression) -> list[Reference]:
    """The names an expression refers to, in the order written."""
    return [e for e in subexpressions(expression) if isinstance(e, Reference)]


def sizes(expression: Expression) -> list[str]:
    """The sorts whose size(SORT) an expression uses."""
    return [a.name for e in subexpressions(expression) if isinstance(e, Call) and e.name == "size"
            for a in e.arguments if isinstance(a, Reference)]
