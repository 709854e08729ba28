"""Rules that may have no finite grounding, found before clingo grounds forever.

clingo's grounding terminates unless some recursion builds ever larger terms:
``p(X+1) :- p(X).``.  A rule is suspect when a head argument applies arithmetic to a
variable that only positive body atoms of the head's own recursive component bind, and no
comparison (``X < m``) or other atom bounds it.  This is a syntactic approximation (in both
directions), so it only warns and lowers the grounding memory limit; the limit stops the
grounding in any case.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import networkx as nx
from clingo import ast

from ..errors import SourceLocation


@dataclass(frozen=True)
class SuspectRule:
    """A rule whose head may grow without bound: where, which variable, through which predicate."""

    location: SourceLocation
    variable: str
    predicate: str


def suspect_rules(statements: Sequence[ast.AST]) -> tuple[SuspectRule, ...]:
    """The rules that may have no finite grounding (see the module docstring)."""
    rules = [s for s in statements if s.ast_type == ast.ASTType.Rule]
    graph: nx.DiGraph = nx.DiGraph()
    shapes = []
    for rule in rules:
        heads = list(_head_atoms(rule.head))
        body = [_positive_atom(literal) for literal in rule.body]
        positive = [atom for atom in body if atom is not None]
        for head in heads:
            graph.add_node(_signature(head))
            for atom in positive:
                graph.add_edge(_signature(head), _signature(atom))
        shapes.append((rule, heads, positive))
    component: dict[tuple[str, int], int] = {}
    size: dict[int, int] = {}
    for index, nodes in enumerate(nx.strongly_connected_components(graph)):
        size[index] = len(nodes)
        component.update((node, index) for node in nodes)
    recursive = {node for node in graph if graph.has_edge(node, node) or size[component[node]] > 1}
    found = []
    for rule, heads, positive in shapes:
        bounded = {name for literal in rule.body if _is_comparison(literal) for name in _variables(literal)}
        for head in heads:
            here = _signature(head)
            if here not in recursive:
                continue
            for name in sorted(_grown_variables(head) - bounded):
                binders = [atom for atom in positive if name in set(_variables(atom))]
                if binders and all(component.get(_signature(atom)) == component[here] for atom in binders):
                    begin = rule.location.begin
                    found.append(SuspectRule(SourceLocation(begin.filename, begin.line, begin.column),
                                             name, f"{here[0]}/{here[1]}"))
                    break
    return tuple(found)


def _head_atoms(head: ast.AST) -> Iterator[ast.AST]:
    if head.ast_type == ast.ASTType.Literal:
        if head.atom.ast_type == ast.ASTType.SymbolicAtom:
            yield head.atom.symbol
    elif head.ast_type in (ast.ASTType.Disjunction, ast.ASTType.Aggregate):
        for element in head.elements:
            literal = element.literal
            if literal.atom.ast_type == ast.ASTType.SymbolicAtom:
                yield literal.atom.symbol


def _positive_atom(literal: ast.AST) -> ast.AST | None:
    if (literal.ast_type == ast.ASTType.Literal and literal.sign == ast.Sign.NoSign
            and literal.atom.ast_type == ast.ASTType.SymbolicAtom):
        return literal.atom.symbol
    return None


def _is_comparison(literal: ast.AST) -> bool:
    return literal.ast_type == ast.ASTType.Literal and literal.atom.ast_type == ast.ASTType.Comparison


def _signature(term: ast.AST) -> tuple[str, int]:
    if term.ast_type == ast.ASTType.Function:
        return (term.name, len(term.arguments))
    if term.ast_type == ast.ASTType.UnaryOperation:  # classical negation -p(X)
        inner = _signature(term.argument)
        return ("-" + inner[0], inner[1])
    return (str(term), 0)


_GROWING = (ast.BinaryOperator.Plus, ast.BinaryOperator.Minus, ast.BinaryOperator.Multiplication)


def _grown_variables(atom: ast.AST) -> set[str]:
    """Variables that an argument of a head atom moves away from their value: X in p(X+1),
    p(X-1), p(2*X); not in p((X+1)\\4) or p(1-X), which stay within bounds."""
    if atom.ast_type == ast.ASTType.UnaryOperation:
        atom = atom.argument
    if atom.ast_type != ast.ASTType.Function:
        return set()
    grown: set[str] = set()
    for argument in atom.arguments:
        if argument.ast_type != ast.ASTType.BinaryOperation or argument.operator_type not in _GROWING:
            continue
        operands = [argument.left] if argument.operator_type == ast.BinaryOperator.Minus else [argument.left, argument.right]
        for operand in operands:
            if operand.ast_type == ast.ASTType.Variable and operand.name != "_":
                grown.add(operand.name)
    return grown


def _variables(node: ast.AST) -> Iterator[str]:
    for child in _nodes(node):
        if child.ast_type == ast.ASTType.Variable and child.name != "_":
            yield child.name


def _nodes(node: ast.AST) -> Iterator[ast.AST]:
    yield node
    for key in node.child_keys:
        value = getattr(node, key)
        if isinstance(value, ast.AST):
            yield from _nodes(value)
        elif value is not None and not isinstance(value, (str, int)):
            for item in value:
                if isinstance(item, ast.AST):
                    yield from _nodes(item)
