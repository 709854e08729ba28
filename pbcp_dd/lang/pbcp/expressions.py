"""The arithmetic of pBC+ descriptions: what names, functions and tables mean in the one
evaluator (:mod:`pbcp_dd.lang.arithmetic`), conditions, and the variables an expression,
a condition or a term mentions.

Arithmetic is exact (fractions) with `**`, `abs`, `min`, `max`, `pow`, `sqrt`, `round` and
the tables of `:- parameters`; a value that must be exact (a probability, an object, what
clingo sees) and is not is an error that says to round it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction

from ..arithmetic import Numeric, power, references, sizes, subexpressions
from ..arithmetic import evaluate as evaluate_in
from ..hints import did_you_mean
from ..source import Span, located_error
from .printer import format_expression
from .symbols import Symbols, Value
from .syntax import Arithmetic, Call, Condition, Expression, Name, Number, Reference, Term
from .written import number_text

FUNCTIONS = ("abs", "max", "min", "pow", "round", "size", "sqrt")
"""The functions of arithmetic expressions (besides the tables of `:- parameters`)."""

_ARITY = {"abs": (1, 1), "sqrt": (1, 1), "pow": (2, 2), "round": (2, 2), "min": (1, None), "max": (1, None)}


def evaluate(expression: Expression, symbols: Symbols, variables: Mapping[str, Value] | None = None) -> Fraction:
    """The exact value of a constant expression (parameters, numbers, size(sort), bound
    variables, functions and tables); an irrational one is an error that says to round it."""
    value = evaluate_numeric(expression, symbols, variables)
    if isinstance(value, float):
        raise located_error(f"this expression is not exact (it is {value!r}: sqrt or a fractional power)",
                            getattr(expression, "span", None),
                            "round it to a decimal, e.g. round(EXPRESSION, 6): probabilities, object intervals and "
                            "the values clingo sees are exact numbers")
    return value


def evaluate_numeric(expression: Expression, symbols: Symbols, variables: Mapping[str, Value] | None = None) -> Numeric:
    """The value of a constant expression, exact where the arithmetic is (see `Numeric`)."""
    return evaluate_in(expression, _Scope(symbols, variables))


@dataclass(frozen=True)
class _Scope:
    """Parameters, tables, sizes and the bound variables of a description."""

    symbols: Symbols
    variables: Mapping[str, Value] | None

    def reference(self, expression: Reference) -> Numeric:
        symbols, variables = self.symbols, self.variables
        if variables is not None and expression.name in variables:
            value = variables[expression.name]
            if isinstance(value, Fraction):
                return value
            raise located_error(f"{expression.name} is {value}, not a number", expression.span)
        if expression.name in symbols.parameters:
            return symbols.parameters[expression.name]
        if expression.name in symbols.tables:
            example = ", ".join(map(str, next(iter(symbols.tables[expression.name]))))
            raise located_error(f"{expression.name} is a table of numbers, not a number", expression.span,
                                f"write one of its entries, e.g. {expression.name}({example})")
        if expression.name in symbols.variables:
            raise located_error(f"the variable {expression.name} cannot occur in this expression", expression.span,
                                "probabilities and object conditions are built from numbers and parameters")
        raise located_error(f"unknown parameter {expression.name!r}", expression.span,
                            *did_you_mean(expression.name, [*symbols.parameters, *symbols.tables]),
                            "declare it with `:- parameters NAME = VALUE.` or define it with -c NAME=VALUE")

    def call(self, expression: Call) -> Numeric:
        """A function (`FUNCTIONS`) or an entry of a table of numbers."""
        symbols, variables = self.symbols, self.variables
        name, arguments = expression.name, expression.arguments
        if name == "size" and len(arguments) == 1 and isinstance(arguments[0], Reference):
            sort = arguments[0].name
            if sort not in symbols.sorts:
                raise located_error(f"size({sort}) needs a declared sort", expression.span)
            return Fraction(len(symbols.sorts[sort]))
        if name in symbols.tables:
            return self._entry(expression)
        if name not in _ARITY:
            raise located_error(f"unknown function {name}", expression.span,
                                *did_you_mean(name, [*FUNCTIONS, *symbols.tables]),
                                "expressions may use " + ", ".join(f"{f}(...)" for f in FUNCTIONS) + ", x ** y"
                                + (" and the tables " + ", ".join(symbols.tables) if symbols.tables else ""))
        low, high = _ARITY[name]
        if len(arguments) < low or (high is not None and len(arguments) > high):
            wanted = f"{low}" if low == high else f"at least {low}"
            raise located_error(f"{name} takes {wanted} argument{'s' if low != 1 or high is None else ''}, "
                                f"not {len(arguments)}", expression.span)
        values = [evaluate_numeric(a, symbols, variables) for a in arguments]
        if name == "abs":
            return -values[0] if values[0] < 0 else values[0]
        if name == "min":
            return min(values)
        if name == "max":
            return max(values)
        if name == "pow":
            return power(values[0], values[1], expression)
        if name == "sqrt":
            return _square_root(values[0], expression)
        digits = values[1]
        if not (isinstance(digits, Fraction) and digits.denominator == 1 and 0 <= digits <= 30):
            raise located_error(f"round(x, d) rounds to d decimals, a whole number from 0 to 30, not {digits}",
                                arguments[1].span if hasattr(arguments[1], "span") else expression.span)
        # the exact binary value of a float is rounded (half to even), as Python and printf do
        return round(Fraction(values[0]), int(digits))

    def _entry(self, expression: Call) -> Fraction:
        """An entry of a table of numbers."""
        name = expression.name
        key = tuple(evaluate(a, self.symbols, self.variables) for a in expression.arguments)
        table = self.symbols.tables[name]
        if key not in table:
            defined = ", ".join(_indices(name, k) for k in list(table)[:6])
            raise located_error(f"{_indices(name, key)} is not defined",
                                expression.span, f"the table {name} has {len(table)} entries: {defined}"
                                + (", ..." if len(table) > 6 else ""),
                                f"define it with `:- parameters {name}(...) = VALUE.`")
        return table[key]

    def division_by_zero(self, expression: Arithmetic) -> Exception:
        return located_error("division by zero", expression.span,
                             *_division_notes(expression.right, self.symbols, self.variables))


def _indices(name: str, key: tuple[Fraction, ...]) -> str:
    """`name(i, ...)`: an entry of a table as written."""
    return f"{name}({', '.join(number_text(i).strip(chr(34)) for i in key)})"


def _square_root(value: Numeric, expression: Call) -> Numeric:
    """sqrt, exact where the root of a fraction is one."""
    if value < 0:
        raise located_error(f"the square root of a negative number ({float(value)})", expression.span)
    if isinstance(value, Fraction):
        root = (math.isqrt(value.numerator), math.isqrt(value.denominator))
        if root[0] ** 2 == value.numerator and root[1] ** 2 == value.denominator:
            return Fraction(root[0], root[1])
    return math.sqrt(value)


def _division_notes(divisor: Expression, symbols: Symbols, variables: Mapping[str, Value] | None) -> list[str]:
    """What the divisor is and the values it was computed from."""
    if isinstance(divisor, Number):
        return ["the denominator of a fraction must not be 0"]
    notes = [f"the divisor `{format_expression(divisor)}` is 0"]
    names = sorted({n for n in reference_names(divisor) if variables is None or n not in variables})
    values = [f"{n} = {number_text(symbols.parameters[n]).strip(chr(34))}" for n in names if n in symbols.parameters]
    counts = [f"size({s}) = {len(symbols.sorts[s])}" for s in sizes(divisor) if s in symbols.sorts]
    if values:
        notes.append(f"with {', '.join([*values, *counts])}: change the parameters (`:- parameters` or -c NAME=VALUE)")
    elif counts:
        notes.append(f"with {', '.join(counts)}: declare more objects")
    return notes


def holds(condition: Condition, symbols: Symbols, variables: Mapping[str, Value] | None = None) -> bool:
    """Whether a condition without free variables holds."""
    def value(expression: Expression) -> Value:
        if isinstance(expression, Reference) and variables is not None and expression.name in variables:
            return variables[expression.name]
        if isinstance(expression, Reference) and expression.name in symbols.object_names:
            return symbols.object_names[expression.name]
        return evaluate(expression, symbols, variables)

    left, right = value(condition.left), value(condition.right)
    operator = condition.operator
    if operator in ("=", "=="):
        return left == right
    if operator == "!=":
        return left != right
    if not (isinstance(left, Fraction) and isinstance(right, Fraction)):
        raise located_error(f"{operator} compares numbers", condition.span, "objects can be compared with = and !=")
    return {"<": left < right, "<=": left <= right, ">": left > right, ">=": left >= right}[operator]


def reference_names(expression: Expression) -> list[str]:
    """The names an expression refers to (parameters or variables), in order."""
    return [r.name for r in references(expression)]


def variables_in(expression: Expression, symbols: Symbols) -> list[str]:
    """The description's variables an expression mentions, in order."""
    return [n for n in reference_names(expression) if n in symbols.variables]


