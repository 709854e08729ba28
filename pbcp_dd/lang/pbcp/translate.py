"""Check a pBC+ action description and translate it into the internal LPMLN program.

The translation is the paper's (Figure 1, restated in shared/DESIGN.md), with the time
step as the last argument of every atom, as the LPMLN front end expects:

    static law            caused F if G                α: i:F ← i:G                 (i = 0..m)
    fluent dynamic law    caused F if G after H        α: i+1:F ← i+1:G ∧ i:H       (i = 0..m-1)
    pf declaration        caused c = {v: p, ...} if F  ln(p): i:c=v ← i:F
    initpf declaration    caused c = {v: p, ...}       ln(p): 0:c=v                 (in D_init)
    initial static law    initially F if G             α: ⊥ ← ¬0:F ∧ 0:G            (in D_init)
    observation law       observed F if G after H      α: i+1:F ← i+1:G ∧ i:H
    utility law           reward v if F after G        α: utility(v, i+1, id, X⃗) ← i+1:F ∧ i:G
    no concurrency        noconcurrency                α: ⊥ ← 2 {i:a=t : a an action}   (i = 0..m-1)
    an action every step  exactly one action           α: pbcp_some_action(i) ← i:a=t   (each action a)
                                                       α: ⊥ ← not pbcp_some_action(i)   (i = 0..m-1)
                                                       and the rule of noconcurrency
                          at least one action          the first two rules only

plus choices for the initial value of regular fluents, for actions, for observations (NA
by default), the uniqueness and existence of every constant's value, and the usual BC+
abbreviations (`inertial`, `exogenous`, `default`, `nonexecutable`, `unless`, and
`noconcurrency` for "at most one action at a time").  `exactly one action` removes the
assignment with no action true (`none`) from A; with `noconcurrency` as well the
at-most-one constraint is written twice, once for each law, which changes nothing (a hard
rule).  Schematic variables range over their sorts (domain atoms in the rule bodies);
clingo does the grounding.  A pf declaration reaches its weighted rules through one atom
per instance, ``pbcp_applies(id, c, args, vars, i) ← i:F ∧ ¬ab``, so that a disjunctive
condition does not repeat the weights; :mod:`.declarations` checks that exactly one
declaration applies to every instance.

Arithmetic is exact (fractions) with `**`, `abs`, `min`, `max`, `pow`, `sqrt`, `round` and
the tables of `:- parameters`; what clingo's integer arithmetic cannot compute in a `where`
condition is evaluated here and given to clingo as `pbcp_where_ID` facts, and a pf
declaration whose probabilities depend on its variables becomes one weighted rule per
binding.

Every law is checked first: names are declared, values lie in the constant's domain,
constants of each kind occur only where the paper allows them, pf conditions mention only
rigid constants (Assumption 4), and each ground pf declaration gives every value a
probability in (0, 1) with probabilities summing to one (exact fractions).
"""

from __future__ import annotations

import itertools
import math
import re
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction

from ...errors import AssumptionViolation, InputError, PbcpWarning, UsageError
from ..constants import Kind
from ..hints import did_you_mean
from .printer import format_condition, format_expression
from .syntax import (
    And,
    Arithmetic,
    Call,
    Choice,
    Comparison,
    Condition,
    ConstantGroup,
    Declaration,
    Distribution,
    Expression,
    Formula,
    HeadItem,
    Interval,
    Law,
    Literal,
    Minus,
    Name,
    Not,
    NotApplicable,
    Number,
    ObjectGroup,
    Or,
    Parameter,
    Program,
    Reference,
    SortName,
    Span,
    Term,
    Truth,
    VariableGroup,
)

BOOLEAN = "boolean"
DECLARATION_PREDICATE = "pbcp_applies"
WHERE_PREDICATE = "pbcp_where_"
"""`pbcp_where_ID(X, ...)`: the bindings of a `where` condition that clingo cannot compute
(functions, tables, powers), tabulated by the translator."""
_WHERE_LIMIT = 1_000_000
"""The most bindings the translator evaluates for one such condition."""
"""pbcp_applies(id, pf predicate, (instance arguments), (other variables), step): pf declaration
`id` applies to that instance (its condition holds, it is not defeated)."""
SOME_ACTION_PREDICATE = "pbcp_some_action"
"""pbcp_some_action(step): some action is true at that step (`exactly one action`, `at least one action`)."""
PAIRWISE_UP_TO = 32
"""A constant with more values says "one value at a time" with one #count, not a rule per pair."""

# declared kind -> (pBC+ kind, the kind of its LPMLN predicate)
KINDS = {
    "inertialFluent": ("regular", Kind.FLUENT),
    "simpleFluent": ("regular", Kind.FLUENT),
    "sdFluent": ("sd", Kind.FLUENT),
    "rigid": ("rigid", Kind.RIGID),
    "action": ("action", Kind.ACTION),
    "exogenousAction": ("action", Kind.ACTION),
    "pf": ("pf", Kind.PF),
    "initpf": ("initpf", Kind.INITPF),
    "observation": ("observation", Kind.OBSERVATION),
}
_LPMLN_KIND = {pbcp_kind: kind for pbcp_kind, kind in KINDS.values()}
_KIND_WORDS = {
    "regular": "regular fluent", "sd": "statically determined fluent", "rigid": "rigid constant",
    "action": "action", "pf": "pf constant", "initpf": "initpf constant", "observation": "observation constant",
}


def _error(message: str, span: Span | None, *notes: str) -> InputError:
    location = span.location() if span is not None and span.line else None
    return InputError(message, location, notes)


# ---------------------------------------------------------------------------------------
# Symbols
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ConstantInfo:
    name: str
    kind: str  # regular, sd, rigid, action, pf, initpf, observation
    argument_sorts: tuple[str, ...]
    sort: str
    inertial: bool
    span: Span

    @property
    def prefix(self) -> str:
        return _LPMLN_KIND[self.kind].prefix

    @property
    def boolean(self) -> bool:
        return self.sort == BOOLEAN

    def describe(self) -> str:
        return f"{_KIND_WORDS[self.kind]} {self.name}"


Value = str | Fraction
"""A ground object: its clingo text, or a number."""


@dataclass
class Symbols:
    parameters: dict[str, Fraction] = field(default_factory=dict)
    tables: dict[str, dict[tuple[Fraction, ...], Fraction]] = field(default_factory=dict)  # name -> indices -> value
    sorts: dict[str, list[Value]] = field(default_factory=dict)
    sort_spans: dict[str, Span] = field(default_factory=dict)
    constants: dict[str, ConstantInfo] = field(default_factory=dict)
    variables: dict[str, str] = field(default_factory=dict)
    abnormalities: dict[str, tuple[str, ...]] = field(default_factory=dict)
    object_names: dict[str, str] = field(default_factory=dict)  # written name -> clingo name
    removed: dict[Value, Span | None] = field(default_factory=dict)  # object -> its `:- remove`

    def domain(self, constant: ConstantInfo) -> list[Value]:
        values: list[Value] = ["t", "f"] if constant.boolean else list(self.sorts[constant.sort])
        if constant.kind == "observation":
            values.append("na")
        return values


_RESERVED_OBJECTS = {
    "na": "the value NA of observation constants",
    "m": "the maximum step of D0 and D1",
    "not": "a clingo keyword",
    "t": "the value true of Boolean constants",
    "f": "the value false of Boolean constants",
}
"""Objects whose clingo names the translation uses for something else."""


def _clingo_name(name: str) -> str:
    """An object's clingo constant: its name with a lowercase first letter."""
    return name[0].lower() + name[1:] if name[0].isupper() else name


Numeric = Fraction | float
"""The value of an arithmetic expression: exact, or a float once `sqrt` or a fractional power
made it irrational (`round(x, d)` makes it exact again; a probability must be exact)."""

_FUNCTIONS = ("abs", "max", "min", "pow", "round", "size", "sqrt")
"""The functions of arithmetic expressions (besides the tables of `:- parameters`)."""

_POWER_LIMIT = 10_000
"""The largest integer exponent evaluated exactly (a bigger one is almost surely a typo)."""


def _evaluate(expression: Expression, symbols: Symbols, variables: Mapping[str, Value] | None = None) -> Fraction:
    """The exact value of a constant expression (parameters, numbers, size(sort), bound
    variables, functions and tables); an irrational one is an error that says to round it."""
    value = _evaluate_numeric(expression, symbols, variables)
    if isinstance(value, float):
        raise _error(f"this expression is not exact (it is {value!r}: sqrt or a fractional power)",
                     getattr(expression, "span", None),
                     "round it to a decimal, e.g. round(EXPRESSION, 6): probabilities, object intervals and "
                     "the values clingo sees are exact numbers")
    return value


def _evaluate_numeric(expression: Expression, symbols: Symbols, variables: Mapping[str, Value] | None = None) -> Numeric:
    """The value of a constant expression, exact where the arithmetic is (see `Numeric`)."""
    if isinstance(expression, Number):
        return expression.value
    if isinstance(expression, Reference):
        if variables is not None and expression.name in variables:
            value = variables[expression.name]
            if isinstance(value, Fraction):
                return value
            raise _error(f"{expression.name} is {value}, not a number", expression.span)
        if expression.name in symbols.parameters:
            return symbols.parameters[expression.name]
        if expression.name in symbols.tables:
            raise _error(f"{expression.name} is a table of numbers, not a number", expression.span,
                         f"write one of its entries, e.g. {expression.name}({', '.join(map(str, next(iter(symbols.tables[expression.name]))))})")
        if expression.name in symbols.variables:
            raise _error(f"the variable {expression.name} cannot occur in this expression", expression.span,
                         "probabilities and object conditions are built from numbers and parameters")
        raise _error(f"unknown parameter {expression.name!r}", expression.span,
                     *did_you_mean(expression.name, [*symbols.parameters, *symbols.tables]),
                     "declare it with `:- parameters NAME = VALUE.` or define it with -c NAME=VALUE")
    if isinstance(expression, Call):
        return _call(expression, symbols, variables)
    if isinstance(expression, Minus):
        return -_evaluate_numeric(expression.operand, symbols, variables)
    left = _evaluate_numeric(expression.left, symbols, variables)
    right = _evaluate_numeric(expression.right, symbols, variables)
    if expression.operator == "+":
        return left + right
    if expression.operator == "-":
        return left - right
    if expression.operator == "*":
        return left * right
    if expression.operator == "**":
        return _power(left, right, expression)
    if right == 0:
        raise _error("division by zero", expression.span, *_division_notes(expression.right, symbols, variables))
    return left / right


def _power(base: Numeric, exponent: Numeric, expression: Arithmetic | Call) -> Numeric:
    """base ** exponent: exact for an integer exponent, a float for a fractional one."""
    if base == 0 and exponent < 0:
        raise _error("0 to a negative power (a division by zero)", expression.span)
    if isinstance(exponent, Fraction) and exponent.denominator == 1 and isinstance(base, Fraction):
        if abs(exponent) > _POWER_LIMIT:
            raise _error(f"the exponent {exponent} is larger than {_POWER_LIMIT:,}", expression.span,
                         "exact powers are computed digit by digit; use a smaller exponent")
        return base ** int(exponent)
    if base < 0:
        raise _error(f"a negative number ({float(base)}) to the fractional power {float(exponent)}", expression.span,
                     "fractional powers are defined for non-negative bases only")
    return float(base) ** float(exponent)


