"""The implicit rules of a description: time steps, sorts, and for every constant the choice
of its initial value (regular fluents), its choices at each step (actions, observations,
NA by default), and the uniqueness and existence of its value."""

from __future__ import annotations

import dataclasses

from . import rules
from .formulas import atom_of, sort_atom, value_term
from .rules import (
    Atom,
    Choice,
    Comment,
    Comparison,
    Conditional,
    Defined,
    Ground,
    Line,
    Literal,
    Rule,
    Variable,
)
from .symbols import ConstantInfo, PbcpKind, Symbols

PAIRWISE_UP_TO = 32
"""A constant with more values says "one value at a time" with one #count, not a rule per pair."""


def preamble(symbols: Symbols) -> tuple[list[Line], list[Line]]:
    """The implicit rules (steps, sorts, choices, uniqueness and existence of values),
    each with the declaration it comes from; the second list goes to D_init."""
    step, next_step, first = Variable("I"), rules.Operation("+", Variable("I"), Ground("1"), spaced=False), Ground("0")
    lines: list[Line] = [
        Comment("% --- time steps, sorts and the implicit rules of every constant"),
        Rule(Atom("pbcp_step", (rules.Operation("..", first, Ground("m"), spaced=False),))),
        Rule(Atom("pbcp_astep", (rules.Operation("..", first, rules.Operation("-", Ground("m"), Ground("1"), spaced=False),
                                                 spaced=False),))),
        Rule(Atom("pbcp_sort_boolean", (rules.Pool((Ground("t"), Ground("f"))),)))]
    for name, sorts in symbols.abnormalities.items():
        lines.append(Defined(f"pbcp_ab_{name}", len(sorts) + 1))
    # the front end has checked every name, so clingo's "atom does not occur in any rule
    # head" could only be about an implicit rule (a Boolean rigid constant no law makes true)
    for constant in symbols.constants.values():
        if constant.kind is PbcpKind.INITPF:
            continue  # D_init only
        arity = len(constant.argument_sorts) + (1 if constant.kind is PbcpKind.RIGID else 2)
        lines.append(Defined(constant.prefix + constant.name, arity))
    for sort, objects in symbols.sorts.items():
        if objects:
            lines.append(Rule(Atom(f"pbcp_sort_{sort}", (rules.pool([value_term(o) for o in objects]),)),
                              span=symbols.sort_spans.get(sort)))
    init_lines: list[Line] = []
    for constant in symbols.constants.values():
        emitted = _constant_rules(constant, len(symbols.sorts.get(constant.sort, ())), step, next_step)
        located = [dataclasses.replace(r, span=constant.span) for r in emitted]
        if constant.kind is PbcpKind.INITPF:
            init_lines += [Comment(f"% {constant.describe()}"), *located]
        elif emitted:
            lines += [Comment(f"% {constant.describe()}"), *located]
    return lines, init_lines


def _constant_rules(constant: ConstantInfo, values: int, step: rules.Term, next_step: rules.Term) -> list[Rule]:
    """The implicit rules of one constant (`values`: the size of its sort)."""
    arguments = [Variable(f"A{i}") for i in range(len(constant.argument_sorts))]
    guards = tuple(sort_atom(s, a) for s, a in zip(constant.argument_sorts, arguments, strict=True))
    predicate = constant.prefix + constant.name
    sort = constant.sort
    value, first = Variable("V"), Ground("0")
    steps, action_steps = Literal(Atom("pbcp_step", (step,))), Literal(Atom("pbcp_astep", (step,)))

    def atom(value: rules.Term, step: rules.Term | None) -> Atom:
        return atom_of(predicate, arguments, value, step)

    def rule(head: rules.Head | None, *body: rules.BodyElement) -> Rule:
        return Rule(head, (*guards, *body))

    def unique(step: rules.Term | None, steps: Literal | None) -> Rule:
        """"Two values at once" is false: a rule per pair of values, ``c(V1), c(V2), V1 != V2``
        (the shape the explanations of a violation read), or, past PAIRWISE_UP_TO values, one
        count, linear in the values when grounded where the pairs are quadratic (half a
        million rules for a 1,000-cell fluent)."""
        if values <= PAIRWISE_UP_TO:
            one, other = Variable("V1"), Variable("V2")
            return rule(None, Literal(atom(one, step)), Literal(atom(other, step)), Comparison("!=", one, other))
        return rule(None, *([steps] if steps else []), rules.TwoValues(value, atom(value, step)))

    def some_value(step: rules.Term | None) -> Conditional:
        """`not c(V) : pbcp_sort_SORT(V)` (with its `not`, c has no value)."""
        return Conditional(Literal(atom(value, step), 1), (sort_atom(sort, value),))

    kind = constant.kind
    emitted: list[Rule] = []
    if kind is PbcpKind.REGULAR:
        emitted.append(rule(Choice((atom(value, first),)), sort_atom(sort, value)))
        if constant.inertial:
            emitted.append(rule(Choice((atom(value, next_step),)), Literal(atom(value, step)), action_steps))
    if kind in (PbcpKind.REGULAR, PbcpKind.SD, PbcpKind.OBSERVATION):
        emitted.append(unique(step, steps))
        if kind is PbcpKind.OBSERVATION:
            no_value = Conditional(Literal(atom(value, step), 1), (sort_atom(sort, value),), after_semicolon=True)
            emitted.append(rule(None, steps, Literal(atom(Ground("na"), step), 1), no_value))
            emitted.append(rule(Choice((atom(value, first),)), sort_atom(sort, value)))
            emitted.append(rule(Choice((atom(Ground("na"), step),)), steps))
        else:
            emitted.append(rule(None, steps, some_value(step)))
    if kind is PbcpKind.ACTION:
        true, false = atom(Ground("t"), step), atom(Ground("f"), step)
        emitted.append(rule(Choice((true, false)), action_steps))
        emitted.append(rule(None, Literal(true), Literal(false)))
        emitted.append(rule(None, action_steps, Literal(true, 1), Literal(false, 1)))
    if kind is PbcpKind.PF:
        emitted.append(unique(step, action_steps))
        emitted.append(rule(None, action_steps, some_value(step)))
    if kind is PbcpKind.RIGID:
        emitted.append(unique(None, None))
        emitted.append(rule(None, some_value(None)))
        if constant.boolean:
            emitted.append(rule(atom(Ground("f"), None), Literal(atom(Ground("t"), None), 1)))
    if kind is PbcpKind.INITPF:
        emitted.append(unique(first, None))
        emitted.append(rule(None, some_value(first)))
    return emitted
