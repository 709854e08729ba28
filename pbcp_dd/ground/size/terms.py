"""Terms read once from clingo's AST into tuples (attribute access on the AST is slow), and
their values when the variables range over value sets.

A term is a tuple whose first entry is its kind (:data:`VALUE`, :data:`VAR`, :data:`FUN`,
...); :class:`Evaluator` gives the :class:`~.values.Values` of a term under given variable
values and constants.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

from clingo import ast
from clingo.symbol import Symbol, SymbolType

from .values import NOTHING, UNBOUNDED, Predicate, Value, Values, binary, interval, product, unary

VALUE, VAR, FUN, POOL, INTERVAL, BIN, UN, OTHER = range(8)

Term = tuple[Any, ...]
Atom = tuple[Predicate, tuple[Term, ...]]


def read_term(node: ast.AST) -> Term:
    kind = node.ast_type
    if kind == ast.ASTType.SymbolicTerm:
        symbol = node.symbol
        if symbol.type == SymbolType.Function and symbol.arguments:
            return (FUN, symbol.name, tuple((VALUE, native(a)) for a in symbol.arguments))
        return (VALUE, native(symbol))
    if kind == ast.ASTType.Variable:
        return (VAR, node.name)
    if kind == ast.ASTType.Function:
        arguments = tuple(read_term(a) for a in node.arguments)
        return (FUN, node.name, arguments) if arguments or not node.name else (VALUE, node.name)
    if kind == ast.ASTType.Pool:
        return (POOL, tuple(read_term(a) for a in node.arguments))
    if kind == ast.ASTType.Interval:
        return (INTERVAL, read_term(node.left), read_term(node.right))
    if kind == ast.ASTType.BinaryOperation:
        return (BIN, node.operator_type, read_term(node.left), read_term(node.right))
    if kind == ast.ASTType.UnaryOperation:
        return (UN, node.operator_type, read_term(node.argument))
    return (OTHER,)


def atom_of(term: Term) -> Atom | None:
    """The predicate and arguments of an atom's term (`-p(X)` is predicate `-p`)."""
    if term[0] == FUN:
        return (term[1], len(term[2])), term[2]
    if term[0] == VALUE and isinstance(term[1], str):
        return (term[1], 0), ()
    if term[0] == UN and term[1] == ast.UnaryOperator.Minus:
        inner = atom_of(term[2])
        if inner is not None:
            return ("-" + inner[0][0], inner[0][1]), inner[1]
    return None


def variables_of(term: Term) -> Iterator[str]:
    kind = term[0]
    if kind == VAR:
        if term[1] != "_":
            yield term[1]
    elif kind in (FUN, POOL):
        for argument in term[-1]:
            yield from variables_of(argument)
    elif kind == INTERVAL:
        yield from variables_of(term[1])
        yield from variables_of(term[2])
    elif kind in (BIN, UN):
        for part in term[2:]:
            yield from variables_of(part)


def native(symbol: Symbol) -> Value:
    kind = symbol.type
    if kind == SymbolType.Number:
        return symbol.number
    if kind == SymbolType.String:
        return ('"', symbol.string)
    if kind == SymbolType.Function:
        arguments = symbol.arguments
        value: Value = (symbol.name, *(native(a) for a in arguments)) if arguments or not symbol.name else symbol.name
        return value if symbol.positive else ("-", value)
    return ("#", str(symbol))  # #inf, #sup


class Evaluator:
    """The values of a term when its variables range over given value sets."""

    def __init__(self, constants: Mapping[str, Value], variables: Mapping[str, Values] | None = None) -> None:
        self.constants = constants
        self.variables = variables or {}

    def values(self, term: Term) -> Values | None:
        """The term's values (None: a variable without values)."""
        kind = term[0]
        if kind == VALUE:
            value = term[1]
            return Values.of([self.constants.get(value, value) if isinstance(value, str) else value])
        if kind == VAR:
            return UNBOUNDED if term[1] == "_" else self.variables.get(term[1])
        if kind == FUN:
            arguments = [self.values(a) for a in term[2]]
            if any(a is None for a in arguments):
                return None
            return product(term[1], [a for a in arguments if a is not None])
        if kind == POOL:
            result = NOTHING
            for argument in term[1]:
                found = self.values(argument)
                if found is None:
                    return None
                result = result.union(found)
            return result
        if kind == INTERVAL:
            low, high = self.values(term[1]), self.values(term[2])
            return None if low is None or high is None else interval(low, high)
        if kind == BIN:
            left, right = self.values(term[2]), self.values(term[3])
            return None if left is None or right is None else binary(term[1], left, right)
        if kind == UN:
            argument = self.values(term[2])
            if argument is None or argument.items is None:
                return argument
            return Values.of(unary(term[1], value) for value in argument.items)
        return UNBOUNDED