def _call(expression: Call, symbols: Symbols, variables: Mapping[str, Value] | None) -> Numeric:
    """A function (`_FUNCTIONS`) or an entry of a table of numbers."""
    name, arguments = expression.name, expression.arguments
    if name == "size" and len(arguments) == 1 and isinstance(arguments[0], Reference):
        sort = arguments[0].name
        if sort not in symbols.sorts:
            raise _error(f"size({sort}) needs a declared sort", expression.span)
        return Fraction(len(symbols.sorts[sort]))
    if name in symbols.tables:
        key = tuple(_evaluate(a, symbols, variables) for a in arguments)
        table = symbols.tables[name]
        if key not in table:
            defined = ", ".join(f"{name}({', '.join(_format_number(i).strip(chr(34)) for i in k)})" for k in list(table)[:6])
            raise _error(f"{name}({', '.join(_format_number(i).strip(chr(34)) for i in key)}) is not defined",
                         expression.span, f"the table {name} has {len(table)} entries: {defined}"
                         + (", ..." if len(table) > 6 else ""),
                         f"define it with `:- parameters {name}(...) = VALUE.`")
        return table[key]
    arity = {"abs": (1, 1), "sqrt": (1, 1), "pow": (2, 2), "round": (2, 2), "min": (1, None), "max": (1, None)}
    if name not in arity or name == "size":
        raise _error(f"unknown function {name}", expression.span,
                     *did_you_mean(name, [*_FUNCTIONS, *symbols.tables]),
                     "expressions may use " + ", ".join(f"{f}(...)" for f in _FUNCTIONS) + ", x ** y"
                     + (" and the tables " + ", ".join(symbols.tables) if symbols.tables else ""))
    low, high = arity[name]
    if len(arguments) < low or (high is not None and len(arguments) > high):
        wanted = f"{low}" if low == high else f"at least {low}"
        raise _error(f"{name} takes {wanted} argument{'s' if low != 1 or high is None else ''}, not {len(arguments)}",
                     expression.span)
    values = [_evaluate_numeric(a, symbols, variables) for a in arguments]
    if name == "abs":
        return -values[0] if values[0] < 0 else values[0]
    if name == "min":
        return min(values)
    if name == "max":
        return max(values)
    if name == "pow":
        return _power(values[0], values[1], expression)
    if name == "sqrt":
        value = values[0]
        if value < 0:
            raise _error(f"the square root of a negative number ({float(value)})", expression.span)
        if isinstance(value, Fraction):
            root = (math.isqrt(value.numerator), math.isqrt(value.denominator))
            if root[0] ** 2 == value.numerator and root[1] ** 2 == value.denominator:
                return Fraction(root[0], root[1])
        return math.sqrt(value)
    digits = values[1]
    if not (isinstance(digits, Fraction) and digits.denominator == 1 and 0 <= digits <= 30):
        raise _error(f"round(x, d) rounds to d decimals, a whole number from 0 to 30, not {digits}",
                     arguments[1].span if hasattr(arguments[1], "span") else expression.span)
    # the exact binary value of a float is rounded (half to even), as Python and printf do
    return round(Fraction(values[0]), int(digits))


def _division_notes(divisor: Expression, symbols: Symbols, variables: Mapping[str, Value] | None) -> list[str]:
    """What the divisor is and the values it was computed from."""
    if isinstance(divisor, Number):
        return ["the denominator of a fraction must not be 0"]
    notes = [f"the divisor `{format_expression(divisor)}` is 0"]
    names = sorted({n for n in _references(divisor) if variables is None or n not in variables})
    values = [f"{n} = {_format_number(symbols.parameters[n]).strip(chr(34))}" for n in names if n in symbols.parameters]
    sizes = [f"size({s}) = {len(symbols.sorts[s])}" for s in _sizes(divisor) if s in symbols.sorts]
    if values:
        notes.append(f"with {', '.join([*values, *sizes])}: change the parameters (`:- parameters` or -c NAME=VALUE)")
    elif sizes:
        notes.append(f"with {', '.join(sizes)}: declare more objects")
    return notes


def _references(expression: Expression) -> list[str]:
    """The names an expression refers to (parameters or variables), in order."""
    if isinstance(expression, Reference):
        return [expression.name]
    if isinstance(expression, Minus):
        return _references(expression.operand)
    if isinstance(expression, Arithmetic):
        return _references(expression.left) + _references(expression.right)
    if isinstance(expression, Call) and expression.name != "size":
        return [n for a in expression.arguments for n in _references(a)]
    return []


def _sizes(expression: Expression) -> list[str]:
    """The sorts whose size(SORT) an expression uses."""
    if isinstance(expression, Call):
        if expression.name == "size":
            return [a.name for a in expression.arguments if isinstance(a, Reference)]
        return [n for a in expression.arguments for n in _sizes(a)]
    if isinstance(expression, Minus):
        return _sizes(expression.operand)
    if isinstance(expression, Arithmetic):
        return _sizes(expression.left) + _sizes(expression.right)
    return []


def _holds(condition: Condition, symbols: Symbols, variables: Mapping[str, Value] | None = None) -> bool:
    def value(expression: Expression) -> Value:
        if isinstance(expression, Reference) and variables is not None and expression.name in variables:
            return variables[expression.name]
        if isinstance(expression, Reference) and expression.name in symbols.object_names:
            return symbols.object_names[expression.name]
        return _evaluate(expression, symbols, variables)

    left, right = value(condition.left), value(condition.right)
    operator = condition.operator
    if operator in ("=", "=="):
        return left == right
    if operator == "!=":
        return left != right
    if not (isinstance(left, Fraction) and isinstance(right, Fraction)):
        raise _error(f"{operator} compares numbers", condition.span, "objects can be compared with = and !=")
    return {"<": left < right, "<=": left <= right, ">": left > right, ">=": left >= right}[operator]


_DNF_LIMIT = 1024
"""The most rules one law may become: conditions are multiplied out into disjunctive normal form."""

_USER = "X_u_"
"""Prefix of the clingo variables that stand for the description's variables; the
translation's own variables (X_I for the step, X_V for a value) can never be written so."""


def _format_number(value: Fraction) -> str:
    return str(value.numerator) if value.denominator == 1 else f'"{value.numerator}/{value.denominator}"'


def collect_symbols(programs: Sequence[Program], constants: Mapping[str, str]) -> Symbols:
    """Declarations of all files, in order (parameters first, `-c` overriding them)."""
    symbols = Symbols()
    overrides = {}
    for name, text in constants.items():
        try:
            overrides[name] = Fraction(text.strip().strip('"'))
        except (ValueError, ZeroDivisionError):
            raise InputError(f"the constant {name}={text} is not a number",
                             notes=["parameters of pBC+ descriptions are numbers: -c n_items=3 or -c acc=0.7"]) from None
    declarations = [s for p in programs for s in p.statements if isinstance(s, Declaration)]
    declared_in: dict[str, Span] = {}
    first_declared: dict[str, Span] = {}
    for declaration in declarations:
        for parameter in declaration.groups if declaration.kind == "parameters" else ():
            assert isinstance(parameter, Parameter)
            if not parameter.indices:
                first_declared.setdefault(parameter.name, parameter.span)
    for declaration in declarations:
        if declaration.kind == "parameters":
            statement = [p for p in declaration.groups if isinstance(p, Parameter) and not p.indices]
            entries = [p for p in declaration.groups if isinstance(p, Parameter) and p.indices]
            for parameter in statement:
                previous = declared_in.get(parameter.name)
                if previous is not None and previous.path == parameter.span.path:
                    raise _error(f"the parameter {parameter.name} is declared twice", parameter.span,
                                 f"first declared at {previous.location()}; a later file (an elaboration) "
                                 "may change it")
                if parameter.name in symbols.tables:
                    raise _error(f"{parameter.name} is a table of numbers and cannot also be a parameter",
                                 parameter.span, "give the parameter another name")
                declared_in[parameter.name] = parameter.span
            _define_parameters(statement, symbols, overrides, first_declared)
            for entry in entries:
                _define_table_entry(entry, symbols, declared_in)
    unknown = sorted(set(overrides) - set(symbols.parameters))
    if unknown:
        raise UsageError(f"-c {unknown[0]}=...: the description has no parameter {unknown[0]}",
                         notes=["its parameters are " + (", ".join(sorted(symbols.parameters)) or "none")
                                + "; declare new ones with `:- parameters NAME = VALUE.`"])
    for declaration in declarations:
        if declaration.kind == "sorts":
            for sort in declaration.groups:
                assert isinstance(sort, SortName)
                if sort.name in symbols.sorts or sort.name == BOOLEAN:
                    raise _error(f"the sort {sort.name} is declared twice", sort.span)
                symbols.sorts[sort.name] = []
                symbols.sort_spans[sort.name] = sort.span
    for declaration in declarations:
        if declaration.kind == "objects":
            for group in declaration.groups:
                assert isinstance(group, ObjectGroup)
                if group.sort not in symbols.sorts:
                    raise _error(f"unknown sort {group.sort!r}", group.span, *did_you_mean(group.sort, symbols.sorts),
                                 "declare it with `:- sorts NAME.`" + _known(symbols.sorts))
                for item in group.items:
                    if item.condition is not None and not _holds(item.condition, symbols):
                        continue
                    for value in _expand_object(item.term, symbols):
                        if value in symbols.sorts[group.sort]:
                            raise _error(f"{value} is declared twice as an object of {group.sort}", item.span)
                        symbols.sorts[group.sort].append(value)
    removed: set[Value] = set()
    for declaration in declarations:
        if declaration.kind == "remove":
            for term in declaration.groups:
                for value in _expand_object(term, symbols):  # type: ignore[arg-type]
                    if not any(value in objects for objects in symbols.sorts.values()):
                        raise _error(f"{value} is not an object", getattr(term, "span", None),
                                     *did_you_mean(_written(term) if isinstance(term, Name) else str(value),
                                                   symbols.object_names),
                                     "`:- remove` takes objects declared with `:- objects`")
                    removed.add(value)
                    symbols.removed.setdefault(value, getattr(term, "span", None))
    for sort in symbols.sorts:
        symbols.sorts[sort] = [v for v in symbols.sorts[sort] if v not in removed]
    for declaration in declarations:
        if declaration.kind == "constants":
            for group in declaration.groups:
                assert isinstance(group, ConstantGroup)
                _declare_constants(group, symbols)
    for declaration in declarations:
        if declaration.kind == "variables":
            for group in declaration.groups:
                assert isinstance(group, VariableGroup)
                if group.sort not in symbols.sorts and group.sort != BOOLEAN:
                    raise _error(f"unknown sort {group.sort!r} for variables {', '.join(group.names)}", group.span,
                                 *did_you_mean(group.sort, [*symbols.sorts, BOOLEAN]),
                                 "declare it with `:- sorts NAME.`" + _known(symbols.sorts))
                for name in group.names:
                    if name in symbols.parameters:
                        raise _error(f"{name} is declared both as a parameter and as a variable", group.span,
                                     "rename the variable (names may end in ', as in p')")
                    if name in symbols.constants:
                        raise _error(f"{name} is declared both as a constant and as a variable", group.span)
                    if name in symbols.object_names:
                        raise _error(f"{name} is declared both as an object and as a variable", group.span)
                    if symbols.variables.get(name, group.sort) != group.sort:
                        raise _error(f"the variable {name} is declared again, now over {group.sort} "
                                     f"(before: {symbols.variables[name]})", group.span,
                                     "give each variable one sort; declare another name, e.g. " + name + "'")
                    symbols.variables[name] = group.sort
    for name in symbols.constants:
        if name in symbols.object_names:
            raise _error(f"{name} is declared both as a constant and as an object", symbols.constants[name].span)
    return symbols


