"""Print a pBC+ syntax tree as `.pbcp` text that parses back to the same tree.

Used by `pbcp-dd fmt` and by the round-trip tests; parentheses are added exactly where
the grammar's precedence needs them (`|` < `&` < `not`; `+ -` < `* /`, left-associative).
"""

from __future__ import annotations

from fractions import Fraction

from . import syntax


def format_program(program: syntax.Program) -> str:
    """The text of a whole description, one statement per line."""
    return "".join(format_statement(statement) + "\n" for statement in program.statements)


def format_statement(statement: syntax.Declaration | syntax.Law) -> str:
    if isinstance(statement, syntax.Declaration):
        return _declaration(statement)
    return _law(statement)


def format_number(value: Fraction) -> str:
    """A decimal that reads back as exactly `value` (numbers in the input are decimals)."""
    sign = "-" if value < 0 else ""
    value = abs(value)
    if value.denominator == 1:
        return f"{sign}{value.numerator}"
    digits = 0
    scaled = value
    while scaled.denominator != 1:
        scaled *= 10
        digits += 1
        if digits > 60:
            raise ValueError(f"{value} has no finite decimal expansion")
    whole, fraction = divmod(scaled.numerator, 10**digits)
    return f"{sign}{whole}.{fraction:0{digits}d}"


# --- declarations ------------------------------------------------------------------------


def _declaration(declaration: syntax.Declaration) -> str:
    kind = declaration.kind
    groups = declaration.groups
    if kind == "sorts":
        return ":- sorts " + ", ".join(g.name for g in groups if isinstance(g, syntax.SortName)) + "."
    if kind == "objects":
        return ":- objects " + "; ".join(_object_group(g) for g in groups if isinstance(g, syntax.ObjectGroup)) + "."
    if kind == "constants":
        return ":- constants " + "; ".join(_constant_group(g) for g in groups if isinstance(g, syntax.ConstantGroup)) + "."
    if kind == "variables":
        return ":- variables " + "; ".join(
            f"{', '.join(g.names)} :: {g.sort}" for g in groups if isinstance(g, syntax.VariableGroup)) + "."
    if kind == "parameters":
        return ":- parameters " + ", ".join(
            _parameter(p) for p in groups if isinstance(p, syntax.Parameter)) + "."
    if kind == "remove":
        return ":- remove " + ", ".join(format_term(t) for t in groups) + "."  # type: ignore[arg-type]
    raise ValueError(f"unknown declaration {kind}")


def _object_group(group: syntax.ObjectGroup) -> str:
    return ", ".join(_object_item(item) for item in group.items) + f" :: {group.sort}"


def _object_item(item: syntax.ObjectItem) -> str:
    text = format_term(item.term)
    if item.condition is not None:
        text += " if " + format_condition(item.condition)
    return text


def _constant_group(group: syntax.ConstantGroup) -> str:
    return ", ".join(_signature(s) for s in group.signatures) + " :: " + _kind(group.kind)


def _signature(signature: syntax.ConstantSignature) -> str:
    if not signature.argument_sorts:
        return signature.name
    return f"{signature.name}({', '.join(signature.argument_sorts)})"


def _kind(kind: syntax.KindWord) -> str:
    return kind.name if kind.sort is None else f"{kind.name}({kind.sort})"


# --- laws --------------------------------------------------------------------------------


def _law(law: syntax.Law) -> str:
    kind = law.kind
    if kind == "noconcurrency":
        return "noconcurrency."
    if kind == "exactly_one_action":
        return "exactly one action."
    if kind == "at_least_one_action":
        return "at least one action."
    if kind in ("inertial", "exogenous"):
        text = f"{kind} " + ", ".join(format_term(t) for t in law.constants)
    elif kind == "caused":
        text = "caused " + " & ".join(_head_item(item) for item in law.head)
    elif kind in ("default", "initially", "observed"):
        text = f"{kind} " + _head_item(law.head[0])
    elif kind == "nonexecutable":
        assert law.formula is not None
        text = "nonexecutable " + format_formula(law.formula)
    elif kind == "reward":
        assert law.value is not None
        text = "reward " + format_expression(law.value)
    else:
        raise ValueError(f"unknown law {kind}")
    if law.if_ is not None:
        text += " if " + format_formula(law.if_)
    if law.after is not None:
        text += " after " + format_formula(law.after)
    if law.unless:
        text += " unless " + ", ".join(format_term(t) for t in law.unless)
    if law.where:
        text += " where " + ", ".join(format_condition(c) for c in law.where)
    return text + "."


