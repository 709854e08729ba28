"""The rules the translation of a description consists of: typed, each carrying the span of
the declaration or law it comes from.

A rule is written as LPMLN text only for `pbcp-dd translate` (``str(rule)``); the grounder
gets clingo's AST of it (:meth:`Rule.statement`), built here, every node located at the
rule's span.  Terms, atoms and body elements are the few shapes the translation writes.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

import clingo
from clingo import ast

from ..source import Span, located_error

# --- terms ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Variable:
    name: str

    def __str__(self) -> str:
        return self.name

    def term(self, location: ast.Location) -> ast.AST:
        return ast.Variable(location, self.name)


@dataclass(frozen=True)
class Ground:
    """A ground term in clingo syntax: an object (`coffee`, `cell(1,2)`), a number, a
    string (`"1/3"`), `t`, `f`, `na`, `m`, or a predicate name used as a term."""

    text: str

    def __str__(self) -> str:
        return self.text

    def term(self, location: ast.Location) -> ast.AST:
        return _symbol_term(clingo.parse_term(self.text), location)


@dataclass(frozen=True)
class Function:
    """`name(arguments)`; the name "" is a tuple (`(a,)`, `(a,b)`, `()`)."""

    name: str
    arguments: tuple[Term, ...]

    def __str__(self) -> str:
        texts = [str(a) for a in self.arguments]
        if not self.name:
            return f"({','.join(texts)}{',' if len(texts) == 1 else ''})"
        return f"{self.name}({','.join(texts)})"

    def term(self, location: ast.Location) -> ast.AST:
        return ast.Function(location, self.name, [a.term(location) for a in self.arguments], False)


_OPERATORS = {"+": ast.BinaryOperator.Plus, "-": ast.BinaryOperator.Minus,
              "*": ast.BinaryOperator.Multiplication, "**": ast.BinaryOperator.Power}


@dataclass(frozen=True)
class Operation:
    """`left op right`: spaced and in parentheses for the description's arithmetic
    (`(X_u_i + 1)`), tight for the translation's own (`X_I+1`, the interval `0..m`)."""

    operator: str
    left: Term
    right: Term
    spaced: bool = True

    def __str__(self) -> str:
        if self.spaced:
            return f"({self.left} {self.operator} {self.right})"
        return f"{self.left}{self.operator}{self.right}"

    def term(self, location: ast.Location) -> ast.AST:
        left, right = self.left.term(location), self.right.term(location)
        if self.operator == "..":
            return ast.Interval(location, left, right)
        return ast.BinaryOperation(location, _OPERATORS[self.operator], left, right)


@dataclass(frozen=True)
class Negative:
    """`-(operand)`."""

    operand: Term

    def __str__(self) -> str:
        return f"-({self.operand})"

    def term(self, location: ast.Location) -> ast.AST:
        return ast.UnaryOperation(location, ast.UnaryOperator.Minus, self.operand.term(location))


Term = Variable | Ground | Function | Operation | Negative


@dataclass(frozen=True)
class Pool:
    """`a; b; c` as an argument of an atom: an atom for each."""

    alternatives: tuple[Term, ...]

    def __str__(self) -> str:
        return "; ".join(str(a) for a in self.alternatives)

STEP = Variable("X_I")
NEXT_STEP = Operation("+", STEP, Ground("1"), spaced=False)


CLINGO_INTEGERS = range(-(2**31), 2**31)
"""The integers clingo's terms hold (32 bits); bigger ones wrap around in clingo."""


def fits_clingo(value: Fraction) -> bool:
    """Whether `value` is an integer clingo can hold, or a fraction (written as a string)."""
    return value.denominator != 1 or value.numerator in CLINGO_INTEGERS


def check_clingo_integer(value: Fraction, span: Span | None, what: str) -> None:
    """A located error when `value` is an integer clingo cannot hold."""
    if not fits_clingo(value):
        raise located_error(f"{what} {value} is outside clingo's integers "
                            f"({CLINGO_INTEGERS.start:,}..{CLINGO_INTEGERS.stop - 1:,})", span,
                            "clingo computes with 32-bit integers, and a bigger number would wrap around: "
                            "scale the numbers (thousands instead of units, for example)")


def number(value: Fraction) -> Ground:
    """A number as clingo reads it: an integer, or the string of a fraction ("1/3")."""
    return Ground(str(value.numerator) if value.denominator == 1 else f'"{value.numerator}/{value.denominator}"')


def pool(alternatives: Sequence[Term]) -> Term | Pool:
    return alternatives[0] if len(alternatives) == 1 else Pool(tuple(alternatives))