def mentions_variables(expression: Expression, symbols: Symbols) -> bool:
    return any(n in symbols.variables for n in reference_names(expression))


def reference_span(expression: Expression, name: str) -> Span | None:
    """Where an expression first mentions a name."""
    return next((r.span for r in references(expression) if r.name == name), None)


def distinct(names: Sequence[str]) -> list[str]:
    return list(dict.fromkeys(names))


def computed_here(condition: Condition, symbols: Symbols) -> bool:
    """Whether a condition with variables needs the translator: clingo's integer arithmetic
    has no functions, tables or powers."""
    def needs(expression: Expression) -> bool:
        return any((isinstance(e, Call) and e.name != "size") or (isinstance(e, Arithmetic) and e.operator == "**")
                   for e in subexpressions(expression))

    return bool(referenced(condition, symbols)) and (needs(condition.left) or needs(condition.right))


def referenced(condition: Condition, symbols: Symbols) -> list[str]:
    """The variables a condition mentions, each once, in order."""
    return distinct([*variables_in(condition.left, symbols), *variables_in(condition.right, symbols)])


def term_variables(term: Term, symbols: Symbols) -> list[str]:
    """The variables a term mentions (with repetitions), in order."""
    if isinstance(term, Name):
        if term.name in symbols.variables and not term.arguments:
            return [term.name]
        return [n for a in term.arguments for n in term_variables(a, symbols)]
    return []
