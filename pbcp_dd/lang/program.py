"""The internal LPMLN program every front end produces and every compiler consumes.

An :class:`LpmlnProgram` is clingo's AST of the input with each soft rule already rewritten
into hard rules plus an auxiliary atom (the translation of Lee, Talsania and Wang 2017):

    w : H :- B.          becomes       H :- B, not __pbcp_unsat(k, (X1,...,Xn)).
                                       __pbcp_unsat(k, (X1,...,Xn)) :- B, not H.

where ``X1..Xn`` are the rule's global variables, so that every ground instance of the
soft rule gets its own atom.  The stable models of the rewritten program are exactly the
LPMLN stable models of the input (those that satisfy every hard rule), and a model's
weight is ``exp(sum of w over the soft rules it satisfies)``, i.e. ``exp(w)`` for every
ground instance whose ``__pbcp_unsat`` atom is false.  The weights live in
:attr:`LpmlnProgram.soft_rules`, indexed by ``k``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

from clingo import ast
from clingo.symbol import SymbolType

from ..errors import SourceLocation

UNSAT_PREDICATE = "__pbcp_unsat"
"""Name of the auxiliary atom that is true exactly when a ground soft rule is violated."""

INIT_PART = "init"
"""The `#program` part holding D_init (initial static laws and initpf declarations)."""

BASE_PART = "base"
"""The `#program` part holding D_m."""


@dataclass(frozen=True)
class SoftRule:
    """A weighted rule of the input: its LPMLN weight and where it was written."""

    index: int
    weight: float
    text: str
    location: SourceLocation
    probability: Fraction | None = None
    """The p of `@log(p)` when it is rational, kept for exact reporting."""

    def factor_satisfied(self) -> float:
        """Relative weight of a model that satisfies a ground instance (violating ones get 1).

        The pair (satisfied, violated) is scaled so that both factors are at most one:
        ``(exp(w), 1)`` for ``w <= 0`` and ``(1, exp(-w))`` for ``w > 0``; the common
        factor cancels in every probability.
        """
        return math.exp(self.weight) if self.weight <= 0 else 1.0

    def factor_violated(self) -> float:
        """Relative weight of a model that violates a ground instance of this rule."""
        return 1.0 if self.weight <= 0 else math.exp(-self.weight)

    def exact_factors(self) -> tuple[Fraction, Fraction] | None:
        """(satisfied, violated) factors as fractions, when the weight is ln of a rational."""
        p = self.probability
        if p is None:
            return None
        return (p, Fraction(1)) if p <= 1 else (Fraction(1), 1 / p)


@dataclass(frozen=True)
class LpmlnProgram:
    """A parsed LPMLN program, ready for grounding.

    `statements` are clingo AST statements (soft rules already rewritten, locations naming
    the real files); `constants` are the `-c NAME=VALUE` definitions to pass to clingo;
    `head_locations` maps a predicate signature to the first rule that can derive it, so
    that errors about ground atoms can point at the source.
    """

    statements: tuple[ast.AST, ...]
    soft_rules: tuple[SoftRule, ...]
    sources: tuple[str, ...]
    constants: Mapping[str, str] = field(default_factory=dict)
    head_locations: Mapping[tuple[str, int], SourceLocation] = field(default_factory=dict)
    parts: frozenset[str] = frozenset({BASE_PART})
    at_most_one_action: bool = False
    """Add the paper's C(m) to every grounding: at most one action is true at each step."""

    @functools.cached_property
    def idle_predicates(self) -> frozenset[tuple[str, int]]:
        """Predicates that only normal rules derive and no rule reads (in no body, no choice,
        no disjunction, no `#external`): the rest of the program is a splitting set below
        them, so their atoms follow from the other atoms and change none of them."""
        read: set[tuple[str, int]] = set()
        chosen: set[tuple[str, int]] = set()
        derived: set[tuple[str, int]] = set()
        for statement in self.statements:
            if statement.ast_type == ast.ASTType.Rule:
                head = statement.head
                if head.ast_type == ast.ASTType.Literal and head.sign == ast.Sign.NoSign:
                    derived.update(_predicates(head))
                else:
                    chosen.update(_predicates(head))
                for literal in statement.body:
                    read.update(_predicates(literal))
            elif statement.ast_type == ast.ASTType.External:
                chosen.update(_predicates(statement.atom))
                read.update(p for b in statement.body for p in _predicates(b))
        return frozenset(derived - read - chosen)

    @property
    def has_init(self) -> bool:
        """Whether the program has a `#program init.` part (D_init)."""
        return INIT_PART in self.parts

    def location_of(self, predicate: str, arity: int) -> SourceLocation | None:
        """Return where a rule with head predicate `predicate/arity` is first written."""
        return self.head_locations.get((predicate, arity))


def _predicates(node: ast.AST) -> list[tuple[str, int]]:
    """The predicates of the atoms anywhere inside an AST node."""
    found: list[tuple[str, int]] = []
    stack = [node]
    while stack:
        current = stack.pop()
        if current.ast_type == ast.ASTType.SymbolicAtom:
            symbol = current.symbol
            while symbol.ast_type == ast.ASTType.UnaryOperation:  # classical negation
                symbol = symbol.argument
            if symbol.ast_type == ast.ASTType.Function:
                found.append((symbol.name, len(symbol.arguments)))
            elif symbol.ast_type == ast.ASTType.SymbolicTerm and symbol.symbol.type == SymbolType.Function:
                found.append((symbol.symbol.name, len(symbol.symbol.arguments)))
            continue
        for key in current.child_keys:
            child = getattr(current, key)
            if isinstance(child, ast.AST):
                stack.append(child)
            elif isinstance(child, Sequence) and not isinstance(child, str):
                stack.extend(c for c in child if isinstance(c, ast.AST))
    return found


def relocated(statement: ast.AST, move: Callable[[ast.Location], ast.Location]) -> ast.AST:
    """The statement with `move` applied to its location and to those of all nodes inside it."""
    return _Relocation(move)(statement)


class _Relocation(ast.Transformer):
    def __init__(self, move: Callable[[ast.Location], ast.Location]) -> None:
        self.move = move

    def visit(self, ast: ast.AST, *args: Any, **kwargs: Any) -> ast.AST:
        node = ast
        update = self.visit_children(node)
        if "location" in node.keys():  # noqa: SIM118 (AST is not a dict)
            update["location"] = self.move(node.location)
        return node.update(**update)