def _symbol_term(symbol: clingo.Symbol, location: ast.Location) -> ast.AST:
    """A ground term as clingo's parser builds it."""
    if symbol.type == clingo.SymbolType.Number and CLINGO_INTEGERS.start < symbol.number < 0:
        return ast.UnaryOperation(location, ast.UnaryOperator.Minus,
                                  ast.SymbolicTerm(location, clingo.Number(-symbol.number)))
    if symbol.type == clingo.SymbolType.Function and (symbol.arguments or not symbol.name):
        return ast.Function(location, symbol.name, [_symbol_term(a, location) for a in symbol.arguments], False)
    return ast.SymbolicTerm(location, symbol)


# --- atoms and body elements -----------------------------------------------------------------


@dataclass(frozen=True)
class Atom:
    """`predicate(arguments)`; `spaced` writes `, ` between the arguments."""

    predicate: str
    arguments: tuple[Term | Pool, ...] = ()
    spaced: bool = False

    def __str__(self) -> str:
        if not self.arguments:
            return self.predicate
        return f"{self.predicate}({(', ' if self.spaced else ',').join(str(a) for a in self.arguments)})"

    def literal(self, location: ast.Location, sign: int = ast.Sign.NoSign) -> ast.AST:
        return ast.Literal(location, sign, self.atom(location))

    def atom(self, location: ast.Location) -> ast.AST:
        choices = [a.alternatives if isinstance(a, Pool) else (a,) for a in self.arguments]
        functions = [ast.Function(location, self.predicate, [a.term(location) for a in arguments], False)
                     for arguments in itertools.product(*choices)]
        return ast.SymbolicAtom(functions[0] if len(functions) == 1 else ast.Pool(location, functions))


_SIGNS = {0: "", 1: "not ", 2: "not not "}


@dataclass(frozen=True)
class Literal:
    """An atom, `not` atom (negation 1) or `not not` atom (negation 2)."""

    atom: Atom
    negation: int = 0

    def __str__(self) -> str:
        return _SIGNS[self.negation] + str(self.atom)

    def element(self, location: ast.Location) -> ast.AST:
        return self.atom.literal(location, self.negation)


_COMPARISONS = {"=": ast.ComparisonOperator.Equal, "==": ast.ComparisonOperator.Equal, "!=": ast.ComparisonOperator.NotEqual,
                "<": ast.ComparisonOperator.LessThan, "<=": ast.ComparisonOperator.LessEqual,
                ">": ast.ComparisonOperator.GreaterThan, ">=": ast.ComparisonOperator.GreaterEqual}


@dataclass(frozen=True)
class Comparison:
    operator: str
    left: Term
    right: Term

    def __str__(self) -> str:
        return f"{self.left} {self.operator} {self.right}"

    def element(self, location: ast.Location) -> ast.AST:
        guard = ast.Guard(_COMPARISONS[self.operator], self.right.term(location))
        return ast.Literal(location, ast.Sign.NoSign, ast.Comparison(self.left.term(location), [guard]))


@dataclass(frozen=True)
class Conditional:
    """`literal : condition, ...` (last in a body); `after_semicolon` writes `; ` before it."""

    literal: Literal
    condition: tuple[Literal, ...]
    after_semicolon: bool = False

    def __str__(self) -> str:
        return f"{self.literal} : {', '.join(str(c) for c in self.condition)}"

    def element(self, location: ast.Location) -> ast.AST:
        return ast.ConditionalLiteral(location, self.literal.element(location),
                                      [c.element(location) for c in self.condition])


@dataclass(frozen=True)
class TwoOf:
    """`2 { atom : condition; ... }`: at least two of the atoms hold."""

    elements: tuple[tuple[Atom, tuple[Literal, ...]], ...]

    def __str__(self) -> str:
        texts = [str(atom) + (" : " + ", ".join(str(c) for c in condition) if condition else "")
                 for atom, condition in self.elements]
        return "2 { " + "; ".join(texts) + " }"

    def element(self, location: ast.Location) -> ast.AST:
        elements = [ast.ConditionalLiteral(location, atom.literal(location), [c.element(location) for c in condition])
                    for atom, condition in self.elements]
        guard = ast.Guard(ast.ComparisonOperator.LessEqual, ast.SymbolicTerm(location, clingo.Number(2)))
        return ast.Literal(location, ast.Sign.NoSign, ast.Aggregate(location, guard, elements, None))


