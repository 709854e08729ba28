"""pf and initpf declarations (`caused c = {v1: p1, ...} if F unless ab where ...`).

A declaration reaches its weighted rules through one atom per instance,
``pbcp_applies(id, c, args, vars, i) ← i:F ∧ ¬ab``, so that a disjunctive condition does
not repeat the weights; :mod:`.declarations` checks that exactly one declaration applies to
every instance.  A declaration whose probabilities depend on its variables becomes one
weighted rule per binding.  Each ground declaration must give every value a probability in
(0, 1), the probabilities summing to one (exact fractions).
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Mapping
from fractions import Fraction

from ...errors import PbcpWarning
from ..source import Span, located_error
from . import rules
from .expressions import (
    distinct,
    evaluate,
    holds,
    reference_span,
    referenced,
    term_variables,
    variables_in,
)
from .formulas import USER, Context, Formulas, atom_of, sort_atom, value_term
from .rules import Rule
from .symbols import BOOLEAN, ConstantInfo, PbcpKind, Symbols, Value
from .syntax import Distribution, Law, Name, Number, Term, Truth
from .written import clingo_name, shown_value, value_text

DECLARATION_PREDICATE = "pbcp_applies"
"""pbcp_applies(id, pf predicate, (instance arguments), (other variables), step): pf declaration
`id` applies to that instance (its condition holds, it is not defeated)."""


class Distributions:
    """Translates the pf and initpf declarations; remembers them for the checks after the laws."""

    def __init__(self, formulas: Formulas) -> None:
        self.formulas = formulas
        self.symbols = formulas.symbols
        self.declarations: list[tuple[Span, str]] = []
        self.pf_unless: list[tuple[str, Span]] = []

    def declaration(self, law: Law, distribution: Distribution) -> list[Rule]:
        """The rules of a pf or initpf declaration, after checking its distributions."""
        if law.after is not None:
            raise located_error("a pf declaration has no `after` part", law.span)
        term = distribution.constant
        if not isinstance(term, Name) or term.name not in self.symbols.constants:
            raise located_error("a distribution c = {...} needs a pf or initpf constant", getattr(term, "span", None))
        constant = self.symbols.constants[term.name]
        if constant.kind not in (PbcpKind.PF, PbcpKind.INITPF):
            raise located_error(f"only pf and initpf constants have distributions; {constant.name} is a {constant.kind.words}",
                                distribution.span, "declare it as pf(SORT) or initpf(SORT)")
        init = constant.kind is PbcpKind.INITPF
        context = Context("pf", law.span)
        step = rules.Ground("0") if init else rules.STEP
        _, predicate, arguments = self.formulas.constant(term, context, "head")
        condition_bodies = self.formulas.dnf(law.if_, context, "if", step) if law.if_ is not None else [[]]
        unless = [self.formulas.unless(t, context, step) for t in law.unless]
        self.pf_unless += [(t.name, law.span) for t in law.unless if isinstance(t, Name)]
        where = self.formulas.where(law.where, context)
        by_binding = self._check_distribution(constant, term, distribution, law)
        # one atom says that the declaration applies to an instance: a disjunctive condition
        # or several bindings of its variables must not repeat the weights
        identifier = len(self.declarations)
        self.declarations.append((law.span, constant.name))
        variables = [rules.Variable(f"{USER}{name}") for name in context.variables]
        others = tuple(v for v in variables if v not in arguments)
        applies = rules.Atom(DECLARATION_PREDICATE, (rules.Ground(str(identifier)), rules.Ground(predicate),
                                                     rules.Function("", tuple(arguments)), rules.Function("", others),
                                                     step), spaced=True)
        guards = ([] if init else [rules.ACTION_STEP]) + self.formulas.sort_atoms(context)
        # an argument built from variables, P(o(dx, dy)), applies only where it is an object
        guards += [sort_atom(sort, argument) for a, sort, argument in zip(term.arguments, constant.argument_sorts,
                                                                          arguments, strict=True)
                   if isinstance(a, Name) and a.arguments and term_variables(a, self.symbols)]
        result = [Rule(applies, (*guards, *body, *unless, *where), init=init) for body in condition_bodies]
        for index, entry in enumerate(distribution.entries):
            entry_context = Context("pf", law.span, dict(context.variables))
            value = self.formulas.term(entry.value, entry_context, constant.sort, constant.name)
            atom = atom_of(predicate, arguments, value, step)
            entry_where = self.formulas.where(entry.where, entry_context)
            new_sorts = [a for a in self.formulas.sort_atoms(entry_context) if a not in self.formulas.sort_atoms(context)]
            names = distinct(variables_in(entry.probability, self.symbols))
            if not names:
                probability = evaluate(entry.probability, self.symbols)
                result.append(Rule(atom, (rules.Literal(applies), *new_sorts, *entry_where), probability, init))
                continue
            # a probability that depends on variables: one weighted rule per binding of them
            for values, probability in by_binding[index].items():
                equalities = [rules.Comparison("=", rules.Variable(f"{USER}{n}"), value_term(v))
                              for n, v in zip(names, values, strict=True)]
                result.append(Rule(atom, (rules.Literal(applies), *new_sorts, *entry_where, *equalities),
                                   probability, init))
        return result

    def _check_distribution(self, constant: ConstantInfo, term: Name, distribution: Distribution,
                            law: Law) -> list[dict[tuple[Value, ...], Fraction]]:
        """Ground the declaration over the sorts: each instance a distribution on the domain.
        Returns, for each entry, its probability for each binding of the variables it mentions."""
        symbols = self.symbols
        by_binding: list[dict[tuple[Value, ...], Fraction]] = [{} for _ in distribution.entries]
        probability_variables = [distinct(variables_in(e.probability, symbols)) for e in distribution.entries]
        law_variables = distinct(term_variables(term, symbols))
        for condition in law.where:
            law_variables += [n for n in referenced(condition, symbols) if n not in law_variables]
        domains = [symbols.sorts.get(symbols.variables[v], ["t", "f"]) if symbols.variables[v] != BOOLEAN else ["t", "f"]
                   for v in law_variables]
        domain = symbols.domain(constant)
        for combination in itertools.product(*domains):
            binding: dict[str, Value] = dict(zip(law_variables, combination, strict=True))
            if not all(holds(c, symbols, binding) for c in law.where):
                continue
            if not all(ground_value(a, symbols, binding) in symbols.sorts.get(sort, ())
                       for a, sort in zip(term.arguments, constant.argument_sorts, strict=False)
                       if isinstance(a, Name) and a.arguments):
                continue  # c(f(x)) with f(x) no object of c's argument sort: no instance
            mass: dict[Value, Fraction] = {}
            for index, entry in enumerate(distribution.entries):
                free = [n for n in term_variables(entry.value, symbols) if n not in binding]
                for condition in entry.where:
                    free += [n for n in referenced(condition, symbols) if n not in binding and n not in free]
                free_domains = [symbols.sorts.get(symbols.variables[v], []) if symbols.variables[v] != BOOLEAN else ["t", "f"]
                                for v in free]
                for values in itertools.product(*free_domains):
                    local = {**binding, **dict(zip(free, values, strict=True))}
                    if not all(holds(c, symbols, local) for c in entry.where):
                        continue
                    value = ground_value(entry.value, symbols, local)
                    unbound = [n for n in probability_variables[index] if n not in local]
                    if unbound:
                        raise located_error(f"the probability depends on the variable {unbound[0]}, which neither the "
                                            "constant's arguments nor a where condition bind",
                                            reference_span(entry.probability, unbound[0]) or entry.span,
                                            f"use {unbound[0]} in the arguments of {constant.name} or in a where condition")
                    probability = evaluate(entry.probability, symbols, local)
                    by_binding[index][tuple(local[n] for n in probability_variables[index])] = probability
                    instance = instance_name(constant, term, binding, symbols)
                    if value not in domain:
                        raise located_error(f"{shown_value(value, symbols)} is not a value of {instance}", entry.span, self.formulas.objects_note(constant.sort))
                    if value in mass:
                        raise located_error(f"the distribution of {instance} gives {shown_value(value, symbols)} two probabilities",
                                            entry.span, "each value appears once in c = {v1: p1, ..., vn: pn}")
                    if not 0 < probability < 1:
                        raise located_error(f"the probability {probability} of {instance} = {shown_value(value, symbols)} is not in (0, 1)",
                                            entry.span, "a value with probability 0 or 1 does not need a pf constant")
                    mass[value] = probability
            instance = instance_name(constant, term, binding, symbols)
            missing = [v for v in domain if v not in mass]
            if missing:
                raise located_error(f"the distribution of {instance} gives no probability to {', '.join(shown_value(v, symbols) for v in missing)}",
                                    distribution.span, "the values of a pf declaration are exactly the values of its constant")
            total = sum(mass.values())
            if abs(float(total) - 1.0) > 1e-9:
                raise located_error(f"the probabilities of {instance} sum to {total} ({float(total):.12g}), not 1",
                                    distribution.span, "pbcp-dd never renormalizes a distribution")
            if total != 1:
                span = distribution.span
                where = f"{span.location()}: " if span is not None and span.line else ""
                warnings.warn(PbcpWarning(
                    f"{where}the probabilities of {instance} sum to {float(total)!r}, not exactly 1 (within "
                    "1e-9, taken as rounding, so LPMLN's normalization moves each by at most 1e-9 of itself); "
                    "write fractions such as 1/3 to be exact"),
                    stacklevel=2)
        return by_binding

    def instances(self) -> tuple[tuple[str, str, str, bool], ...]:
        """Every instance of a pf or initpf constant (see `Translation.pf_instances`)."""
        instances = []
        for constant in self.symbols.constants.values():
            if constant.kind not in (PbcpKind.PF, PbcpKind.INITPF):
                continue
            domains = [self.symbols.domain(ConstantInfo("", PbcpKind.REGULAR, (), sort, False, constant.span))
                       for sort in constant.argument_sorts]
            for values in itertools.product(*domains):
                arguments = str(rules.Function("", tuple(value_term(v) for v in values)))
                written = [shown_value(v, self.symbols) for v in values]
                name = constant.name + (f"({', '.join(written)})" if written else "")
                instances.append((constant.prefix + constant.name, name, arguments, constant.kind is PbcpKind.INITPF))
        return tuple(instances)


def ground_value(term: Term, symbols: Symbols, binding: Mapping[str, Value]) -> Value:
    """The object a term stands for under a binding of its variables."""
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
            return symbols.object_names.get(term.name, clingo_name(term.name))
        return f"{clingo_name(term.name)}({','.join(value_text(ground_value(a, symbols, binding)) for a in term.arguments)})"
    if isinstance(term, Truth):
        return "t" if term.value else "f"
    return "na"


def instance_name(constant: ConstantInfo, term: Name, binding: Mapping[str, Value], symbols: Symbols) -> str:
    """An instance of a constant as the user would write it: `Pf_Item(coffee)`."""
    if not term.arguments:
        return constant.name
    values = [shown_value(ground_value(a, symbols, binding), symbols) for a in term.arguments]
    return f"{constant.name}({','.join(values)})"