def _define_parameters(group: Sequence[Parameter], symbols: Symbols, overrides: Mapping[str, Fraction],
                       first_declared: Mapping[str, Span]) -> None:
    """Evaluate the parameters of one `:- parameters` statement in the order their definitions
    need (any order is allowed within a statement); a parameter that mentions itself means
    its value from an earlier statement (an elaboration may write `n = n + 1`)."""
    pending = {p.name: p for p in group if p.name not in overrides}
    for parameter in group:
        if parameter.name in overrides:
            symbols.parameters[parameter.name] = overrides[parameter.name]

    def waits_for(parameter: Parameter) -> list[str]:
        return [n for n in _references(parameter.value) if n in pending and n != parameter.name]

    while pending:
        ready = [p for p in group if p.name in pending and not waits_for(p)]
        if not ready:
            raise _parameter_cycle(group, pending, waits_for)
        for parameter in ready:
            for name in _references(parameter.value):
                if name in symbols.parameters or (name in pending and name != parameter.name):
                    continue
                if name == parameter.name:
                    raise _error(f"the parameter {name} is defined from itself", parameter.span,
                                 "give it a number, or define it from other parameters")
                later = first_declared.get(name)
                if later is not None:
                    raise _error(f"the parameter {name} is used before its declaration at {later.location()}",
                                 parameter.span, "declare it in an earlier `:- parameters` statement, or in "
                                 "this one (the parameters of one statement may use each other in any order)")
            symbols.parameters[parameter.name] = _evaluate(parameter.value, symbols)
            del pending[parameter.name]


def _define_table_entry(entry: Parameter, symbols: Symbols, declared_in: dict[str, Span]) -> None:
    """One entry `name(i, ...) = value` of a table of numbers (after the statement's parameters)."""
    if entry.name in symbols.parameters:
        raise _error(f"{entry.name} is a parameter and cannot also be a table", entry.span,
                     "give the table another name")
    if entry.name in _FUNCTIONS:
        raise _error(f"{entry.name} is a function of arithmetic expressions and cannot be a table", entry.span)
    key = tuple(_evaluate(i, symbols) for i in entry.indices)
    table = symbols.tables.setdefault(entry.name, {})
    if table and len(next(iter(table))) != len(key):
        raise _error(f"the table {entry.name} has entries with {len(next(iter(table)))} and with {len(key)} indices",
                     entry.span, "give every entry of a table the same number of indices")
    written = f"{entry.name}({', '.join(_format_number(i).strip(chr(34)) for i in key)})"
    previous = declared_in.get(written)
    if previous is not None and previous.path == entry.span.path:
        raise _error(f"{written} is defined twice", entry.span,
                     f"first defined at {previous.location()}; a later file (an elaboration) may change it")
    declared_in[written] = entry.span
    table[key] = _evaluate(entry.value, symbols)


def _parameter_cycle(group: Sequence[Parameter], pending: Mapping[str, Parameter],
                     waits_for: Callable[[Parameter], list[str]]) -> InputError:
    """The error for parameters defined from each other: the cycle, in the statement's order."""
    path = [next(p for p in group if p.name in pending)]
    while True:
        following = pending[waits_for(path[-1])[0]]
        if following in path:
            cycle = path[path.index(following):]
            break
        path.append(following)
    cycle = sorted(cycle, key=lambda p: group.index(p))
    names = [p.name for p in cycle]
    listed = ", ".join(names[:-1]) + " and " + names[-1]
    definitions = ", ".join(f"{p.name} = {format_expression(p.value)}" for p in cycle)
    return _error(f"the parameters {listed} are defined from each other ({definitions})", cycle[0].span,
                  "give one of them a number")


def _known(names: Mapping[str, object] | Sequence[str]) -> str:
    listed = sorted(names)
    return f" (declared: {', '.join(listed)})" if listed else ""


def _expand_object(term: Term, symbols: Symbols) -> Iterator[Value]:
    """The objects a declaration item stands for (intervals expand)."""
    if isinstance(term, Number):
        yield term.value
        return
    if isinstance(term, NotApplicable):
        raise _error("NA is not an object: it is the value of observation constants that do not apply", term.span)
    if isinstance(term, Interval):
        for number in _interval(term, symbols):
            yield Fraction(number)
        return
    assert isinstance(term, Name)
    if not term.arguments:
        clingo = _clingo_name(term.name)
        reserved = _RESERVED_OBJECTS.get(clingo)
        if reserved is not None or clingo.startswith("_"):
            raise _error(f"the object {term.name} would be the clingo name {clingo}, "
                         f"{reserved or 'which clingo reads as a variable'}", term.span,
                         f"rename the object (for instance {term.name.lstrip('_') or 'Object'}1)")
        previous = next((written for written, c in symbols.object_names.items() if c == clingo and written != term.name), None)
        if previous is not None:
            raise _error(f"the objects {previous} and {term.name} would have the same name {clingo}", term.span,
                         "object names are translated with a lowercase first letter")
        symbols.object_names[term.name] = clingo
        yield clingo
        return
    choices: list[list[str]] = []
    for argument in term.arguments:
        if isinstance(argument, Interval):
            choices.append([str(k) for k in _interval(argument, symbols)])
        else:
            choices.append([str(_value_text(v)) for v in _expand_object(argument, symbols)])
    name = _clingo_name(term.name)
    for combination in itertools.product(*choices):
        yield f"{name}({','.join(combination)})"


def _interval(interval: Interval, symbols: Symbols) -> range:
    low, high = _evaluate(interval.low, symbols), _evaluate(interval.high, symbols)
    if low.denominator != 1 or high.denominator != 1:
        raise _error(f"the bounds of an interval must be integers, not {low} and {high}", interval.span)
    if high - low + 1 > _INTERVAL_LIMIT:
        raise _error(f"the interval {low}..{high} has {int(high - low + 1):,} objects, more than the limit of "
                     f"{_INTERVAL_LIMIT:,}", interval.span,
                     "the limit is fixed, and mostly catches a mistyped bound: every object is an instance of each "
                     "constant and law over its sort, so a sort this large makes groundings and diagrams of that "
                     "size for each of them",
                     "write a smaller interval, or measure the quantity in coarser units")
    return range(int(low), int(high) + 1)


_INTERVAL_LIMIT = 100_000
"""The most objects one interval of an object declaration may give."""


def _shown(value: Value, symbols: Symbols) -> str:
    """A value as the user wrote it: true/false, the object's declared name, a number."""
    if isinstance(value, Fraction):
        return str(value)
    if value in ("t", "f"):
        return "true" if value == "t" else "false"
    written = next((w for w, c in symbols.object_names.items() if c == value), None)
    return written if written is not None else value


def _value_text(value: Value) -> str:
    if isinstance(value, Fraction):
        return _format_number(value)
    return value


def _declare_constants(group: ConstantGroup, symbols: Symbols) -> None:
    kind = group.kind
    if kind.name not in KINDS:
        raise _error(f"unknown kind of constant {kind.name!r}", kind.span, *did_you_mean(kind.name, KINDS),
                     "the kinds are " + ", ".join(KINDS))
    pbcp_kind = KINDS[kind.name][0]
    sort = kind.sort or BOOLEAN
    if sort != BOOLEAN and sort not in symbols.sorts:
        raise _error(f"unknown sort {sort!r} for the values of {', '.join(s.name for s in group.signatures)}", kind.span,
                     *did_you_mean(sort, [*symbols.sorts, BOOLEAN]),
                     "declare it with `:- sorts NAME.`" + _known(symbols.sorts))
    if pbcp_kind == "action" and sort != BOOLEAN:
        raise _error("actions are Boolean", kind.span, f"write `{kind.name}` without a sort")
    for signature in group.signatures:
        if signature.name in symbols.constants:
            raise _error(f"the constant {signature.name} is declared twice", signature.span,
                         f"first declared at {symbols.constants[signature.name].span.location()}")
        for argument in signature.argument_sorts:
            if argument not in symbols.sorts and argument != BOOLEAN:
                raise _error(f"unknown sort {argument!r} in the arguments of {signature.name}", signature.span,
                             *did_you_mean(argument, [*symbols.sorts, BOOLEAN]),
                             "declare it with `:- sorts NAME.`" + _known(symbols.sorts))
        symbols.constants[signature.name] = ConstantInfo(
            signature.name, pbcp_kind, signature.argument_sorts, sort, kind.name == "inertialFluent", signature.span)


# ---------------------------------------------------------------------------------------
# Laws
# ---------------------------------------------------------------------------------------

# where each kind of constant may occur: law -> part -> kinds
_ALLOWED = {
    ("static", "head"): {"regular", "sd", "rigid", "ab"},
    ("static", "if"): {"regular", "sd", "rigid", "ab"},
    ("constraint", "if"): {"regular", "sd", "rigid", "observation", "ab"},
    ("rigid", "head"): {"rigid"},
    ("rigid", "if"): {"rigid"},
    ("dynamic", "head"): {"regular", "ab"},
    ("dynamic", "if"): {"regular", "sd", "rigid", "ab"},
    ("dynamic", "after"): {"regular", "sd", "rigid", "action", "pf", "ab"},
    ("pf", "if"): {"rigid"},
    ("initially", "head"): {"regular", "sd"},
    ("initially", "if"): {"regular", "sd", "rigid", "initpf"},
    ("observed", "head"): {"observation"},
    ("observed", "if"): {"regular", "sd", "rigid"},
    ("observed", "after"): {"action", "pf", "rigid"},
    ("reward", "if"): {"regular", "sd", "rigid"},
    ("reward", "after"): {"regular", "sd", "rigid", "action"},
    ("nonexecutable", "formula"): {"regular", "sd", "rigid", "action", "pf"},
    ("nonexecutable", "if"): {"regular", "sd", "rigid"},
}
_PART_WORDS = {"head": "head", "if": "`if` part", "after": "`after` part", "formula": "formula"}
_LAW_WORDS = {"static": "a static law", "constraint": "a static constraint", "rigid": "a rigid static law",
              "dynamic": "a fluent dynamic law", "pf": "a pf declaration",
              "initially": "an initial static law", "observed": "an observation law", "reward": "a utility law",
              "nonexecutable": "a nonexecutable law"}
_WHY = {
    "pf": "pf constants occur in the `after` part of dynamic laws and observation laws",
    "initpf": "initpf constants occur only in initpf declarations and in the `if` part of `initially` laws",
    "observation": "observation constants occur in the head of `observed` laws and in static constraints "
                   "(`caused false if ...`)",
    "action": "actions occur only in `after` parts (and in nonexecutable laws)",
    "rigid": "rigid constants never change",
    "sd": "statically determined fluents are defined by static laws on the same step",
    "regular": "regular fluents belong to the state: they occur in heads of static and dynamic laws and in "
               "`if` parts (and in the `after` part of dynamic laws)",
    "ab": "abnormality atoms",
}


@dataclass
class _Rule:
    head: str | None  # None: a constraint
    body: list[str]
    weight: str | None = None  # `@log(...)` for pf and initpf declarations
    init: bool = False

    def text(self) -> str:
        body = ", ".join(self.body)
        prefix = f"{self.weight} " if self.weight else ""
        if self.head is None:
            return f"{prefix}:- {body}."
        return f"{prefix}{self.head} :- {body}." if body else f"{prefix}{self.head}."


