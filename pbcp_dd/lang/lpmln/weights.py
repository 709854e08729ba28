"""The weights of LPMLN rules: ``@log(p)`` with p a constant expression (numbers, `#const`
and `-c` constants, + - * / and parentheses), evaluated exactly by the one evaluator of
:mod:`pbcp_dd.lang.arithmetic`, or a number."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from fractions import Fraction

from clingo import ast

from ...errors import InputError, SourceLocation
from ..arithmetic import (
    Arithmetic,
    Call,
    Expression,
    Minus,
    Number,
    Reference,
    evaluate,
    references,
)
from ..hints import decimal_comma_hint
from .scan import Weight
from .statements import ast_location


class _WeightExpression:
    """Recursive-descent parser of the argument of @log(...) into an arithmetic expression.

    Names and divisions are evaluated as soon as they are read, so that the first error in
    the text is the one reported; the expression is also the :class:`~pbcp_dd.lang.arithmetic.Scope`
    of its evaluation (the constants, and what a division by zero says).
    """

    _TOKEN = re.compile(r"\s*(?:(\d+\.\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?|\d+(?:[eE][+-]?\d+)?)|([A-Za-z_][A-Za-z0-9_']*)|(.))")

    def __init__(self, text: str, constants: Mapping[str, Fraction], location: SourceLocation) -> None:
        self.location = location
        self.constants = constants
        self.text = text
        self.tokens: list[tuple[str, str]] = []
        for match in self._TOKEN.finditer(text):
            number, name, other = match.groups()
            if number is not None:
                self.tokens.append(("num", number))
            elif name is not None:
                self.tokens.append(("name", name))
            elif other is not None and not other.isspace():
                self.tokens.append(("op", other))
        self.pos = 0
        self.written: dict[int, str] = {}  # id of an operand -> its tokens, as written

    def error(self, message: str, *notes: str) -> InputError:
        return InputError(message, self.location, notes=[
            *notes, "a weight is @log(p) with p built from numbers, #const constants, + - * / and parentheses",
        ])

    def peek(self) -> tuple[str, str] | None:
        return self.tokens[self.pos] if self.pos < len(self.tokens) else None

    def take(self) -> tuple[str, str]:
        token = self.peek()
        if token is None:
            raise self.error("unexpected end of the weight expression")
        self.pos += 1
        return token

    def value(self) -> Fraction:
        expression = self.sum()
        token = self.peek()
        if token is not None:
            comma = decimal_comma_hint(self.text, self.text.find(",") + 1) if token[1] == "," else None
            raise self.error(f"unexpected {token[1]!r} in the weight expression", *([comma] if comma else []))
        return self.evaluated(expression)

    def evaluated(self, expression: Expression) -> Fraction:
        value = evaluate(expression, self)
        assert isinstance(value, Fraction)  # no sqrt and no powers
        return value

    def sum(self) -> Expression:
        expression = self.product()
        while (token := self.peek()) is not None and token[1] in "+-" and token[0] == "op":
            self.pos += 1
            expression = Arithmetic(token[1], expression, self.product())
        return expression

    def product(self) -> Expression:
        expression = self.unary()
        while (token := self.peek()) is not None and token[0] == "op" and token[1] in "*/":
            self.pos += 1
            expression = Arithmetic(token[1], expression, self.unary())
            if token[1] == "/":
                self.evaluated(expression)
        return expression

    def unary(self) -> Expression:
        start = self.pos
        expression = self._unary()
        tokens = " ".join(text for _, text in self.tokens[start:self.pos])
        self.written[id(expression)] = tokens.replace("( ", "(").replace(" )", ")")
        return expression

    def _unary(self) -> Expression:
        token = self.take()
        if token == ("op", "-"):
            return Minus(self.unary())
        if token == ("op", "+"):
            return self.unary()
        if token == ("op", "("):
            expression = self.sum()
            if self.take() != ("op", ")"):
                raise self.error("expected `)` in the weight expression")
            return expression
        if token[0] == "num":
            return Number(Fraction(token[1]))
        if token[0] == "name":
            reference = Reference(token[1])
            self.evaluated(reference)
            return reference
        raise self.error(f"unexpected {token[1]!r} in the weight expression")

    # --- the scope of the evaluation ---------------------------------------------------

    def reference(self, expression: Reference) -> Fraction:
        unreadable = self.constants.unreadable if isinstance(self.constants, WeightConstants) else {}
        if expression.name in unreadable:
            written = unreadable[expression.name]
            raise InputError(
                f"the constant {expression.name!r} of a weight is {written}, not a number", self.location,
                notes=["clingo computes #const terms with integers (2/10 is 0), so weights read only numbers "
                       "and strings holding a decimal or a fraction",
                       f'write for example #const {expression.name} = "0.2". or -c {expression.name}=0.2'],
            )
        if expression.name not in self.constants:
            raise InputError(
                f"unknown constant {expression.name!r} in a weight", self.location,
                notes=["weights may use constants defined by #const or -c with a numeric value",
                       "variables of the rule cannot appear in its weight"],
            )
        return self.constants[expression.name]

    def call(self, expression: Call) -> Fraction:
        raise self.error(f"unexpected {expression.name!r} in the weight expression")  # never read

    def division_by_zero(self, expression: Arithmetic) -> InputError:
        """What the divisor is, and the constants it was computed from."""
        divisor = expression.right
        notes = [f"the divisor `{self.written[id(divisor)]}` is 0"]
        names = sorted({r.name for r in references(divisor)})
        if names:
            values = ", ".join(f"{name} = {self.constants[name]}" for name in names)
            notes.append(f"with {values}: change the constants (#const or -c NAME=VALUE)")
        return self.error("division by zero in the weight expression", *notes)


class WeightConstants(dict[str, Fraction]):
    """The numeric values of the constants weights may use, and the text of the constants
    whose value is not a number (for the message when a weight names one)."""

    def __init__(self) -> None:
        super().__init__()
        self.unreadable: dict[str, str] = {}


def numeric_constants(
    statements: Sequence[ast.AST], constants: Mapping[str, str]
) -> WeightConstants:
    """The numeric values of the `#const` and `-c` constants (the latter win), for weights."""
    values = WeightConstants()
    for statement in statements:
        if statement.ast_type == ast.ASTType.Definition:
            if statement.name == "m":
                raise InputError(
                    "the constant m is the maximum time step and is set by pbcp-dd itself",
                    ast_location(statement.location),
                    notes=["m is 0 when D0 is grounded and 1 for D1; remove this #const"])
            value = _numeric_term(statement.value)
            if value is not None:
                values[statement.name] = value
                values.unreadable.pop(statement.name, None)
            else:
                values.pop(statement.name, None)
                values.unreadable[statement.name] = str(statement.value)
    for name, text in constants.items():
        try:
            values[name] = Fraction(text.strip().strip('"').replace(" ", ""))
            values.unreadable.pop(name, None)
        except (ValueError, ZeroDivisionError):
            values.pop(name, None)
            values.unreadable[name] = text
    return values


def _numeric_term(term: ast.AST) -> Fraction | None:
    if term.ast_type == ast.ASTType.SymbolicTerm:
        symbol = term.symbol
        if symbol.type == symbol.type.Number:
            return Fraction(symbol.number)
        if symbol.type == symbol.type.String:
            try:
                return Fraction(symbol.string.replace(" ", ""))
            except (ValueError, ZeroDivisionError):
                return None
    if term.ast_type == ast.ASTType.UnaryOperation and term.operator_type == ast.UnaryOperator.Minus:
        inner = _numeric_term(term.argument)
        return None if inner is None else -inner
    return None


def evaluate_weight(weight: Weight, constants: Mapping[str, Fraction]) -> tuple[float, Fraction | None]:
    """The weight w of a rule, and p when it is written @log(p)."""
    try:
        value, probability = _weight_value(weight, constants)
    except (OverflowError, ValueError):
        value = math.inf
    if not math.isfinite(value) or abs(value) > _WEIGHT_LIMIT:
        raise InputError(
            f"the weight {weight.text.strip()} is out of range", weight.location,
            notes=[f"weights must lie within ±{_WEIGHT_LIMIT:g} (a probability within e^-{_WEIGHT_LIMIT:g}..1); "
                   "for a rule that must hold, drop the weight"])
    return value, probability


_WEIGHT_LIMIT = 700.0
"""|w| beyond this makes e^w overflow or underflow a double."""


def _weight_value(weight: Weight, constants: Mapping[str, Fraction]) -> tuple[float, Fraction | None]:
    if weight.expression is None:
        return float(Fraction(weight.text)), None
    if not weight.expression.strip():
        raise InputError("empty @log()", weight.location,
                         notes=["write the probability or positive number inside, e.g. @log(0.85)"])
    value = weight.probability
    if value is None:
        value = _WeightExpression(weight.expression, constants, weight.location).value()
    if value <= 0:
        raise InputError(
            f"@log needs a positive argument, got {weight.expression.strip()} = {value}",
            weight.location,
            notes=["@log(p) stands for the weight ln(p); a probability of 0 is a hard constraint `:- body.`"],
        )
    return math.log(value), value


