"""The atoms, formulas and conditions of laws as clingo text, checked against the declarations.

A formula becomes a list of bodies (disjunctive normal form); each part of a law may mention
the kinds of constants the paper allows there (`_ALLOWED`).  The description's variables
become clingo variables `X_u_NAME`; the translation's own are X_I (the step) and X_V (a
value), which no description can write.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction

from ...errors import AssumptionViolation, PbcpError
from ..hints import did_you_mean
from ..source import Span, located_error
from . import rules, syntax
from .expressions import (
    computed_here,
    distinct,
    evaluate,
    holds,
    mentions_variables,
    referenced,
    variables_in,
)
from .printer import format_condition, format_expression
from .symbols import BOOLEAN, ConstantInfo, PbcpKind, Symbols, Value
from .written import clingo_name, known_note, number_text, shown_value, written_name

WHERE_PREDICATE = "pbcp_where_"
"""`pbcp_where_ID(X, ...)`: the bindings of a `where` condition that clingo cannot compute
(functions, tables, powers), tabulated by the translator."""
_WHERE_LIMIT = 1_000_000
"""The most bindings the translator evaluates for one such condition."""

_DNF_LIMIT = 1024
"""The most rules one law may become: conditions are multiplied out into disjunctive normal form."""

USER = "X_u_"
"""Prefix of the clingo variables that stand for the description's variables; the
translation's own variables (X_I for the step, X_V for a value) can never be written so."""

# where each kind of constant may occur: law -> part -> kinds
_ALLOWED = {
    ("static", "head"): {PbcpKind.REGULAR, PbcpKind.SD, PbcpKind.RIGID, PbcpKind.ABNORMALITY},
    ("static", "if"): {PbcpKind.REGULAR, PbcpKind.SD, PbcpKind.RIGID, PbcpKind.ABNORMALITY},
    ("constraint", "if"): {PbcpKind.REGULAR, PbcpKind.SD, PbcpKind.RIGID, PbcpKind.OBSERVATION, PbcpKind.ABNORMALITY},
    ("rigid", "head"): {PbcpKind.RIGID},
    ("rigid", "if"): {PbcpKind.RIGID},
    ("dynamic", "head"): {PbcpKind.REGULAR, PbcpKind.ABNORMALITY},
    ("dynamic", "if"): {PbcpKind.REGULAR, PbcpKind.SD, PbcpKind.RIGID, PbcpKind.ABNORMALITY},
    ("dynamic", "after"): {PbcpKind.REGULAR, PbcpKind.SD, PbcpKind.RIGID, PbcpKind.ACTION, PbcpKind.PF, PbcpKind.ABNORMALITY},
    ("pf", "if"): {PbcpKind.RIGID},
    ("initially", "head"): {PbcpKind.REGULAR, PbcpKind.SD},
    ("initially", "if"): {PbcpKind.REGULAR, PbcpKind.SD, PbcpKind.RIGID, PbcpKind.INITPF},
    ("observed", "head"): {PbcpKind.OBSERVATION},
    ("observed", "if"): {PbcpKind.REGULAR, PbcpKind.SD, PbcpKind.RIGID},
    ("observed", "after"): {PbcpKind.ACTION, PbcpKind.PF, PbcpKind.RIGID},
    ("reward", "if"): {PbcpKind.REGULAR, PbcpKind.SD, PbcpKind.RIGID},
    ("reward", "after"): {PbcpKind.REGULAR, PbcpKind.SD, PbcpKind.RIGID, PbcpKind.ACTION},
    ("nonexecutable", "formula"): {PbcpKind.REGULAR, PbcpKind.SD, PbcpKind.RIGID, PbcpKind.ACTION, PbcpKind.PF},
    ("nonexecutable", "if"): {PbcpKind.REGULAR, PbcpKind.SD, PbcpKind.RIGID},
}
_PART_WORDS = {"head": "head", "if": "`if` part", "after": "`after` part", "formula": "formula"}
_LAW_WORDS = {"static": "a static law", "constraint": "a static constraint", "rigid": "a rigid static law",
              "dynamic": "a fluent dynamic law", "pf": "a pf declaration",
              "initially": "an initial static law", "observed": "an observation law", "reward": "a utility law",
              "nonexecutable": "a nonexecutable law"}