@dataclass
class _Context:
    """Translating one law: its variables, the step of each part, its kind."""

    law: str
    span: Span
    variables: dict[str, str] = field(default_factory=dict)  # name -> sort, in order of appearance


class Translator:
    """pBC+ programs (several files) to LPMLN text with a map back to the laws."""

    def __init__(self, programs: Sequence[Program], constants: Mapping[str, str]) -> None:
        self.programs = programs
        self.symbols = collect_symbols(programs, constants)
        self.utility_ids = itertools.count()
        self.base: list[tuple[str, Span | None]] = []
        self.init: list[tuple[str, Span | None]] = []
        self.sources = {p.path: p.source for p in programs}
        self.ab_causes: dict[str, list[tuple[Span, str | None, set[str]]]] = {}
        self.pf_unless: list[tuple[str, Span]] = []
        self.caused: set[str] = set()
        self.declarations: list[tuple[Span, str]] = []
        self.where_facts: list[tuple[str, Span | None]] = []
        self.where_tables: dict[tuple[str, tuple[str, ...]], str] = {}  # (condition, variables) -> predicate
        for program in programs:
            for statement in program.statements:
                if isinstance(statement, Law):
                    for term in statement.unless:
                        self._declare_abnormality(term)

    # --- names ------------------------------------------------------------------------

    def _declare_abnormality(self, term: Term) -> None:
        if not isinstance(term, Name):
            raise _error("`unless` takes an abnormality name such as ab or ab(I)", getattr(term, "span", None))
        if term.name in self.symbols.constants:
            raise _error(f"{term.name} is a constant; `unless` takes an abnormality atom", term.span,
                         "abnormality atoms are false unless a static law makes them true, e.g. `caused ab if Noise.`")
        sorts = tuple(self.symbols.variables.get(a.name, "") if isinstance(a, Name) else "" for a in term.arguments)
        previous = self.symbols.abnormalities.setdefault(term.name, sorts)
        if len(previous) != len(sorts):
            raise _error(f"the abnormality {term.name} is used with {len(previous)} and with {len(sorts)} arguments", term.span)

    def _term(self, term: Term | Truth, context: _Context, sort: str | None, what: str) -> str:
        """Clingo text of an argument or value of sort `sort` (None: any)."""
        symbols = self.symbols
        if isinstance(term, Truth):
            if sort not in (BOOLEAN, None):
                raise _error(f"{what} takes values in {sort}, not {str(term.value).lower()}", term.span)
            return "t" if term.value else "f"
        if isinstance(term, NotApplicable):
            raise _error(f"NA is only a value of observation constants, not of {what}", term.span)
        if isinstance(term, Number):
            if sort == BOOLEAN:
                raise _error(f"{_format_number(term.value)} is not a truth value ({what})", term.span,
                             "Boolean values are true and false")
            if sort is not None and term.value not in symbols.sorts.get(sort, []):
                raise _error(f"{_format_number(term.value)} is not an object of the sort {sort} ({what})", term.span,
                             self._objects_note(sort))
            return _format_number(term.value)
        if isinstance(term, Interval):
            raise _error("intervals are only allowed in object declarations", term.span)
        if term.name in symbols.variables and not term.arguments:
            variable_sort = symbols.variables[term.name]
            if sort is not None and variable_sort != sort:
                raise _error(f"the variable {term.name} ranges over {variable_sort}, but {what} takes values in {sort}",
                             term.span, "declare a variable of the right sort in `:- variables`")
            context.variables.setdefault(term.name, variable_sort)
            return f"{_USER}{term.name}"
        if term.name in symbols.constants:
            raise _error(f"the constant {term.name} cannot be an argument or a value", term.span,
                         "compare constants through variables: `A = X & B = X`")
        if term.name in symbols.parameters and not term.arguments:
            value = symbols.parameters[term.name]
            if sort is not None and value not in symbols.sorts.get(sort, []):
                raise _error(f"the parameter {term.name} = {value} is not an object of {sort}", term.span)
            return _format_number(value)
        if sort != BOOLEAN and not term.arguments and term.name not in symbols.object_names:
            raise _error(f"undeclared name {_written(term)!r}", term.span, *self._near_names(term.name, sort),
                         "declare it as an object, constant, variable or parameter",
                         *([self._objects_note(sort)] if sort is not None else []))
        text = self._object_text(term, context)
        if sort == BOOLEAN:
            if text in ("true", "false"):
                return "t" if text == "true" else "f"
            raise _error(f"{_written(term)} is not a truth value ({what})", term.span, "Boolean values are true and false")
        if sort is not None and text not in symbols.sorts.get(sort, []):
            if text in symbols.removed:
                span = symbols.removed[text]
                raise _error(f"{_written(term)} was removed" + (f" by `:- remove` at {span.location()}" if span else ""),
                             term.span, "an elaboration that removes an object must also drop or change the laws "
                             "that name it", self._objects_note(sort))
            if not any(text in objects for objects in symbols.sorts.values()) and _USER not in text:
                raise _error(f"undeclared name {_written(term)!r}", term.span, *self._near_names(term.name, sort),
                             "declare it as an object, constant, variable or parameter", self._objects_note(sort))
            if _USER not in text:
                raise _error(f"{_written(term)} is not an object of the sort {sort} ({what})", term.span,
                             self._objects_note(sort))
        return text

    def _near_names(self, name: str, sort: str | None) -> list[str]:
        """`did you mean` for a name where a value of `sort` (None: any value, or a constant) is
        expected: the objects of the sort, the variables over it, parameters."""
        symbols = self.symbols
        if sort is None:
            candidates = [*symbols.object_names, *symbols.variables, *symbols.parameters, *symbols.constants]
        else:
            objects = set(symbols.sorts.get(sort, []))
            candidates = [*(w for w, c in symbols.object_names.items() if c in objects),
                          *(v for v, s in symbols.variables.items() if s == sort), *symbols.parameters]
        return did_you_mean(name, candidates)

    def _object_text(self, term: Name, context: _Context) -> str:
        if not term.arguments:
            return self.symbols.object_names.get(term.name, _clingo_name(term.name))
        parts = [self._term(a, context, None, f"an argument of {term.name}") for a in term.arguments]
        return f"{_clingo_name(term.name)}({','.join(parts)})"

    def _objects_note(self, sort: str) -> str:
        if sort == BOOLEAN:
            return "the values of a Boolean constant are true and false"
        objects = self.symbols.sorts.get(sort, [])
        shown = ", ".join(_shown(v, self.symbols) for v in objects[:8]) + (", ..." if len(objects) > 8 else "")
        return f"the objects of {sort} are {shown}" if objects else f"the sort {sort} has no objects"

    def _constant(self, term: Term, context: _Context, part: str) -> tuple[ConstantInfo | None, str, list[str]]:
        """(constant, predicate with arguments but without value and step, argument texts)."""
        if not isinstance(term, Name):
            raise _error("expected a constant", getattr(term, "span", None))
        symbols = self.symbols
        if term.name in symbols.abnormalities:
            self._allowed(context, part, "ab", term)
            arity = len(symbols.abnormalities[term.name])
            if len(term.arguments) != arity:
                raise _error(f"the abnormality {term.name} has {arity} argument(s) in `unless`, "
                             f"{len(term.arguments)} here", term.span,
                             "use an abnormality atom with the same arguments everywhere")
            arguments = [self._term(a, context, None, f"an argument of {term.name}") for a in term.arguments]
            return None, f"pbcp_ab_{term.name}", arguments
        constant = symbols.constants.get(term.name)
        if constant is None:
            if term.name in symbols.variables or term.name in symbols.object_names or term.name in symbols.parameters:
                raise _error(f"{term.name} is not a constant", term.span, "a law's atoms are c, ~c or c = v with c a constant")
            raise _error(f"undeclared constant {term.name!r}", term.span,
                         *did_you_mean(term.name, [*symbols.constants, *symbols.abnormalities]),
                         "declare it in `:- constants`" + _known(symbols.constants),
                         "an abnormality atom is introduced by the `unless` part of a law")
        if len(term.arguments) != len(constant.argument_sorts):
            raise _error(f"{constant.name} takes {len(constant.argument_sorts)} argument(s), not {len(term.arguments)}",
                         term.span, f"declared at {constant.span.location()}")
        self._allowed(context, part, constant.kind, term)
        arguments = [self._term(a, context, s, f"argument {i + 1} of {constant.name}")
                     for i, (a, s) in enumerate(zip(term.arguments, constant.argument_sorts, strict=True))]
        return constant, constant.prefix + constant.name, arguments

    def _allowed(self, context: _Context, part: str, kind: str, term: Name) -> None:
        allowed = _ALLOWED.get((context.law, part))
        if allowed is None or kind in allowed:
            return
        word = "abnormality atom" if kind == "ab" else _KIND_WORDS[kind]
        message = f"the {word} {term.name} cannot occur in the {_PART_WORDS[part]} of {_LAW_WORDS[context.law]}"
        if (context.law, part) in (("pf", "if"), ("rigid", "if")):
            note = ("the condition of a pf declaration mentions only rigid constants, so that it is true in all "
                    "states or in none" if context.law == "pf" else
                    "a law that causes a rigid constant mentions only rigid constants, so that its value is the "
                    "same at every step and in every state")
            raise AssumptionViolation(4, message, notes=[note], location=term.span.location() if term.span.line else None)
        notes = [_WHY[kind]]
        if context.law == "reward" and part == "if" and kind == "action":
            notes.append("the `if` part of a utility law is about the next state: write the action in the `after` part")
        if context.law == "static" and kind == "action":
            notes.append("a law that mentions an action is a dynamic law: `caused F after A`")
        raise _error(message, term.span, *notes)

    def _atom(self, literal: Literal, context: _Context, part: str, step: str) -> tuple[str | None, str | None]:
        """(atom text, comparison text): a literal is either a constant atom or a comparison."""
        term = literal.term
        symbols = self.symbols
        is_constant = isinstance(term, Name) and (term.name in symbols.constants or term.name in symbols.abnormalities)
        if not is_constant:
            if literal.value is None or literal.tilde:
                if isinstance(term, Name) and term.name not in symbols.variables and term.name not in symbols.object_names:
                    raise _error(f"undeclared constant {term.name!r}", term.span,
                                 *did_you_mean(term.name, [*symbols.constants, *symbols.abnormalities]),
                                 "declare it in `:- constants`" + _known(symbols.constants))
                raise _error(f"{_written(term)} is not a constant", getattr(term, "span", None),
                             "a law's atoms are c, ~c or c = v with c a constant")
            left = self._term(term, context, None, "a comparison")
            right = self._term(literal.value, context, None, "a comparison") if not isinstance(literal.value, Truth) else str(literal.value.value).lower()
            return None, f"{left} = {right}"
        constant, predicate, arguments = self._constant(term, context, part)
        if constant is None:  # an abnormality atom
            if literal.value is not None or literal.tilde:
                raise _error(f"the abnormality {_written(term)} is an atom without a value", literal.span)
            return self._format(predicate, arguments, None, step), None
        what = constant.name
        if literal.tilde or literal.value is None:
            if not constant.boolean:
                raise _error(f"{constant.describe()} is not Boolean: write {constant.name} = VALUE", literal.span,
                             self._objects_note(constant.sort))
            value = "f" if literal.tilde else "t"
        elif isinstance(literal.value, NotApplicable) and constant.kind == "observation":
            value = "na"
        else:
            value = self._term(literal.value, context, constant.sort, what)
        return self._format(predicate, arguments, value, None if constant.kind == "rigid" else step), None

    @staticmethod
    def _format(predicate: str, arguments: list[str], value: str | None, step: str | None) -> str:
        parts = [*arguments]
        if value is not None:
            parts.append(value)
        if step is not None:
            parts.append(step)
        return f"{predicate}({','.join(parts)})" if parts else predicate

    # --- formulas -----------------------------------------------------------------------

    def _dnf(self, formula: Formula, context: _Context, part: str, step: str, depth: int = 0) -> list[list[str]]:
        """Disjunctive normal form: a list of conjunctions of body literals.

        `depth` counts the negations above (1: `not`, 2: `not not`), pushed to the atoms
        by De Morgan's laws, which hold under the stable model semantics (logic of
        here-and-there).
        """
        if isinstance(formula, Truth):
            return [[]] if formula.value == (depth % 2 == 0) else []
        if isinstance(formula, Not):
            return self._dnf(formula.operand, context, part, step, 1 if depth != 1 else 2)
        if isinstance(formula, (And, Or)):
            conjunctive = isinstance(formula, And) == (depth != 1)
            parts = [self._dnf(f, context, part, step, depth) for f in formula.operands]
            if conjunctive:
                result: list[list[str]] = [[]]
                for alternatives in parts:
                    if len(result) * len(alternatives) > _DNF_LIMIT:
                        raise _error(f"this condition has more than {_DNF_LIMIT:,} alternatives when multiplied out "
                                     "(each becomes a rule)", getattr(formula, "span", None),
                                     "split the law, or name a sub-condition with a statically determined "
                                     "fluent (caused Helper if ...) and use it here")
                    result = [left + right for left in result for right in alternatives]
                return result
            return [c for alternatives in parts for c in alternatives]
        if isinstance(formula, Comparison):
            left = self._term(formula.left, context, None, "a comparison")
            right = self._term(formula.right, context, None, "a comparison")
            operator = _negated(formula.operator) if depth == 1 else formula.operator
            return [[f"{left} {operator} {right}"]]
        atom, comparison = self._atom(formula, context, part, step)
        if comparison is not None:
            return [[comparison if depth != 1 else comparison.replace(" = ", " != ")]]
        assert atom is not None
        return [[("not " if depth == 1 else "not not " if depth == 2 else "") + atom]]

    def _where(self, conditions: Sequence[Condition], context: _Context) -> list[str]:
        """The conditions as clingo comparisons; one that clingo cannot compute is evaluated
        here, where the conditions before it hold (as Python's `and`: `i < k, x == pos(i)`)."""
        return [self._tabulated(conditions[:j + 1], context) if _computed_here(c, self.symbols)
                else self._comparison(c, context) for j, c in enumerate(conditions)]

    def _comparison(self, condition: Condition, context: _Context) -> str:
        """A `where` comparison; a non-integer constant against an integer expression is
        rewritten exactly (n > 3/2 is n > 1), since clingo compares integers only."""
        operator = "=" if condition.operator == "==" else condition.operator
        left, right = condition.left, condition.right
        sides = [(left, _mentions_variables(left, self.symbols)), (right, _mentions_variables(right, self.symbols))]
        constant_side = 1 if sides[0][1] else 0
        constant = (left, right)[constant_side]
        is_object = (isinstance(constant, Reference) and constant.name in self.symbols.object_names
                     and constant.name not in self.symbols.parameters)
        if sides[0][1] != sides[1][1] and not is_object:
            value = _evaluate(constant, self.symbols)
            if value.denominator != 1:
                variable_text = self._expression((left, right)[1 - constant_side], context)
                if constant_side == 0:  # q OP x  is  x OP' q
                    operator = {"<": ">", "<=": ">=", ">": "<", ">=": "<="}.get(operator, operator)
                floor = value.numerator // value.denominator
                if operator in (">", ">="):
                    return f"{variable_text} > {floor}"
                if operator in ("<", "<="):
                    return f"{variable_text} <= {floor}"
                return "0 = 0" if operator == "!=" else "0 != 0"
        return f"{self._expression(left, context)} {operator} {self._expression(right, context)}"

    def _tabulated(self, conditions: Sequence[Condition], context: _Context) -> str:
        """The last condition, with variables that clingo cannot compute (a function, a
        table, a power): the translator evaluates it for every binding of the variables of
        the conditions up to it where the earlier ones hold, and gives clingo the bindings
        where it holds too, as facts."""
        symbols = self.symbols
        condition = conditions[-1]
        names = _unique([n for c in conditions for n in _referenced(c, symbols)])
        for name in names:
            context.variables.setdefault(name, symbols.variables[name])
        domains = [["t", "f"] if symbols.variables[n] == BOOLEAN else symbols.sorts.get(symbols.variables[n], [])
                   for n in names]
        size = math.prod(len(d) for d in domains)
        if size > _WHERE_LIMIT:
            raise _error(f"this condition would be evaluated for {size:,} bindings of {', '.join(names)}, more than "
                         f"{_WHERE_LIMIT:,}", condition.span,
                         "conditions with functions or tables are evaluated by the translator for every binding "
                         "of their variables; split the condition, or give clingo the integer arithmetic")
        key = (", ".join(format_condition(c) for c in conditions), tuple(names))
        predicate = self.where_tables.get(key)
        if predicate is None:
            predicate = f"{WHERE_PREDICATE}{len(self.where_tables)}"
            self.where_tables[key] = predicate
            self.where_facts.append((f"#defined {predicate}/{len(names)}.", None))
            for values in itertools.product(*domains):
                binding = dict(zip(names, values, strict=True))
                if all(_holds(c, symbols, binding) for c in conditions):
                    self.where_facts.append((f"{predicate}({','.join(_value_text(v) for v in values)}).", condition.span))
        return f"{predicate}({','.join(f'{_USER}{n}' for n in names)})"

    def _expression(self, expression: Expression, context: _Context) -> str:
        """Clingo text of an arithmetic expression (exact value if it has no variables)."""
        if isinstance(expression, Reference) and expression.name in self.symbols.object_names \
                and expression.name not in self.symbols.parameters:
            return self.symbols.object_names[expression.name]
        if not _mentions_variables(expression, self.symbols):
            value = _evaluate(expression, self.symbols)
            return _format_number(value)
        if isinstance(expression, Reference):
            if expression.name in self.symbols.variables:
                context.variables.setdefault(expression.name, self.symbols.variables[expression.name])
                return f"{_USER}{expression.name}"
            return self._term(Name(expression.name, (), expression.span), context, None, "an expression")
        if isinstance(expression, Minus):
            return f"-({self._expression(expression.operand, context)})"
        if isinstance(expression, Arithmetic):
            for operand in (expression.left, expression.right):
                if not _mentions_variables(operand, self.symbols) and _evaluate(operand, self.symbols).denominator != 1:
                    raise _error(f"{_format_number(_evaluate(operand, self.symbols)).strip(chr(34))} is not an integer, "
                                 "and arithmetic with variables is integer arithmetic", getattr(operand, "span", expression.span),
                                 "use integer parameters where variables are involved (scale the values, "
                                 "e.g. prices in cents)")
            if expression.operator == "/":
                raise _error("a division whose operands depend on variables would be rounded to an integer",
                             expression.span, "divide constants only (numbers, parameters, size(SORT)), "
                             "or use a variable that ranges over the exact values")
            return f"({self._expression(expression.left, context)} {expression.operator} {self._expression(expression.right, context)})"
        raise _error("this expression cannot depend on variables", getattr(expression, "span", None))

    def _sort_atoms(self, context: _Context) -> list[str]:
        return [f"pbcp_sort_{sort}({_USER}{name})" for name, sort in context.variables.items()]

    # --- laws --------------------------------------------------------------------------

    def translate(self) -> Translation:
        self._check_not_empty()
        for program in self.programs:
            for statement in program.statements:
                if isinstance(statement, Law):
                    self._law(statement)
        self._check_abnormalities()
        self._check_values_given()
        preamble, init_preamble = self._preamble()
        paths = ", ".join(p.path for p in self.programs)
        lines: list[tuple[str, Span | None]] = [(f"% generated by pbcp-dd from {paths}", None), ("", None)]
        lines += preamble
        if self.where_facts:
            lines += [("", None), ("% --- the bindings of where conditions with functions or tables", None)]
            lines += self.where_facts
        lines += [("", None), ("% --- the causal laws", None)]
        lines += self.base
        if self.init or init_preamble:
            lines += [("", None), ("#program init.", None)]
            lines += init_preamble
            lines += self.init
        text = "\n".join(line for line, _ in lines) + "\n"
        spans = {number: span for number, (_, span) in enumerate(lines, start=1) if span is not None}
        check = [line for line, _ in lines if line.startswith(("#defined", "#program")) or _rigid_part(line)]
        return Translation(text, spans, tuple(p.path for p in self.programs), tuple(self.declarations),
                           self._pf_instances(), "\n".join(check) + "\n")

    def _check_not_empty(self) -> None:
        """A description without constants and laws would be a POMDP of one state: refuse it."""
        if self.symbols.constants or any(isinstance(s, Law) for p in self.programs for s in p.statements):
            return
        paths = [p.path for p in self.programs]
        what = "the description" if len(paths) == 1 else f"the description ({', '.join(paths)})"
        raise _error(f"{what} declares no constant and states no law, so there is nothing to compile",
                     Span(paths[0], 1, 1, 1, 1),
                     "a pBC+ description declares its constants (`:- constants Pos :: inertialFluent(door).`) "
                     "and states laws about them (`caused ...`, `observed ...`, `reward ...`), "
                     "each ending with `.`; comments start with %")

    def _pf_instances(self) -> tuple[tuple[str, str, str, bool], ...]:
        instances = []
        for constant in self.symbols.constants.values():
            if constant.kind not in ("pf", "initpf"):
                continue
            domains = [self.symbols.domain(ConstantInfo("", "regular", (), sort, False, constant.span))
                       for sort in constant.argument_sorts]
            for values in itertools.product(*domains):
                texts = [_value_text(v) for v in values]
                shown = [_shown(v, self.symbols) for v in values]
                name = constant.name + (f"({', '.join(shown)})" if shown else "")
                instances.append((constant.prefix + constant.name, name, _tuple(texts), constant.kind == "initpf"))
        return tuple(instances)

    def _emit(self, rules: Sequence[_Rule], span: Span) -> None:
        comment = f"% {span.path}:{span.line}: {self._source_line(span)}" if span.line else None
        commented: set[bool] = set()
        for rule in rules:
            target = self.init if rule.init else self.base
            if comment and rule.init not in commented:
                target.append((comment, None))
                commented.add(rule.init)
            target.append((rule.text(), span))

    def _source_line(self, span: Span) -> str:
        """The first line of a law as written, shortened for a comment."""
        text = self.sources.get(span.path, "").splitlines()
        if not 0 < span.line <= len(text):
            return ""
        line = text[span.line - 1][span.column - 1:].strip()
        return line if len(line) <= 100 else line[:97] + "..."

    def _record_abnormality_cause(self, law: Law, choice: bool) -> None:
        """Remember what an abnormality atom depends on (Assumption 4 for pf `unless`)."""
        kinds: set[str] = set()
        abnormalities: set[str] = set()
        for formula in (law.if_, law.after):
            if formula is not None:
                for name in _constant_names(formula):
                    if name in self.symbols.constants:
                        kinds.add(self.symbols.constants[name].kind)
                    elif name in self.symbols.abnormalities:
                        abnormalities.add(name)
        for term in law.unless:
            if isinstance(term, Name):
                abnormalities.add(term.name)
        for item in law.head:
            literal = item.literal if isinstance(item, Choice) else item
            if isinstance(literal, Literal) and isinstance(literal.term, Name) and literal.term.name in self.symbols.abnormalities:
                reason = None
                if choice or isinstance(item, Choice):
                    reason = "a choice (default)"
                elif law.after is not None:
                    reason = "a dynamic law"
                elif kinds - {"rigid"}:
                    kind = sorted(kinds - {"rigid"})[0]
                    reason = f"a law that mentions a {_KIND_WORDS[kind]}"
                self.ab_causes.setdefault(literal.term.name, []).append((law.span, reason, abnormalities))

    def _check_abnormalities(self) -> None:
        """An abnormality in the `unless` part of a pf declaration must be rigid (Assumption 4)."""
        varying: dict[str, tuple[Span, str]] = {}
        changed = True
        while changed:
            changed = False
            for name, causes in self.ab_causes.items():
                if name in varying:
                    continue
                for span, reason, depends in causes:
                    inherited = next((d for d in sorted(depends) if d in varying), None)
                    if reason is None and inherited is not None:
                        reason = f"a law that depends on the abnormality {inherited}"
                    if reason is not None:
                        varying[name] = (span, reason)
                        changed = True
                        break
        for name, span in self.pf_unless:
            if name in varying:
                cause_span, reason = varying[name]
                raise AssumptionViolation(
                    4, f"the pf declaration depends on the abnormality {name}, which is not rigid",
                    notes=[f"{name} is caused at {cause_span.location()} by {reason}",
                           "a pf declaration may depend only on rigid constants, so that its distribution "
                           "is the same in every state"],
                    location=span.location())

    def _law(self, law: Law) -> None:
        handler = getattr(self, f"_law_{law.kind}")
        rules = handler(law)
        self._emit(rules, law.span)
        heads: list[Term] = list(law.constants) if law.kind in ("inertial", "exogenous") else []
        for item in law.head:
            if isinstance(item, Distribution):
                heads.append(item.constant)
            elif isinstance(item, Choice):
                heads.append(item.literal.term)
            elif isinstance(item, Literal):
                heads.append(item.term)
        self.caused.update(t.name for t in heads if isinstance(t, Name))

    def _check_values_given(self) -> None:
        """Constants without a default value need some law that gives them one."""
        for constant in self.symbols.constants.values():
            if constant.name in self.caused:
                continue
            kind = constant.kind
            if kind == "pf" or kind == "initpf":
                raise _error(f"the {_KIND_WORDS[kind]} {constant.name} has no declaration", constant.span,
                             f"give its distribution: `caused {constant.name} = {{v1: p1, ..., vn: pn}}.`")
            if kind == "sd" or (kind == "rigid" and not constant.boolean) or (kind == "regular" and not constant.inertial):
                raise _error(f"the {_KIND_WORDS[kind]} {constant.name} has no law that gives it a value",
                             constant.span,
                             f"add a law such as `caused {constant.name} = v if ...` or `default {constant.name} = v`"
                             + ("" if kind != "regular" else ", or declare it as an inertialFluent"))

    def _law_caused(self, law: Law) -> list[_Rule]:
        distributions = [h for h in law.head if isinstance(h, Distribution)]
        if distributions:
            if len(law.head) != 1:
                raise _error("a pf declaration has a single head c = {v1: p1, ...}", law.span)
            return self._declaration(law, distributions[0])
        dynamic = law.after is not None
        self._record_abnormality_cause(law, choice=False)
        constraint = all(isinstance(item, Truth) and not item.value for item in law.head)
        kind = "dynamic" if dynamic else "constraint" if constraint else "static"
        if not dynamic and any(self._is_rigid(item) for item in law.head):
            kind = "rigid"
            if law.unless:
                raise _error("a law that causes a rigid constant cannot have an `unless` part", law.span,
                             "abnormality atoms depend on the time step; rigid constants do not")
        context = _Context(kind, law.span)
        head_step, body_step = ("X_I+1", "X_I") if dynamic else ("X_I", "X_I")
        bodies = self._bodies(law, context, head_step, body_step)
        rules = []
        for item in law.head:
            if isinstance(item, Truth):
                if item.value:
                    raise _error("`caused true` says nothing", item.span, "write the atom the law causes")
                head = None
            elif isinstance(item, Choice):
                atom, comparison = self._atom(item.literal, context, "head", head_step)
                if comparison is not None:
                    raise _error("a choice {c = v} needs a constant", item.span)
                head = "{" + str(atom) + "}"
            else:
                assert isinstance(item, Literal)
                atom, comparison = self._atom(item, context, "head", head_step)
                if comparison is not None:
                    raise _error("the head of a law is a constant atom, `false` or a choice", item.span)
                head = atom
            rules.extend(self._rules(head, bodies, context, law, "pbcp_astep(X_I)" if dynamic else "pbcp_step(X_I)"))
        return rules

    def _is_rigid(self, item: HeadItem) -> bool:
        literal = item.literal if isinstance(item, Choice) else item
        if not isinstance(literal, Literal) or not isinstance(literal.term, Name):
            return False
        constant = self.symbols.constants.get(literal.term.name)
        return constant is not None and constant.kind == "rigid"

    def _bodies(self, law: Law, context: _Context, if_step: str, after_step: str) -> list[list[str]]:
        bodies: list[list[str]] = [[]]
        if law.if_ is not None:
            bodies = self._dnf(law.if_, context, "if", if_step)
        if law.after is not None:
            after = self._dnf(law.after, context, "after", after_step)
            bodies = [left + right for left in bodies for right in after]
        unless = [f"not {self._unless(term, context, if_step)}" for term in law.unless]
        where = self._where(law.where, context)
        return [[*body, *unless, *where] for body in bodies]

    def _unless(self, term: Term, context: _Context, step: str) -> str:
        assert isinstance(term, Name)
        arguments = [self._term(a, context, None, f"an argument of {term.name}") for a in term.arguments]
        return self._format(f"pbcp_ab_{term.name}", arguments, None, step)

    def _rules(self, head: str | None, bodies: list[list[str]], context: _Context, law: Law, step: str,
               *, init: bool = False, weight: str | None = None) -> list[_Rule]:
        uses_step = (head is not None and "X_I" in head) or any("X_I" in item for body in bodies for item in body)
        # a dynamic law holds for each step i < m even when it mentions nothing of step i
        # (`nonexecutable true`): without its guard it would also constrain D0
        dynamic = step.startswith("pbcp_astep")
        guards = ([step] if step and (uses_step or dynamic) else []) + self._sort_atoms(context)
        return [_Rule(head, [*guards, *body], weight, init) for body in bodies]

    def _law_inertial(self, law: Law) -> list[_Rule]:
        rules = []
        for term in law.constants:
            context = _Context("dynamic", law.span)
            constant, predicate, arguments = self._constant(term, context, "head")
            if constant is None or constant.kind != "regular":
                raise _error(f"`inertial` takes regular fluents; {term.name} is {'an abnormality' if constant is None else 'a ' + _KIND_WORDS[constant.kind]}",  # type: ignore[union-attr]
                             law.span, "inertial c says that c keeps its value unless a law changes it")
            value_sort = constant.sort
            now = self._format(predicate, arguments, "X_V", "X_I")
            nxt = self._format(predicate, arguments, "X_V", "X_I+1")
            guards = ["pbcp_astep(X_I)", *self._sort_atoms(context), f"pbcp_sort_{value_sort}(X_V)", *self._where(law.where, context)]
            rules.append(_Rule("{" + nxt + "}", [now, *guards[1:], guards[0]]))
        return rules

    def _law_exogenous(self, law: Law) -> list[_Rule]:
        rules = []
        for term in law.constants:
            context = _Context("static", law.span)
            if not isinstance(term, Name) or term.name not in self.symbols.constants:
                raise _error("`exogenous` takes actions or fluents", getattr(term, "span", None))
            constant = self.symbols.constants[term.name]
            if constant.kind == "action":
                self._constant(term, _Context("dynamic", law.span), "after")
                continue  # actions are exogenous already
            if constant.kind not in ("regular", "sd"):
                raise _error(f"`exogenous` takes actions or fluents, not the {_KIND_WORDS[constant.kind]} {constant.name}", law.span)
            _, predicate, arguments = self._constant(term, context, "head")
            atom = self._format(predicate, arguments, "X_V", "X_I")
            rules.append(_Rule("{" + atom + "}", ["pbcp_step(X_I)", *self._sort_atoms(context),
                                                  f"pbcp_sort_{constant.sort}(X_V)", *self._where(law.where, context)]))
        return rules

    def _law_default(self, law: Law) -> list[_Rule]:
        (literal,) = law.head
        assert isinstance(literal, Literal)
        return self._law_caused(Law("caused", (Choice(literal, literal.span),), law.if_, law.after, law.unless,
                                    law.where, span=law.span))

    def _law_nonexecutable(self, law: Law) -> list[_Rule]:
        context = _Context("nonexecutable", law.span)
        assert law.formula is not None
        bodies = self._dnf(law.formula, context, "formula", "X_I")
        if law.if_ is not None:
            condition = self._dnf(law.if_, context, "if", "X_I")
            bodies = [left + right for left in bodies for right in condition]
        unless = [f"not {self._unless(term, context, 'X_I')}" for term in law.unless]
        bodies = [[*b, *unless, *self._where(law.where, context)] for b in bodies]
        return self._rules(None, bodies, context, law, "pbcp_astep(X_I)")

    def _law_initially(self, law: Law) -> list[_Rule]:
        context = _Context("initially", law.span)
        (literal,) = law.head
        assert isinstance(literal, Literal)
        atom, comparison = self._atom(literal, context, "head", "0")
        if comparison is not None:
            raise _error("`initially` takes a fluent atom", literal.span)
        bodies = self._dnf(law.if_, context, "if", "0") if law.if_ is not None else [[]]
        where = self._where(law.where, context)
        return [_Rule(None, [f"not {atom}", *self._sort_atoms(context), *body, *where], None, True) for body in bodies]

    def _law_observed(self, law: Law) -> list[_Rule]:
        context = _Context("observed", law.span)
        (literal,) = law.head
        assert isinstance(literal, Literal)
        atom, comparison = self._atom(literal, context, "head", "X_I+1")
        if comparison is not None:
            raise _error("`observed` takes an observation atom", literal.span)
        bodies = self._bodies(law, context, "X_I+1", "X_I")
        return self._rules(atom, bodies, context, law, "pbcp_astep(X_I)")

    def _law_reward(self, law: Law) -> list[_Rule]:
        context = _Context("reward", law.span)
        bodies = self._bodies(law, context, "X_I+1", "X_I")
        assert law.value is not None
        value = self._expression(law.value, context)
        for name in _variables_in(law.value, self.symbols):
            sort = self.symbols.variables[name]
            objects = self.symbols.sorts.get(sort, []) if sort != BOOLEAN else ["t", "f"]
            if any(not isinstance(o, Fraction) for o in objects):
                raise _error(f"the reward depends on the variable {name}, which ranges over {sort}, "
                             "a sort that is not all numbers", getattr(law.value, "span", law.span),
                             "a reward is a number: use a variable over a numeric sort, or a parameter")
        identifier = next(self.utility_ids)
        names = tuple(f"{_USER}{name}" for name in context.variables)
        head = f"utility({value}, X_I+1, {identifier}, ({','.join(names)}{',' if len(names) == 1 else ''}))"
        return [_Rule(head, ["pbcp_astep(X_I)", *self._sort_atoms(context), *body]) for body in bodies]

    def _action_atoms(self, law: Law, written: str) -> list[tuple[str, list[str]]]:
        """Every action constant as the atom `i:a = t` (arguments Y0, Y1, ...) with the sort
        atoms of its arguments; a located error if the description has no actions."""
        atoms = []
        for constant in self.symbols.constants.values():
            if constant.kind != "action":
                continue
            variables = [f"Y{i}" for i in range(len(constant.argument_sorts))]
            atom = self._format(constant.prefix + constant.name, variables, "t", "X_I")
            atoms.append((atom, [f"pbcp_sort_{s}({v})" for s, v in zip(constant.argument_sorts, variables, strict=True)]))
        if not atoms:
            raise _error(f"`{written}` needs actions", law.span,
                         "declare them in `:- constants`, e.g. `Listen, Open(door) :: exogenousAction`")
        return atoms

    def _at_most_one_action(self, law: Law, written: str) -> _Rule:
        """⊥ ← two actions at step i (i < m)."""
        elements = [atom + (" : " + ", ".join(conditions) if conditions else "")
                    for atom, conditions in self._action_atoms(law, written)]
        return _Rule(None, ["pbcp_astep(X_I)", "2 { " + "; ".join(elements) + " }"])

    def _at_least_one_action_rules(self, law: Law, written: str) -> list[_Rule]:
        """pbcp_some_action(i) ← i:a = t for every action a, and ⊥ ← not pbcp_some_action(i)
        (i < m): some action happens at every step."""
        some = f"{SOME_ACTION_PREDICATE}(X_I)"
        rules = [_Rule(some, ["pbcp_astep(X_I)", *conditions, atom]) for atom, conditions in self._action_atoms(law, written)]
        rules.append(_Rule(None, ["pbcp_astep(X_I)", f"not {some}"]))
        return rules

    def _law_noconcurrency(self, law: Law) -> list[_Rule]:
        return [self._at_most_one_action(law, "noconcurrency")]

    def _law_exactly_one_action(self, law: Law) -> list[_Rule]:
        # with `noconcurrency.` too the at-most-one constraint appears twice (once per law,
        # each located at its own law): a hard rule twice is the same hard rule
        return [*self._at_least_one_action_rules(law, "exactly one action"),
                self._at_most_one_action(law, "exactly one action")]

    def _law_at_least_one_action(self, law: Law) -> list[_Rule]:
        return self._at_least_one_action_rules(law, "at least one action")

    # --- pf and initpf declarations -------------------------------------------------------------

    def _declaration(self, law: Law, distribution: Distribution) -> list[_Rule]:
        if law.after is not None:
            raise _error("a pf declaration has no `after` part", law.span)
        term = distribution.constant
        if not isinstance(term, Name) or term.name not in self.symbols.constants:
            raise _error("a distribution c = {...} needs a pf or initpf constant", getattr(term, "span", None))
        constant = self.symbols.constants[term.name]
        if constant.kind not in ("pf", "initpf"):
            raise _error(f"only pf and initpf constants have distributions; {constant.name} is a {_KIND_WORDS[constant.kind]}",
                         distribution.span, "declare it as pf(SORT) or initpf(SORT)")
        init = constant.kind == "initpf"
        context = _Context("pf", law.span)
        step = "0" if init else "X_I"
        _, predicate, arguments = self._constant(term, context, "head")
        condition_bodies = self._dnf(law.if_, context, "if", step) if law.if_ is not None else [[]]
        unless = [f"not {self._unless(t, context, step)}" for t in law.unless]
        self.pf_unless += [(t.name, law.span) for t in law.unless if isinstance(t, Name)]
        where = self._where(law.where, context)
        by_binding = self._check_distribution(constant, term, distribution, law)
        # one atom says that the declaration applies to an instance: a disjunctive condition
        # or several bindings of its variables must not repeat the weights
        identifier = len(self.declarations)
        self.declarations.append((law.span, constant.name))
        others = [f"{_USER}{name}" for name in context.variables if f"{_USER}{name}" not in arguments]
        applies = (f"{DECLARATION_PREDICATE}({identifier}, {predicate}, {_tuple(arguments)}, "
                   f"{_tuple(others)}, {step})")
        guards = ([] if init else ["pbcp_astep(X_I)"]) + self._sort_atoms(context)
        # an argument built from variables, P(o(dx, dy)), applies only where it is an object
        guards += [f"pbcp_sort_{sort}({text})" for a, sort, text in zip(term.arguments, constant.argument_sorts, arguments,
                                                                          strict=True)
                   if isinstance(a, Name) and a.arguments and _term_variables(a, self.symbols)]
        rules = [_Rule(applies, [*guards, *body, *unless, *where], None, init) for body in condition_bodies]
        for index, entry in enumerate(distribution.entries):
            entry_context = _Context("pf", law.span, dict(context.variables))
            value = self._term(entry.value, entry_context, constant.sort, constant.name)
            atom = self._format(predicate, arguments, value, step)
            entry_where = self._where(entry.where, entry_context)
            new_sorts = [a for a in self._sort_atoms(entry_context) if a not in self._sort_atoms(context)]
            names = _unique(_variables_in(entry.probability, self.symbols))
            if not names:
                probability = _evaluate(entry.probability, self.symbols)
                rules.append(_Rule(atom, [applies, *new_sorts, *entry_where],
                                   f"@log({probability.numerator}/{probability.denominator})", init))
                continue
            # a probability that depends on variables: one weighted rule per binding of them
            for values, probability in by_binding[index].items():
                equalities = [f"{_USER}{n} = {_value_text(v)}" for n, v in zip(names, values, strict=True)]
                rules.append(_Rule(atom, [applies, *new_sorts, *entry_where, *equalities],
                                   f"@log({probability.numerator}/{probability.denominator})", init))
        return rules

    def _check_distribution(self, constant: ConstantInfo, term: Name, distribution: Distribution,
                            law: Law) -> list[dict[tuple[Value, ...], Fraction]]:
        """Ground the declaration over the sorts: each instance a distribution on the domain.
        Returns, for each entry, its probability for each binding of the variables it mentions."""
        symbols = self.symbols
        by_binding: list[dict[tuple[Value, ...], Fraction]] = [{} for _ in distribution.entries]
        probability_variables = [_unique(_variables_in(e.probability, symbols)) for e in distribution.entries]
        law_variables = _unique(_term_variables(term, symbols))
        for condition in law.where:
            law_variables += [n for n in _referenced(condition, symbols) if n not in law_variables]
        domains = [symbols.sorts.get(symbols.variables[v], ["t", "f"]) if symbols.variables[v] != BOOLEAN else ["t", "f"]
                   for v in law_variables]
        domain = symbols.domain(constant)
        for combination in itertools.product(*domains):
            binding: dict[str, Value] = dict(zip(law_variables, combination, strict=True))
            if not all(_holds(c, symbols, binding) for c in law.where):
                continue
            if not all(_ground_value(a, symbols, binding) in symbols.sorts.get(sort, ())
                       for a, sort in zip(term.arguments, constant.argument_sorts, strict=False)
                       if isinstance(a, Name) and a.arguments):
                continue  # c(f(x)) with f(x) no object of c's argument sort: no instance
            mass: dict[Value, Fraction] = {}
            for index, entry in enumerate(distribution.entries):
                free = [n for n in _term_variables(entry.value, symbols) if n not in binding]
                for condition in entry.where:
                    free += [n for n in _referenced(condition, symbols) if n not in binding and n not in free]
                free_domains = [symbols.sorts.get(symbols.variables[v], []) if symbols.variables[v] != BOOLEAN else ["t", "f"]
                                for v in free]
                for values in itertools.product(*free_domains):
                    local = {**binding, **dict(zip(free, values, strict=True))}
                    if not all(_holds(c, symbols, local) for c in entry.where):
                        continue
                    value = _ground_value(entry.value, symbols, local)
                    unbound = [n for n in probability_variables[index] if n not in local]
                    if unbound:
                        raise _error(f"the probability depends on the variable {unbound[0]}, which neither the "
                                     "constant's arguments nor a where condition bind",
                                     _reference_span(entry.probability, unbound[0]) or entry.span,
                                     f"use {unbound[0]} in the arguments of {constant.name} or in a where condition")
                    probability = _evaluate(entry.probability, symbols, local)
                    by_binding[index][tuple(local[n] for n in probability_variables[index])] = probability
                    instance = _instance(constant, term, binding, symbols)
                    if value not in domain:
                        raise _error(f"{_shown(value, symbols)} is not a value of {instance}", entry.span, self._objects_note(constant.sort))
                    if value in mass:
                        raise _error(f"the distribution of {instance} gives {_shown(value, symbols)} two probabilities",
                                     entry.span, "each value appears once in c = {v1: p1, ..., vn: pn}")
                    if not 0 < probability < 1:
                        raise _error(f"the probability {probability} of {instance} = {_shown(value, symbols)} is not in (0, 1)",
                                     entry.span, "a value with probability 0 or 1 does not need a pf constant")
                    mass[value] = probability
            instance = _instance(constant, term, binding, symbols)
            missing = [v for v in domain if v not in mass]
            if missing:
                raise _error(f"the distribution of {instance} gives no probability to {', '.join(_shown(v, symbols) for v in missing)}",
                             distribution.span, "the values of a pf declaration are exactly the values of its constant")
            total = sum(mass.values())
            if abs(float(total) - 1.0) > 1e-9:
                raise _error(f"the probabilities of {instance} sum to {total} ({float(total):.12g}), not 1",
                             distribution.span, "pbcp-dd never renormalizes a distribution")
            if total != 1:
                span = distribution.span
                where = f"{span.location()}: " if span is not None and span.line else ""
                warnings.warn(PbcpWarning(
                    f"{where}the probabilities of {instance} sum to {float(total):.12g}, not exactly 1 (within "
                    "1e-9, taken as rounding); LPMLN normalizes them; write fractions such as 1/3 to be exact"),
                    stacklevel=2)
        return by_binding

    # --- implicit rules ----------------------------------------------------------------

    def _preamble(self) -> tuple[list[tuple[str, Span | None]], list[tuple[str, Span | None]]]:
        """The implicit rules (steps, sorts, choices, uniqueness and existence of values),
        each paired with the declaration it comes from; the second list goes to D_init."""
        symbols = self.symbols
        lines: list[tuple[str, Span | None]] = [
            ("% --- time steps, sorts and the implicit rules of every constant", None),
            ("pbcp_step(0..m).", None), ("pbcp_astep(0..m-1).", None), ("pbcp_sort_boolean(t; f).", None)]
        for name, sorts in symbols.abnormalities.items():
            lines.append((f"#defined pbcp_ab_{name}/{len(sorts) + 1}.", None))
        # the front end has checked every name, so clingo's "atom does not occur in any rule
        # head" could only be about an implicit rule (a Boolean rigid constant no law makes true)
        for constant in symbols.constants.values():
            if constant.kind == "initpf":
                continue  # D_init only
            arity = len(constant.argument_sorts) + (1 if constant.kind == "rigid" else 2)
            lines.append((f"#defined {constant.prefix}{constant.name}/{arity}.", None))
        for sort, objects in symbols.sorts.items():
            if objects:
                lines.append((f"pbcp_sort_{sort}({'; '.join(_value_text(o) for o in objects)}).",
                              symbols.sort_spans.get(sort)))
        init_lines: list[tuple[str, Span | None]] = []
        for constant in symbols.constants.values():
            emitted: list[str] = []
            init_emitted: list[str] = []
            arguments = [f"A{i}" for i in range(len(constant.argument_sorts))]
            guards = [f"pbcp_sort_{s}(A{i})" for i, s in enumerate(constant.argument_sorts)]
            predicate = constant.prefix + constant.name
            sort = constant.sort

            def atom(value: str, step: str | None, predicate: str = predicate, arguments: list[str] = arguments) -> str:
                return self._format(predicate, arguments, value, step)

            def unique(step: str | None, steps: str | None, values: int = len(symbols.sorts.get(sort, ()))) -> list[str]:
                """The body of "two values at once": a rule per pair of values, ``c(V1), c(V2),
                V1 != V2`` (the shape the explanations of a violation read), or, past
                PAIRWISE_UP_TO values, one count, linear in the values when grounded where the
                pairs are quadratic (half a million rules for a 1,000-cell fluent)."""
                if values <= PAIRWISE_UP_TO:
                    return [atom("V1", step), atom("V2", step), "V1 != V2"]
                return [*([steps] if steps else []), f"#count {{ V : {atom('V', step)} }} >= 2"]

            def rule(head: str | None, body: list[str], guards: list[str] = guards) -> str:
                body = [*guards, *body]
                if head is None:
                    return f":- {', '.join(body)}."
                return f"{head} :- {', '.join(body)}." if body else f"{head}."

            kind = constant.kind
            emitted.append(f"% {constant.describe()}")
            if kind == "regular":
                emitted.append(rule("{" + atom("V", "0") + "}", [f"pbcp_sort_{sort}(V)"]))
                if constant.inertial:
                    emitted.append(rule("{" + atom("V", "I+1") + "}", [atom("V", "I"), "pbcp_astep(I)"]))
            if kind in ("regular", "sd", "observation"):
                emitted.append(rule(None, unique("I", "pbcp_step(I)")))
                values = f"{atom('V', 'I')} : pbcp_sort_{sort}(V)"
                if kind == "observation":
                    values = f"{atom('na', 'I')}; not {atom('V', 'I')} : pbcp_sort_{sort}(V)"
                    emitted.append(rule(None, ["pbcp_step(I)", "not " + values]))
                    emitted.append(rule("{" + atom("V", "0") + "}", [f"pbcp_sort_{sort}(V)"]))
                    emitted.append(rule("{" + atom("na", "I") + "}", ["pbcp_step(I)"]))
                else:
                    emitted.append(rule(None, ["pbcp_step(I)", "not " + values]))
            if kind == "action":
                emitted.append(rule("{" + atom("t", "I") + "; " + atom("f", "I") + "}", ["pbcp_astep(I)"]))
                emitted.append(rule(None, [atom("t", "I"), atom("f", "I")]))
                emitted.append(rule(None, ["pbcp_astep(I)", "not " + atom("t", "I"), "not " + atom("f", "I")]))
            if kind == "pf":
                emitted.append(rule(None, unique("I", "pbcp_astep(I)")))
                emitted.append(rule(None, ["pbcp_astep(I)", f"not {atom('V', 'I')} : pbcp_sort_{sort}(V)"]))
            if kind == "rigid":
                emitted.append(rule(None, unique(None, None)))
                emitted.append(rule(None, [f"not {atom('V', None)} : pbcp_sort_{sort}(V)"]))
                if constant.boolean:
                    emitted.append(rule(atom("f", None), [f"not {atom('t', None)}"]))
            if kind == "initpf":
                init_emitted.append(f"% {constant.describe()}")
                init_emitted.append(rule(None, unique("0", None)))
                init_emitted.append(rule(None, [f"not {atom('V', '0')} : pbcp_sort_{sort}(V)"]))
            if len(emitted) > 1:
                lines += [(line, None if line.startswith("%") else constant.span) for line in emitted]
            init_lines += [(line, None if line.startswith("%") else constant.span) for line in init_emitted]
        return lines, init_lines


