"""The signature of a pBC+ description: the declarations of all its files, in order, give
the parameters and tables of numbers, the sorts and their objects (`:- remove` taking some
away), the constants and the variables (:class:`.symbols.Symbols`)."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator, Mapping, Sequence
from fractions import Fraction

from ...errors import InputError, UsageError
from ..hints import did_you_mean
from ..source import Span, located_error
from .expressions import FUNCTIONS, evaluate, holds, reference_names
from .printer import format_condition, format_expression
from .rules import check_clingo_integer
from .symbols import BOOLEAN, DECLARED_KINDS, ConstantInfo, PbcpKind, Symbols, Value
from .syntax import (
    ConstantGroup,
    Declaration,
    Interval,
    Name,
    NotApplicable,
    Number,
    ObjectGroup,
    Parameter,
    Program,
    SortName,
    Term,
    VariableGroup,
)
from .written import clingo_name, known_note, number_text, value_text, written_name

_RESERVED_OBJECTS = {
    "na": "the value NA of observation constants",
    "m": "the maximum step of D0 and D1",
    "not": "a clingo keyword",
    "t": "the value true of Boolean constants",
    "f": "the value false of Boolean constants",
}
"""Objects whose clingo names the translation uses for something else."""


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
                    raise located_error(f"the parameter {parameter.name} is declared twice", parameter.span,
                                        f"first declared at {previous.location()}; a later file (an elaboration) "
                                        "may change it")
                if parameter.name in symbols.tables:
                    raise located_error(f"{parameter.name} is a table of numbers and cannot also be a parameter",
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
                    raise located_error(f"the sort {sort.name} is declared twice", sort.span)
                symbols.sorts[sort.name] = []
                symbols.sort_spans[sort.name] = sort.span
    declared: dict[str, set[Value]] = {}  # the objects of each sort so far (a list search was quadratic)
    for declaration in declarations:
        if declaration.kind == "objects":
            for group in declaration.groups:
                assert isinstance(group, ObjectGroup)
                if group.sort not in symbols.sorts:
                    raise located_error(f"unknown sort {group.sort!r}", group.span, *did_you_mean(group.sort, symbols.sorts),
                                        "declare it with `:- sorts NAME.`" + known_note(symbols.sorts))
                seen = declared.setdefault(group.sort, set(symbols.sorts[group.sort]))
                for item in group.items:
                    if item.condition is not None and not holds(item.condition, symbols):
                        if isinstance(item.term, Name) and not item.term.arguments:
                            symbols.left_out[item.term.name] = (group.sort, format_condition(item.condition))
                        continue
                    for value in _expand_object(item.term, symbols):
                        if value in seen:
                            raise located_error(f"{value} is declared twice as an object of {group.sort}", item.span)
                        seen.add(value)
                        symbols.sorts[group.sort].append(value)
    removed: set[Value] = set()
    for declaration in declarations:
        if declaration.kind == "remove":
            for term in declaration.groups:
                for value in _expand_object(term, symbols):  # type: ignore[arg-type]
                    if not any(value in objects for objects in symbols.sorts.values()):
                        raise located_error(f"{value} is not an object", getattr(term, "span", None),
                                            *did_you_mean(written_name(term) if isinstance(term, Name) else str(value),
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
                    raise located_error(f"unknown sort {group.sort!r} for variables {', '.join(group.names)}", group.span,
                                        *did_you_mean(group.sort, [*symbols.sorts, BOOLEAN]),
                                        "declare it with `:- sorts NAME.`" + known_note(symbols.sorts))
                for name in group.names:
                    if name in symbols.parameters:
                        raise located_error(f"{name} is declared both as a parameter and as a variable", group.span,
                                            "rename the variable (names may end in ', as in p')")
                    if name in symbols.constants:
                        raise located_error(f"{name} is declared both as a constant and as a variable", group.span)
                    if name in symbols.object_names:
                        raise located_error(f"{name} is declared both as an object and as a variable", group.span)
                    if symbols.variables.get(name, group.sort) != group.sort:
                        raise located_error(f"the variable {name} is declared again, now over {group.sort} "
                                            f"(before: {symbols.variables[name]})", group.span,
                                            "give each variable one sort; declare another name, e.g. " + name + "'")
                    symbols.variables[name] = group.sort
    for name, constant in symbols.constants.items():
        if name in symbols.object_names:
            raise located_error(f"{name} is declared both as a constant and as an object", constant.span)
        if not constant.boolean and constant.sort in symbols.sorts and not symbols.sorts[constant.sort]:
            sort_at = symbols.sort_spans.get(constant.sort)
            raise located_error(f"the sort {constant.sort} of the values of {name} has no objects, so {name} can "
                                "have no value", constant.span,
                                f"declare objects of {constant.sort} with `:- objects ... :: {constant.sort}.`"
                                + (f" (the sort is declared at {sort_at.location()})" if sort_at is not None else "")
                                + "; an interval such as 1..n is empty where n < 1")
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
        return [n for n in reference_names(parameter.value) if n in pending and n != parameter.name]

    while pending:
        ready = [p for p in group if p.name in pending and not waits_for(p)]
        if not ready:
            raise _parameter_cycle(group, pending, waits_for)
        for parameter in ready:
            for name in reference_names(parameter.value):
                if name in symbols.parameters or (name in pending and name != parameter.name):
                    continue
                if name == parameter.name:
                    raise located_error(f"the parameter {name} is defined from itself", parameter.span,
                                        "give it a number, or define it from other parameters")
                later = first_declared.get(name)
                if later is not None:
                    raise located_error(f"the parameter {name} is used before its declaration at {later.location()}",
                                        parameter.span, "declare it in an earlier `:- parameters` statement, or in "
                                        "this one (the parameters of one statement may use each other in any order)")
            symbols.parameters[parameter.name] = evaluate(parameter.value, symbols)
            del pending[parameter.name]


def _define_table_entry(entry: Parameter, symbols: Symbols, declared_in: dict[str, Span]) -> None:
    """One entry `name(i, ...) = value` of a table of numbers (after the statement's parameters)."""
    if entry.name in symbols.parameters:
        raise located_error(f"{entry.name} is a parameter and cannot also be a table", entry.span,
                            "give the table another name")
    if entry.name in FUNCTIONS:
        raise located_error(f"{entry.name} is a function of arithmetic expressions and cannot be a table", entry.span)
    key = tuple(evaluate(i, symbols) for i in entry.indices)
    table = symbols.tables.setdefault(entry.name, {})
    if table and len(next(iter(table))) != len(key):
        raise located_error(f"the table {entry.name} has entries with {len(next(iter(table)))} and with {len(key)} indices",
                            entry.span, "give every entry of a table the same number of indices")
    written = f"{entry.name}({', '.join(number_text(i).strip(chr(34)) for i in key)})"
    previous = declared_in.get(written)
    if previous is not None and previous.path == entry.span.path:
        raise located_error(f"{written} is defined twice", entry.span,
                            f"first defined at {previous.location()}; a later file (an elaboration) may change it")
    declared_in[written] = entry.span
    table[key] = evaluate(entry.value, symbols)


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
    return located_error(f"the parameters {listed} are defined from each other ({definitions})", cycle[0].span,
                         "give one of them a number")


def _expand_object(term: Term, symbols: Symbols) -> Iterator[Value]:
    """The objects a declaration item stands for (intervals expand)."""
    if isinstance(term, Number):
        check_clingo_integer(term.value, term.span, "the object")
        yield term.value
        return
    if isinstance(term, NotApplicable):
        raise located_error("NA is not an object: it is the value of observation constants that do not apply", term.span)
    if isinstance(term, Interval):
        for number in _interval(term, symbols):
            yield Fraction(number)
        return
    assert isinstance(term, Name)
    if not term.arguments:
        clingo = clingo_name(term.name)
        reserved = _RESERVED_OBJECTS.get(clingo)
        if reserved is not None or clingo.startswith("_"):
            raise located_error(f"the object {term.name} would be the clingo name {clingo}, "
                                f"{reserved or 'which clingo reads as a variable'}", term.span,
                                f"rename the object (for instance {term.name.lstrip('_') or 'Object'}1)")
        previous = next((written for written, c in symbols.object_names.items() if c == clingo and written != term.name), None)
        if previous is not None:
            raise located_error(f"the objects {previous} and {term.name} would have the same name {clingo}", term.span,
                                "object names are translated with a lowercase first letter")
        symbols.object_names[term.name] = clingo
        yield clingo
        return
    choices: list[list[str]] = []
    for argument in term.arguments:
        if isinstance(argument, Interval):
            choices.append([str(k) for k in _interval(argument, symbols)])
        else:
            choices.append([str(value_text(v)) for v in _expand_object(argument, symbols)])
    name = clingo_name(term.name)
    for combination in itertools.product(*choices):
        yield f"{name}({','.join(combination)})"


def _interval(interval: Interval, symbols: Symbols) -> range:
    low, high = evaluate(interval.low, symbols), evaluate(interval.high, symbols)
    if low.denominator != 1 or high.denominator != 1:
        raise located_error(f"the bounds of an interval must be integers, not {low} and {high}", interval.span)
    for bound in (low, high):
        check_clingo_integer(bound, interval.span, "the bound")
    if high - low + 1 > _INTERVAL_LIMIT:
        raise located_error(f"the interval {low}..{high} has {int(high - low + 1):,} objects, more than the limit of "
                            f"{_INTERVAL_LIMIT:,}", interval.span,
                            "the limit is fixed, and mostly catches a mistyped bound: every object is an instance of each "
                            "constant and law over its sort, so a sort this large makes groundings and diagrams of that "
                            "size for each of them",
                            "write a smaller interval, or measure the quantity in coarser units")
    return range(int(low), int(high) + 1)


_INTERVAL_LIMIT = 100_000
"""The most objects one interval of an object declaration may give."""


def _declare_constants(group: ConstantGroup, symbols: Symbols) -> None:
    kind = group.kind
    if kind.name not in DECLARED_KINDS:
        raise located_error(f"unknown kind of constant {kind.name!r}", kind.span, *did_you_mean(kind.name, DECLARED_KINDS),
                            "the kinds are " + ", ".join(DECLARED_KINDS))
    pbcp_kind = DECLARED_KINDS[kind.name]
    sort = kind.sort or BOOLEAN
    if sort != BOOLEAN and sort not in symbols.sorts:
        raise located_error(f"unknown sort {sort!r} for the values of {', '.join(s.name for s in group.signatures)}", kind.span,
                            *did_you_mean(sort, [*symbols.sorts, BOOLEAN]),
                            "declare it with `:- sorts NAME.`" + known_note(symbols.sorts))
    if pbcp_kind is PbcpKind.ACTION and sort != BOOLEAN:
        raise located_error("actions are Boolean", kind.span, f"write `{kind.name}` without a sort")
    for signature in group.signatures:
        if signature.name in symbols.constants:
            raise located_error(f"the constant {signature.name} is declared twice", signature.span,
                                f"first declared at {symbols.constants[signature.name].span.location()}")
        for argument in signature.argument_sorts:
            if argument not in symbols.sorts and argument != BOOLEAN:
                raise located_error(f"unknown sort {argument!r} in the arguments of {signature.name}", signature.span,
                                    *did_you_mean(argument, [*symbols.sorts, BOOLEAN]),
                                    "declare it with `:- sorts NAME.`" + known_note(symbols.sorts))
        symbols.constants[signature.name] = ConstantInfo(
            signature.name, pbcp_kind, signature.argument_sorts, sort, kind.name == "inertialFluent", signature.span)