_WHY = {
    PbcpKind.PF: "pf constants occur in the `after` part of dynamic laws and observation laws",
    PbcpKind.INITPF: "initpf constants occur only in initpf declarations and in the `if` part of `initially` laws",
    PbcpKind.OBSERVATION: "observation constants occur in the head of `observed` laws and in static constraints "
                   "(`caused false if ...`)",
    PbcpKind.ACTION: "actions occur only in `after` parts (and in nonexecutable laws)",
    PbcpKind.RIGID: "rigid constants never change",
    PbcpKind.SD: "statically determined fluents are defined by static laws on the same step",
    PbcpKind.REGULAR: "regular fluents belong to the state: they occur in heads of static and dynamic laws and in "
               "`if` parts (and in the `after` part of dynamic laws)",
    PbcpKind.ABNORMALITY: "abnormality atoms",
}


@dataclass
class Context:
    """Translating one law: its variables, the step of each part, its kind."""

    law: str
    span: Span
    variables: dict[str, str] = field(default_factory=dict)  # name -> sort, in order of appearance


class Formulas:
    """The clingo text of the terms, atoms, formulas and conditions of laws, checked against
    the declarations; conditions that clingo cannot compute become `pbcp_where_ID` facts."""

    def __init__(self, symbols: Symbols) -> None:
        self.symbols = symbols
        self.where_facts: list[rules.Line] = []
        self.where_tables: dict[tuple[str, tuple[str, ...]], str] = {}  # (condition, variables) -> predicate

    def declare_abnormality(self, term: syntax.Term) -> None:
        """Record an abnormality atom of an `unless` part, with the sorts of its arguments."""
        if not isinstance(term, syntax.Name):
            raise located_error("`unless` takes an abnormality name such as ab or ab(I)", getattr(term, "span", None))
        if term.name in self.symbols.constants:
            raise located_error(f"{term.name} is a constant; `unless` takes an abnormality atom", term.span,
                                "abnormality atoms are false unless a static law makes them true, e.g. `caused ab if Noise.`")
        sorts = tuple(self.symbols.variables.get(a.name, "") if isinstance(a, syntax.Name) else "" for a in term.arguments)
        previous = self.symbols.abnormalities.setdefault(term.name, sorts)
        if len(previous) != len(sorts):
            raise located_error(f"the abnormality {term.name} is used with {len(previous)} and with {len(sorts)} arguments", term.span)

    def term(self, term: syntax.Term | syntax.Truth, context: Context, sort: str | None, what: str) -> rules.Term:
        """An argument or value of sort `sort` (None: any)."""
        symbols = self.symbols
        if isinstance(term, syntax.Truth):
            if sort not in (BOOLEAN, None):
                raise located_error(f"{what} takes values in {sort}, not {str(term.value).lower()}", term.span)
            return rules.Ground("t" if term.value else "f")
        if isinstance(term, syntax.NotApplicable):
            raise located_error(f"NA is only a value of observation constants, not of {what}", term.span)
        if isinstance(term, syntax.Number):
            if sort == BOOLEAN:
                raise located_error(f"{number_text(term.value)} is not a truth value ({what})", term.span,
                                    "Boolean values are true and false")
            if sort is not None and term.value not in symbols.sorts.get(sort, []):
                raise located_error(f"{number_text(term.value)} is not an object of the sort {sort} ({what})", term.span,
                                    self.objects_note(sort))
            rules.check_clingo_integer(term.value, term.span, "the number")
            return rules.number(term.value)
        if isinstance(term, syntax.Interval):
            raise located_error("intervals are only allowed in object declarations", term.span)
        if term.name in symbols.variables and not term.arguments:
            variable_sort = symbols.variables[term.name]
            if sort is not None and variable_sort != sort:
                raise located_error(f"the variable {term.name} ranges over {variable_sort}, but {what} takes values in {sort}",
                                    term.span, "declare a variable of the right sort in `:- variables`")
            context.variables.setdefault(term.name, variable_sort)
            return rules.Variable(f"{USER}{term.name}")
        if term.name in symbols.constants:
            raise located_error(f"the constant {term.name} cannot be an argument or a value", term.span,
                                "compare constants through variables: `A = X & B = X`")
        if term.name in symbols.parameters and not term.arguments:
            value = symbols.parameters[term.name]
            if sort is not None and value not in symbols.sorts.get(sort, []):
                raise located_error(f"the parameter {term.name} = {value} is not an object of {sort}", term.span,
                                    self.objects_note(sort))
            rules.check_clingo_integer(value, term.span, f"the parameter {term.name} =")
            return rules.number(value)
        if term.name in symbols.left_out and not term.arguments and term.name not in symbols.object_names:
            left_sort, condition = symbols.left_out[term.name]
            raise located_error(f"the object {term.name} of {left_sort} is left out: its condition `{condition}` "
                                "is false", term.span,
                                "set the parameters so that the condition holds (-c NAME=VALUE)")
        if sort != BOOLEAN and not term.arguments and term.name not in symbols.object_names:
            raise located_error(f"undeclared name {written_name(term)!r}", term.span, *self._near_names(term.name, sort),
                                "declare it as an object, constant, variable or parameter",
                                *([self.objects_note(sort)] if sort is not None else []))
        found = self._object(term, context)
        text = str(found)
        if sort == BOOLEAN:
            if text in ("true", "false"):
                return rules.Ground("t" if text == "true" else "f")
            raise located_error(f"{written_name(term)} is not a truth value ({what})", term.span, "Boolean values are true and false")
        if sort is not None and text not in symbols.sorts.get(sort, []):
            if text in symbols.removed:
                span = symbols.removed[text]
                raise located_error(f"{written_name(term)} was removed" + (f" by `:- remove` at {span.location()}" if span else ""),
                                    term.span, "an elaboration that removes an object must also drop or change the laws "
                                    "that name it", self.objects_note(sort))
            if not any(text in objects for objects in symbols.sorts.values()) and USER not in text:
                raise located_error(f"undeclared name {written_name(term)!r}", term.span, *self._near_names(term.name, sort),
                                    "declare it as an object, constant, variable or parameter", self.objects_note(sort))
            if USER not in text:
                raise located_error(f"{written_name(term)} is not an object of the sort {sort} ({what})", term.span,
                                    self.objects_note(sort))
        return found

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

    def _object(self, term: syntax.Name, context: Context) -> rules.Term:
        if not term.arguments:
            return rules.Ground(self.symbols.object_names.get(term.name, clingo_name(term.name)))
        parts = tuple(self.term(a, context, None, f"an argument of {term.name}") for a in term.arguments)
        return rules.Function(clingo_name(term.name), parts)

    def objects_note(self, sort: str) -> str:
        if sort == BOOLEAN:
            return "the values of a Boolean constant are true and false"
        objects = self.symbols.sorts.get(sort, [])
        shown = ", ".join(shown_value(v, self.symbols) for v in objects[:8]) + (", ..." if len(objects) > 8 else "")
        return f"the objects of {sort} are {shown}" if objects else f"the sort {sort} has no objects"

    def constant(self, term: syntax.Term, context: Context, part: str) -> tuple[ConstantInfo | None, str, list[rules.Term]]:
        """(constant, its predicate, the arguments without value and step)."""
        if not isinstance(term, syntax.Name):
            raise located_error("expected a constant", getattr(term, "span", None))
        symbols = self.symbols
        if term.name in symbols.abnormalities:
            self._allowed(context, part, PbcpKind.ABNORMALITY, term)
            arity = len(symbols.abnormalities[term.name])
            if len(term.arguments) != arity:
                raise located_error(f"the abnormality {term.name} has {arity} argument(s) in `unless`, "
                                    f"{len(term.arguments)} here", term.span,
                                    "use an abnormality atom with the same arguments everywhere")
            arguments = [self.term(a, context, None, f"an argument of {term.name}") for a in term.arguments]
            return None, f"pbcp_ab_{term.name}", arguments
        constant = symbols.constants.get(term.name)
        if constant is None:
            if term.name in symbols.variables or term.name in symbols.object_names or term.name in symbols.parameters:
                raise located_error(f"{term.name} is not a constant", term.span, "a law's atoms are c, ~c or c = v with c a constant")
            raise located_error(f"undeclared constant {term.name!r}", term.span,
                                *did_you_mean(term.name, [*symbols.constants, *symbols.abnormalities]),
                                "declare it in `:- constants`" + known_note(symbols.constants),
                                "an abnormality atom is introduced by the `unless` part of a law")
        if len(term.arguments) != len(constant.argument_sorts):
            raise located_error(f"{constant.name} takes {len(constant.argument_sorts)} argument(s), not {len(term.arguments)}",
                                term.span, f"declared at {constant.span.location()}")
        self._allowed(context, part, constant.kind, term)
        arguments = [self.term(a, context, s, f"argument {i + 1} of {constant.name}")
                     for i, (a, s) in enumerate(zip(term.arguments, constant.argument_sorts, strict=True))]
        return constant, constant.prefix + constant.name, arguments

    def _allowed(self, context: Context, part: str, kind: PbcpKind, term: syntax.Name) -> None:
        allowed = _ALLOWED.get((context.law, part))
        if allowed is None or kind in allowed:
            return
        message = f"the {kind.words} {term.name} cannot occur in the {_PART_WORDS[part]} of {_LAW_WORDS[context.law]}"
        if (context.law, part) in (("pf", "if"), ("rigid", "if")):
            note = ("the condition of a pf declaration mentions only rigid constants, so that it is true in all "
                    "states or in none" if context.law == "pf" else
                    "a law that causes a rigid constant mentions only rigid constants, so that its value is the "
                    "same at every step and in every state")
            raise AssumptionViolation(4, message, notes=[note], location=term.span.location() if term.span.line else None)
        notes = [_WHY[kind]]
        if context.law == "reward" and part == "if" and kind is PbcpKind.ACTION:
            notes.append("the `if` part of a utility law is about the next state: write the action in the `after` part")
        if context.law == "static" and kind is PbcpKind.ACTION:
            notes.append("a law that mentions an action is a dynamic law: `caused F after A`")
        raise located_error(message, term.span, *notes)

    def atom(self, literal: syntax.Literal, context: Context, part: str,
             step: rules.Term) -> tuple[rules.Atom | None, rules.Comparison | None]:
        """(atom, comparison): a literal is either a constant atom or a comparison."""
        term = literal.term
        symbols = self.symbols
        is_constant = isinstance(term, syntax.Name) and (term.name in symbols.constants or term.name in symbols.abnormalities)
        if not is_constant:
            if literal.value is None or literal.tilde:
                if isinstance(term, syntax.Name) and term.name not in symbols.variables and term.name not in symbols.object_names:
                    raise located_error(f"undeclared constant {term.name!r}", term.span,
                                        *did_you_mean(term.name, [*symbols.constants, *symbols.abnormalities]),
                                        "declare it in `:- constants`" + known_note(symbols.constants))
                raise located_error(f"{written_name(term)} is not a constant", getattr(term, "span", None),
                                    "a law's atoms are c, ~c or c = v with c a constant")
            left = self.term(term, context, None, "a comparison")
            right = self.term(literal.value, context, None, "a comparison") if not isinstance(literal.value, syntax.Truth) \
                else rules.Ground(str(literal.value.value).lower())
            return None, rules.Comparison("=", left, right)
        constant, predicate, arguments = self.constant(term, context, part)
        if constant is None:  # an abnormality atom
            if literal.value is not None or literal.tilde:
                raise located_error(f"the abnormality {written_name(term)} is an atom without a value", literal.span)
            return atom_of(predicate, arguments, None, step), None
        what = constant.name
        if literal.tilde or literal.value is None:
            if not constant.boolean:
                raise located_error(f"{constant.describe()} is not Boolean: write {constant.name} = VALUE", literal.span,
                                    self.objects_note(constant.sort))
            value: rules.Term = rules.Ground("f" if literal.tilde else "t")
        elif isinstance(literal.value, syntax.NotApplicable) and constant.kind is PbcpKind.OBSERVATION:
            value = rules.Ground("na")
        else:
            value = self.term(literal.value, context, constant.sort, what)
        return atom_of(predicate, arguments, value, None if constant.kind is PbcpKind.RIGID else step), None

    # --- formulas -----------------------------------------------------------------------

    def dnf(self, formula: syntax.Formula, context: Context, part: str, step: rules.Term,
            depth: int = 0) -> list[list[rules.BodyElement]]:
        """Disjunctive normal form: a list of conjunctions of body literals.

        `depth` counts the negations above (1: `not`, 2: `not not`), pushed to the atoms
        by De Morgan's laws, which hold under the stable model semantics (logic of
        here-and-there).
        """
        if isinstance(formula, syntax.Truth):
            return [[]] if formula.value == (depth % 2 == 0) else []
        if isinstance(formula, syntax.Not):
            return self.dnf(formula.operand, context, part, step, 1 if depth != 1 else 2)
        if isinstance(formula, (syntax.And, syntax.Or)):
            conjunctive = isinstance(formula, syntax.And) == (depth != 1)
            parts = [self.dnf(f, context, part, step, depth) for f in formula.operands]
            if conjunctive:
                result: list[list[rules.BodyElement]] = [[]]
                for alternatives in parts:
                    if len(result) * len(alternatives) > _DNF_LIMIT:
                        raise located_error(f"this condition has more than {_DNF_LIMIT:,} alternatives when multiplied out "
                                            "(each becomes a rule)", getattr(formula, "span", None),
                                            "split the law, or name a sub-condition with a statically determined "
                                            "fluent (caused Helper if ...) and use it here")
                    result = [left + right for left in result for right in alternatives]
                return result
            return [c for alternatives in parts for c in alternatives]
        if isinstance(formula, syntax.Comparison):
            self._constant_compared(formula)
            left = self.term(formula.left, context, None, "a comparison")
            right = self.term(formula.right, context, None, "a comparison")
            operator = negated(formula.operator) if depth == 1 else formula.operator
            return [[rules.Comparison(operator, left, right)]]
        atom, comparison = self.atom(formula, context, part, step)
        if comparison is not None:
            return [[comparison if depth != 1 else rules.Comparison("!=", comparison.left, comparison.right)]]
        assert atom is not None
        return [[rules.Literal(atom, depth)]]

    def _constant_compared(self, formula: syntax.Comparison) -> None:
        """`c != v` or `c < v` with a constant c: a constant's value is tested with `=` (the
        comparison operators compare objects, variables and numbers)."""
        for side, other in ((formula.left, formula.right), (formula.right, formula.left)):
            if isinstance(side, syntax.Name) and side.name in self.symbols.constants:
                constant, value = written_name(side), written_name(other)
                if formula.operator == "!=":
                    hint = f"write `not {constant} = {value}`"
                else:
                    compared = f"X {formula.operator} {value}" if side is formula.left else f"{value} {formula.operator} X"
                    hint = f"compare its value through a variable: `{constant} = X & {compared}` (X a variable of its sort)"
                shown = f"{written_name(formula.left)} {formula.operator} {written_name(formula.right)}"
                raise located_error(f"`{shown}` compares the constant {side.name}: the value of a constant is tested "
                                    "with `=`", formula.span if formula.span.line else side.span, hint)

    def where(self, conditions: Sequence[syntax.Condition], context: Context) -> list[rules.BodyElement]:
        """The conditions as clingo comparisons; one that clingo cannot compute is evaluated
        here, where the conditions before it hold (as Python's `and`: `i < k, x == pos(i)`)."""
        return [self._tabulated(conditions[:j + 1], context) if computed_here(c, self.symbols)
                else self._comparison(c, context) for j, c in enumerate(conditions)]

    def _comparison(self, condition: syntax.Condition, context: Context) -> rules.Comparison:
        """A `where` comparison; a non-integer constant against an integer expression is
        rewritten exactly (n > 3/2 is n > 1), since clingo compares integers only."""
        operator = "=" if condition.operator == "==" else condition.operator
        left, right = condition.left, condition.right
        sides = [(left, mentions_variables(left, self.symbols)), (right, mentions_variables(right, self.symbols))]
        constant_side = 1 if sides[0][1] else 0
        constant = (left, right)[constant_side]
        is_object = (isinstance(constant, syntax.Reference) and constant.name in self.symbols.object_names
                     and constant.name not in self.symbols.parameters)
        if sides[0][1] != sides[1][1] and not is_object:
            value = evaluate(constant, self.symbols)
            if value.denominator != 1:
                variable = self.expression((left, right)[1 - constant_side], context)
                if constant_side == 0:  # q OP x  is  x OP' q
                    operator = {"<": ">", "<=": ">=", ">": "<", ">=": "<="}.get(operator, operator)
                floor = value.numerator // value.denominator
                if operator in (">", ">="):
                    return rules.Comparison(">", variable, rules.Ground(str(floor)))
                if operator in ("<", "<="):
                    return rules.Comparison("<=", variable, rules.Ground(str(floor)))
                return rules.Comparison("=" if operator == "!=" else "!=", rules.Ground("0"), rules.Ground("0"))
        return rules.Comparison(operator, self.expression(left, context), self.expression(right, context))

    def tabulated_value(self, expression: syntax.Expression, context: Context) -> tuple[rules.Term, rules.Literal]:
        """A reward that depends on variables through what clingo cannot compute (a table, a
        function, a fraction): the translator evaluates it exactly for every binding of its
        variables and gives clingo the values as facts; the term is the variable bound to the
        value by the literal."""
        symbols = self.symbols
        names = variables_in(expression, symbols)
        for name in names:
            context.variables.setdefault(name, symbols.variables[name])
        domains = [["t", "f"] if symbols.variables[n] == BOOLEAN else symbols.sorts.get(symbols.variables[n], [])
                   for n in names]
        span = getattr(expression, "span", context.span)
        size = math.prod(len(d) for d in domains)
        if size > _WHERE_LIMIT:
            raise located_error(f"this reward would be evaluated for {size:,} bindings of {', '.join(names)}, more than "
                                f"{_WHERE_LIMIT:,}", span,
                                "rewards with tables or functions of variables are evaluated by the translator for "
                                "every binding of their variables; give clingo integer arithmetic instead")
        key = ("reward " + format_expression(expression), tuple(names))
        predicate = self.where_tables.get(key)
        if predicate is None:
            predicate = f"{WHERE_PREDICATE}{len(self.where_tables)}"
            self.where_tables[key] = predicate
            self.where_facts.append(rules.Defined(predicate, len(names) + 1))
            for values in itertools.product(*domains):
                binding = dict(zip(names, values, strict=True))
                try:
                    value = evaluate(expression, symbols, binding)
                except PbcpError as error:
                    where = ", ".join(f"{n} = {v}" for n, v in binding.items())
                    raise located_error(f"{error.message} (with {where})", span, *error.notes) from None
                fact = rules.Atom(predicate, (*(value_term(v) for v in values), reward_term(value)))
                self.where_facts.append(rules.Rule(fact, span=span))
        value_variable = rules.Variable(f"{USER}_reward_{predicate}")
        arguments = (*(rules.Variable(f"{USER}{n}") for n in names), value_variable)
        return value_variable, rules.Literal(rules.Atom(predicate, arguments))

    def _tabulated(self, conditions: Sequence[syntax.Condition], context: Context) -> rules.Literal:
        """The last condition, with variables that clingo cannot compute (a function, a
        table, a power): the translator evaluates it for every binding of the variables of
        the conditions up to it where the earlier ones hold, and gives clingo the bindings
        where it holds too, as facts."""
        symbols = self.symbols
        condition = conditions[-1]
        names = distinct([n for c in conditions for n in referenced(c, symbols)])
        for name in names:
            context.variables.setdefault(name, symbols.variables[name])
        domains = [["t", "f"] if symbols.variables[n] == BOOLEAN else symbols.sorts.get(symbols.variables[n], [])
                   for n in names]
        size = math.prod(len(d) for d in domains)
        if size > _WHERE_LIMIT:
            raise located_error(f"this condition would be evaluated for {size:,} bindings of {', '.join(names)}, more than "
                                f"{_WHERE_LIMIT:,}", condition.span,
                                "conditions with functions or tables are evaluated by the translator for every binding "
                                "of their variables; split the condition, or give clingo the integer arithmetic")
        key = (", ".join(format_condition(c) for c in conditions), tuple(names))
        predicate = self.where_tables.get(key)
        if predicate is None:
            predicate = f"{WHERE_PREDICATE}{len(self.where_tables)}"
            self.where_tables[key] = predicate
            self.where_facts.append(rules.Defined(predicate, len(names)))
            for values in itertools.product(*domains):
                binding = dict(zip(names, values, strict=True))
                if all(holds(c, symbols, binding) for c in conditions):
                    fact = rules.Atom(predicate, tuple(value_term(v) for v in values))
                    self.where_facts.append(rules.Rule(fact, span=condition.span))
        return rules.Literal(rules.Atom(predicate, tuple(rules.Variable(f"{USER}{n}") for n in names)))

    def expression(self, expression: syntax.Expression, context: Context) -> rules.Term:
        """An arithmetic expression as a clingo term (its exact value if it has no variables)."""
        if isinstance(expression, syntax.Reference) and expression.name in self.symbols.object_names \
                and expression.name not in self.symbols.parameters:
            return rules.Ground(self.symbols.object_names[expression.name])
        if not mentions_variables(expression, self.symbols):
            value = evaluate(expression, self.symbols)
            rules.check_clingo_integer(value, getattr(expression, "span", context.span), "the value")
            return rules.number(value)
        if isinstance(expression, syntax.Reference):
            if expression.name in self.symbols.variables:
                context.variables.setdefault(expression.name, self.symbols.variables[expression.name])
                return rules.Variable(f"{USER}{expression.name}")
            return self.term(syntax.Name(expression.name, (), expression.span), context, None, "an expression")
        if isinstance(expression, syntax.Minus):
            return rules.Negative(self.expression(expression.operand, context))
        if isinstance(expression, syntax.Arithmetic):
            for operand in (expression.left, expression.right):
                if not mentions_variables(operand, self.symbols) and evaluate(operand, self.symbols).denominator != 1:
                    raise located_error(f"{number_text(evaluate(operand, self.symbols)).strip(chr(34))} is not an integer, "
                                        "and arithmetic with variables is integer arithmetic", getattr(operand, "span", expression.span),
                                        "use integer parameters where variables are involved (scale the values, "
                                        "e.g. prices in cents)")
            if expression.operator == "/":
                raise located_error("a division whose operands depend on variables would be rounded to an integer",
                                    expression.span, "divide constants only (numbers, parameters, size(SORT)), "
                                    "or use a variable that ranges over the exact values")
            return rules.Operation(expression.operator, self.expression(expression.left, context),
                                   self.expression(expression.right, context))
        raise located_error("this expression cannot depend on variables", getattr(expression, "span", None))

    def unless(self, term: syntax.Term, context: Context, step: rules.Term) -> rules.Literal:
        """`not ab(...)` for a term of an `unless` part."""
        assert isinstance(term, syntax.Name)
        arguments = [self.term(a, context, None, f"an argument of {term.name}") for a in term.arguments]
        return rules.Literal(atom_of(f"pbcp_ab_{term.name}", arguments, None, step), 1)

    def sort_atoms(self, context: Context) -> list[rules.Literal]:
        """The sorts of the law's variables, in order of appearance."""
        return [sort_atom(sort, rules.Variable(f"{USER}{name}")) for name, sort in context.variables.items()]