def _constant_names(formula: Formula) -> Iterator[str]:
    """The names used as atoms in a formula (constants and abnormalities)."""
    if isinstance(formula, Literal):
        if isinstance(formula.term, Name):
            yield formula.term.name
    elif isinstance(formula, Not):
        yield from _constant_names(formula.operand)
    elif isinstance(formula, (And, Or)):
        for operand in formula.operands:
            yield from _constant_names(operand)


_RIGID_PART = ("rigid_", "pbcp_ab_", DECLARATION_PREDICATE, WHERE_PREDICATE, "pbcp_sort_", "pbcp_step", "pbcp_astep")
_PREDICATE = re.compile(r"(?<![\w'])([a-z_][A-Za-z0-9_']*)\s*\(")


def _rigid_part(line: str) -> bool:
    """Whether a generated rule belongs to the part that decides the pf declarations: its
    head is one of those atoms, or it is a constraint on rigid constants only."""
    if not line or line.startswith("%"):
        return False
    head, _, body = line.partition(":-")
    head = head.strip()
    if head.startswith("@log") or "utility(" in head:
        return False
    if head:
        match = _PREDICATE.search(head.strip("{} ")) or re.match(r"([a-z_][A-Za-z0-9_']*)", head.strip("{} "))
        return match is not None and match.group(1).startswith(_RIGID_PART)
    predicates = _PREDICATE.findall(body)
    return bool(predicates) and all(p.startswith(_RIGID_PART) for p in predicates) and \
        any(p.startswith("rigid_") for p in predicates)