def _head_item(item: syntax.HeadItem) -> str:
    if isinstance(item, syntax.Truth):
        return "true" if item.value else "false"
    if isinstance(item, syntax.Choice):
        return "{" + _literal(item.literal) + "}"
    if isinstance(item, syntax.Distribution):
        return format_term(item.constant) + " = {" + ", ".join(_entry(e) for e in item.entries) + "}"
    return _literal(item)


def _entry(entry: syntax.Entry) -> str:
    text = f"{format_term(entry.value)}: {format_expression(entry.probability)}"
    if entry.where:
        text += " where " + " & ".join(format_condition(c) for c in entry.where)
    return text


# --- formulas ------------------------------------------------------------------------------

_FORMULA_LEVEL = {syntax.Or: 1, syntax.And: 2, syntax.Not: 3}


def format_formula(formula: syntax.Formula, level: int = 0) -> str:
    own = _FORMULA_LEVEL.get(type(formula), 4)
    if isinstance(formula, syntax.Or):
        text = " | ".join(format_formula(f, own + 1) for f in formula.operands)
    elif isinstance(formula, syntax.And):
        text = " & ".join(format_formula(f, own + 1) for f in formula.operands)
    elif isinstance(formula, syntax.Not):
        text = "not " + format_formula(formula.operand, own)
    elif isinstance(formula, syntax.Truth):
        text = "true" if formula.value else "false"
    elif isinstance(formula, syntax.Comparison):
        text = f"{format_term(formula.left)} {formula.operator} {format_term(formula.right)}"
    else:
        text = _literal(formula)
    return f"({text})" if own < level else text


def _literal(literal: syntax.Literal) -> str:
    term = format_term(literal.term)
    if literal.tilde:
        return "~" + term
    if literal.value is None:
        return term
    if isinstance(literal.value, syntax.Truth):
        return f"{term} = {'true' if literal.value.value else 'false'}"
    return f"{term} = {format_term(literal.value)}"


def format_condition(condition: syntax.Condition) -> str:
    return f"{format_expression(condition.left)} {condition.operator} {format_expression(condition.right)}"


# --- terms and expressions ------------------------------------------------------------------


def format_term(term: syntax.Term) -> str:
    if isinstance(term, syntax.Number):
        return format_number(term.value)
    if isinstance(term, syntax.NotApplicable):
        return "NA"
    if isinstance(term, syntax.Interval):
        return f"{_bound(term.low)}..{_bound(term.high)}"
    if not term.arguments:
        return term.name
    return f"{term.name}({', '.join(format_term(a) for a in term.arguments)})"


def _bound(expression: syntax.Expression) -> str:
    if isinstance(expression, (syntax.Number, syntax.Reference)) or (isinstance(expression, syntax.Minus) and isinstance(expression.operand, syntax.Number)):
        return format_expression(expression)
    return f"({format_expression(expression)})"


def _parameter(parameter: syntax.Parameter) -> str:
    indices = f"({', '.join(format_expression(i) for i in parameter.indices)})" if parameter.indices else ""
    return f"{parameter.name}{indices} = {format_expression(parameter.value)}"


_EXPRESSION_LEVEL = {"+": 1, "-": 1, "*": 2, "/": 2, "**": 4}


def format_expression(expression: syntax.Expression, level: int = 0) -> str:
    if isinstance(expression, syntax.Number):
        text = format_number(expression.value)
        return f"({text})" if level > 3 and expression.value < 0 else text
    if isinstance(expression, syntax.Reference):
        return expression.name
    if isinstance(expression, syntax.Call):
        return f"{expression.name}({', '.join(format_expression(a) for a in expression.arguments)})"
    if isinstance(expression, syntax.Minus):
        text = "-" + format_expression(expression.operand, 3)
        return f"({text})" if level > 3 else text
    own = _EXPRESSION_LEVEL[expression.operator]
    if expression.operator == "**":  # right-associative; its exponent may be a unary minus
        text = f"{format_expression(expression.left, own + 1)} ** {format_expression(expression.right, 3)}"
        return f"({text})" if own < level else text
    text = f"{format_expression(expression.left, own)} {expression.operator} {format_expression(expression.right, own + 1)}"
    return f"({text})" if own < level else text
