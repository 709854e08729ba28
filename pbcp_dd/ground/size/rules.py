"""The rules of the grounded parts of a program, each read once into a :class:`Shape`: what
it binds (positive body atoms, comparisons, conditions) and what it derives; and the values
of the program's `#const` definitions."""

from __future__ import annotations

import threading
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import clingo
from clingo import ast

from ...errors import SourceLocation
from ...lang.program import BASE_PART, INIT_PART
from .terms import VAR, Atom, Evaluator, Term, atom_of, native, read_term, variables_of
from .values import Predicate, Value

_cache: dict[tuple[int, bool], tuple[Sequence[ast.AST], list[Shape], list[ast.AST]]] = {}
_cache_lock = threading.Lock()


def read_rules(statements: Sequence[ast.AST], with_init: bool) -> tuple[list[Shape], list[ast.AST]]:
    """The rules of the grounded parts, read once per program (D0, D1 and D_init share them)."""
    key = (id(statements), with_init)
    with _cache_lock:
        cached = _cache.get(key)
        if cached is not None and cached[0] is statements:
            return cached[1], cached[2]
        rules, definitions = _rules_of(statements, with_init)
        shapes = [shape_of(rule) for rule in rules]
        if len(_cache) >= 8:
            _cache.clear()
        _cache[key] = (statements, shapes, definitions)
        return shapes, definitions


def _rules_of(statements: Sequence[ast.AST], with_init: bool) -> tuple[list[ast.AST], list[ast.AST]]:
    parts = {BASE_PART, INIT_PART} if with_init else {BASE_PART}
    current = BASE_PART
    rules: list[ast.AST] = []
    definitions: list[ast.AST] = []
    for statement in statements:
        kind = statement.ast_type
        if kind == ast.ASTType.Program:
            current = statement.name
        elif kind == ast.ASTType.Definition:
            definitions.append(statement)
        elif current not in parts:
            continue
        elif kind == ast.ASTType.External:
            rules.append(statement)
        elif kind == ast.ASTType.Rule:
            head = statement.head
            if not len(statement.body) and head.ast_type == ast.ASTType.Literal \
                    and head.atom.ast_type == ast.ASTType.SymbolicAtom and head.atom.symbol.ast_type == ast.ASTType.Pool:
                rules.append(statement)  # facts `sort(a; b; ...)`: read as they are (see shape_of)
            else:
                rules.extend(statement.unpool())
    return rules, definitions


def constant_values(definitions: Sequence[ast.AST], overrides: Mapping[str, str], horizon: int) -> dict[str, Value]:
    """`#const` values, overridden by `-c` ones and `m`, evaluated in order."""
    given: dict[str, Value] = {"m": horizon}
    for name, text in overrides.items():
        try:
            given[name] = native(clingo.parse_term(text.strip()))
        except (RuntimeError, ValueError):
            given[name] = ('"', text.strip())
    values = dict(given)
    for definition in definitions:
        if definition.name in given:
            continue
        found = Evaluator(values).values(read_term(definition.value))
        if found is not None and found.items is not None and len(found.items) == 1:
            values[definition.name] = next(iter(found.items))
    return values


@dataclass
class Shape:
    """What a rule binds and derives, read once from its AST."""

    statement: ast.AST
    location: SourceLocation | None
    positive: list[Atom]
    """The positive body atoms outside conditions."""
    comparisons: list[tuple[Term, ast.ComparisonOperator, Term]]
    expansions: list[list[Atom]]
    """The positive condition atoms of each body conditional literal and aggregate element."""
    heads: list[tuple[Atom, list[Atom]]]
    """Head atoms with the positive condition atoms of their element (for local variables)."""
    globals_: list[str]
    body_atoms: list[Predicate]
    """The predicates of the body's atoms (positive or negative) outside conditions."""
    copies: int
    """Alternatives of a pooled fact `sort(a; b; c).` (one ground rule each)."""
    literal_head: bool
    fact: bool
    aggregated: set[str]
    """Variables an aggregate's guard assigns (`X = #count{...}`)."""

    def depends_on(self) -> set[Predicate]:
        """The predicates whose atoms bind this rule's variables."""
        found = {p for p, _ in self.positive}
        for condition in self.expansions:
            found.update(p for p, _ in condition)
        for _, condition in self.heads:
            found.update(p for p, _ in condition)
        return found