def atom_of(predicate: str, arguments: Sequence[rules.Term], value: rules.Term | None,
            step: rules.Term | None) -> rules.Atom:
    """`predicate(arguments, value, step)` without the parts that are None."""
    return rules.Atom(predicate, (*arguments, *(t for t in (value, step) if t is not None)))


def sort_atom(sort: str, term: rules.Term) -> rules.Literal:
    """`pbcp_sort_SORT(term)`: the term is an object of the sort."""
    return rules.Literal(rules.Atom(f"pbcp_sort_{sort}", (term,)))


def reward_term(value: Fraction) -> rules.Term:
    """A reward as a utility atom holds it: an integer clingo can hold, else the exact string
    (``"1/4"``, ``"3000000000"``)."""
    if value.denominator == 1 and value.numerator in rules.CLINGO_INTEGERS:
        return rules.Ground(str(value.numerator))
    text = str(value.numerator) if value.denominator == 1 else f"{value.numerator}/{value.denominator}"
    return rules.Ground(f'"{text}"')


def value_term(value: Value) -> rules.Term:
    """A ground object as a clingo term."""
    return rules.number(value) if isinstance(value, Fraction) else rules.Ground(value)


def negated(operator: str) -> str:
    """The comparison that holds where `operator` does not."""
    return {"=": "!=", "==": "!=", "!=": "=", "<": ">=", "<=": ">", ">": "<=", ">=": "<"}[operator]

