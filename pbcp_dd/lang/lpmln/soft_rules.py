"""Soft rules: each weighted rule becomes hard rules with an auxiliary atom per ground
instance (see :mod:`pbcp_dd.lang.program`)."""

from __future__ import annotations

import warnings
from fractions import Fraction

from clingo import ast
from clingo.symbol import Number

from ...errors import PbcpWarning, SourceLocation, UnsupportedError
from ..program import UNSAT_PREDICATE, SoftRule
from .scan import Weight
from .statements import ast_location


def rewrite_soft_rule(
    rule: ast.AST,
    weight: float,
    probability: Fraction | None,
    source: Weight,
    soft_rules: list[SoftRule],
) -> list[ast.AST]:
    """Translate one weighted rule into hard rules with a `__pbcp_unsat` atom per instance."""
    head = rule.head
    if head.ast_type == ast.ASTType.Aggregate and head.left_guard is None and head.right_guard is None:
        warnings.warn(PbcpWarning(
            f"{source.location}: the weight of {source.text!r} has no effect: a choice rule without bounds holds "
            f"in every interpretation, so no model violates it; give the weight to a rule with an atom head, "
            f"e.g. @log(p) pf_Name(v, I) :- astep(I)."), stacklevel=2)
    rewritten: list[ast.AST] = []
    for instance in rule.unpool(other=True, condition=False):
        instance = _name_globals(instance)
        index = len(soft_rules)
        soft_rules.append(SoftRule(index, weight, source.text, source.location, probability))
        loc = instance.location
        variables = _global_variables(instance)
        unsat = ast.SymbolicAtom(ast.Function(loc, UNSAT_PREDICATE, [
            ast.SymbolicTerm(loc, Number(index)),
            ast.Function(loc, "", [ast.Variable(loc, v) for v in variables], False),
        ], False))
        body = list(instance.body)
        rewritten.append(ast.Rule(loc, instance.head, [*body, ast.Literal(loc, ast.Sign.Negation, unsat)]))
        negated_head = _negate_head(instance.head, ast_location(loc))
        if negated_head is None:
            continue  # the head is #true: the rule is always satisfied
        rewritten.append(ast.Rule(loc, ast.Literal(loc, ast.Sign.NoSign, unsat), [*body, *negated_head]))
    return rewritten


def _negate_head(head: ast.AST, location: SourceLocation) -> list[ast.AST] | None:
    """Body literals that hold exactly when `head` is false (None: the head is always true)."""
    kind = head.ast_type
    if kind == ast.ASTType.Literal:
        atom = head.atom
        if atom.ast_type == ast.ASTType.BooleanConstant:
            return [] if not atom.value else None
        return [head.update(sign=_flip(head.sign))]
    if kind == ast.ASTType.Disjunction:
        body = []
        for element in head.elements:
            literal = element.literal.update(sign=_flip(element.literal.sign))
            if len(element.condition) == 0:
                body.append(literal)
            else:
                body.append(ast.ConditionalLiteral(element.location, literal, element.condition))
        return body
    if kind == ast.ASTType.Aggregate:
        return [ast.Literal(head.location, ast.Sign.Negation, head)]
    raise UnsupportedError(
        "a weighted rule with a #sum/#count head is not supported", location,
        notes=["give the weight to a rule with an atom, a disjunction or a choice `{...}` as head"],
    )


def _flip(sign: int) -> int:
    return ast.Sign.Negation if sign != ast.Sign.Negation else ast.Sign.DoubleNegation


class _VariableCollector(ast.Transformer):
    def __init__(self) -> None:
        self.names: list[str] = []

    def visit_Variable(self, node: ast.AST) -> ast.AST:
        if node.name != "_" and node.name not in self.names:
            self.names.append(node.name)
        return node


def _global_parts(rule: ast.AST) -> list[ast.AST]:
    """The parts of a rule whose variables are global (not local to an aggregate element)."""
    parts: list[ast.AST] = []
    head = rule.head
    if head.ast_type == ast.ASTType.Literal:
        parts.append(head)
    elif head.ast_type in (ast.ASTType.Aggregate, ast.ASTType.HeadAggregate):
        parts.extend(g for g in (head.left_guard, head.right_guard) if g is not None)
    for literal in rule.body:
        if literal.ast_type != ast.ASTType.Literal:
            continue  # conditional literals are local
        atom = literal.atom
        if atom.ast_type in (ast.ASTType.Aggregate, ast.ASTType.BodyAggregate):
            parts.extend(g for g in (atom.left_guard, atom.right_guard) if g is not None)
        else:
            parts.append(literal)
    return parts


def _global_variables(rule: ast.AST) -> list[str]:
    collector = _VariableCollector()
    for part in _global_parts(rule):
        collector(part)
    return collector.names


class _GlobalNamer(ast.Transformer):
    """Name anonymous variables and turn intervals into variables, in global positions.

    Each ground instance of a soft rule is a soft rule of its own, so `_` and intervals
    (which clingo expands into several instances) must become named variables that the
    `__pbcp_unsat` atom can carry.
    """

    def __init__(self, counter: list[int], intervals: list[tuple[str, ast.AST]]) -> None:
        self.counter = counter
        self.intervals = intervals

    def fresh(self, prefix: str) -> str:
        self.counter[0] += 1
        return f"_Pbcp{prefix}{self.counter[0]}"

    def visit_Variable(self, node: ast.AST) -> ast.AST:
        if node.name == "_":
            return node.update(name=self.fresh("Anon"))
        return node

    def visit_Interval(self, node: ast.AST) -> ast.AST:
        name = self.fresh("Interval")
        self.intervals.append((name, node))
        return ast.Variable(node.location, name)

    def visit_Comparison(self, node: ast.AST) -> ast.AST:
        return node  # `X = 1..3` already binds X to each value of the interval


def _name_globals(rule: ast.AST) -> ast.AST:
    counter = [0]
    intervals: list[tuple[str, ast.AST]] = []
    namer = _GlobalNamer(counter, intervals)
    head = rule.head
    if head.ast_type == ast.ASTType.Literal:
        head = namer(head)
    body: list[ast.AST] = []
    for literal in rule.body:
        if literal.ast_type == ast.ASTType.Literal and literal.atom.ast_type not in (
            ast.ASTType.Aggregate, ast.ASTType.BodyAggregate,
        ):
            literal = namer(literal)
        body.append(literal)
    for name, interval in intervals:
        loc = interval.location
        body.append(ast.Literal(loc, ast.Sign.NoSign, ast.Comparison(
            ast.Variable(loc, name), [ast.Guard(ast.ComparisonOperator.Equal, interval)])))
    return rule.update(head=head, body=body)