def _tuple(items: Sequence[str]) -> str:
    """A clingo tuple term (`()`, `(a,)`, `(a,b)`)."""
    return f"({','.join(items)}{',' if len(items) == 1 else ''})"


def _negated(operator: str) -> str:
    return {"=": "!=", "==": "!=", "!=": "=", "<": ">=", "<=": ">", ">": "<=", ">=": "<"}[operator]


def _written(term: Term) -> str:
    if isinstance(term, Name):
        return term.name if not term.arguments else f"{term.name}({', '.join(_written(a) for a in term.arguments)})"
    if isinstance(term, Number):
        return str(term.value)
    return "NA"


def _variables_in(expression: Expression, symbols: Symbols) -> list[str]:
    """The description's variables an expression mentions."""
    if isinstance(expression, Reference):
        return [expression.name] if expression.name in symbols.variables else []
    if isinstance(expression, Minus):
        return _variables_in(expression.operand, symbols)
    if isinstance(expression, Arithmetic):
        return _variables_in(expression.left, symbols) + _variables_in(expression.right, symbols)
    if isinstance(expression, Call) and expression.name != "size":
        return [n for a in expression.arguments for n in _variables_in(a, symbols)]
    return []


def _mentions_variables(expression: Expression, symbols: Symbols) -> bool:
    if isinstance(expression, Reference):
        return expression.name in symbols.variables
    if isinstance(expression, Minus):
        return _mentions_variables(expression.operand, symbols)
    if isinstance(expression, Arithmetic):
        return _mentions_variables(expression.left, symbols) or _mentions_variables(expression.right, symbols)
    if isinstance(expression, Call):
        return any(_mentions_variables(a, symbols) for a in expression.arguments if not isinstance(a, Reference) or expression.name != "size")
    return False