def shape_of(statement: ast.AST) -> Shape:
    positive: list[Atom] = []
    comparisons: list[tuple[Term, ast.ComparisonOperator, Term]] = []
    expansions: list[list[Atom]] = []
    heads: list[tuple[Atom, list[Atom]]] = []
    global_terms: list[Term] = []
    body_atoms: list[Predicate] = []
    copies = 0
    literal_head = False
    aggregated: set[str] = set()

    def add_head(node: ast.AST, condition: list[Atom]) -> Term:
        term = read_term(node)
        atom = atom_of(term)
        if atom is not None:
            heads.append((atom, condition))
        return term

    if statement.ast_type == ast.ASTType.External:
        global_terms.append(add_head(statement.atom.symbol, []))
        body = statement.body
    else:
        body = statement.body
        head = statement.head
        if head.ast_type == ast.ASTType.Literal:
            literal_head = True
            if head.atom.ast_type == ast.ASTType.SymbolicAtom:
                symbol = head.atom.symbol
                alternatives = list(symbol.arguments) if symbol.ast_type == ast.ASTType.Pool else [symbol]
                for alternative in alternatives:
                    global_terms.append(add_head(alternative, []))
                copies = len(alternatives)
            elif head.atom.ast_type == ast.ASTType.Comparison:
                global_terms.append(read_term(head.atom.term))
                global_terms.extend(read_term(g.term) for g in head.atom.guards)
        elif head.ast_type in (ast.ASTType.Disjunction, ast.ASTType.Aggregate):
            for element in head.elements:
                if element.literal.atom.ast_type == ast.ASTType.SymbolicAtom:
                    add_head(element.literal.atom.symbol, _positive_atoms(element.condition))
            if head.ast_type == ast.ASTType.Aggregate:
                global_terms.extend(read_term(g.term) for g in (head.left_guard, head.right_guard) if g is not None)
        elif head.ast_type == ast.ASTType.HeadAggregate:
            for element in head.elements:
                literal = element.condition.literal
                if literal.atom.ast_type == ast.ASTType.SymbolicAtom:
                    add_head(literal.atom.symbol, _positive_atoms(element.condition.condition))
            global_terms.extend(read_term(g.term) for g in (head.left_guard, head.right_guard) if g is not None)
    for literal in body:
        if literal.ast_type == ast.ASTType.ConditionalLiteral:
            expansions.append(_positive_atoms(literal.condition))
            continue
        atom = literal.atom
        kind = atom.ast_type
        if kind == ast.ASTType.SymbolicAtom:
            term = read_term(atom.symbol)
            global_terms.append(term)
            found = atom_of(term)
            if found is not None:
                body_atoms.append(found[0])
                if literal.sign == ast.Sign.NoSign:
                    positive.append(found)
        elif kind == ast.ASTType.Comparison:
            terms = [read_term(atom.term), *(read_term(g.term) for g in atom.guards)]
            global_terms.extend(terms)
            if literal.sign == ast.Sign.NoSign:
                comparisons.extend((terms[i], g.comparison, terms[i + 1]) for i, g in enumerate(atom.guards))
        elif kind in (ast.ASTType.BodyAggregate, ast.ASTType.Aggregate):
            for g in (atom.left_guard, atom.right_guard):
                if g is not None:
                    term = read_term(g.term)
                    global_terms.append(term)
                    if g.comparison == ast.ComparisonOperator.Equal and term[0] == VAR:
                        aggregated.add(term[1])
            for element in atom.elements:
                expansions.append(_positive_atoms(element.condition))
    names = list(dict.fromkeys(name for term in global_terms for name in variables_of(term)))
    fact = statement.ast_type == ast.ASTType.Rule and literal_head and not len(body)
    return Shape(statement, _location(statement), positive, comparisons, expansions, heads, names, body_atoms,
                  copies, literal_head, fact, aggregated)


def _positive_atoms(condition: Iterable[ast.AST]) -> list[Atom]:
    found = []
    for literal in condition:
        if literal.ast_type == ast.ASTType.Literal and literal.sign == ast.Sign.NoSign \
                and literal.atom.ast_type == ast.ASTType.SymbolicAtom:
            atom = atom_of(read_term(literal.atom.symbol))
            if atom is not None:
                found.append(atom)
    return found


def _location(statement: ast.AST) -> SourceLocation | None:
    begin = statement.location.begin
    if not begin.filename or begin.filename.startswith("<"):
        return None
    return SourceLocation(begin.filename, begin.line, begin.column)