@dataclass(frozen=True)
class TwoValues:
    """`#count { V : atom } >= 2`: the atom holds for two values of V."""

    variable: Variable
    atom: Atom

    def __str__(self) -> str:
        return f"#count {{ {self.variable} : {self.atom} }} >= 2"

    def element(self, location: ast.Location) -> ast.AST:
        element = ast.BodyAggregateElement([self.variable.term(location)], [self.atom.literal(location)])
        guard = ast.Guard(ast.ComparisonOperator.LessEqual, ast.SymbolicTerm(location, clingo.Number(2)))
        aggregate = ast.BodyAggregate(location, guard, ast.AggregateFunction.Count, [element], None)
        return ast.Literal(location, ast.Sign.NoSign, aggregate)


BodyElement = Literal | Comparison | Conditional | TwoOf | TwoValues


@dataclass(frozen=True)
class Choice:
    """`{a; b}`: any of the atoms may hold."""

    atoms: tuple[Atom, ...]

    def __str__(self) -> str:
        return "{" + "; ".join(str(a) for a in self.atoms) + "}"

    def head(self, location: ast.Location) -> ast.AST:
        elements = [ast.ConditionalLiteral(location, a.literal(location), []) for a in self.atoms]
        return ast.Aggregate(location, None, elements, None)


Head = Atom | Choice


def atoms_in(element: Head | BodyElement) -> list[Atom]:
    """The atoms of a head or a body element, in order."""
    if isinstance(element, Atom):
        return [element]
    if isinstance(element, Choice):
        return list(element.atoms)
    if isinstance(element, Literal):
        return [element.atom]
    if isinstance(element, Conditional):
        return [element.literal.atom, *(c.atom for c in element.condition)]
    if isinstance(element, TwoOf):
        return [a for atom, condition in element.elements for a in (atom, *(c.atom for c in condition))]
    if isinstance(element, TwoValues):
        return [element.atom]
    return []


# --- statements ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Rule:
    """A rule of the translation: head (None for a constraint), body, the probability p of a
    pf or initpf declaration's weight ln(p), whether it belongs to D_init, and the span of
    the declaration or law it comes from."""

    head: Head | None
    body: tuple[BodyElement, ...] = ()
    probability: Fraction | None = None
    init: bool = False
    span: Span | None = None

    @property
    def weight(self) -> str | None:
        """The weight as written, `@log(p)`."""
        p = self.probability
        return None if p is None else f"@log({p.numerator}/{p.denominator})"

    def __str__(self) -> str:
        body = "".join(("; " if isinstance(e, Conditional) and e.after_semicolon else ", ") + str(e)
                       for e in self.body)[2:]
        prefix = f"{self.weight} " if self.weight else ""
        if self.head is None:
            return f"{prefix}:- {body}."
        return f"{prefix}{self.head} :- {body}." if body else f"{prefix}{self.head}."

    def statement(self, location: ast.Location) -> ast.AST:
        if self.head is None:
            head = ast.Literal(location, ast.Sign.NoSign, ast.BooleanConstant(False))
        elif isinstance(self.head, Choice):
            head = self.head.head(location)
        else:
            head = self.head.literal(location)
        return ast.Rule(location, head, [e.element(location) for e in self.body])


@dataclass(frozen=True)
class Defined:
    """`#defined predicate/arity.`: no warning about a predicate no rule may derive."""

    predicate: str
    arity: int
    span: Span | None = None

    def __str__(self) -> str:
        return f"#defined {self.predicate}/{self.arity}."

    def statement(self, location: ast.Location) -> ast.AST:
        return ast.Defined(location, self.predicate, self.arity, True)


@dataclass(frozen=True)
class Part:
    """`#program name.`: the rules after it belong to that part (`init` is D_init)."""

    name: str
    span: Span | None = None

    def __str__(self) -> str:
        return f"#program {self.name}."

    def statement(self, location: ast.Location) -> ast.AST:
        return ast.Program(location, self.name, [])


@dataclass(frozen=True)
class Comment:
    """A comment line (clingo keeps comments in its AST), or an empty line (text only)."""

    text: str = ""
    span: Span | None = None

    def __str__(self) -> str:
        return self.text

    def statement(self, location: ast.Location) -> ast.AST:
        return ast.Comment(location, self.text, ast.CommentType.Line)


Line = Rule | Defined | Part | Comment

ACTION_STEP = Literal(Atom("pbcp_astep", (STEP,)))
"""`pbcp_astep(X_I)`: X_I is a step with a successor (i < m)."""
EVERY_STEP = Literal(Atom("pbcp_step", (STEP,)))
"""`pbcp_step(X_I)`: X_I is a step (i <= m)."""