def _reference_span(expression: Expression, name: str) -> Span | None:
    """Where an expression first mentions a name."""
    if isinstance(expression, Reference):
        return expression.span if expression.name == name else None
    parts: Sequence[Expression] = (expression.operand,) if isinstance(expression, Minus) else \
        (expression.left, expression.right) if isinstance(expression, Arithmetic) else \
        expression.arguments if isinstance(expression, Call) else ()
    return next((s for s in (_reference_span(p, name) for p in parts) if s is not None), None)


def _unique(names: Sequence[str]) -> list[str]:
    return list(dict.fromkeys(names))


def _computed_here(condition: Condition, symbols: Symbols) -> bool:
    """Whether a condition with variables needs the translator: clingo's integer arithmetic
    has no functions, tables or powers."""
    def needs(expression: Expression) -> bool:
        if isinstance(expression, Call):
            return expression.name != "size" or any(needs(a) for a in expression.arguments)
        if isinstance(expression, Minus):
            return needs(expression.operand)
        if isinstance(expression, Arithmetic):
            return expression.operator == "**" or needs(expression.left) or needs(expression.right)
        return False

    return bool(_referenced(condition, symbols)) and (needs(condition.left) or needs(condition.right))


def _referenced(condition: Condition, symbols: Symbols) -> list[str]:
    names: list[str] = []

    def visit(expression: Expression) -> None:
        if isinstance(expression, Reference) and expression.name in symbols.variables and expression.name not in names:
            names.append(expression.name)
        elif isinstance(expression, Minus):
            visit(expression.operand)
        elif isinstance(expression, Arithmetic):
            visit(expression.left)
            visit(expression.right)
        elif isinstance(expression, Call) and expression.name != "size":
            for argument in expression.arguments:
                visit(argument)

    visit(condition.left)
    visit(condition.right)
    return names


def _term_variables(term: Term, symbols: Symbols) -> list[str]:
    if isinstance(term, Name):
        if term.name in symbols.variables and not term.arguments:
            return [term.name]
        return [n for a in term.arguments for n in _term_variables(a, symbols)]
    return []


def _ground_value(term: Term, symbols: Symbols, binding: Mapping[str, Value]) -> Value:
    if isinstance(term, Number):
        return term.value
    if isinstance(term, Name):
        if term.name in binding:
            return binding[term.name]
        if term.name in symbols.parameters:
            return symbols.parameters[term.name]
        if not term.arguments:
            if term.name in ("true", "false"):
                return "t" if term.name == "true" else "f"
            return symbols.object_names.get(term.name, _clingo_name(term.name))
        return f"{_clingo_name(term.name)}({','.join(_value_text(_ground_value(a, symbols, binding)) for a in term.arguments)})"
    if isinstance(term, Truth):
        return "t" if term.value else "f"
    return "na"


def _instance(constant: ConstantInfo, term: Name, binding: Mapping[str, Value], symbols: Symbols) -> str:
    if not term.arguments:
        return constant.name
    values = [_shown(_ground_value(a, symbols, binding), symbols) for a in term.arguments]
    return f"{constant.name}({','.join(values)})"


@dataclass(frozen=True)
class Translation:
    """The LPMLN program generated from pBC+ files, with the law behind each line."""

    text: str
    spans: Mapping[int, Span]
    """Line of `text` (from 1) -> the declaration or law it was generated from."""
    sources: tuple[str, ...]
    declarations: tuple[tuple[Span, str], ...] = ()
    """The pf and initpf declarations by identifier: (law, constant name)."""
    pf_instances: tuple[tuple[str, str, str, bool], ...] = ()
    """Every instance of a pf or initpf constant: (predicate, its name, arguments as a clingo
    tuple, whether it is an initpf constant)."""
    rigid_program: str = ""
    """The rules that decide which pf declarations apply: steps, sorts, rigid constants,
    abnormality atoms and `pbcp_applies` (a bottom part of the program, plain ASP)."""

    def span_of(self, line: int) -> Span | None:
        return self.spans.get(line)


def translate_programs(programs: Sequence[Program], constants: Mapping[str, str]) -> Translation:
    """The LPMLN translation of pBC+ programs (read together, as one action description)."""
    return Translator(programs, constants).translate()
