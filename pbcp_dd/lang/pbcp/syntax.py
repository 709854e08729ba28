"""The abstract syntax of the pBC+ surface language: frozen nodes, each with its source span
(the arithmetic expressions are those of :mod:`pbcp_dd.lang.arithmetic`).

Names are resolved later (:mod:`pbcp_dd.lang.pbcp.translate`): in the paper's notation a
capitalized name may be a constant (``ItemReq``) or an object, a lowercase one a variable
(``i``), so the parser leaves that to the declarations.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..arithmetic import Arithmetic, Call, Expression, Minus, Number, Reference
from ..source import NO_SPAN, Span

__all__ = [
    "NO_SPAN", "And", "Arithmetic", "Call", "Choice", "Comparison", "Condition", "ConstantGroup",
    "ConstantSignature", "Declaration", "Distribution", "Entry", "Expression", "Formula", "HeadItem",
    "Interval", "KindWord", "Law", "Literal", "Minus", "Name", "Not", "NotApplicable", "Number", "ObjectGroup",
    "ObjectItem", "Or", "Parameter", "Program", "Reference", "SortName", "Span", "Statement", "Term",
    "Truth", "VariableGroup",
]


# --- terms and expressions -----------------------------------------------------------------


@dataclass(frozen=True)
class Name:
    """`name` or `name(arg, ...)`: a constant, an object, a variable or a parameter."""

    name: str
    arguments: tuple[Term, ...] = ()
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class NotApplicable:
    """NA, the default value of observation constants."""

    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class Interval:
    """`low..high` inside an object declaration."""

    low: Expression
    high: Expression
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


Term = Name | Number | NotApplicable | Interval


@dataclass(frozen=True)
class Condition:
    """`left op right` in a where clause or an object declaration."""

    operator: str
    left: Expression
    right: Expression
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


# --- formulas -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Literal:
    """`c` (`c = true` or a comparison), `~c` (`c = false`), or `c = v` (v may be true/false)."""

    term: Term
    value: Term | Truth | None = None
    tilde: bool = False
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class Comparison:
    operator: str
    left: Term
    right: Term
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class Not:
    operand: Formula
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class And:
    operands: tuple[Formula, ...]
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class Or:
    operands: tuple[Formula, ...]
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class Truth:
    value: bool
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


Formula = Literal | Comparison | Not | And | Or | Truth


# --- heads ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Choice:
    """`{c = v}`: c = v may be true (a default)."""

    literal: Literal
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class Entry:
    """`value: probability [where ...]` in a distribution."""

    value: Term
    probability: Expression
    where: tuple[Condition, ...] = ()
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class Distribution:
    """`c = {v1: p1, ...}`: the head of a pf or initpf declaration."""

    constant: Term
    entries: tuple[Entry, ...]
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


HeadItem = Literal | Choice | Truth | Distribution


# --- laws -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Law:
    """Any causal law; `kind` is caused, inertial, exogenous, default, nonexecutable,
    initially, observed, reward, noconcurrency, exactly_one_action (`exactly one action.`)
    or at_least_one_action (`at least one action.`).

    `head` holds the head items of `caused` (several for a conjunction), the literal of
    `default`, `initially` and `observed`; `formula` the formula of `nonexecutable`;
    `constants` the constants of `inertial` and `exogenous`; `value` the reward.
    """

    kind: str
    head: tuple[HeadItem, ...] = ()
    if_: Formula | None = None
    after: Formula | None = None
    unless: tuple[Term, ...] = ()
    where: tuple[Condition, ...] = ()
    formula: Formula | None = None
    constants: tuple[Term, ...] = ()
    value: Expression | None = None
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


# --- declarations ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ObjectItem:
    term: Term
    condition: Condition | None = None
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class ConstantSignature:
    name: str
    argument_sorts: tuple[str, ...] = ()
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class KindWord:
    """The kind of a constant as written, `inertialFluent(item)`, `action`, `pf(answer)` ...
    (what it means: :class:`pbcp_dd.lang.pbcp.symbols.PbcpKind`)."""

    name: str
    sort: str | None = None
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class Declaration:
    """`:- sorts/objects/constants/variables/parameters/remove ...`.

    `groups` holds, per kind of declaration: sort names; (object items, sort); (constant
    signatures, kind); (variable names, sort); (parameter, expression); removed terms.
    """

    kind: str
    groups: tuple[object, ...]
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class SortName:
    name: str
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class ObjectGroup:
    items: tuple[ObjectItem, ...]
    sort: str
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class ConstantGroup:
    signatures: tuple[ConstantSignature, ...]
    kind: KindWord
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class VariableGroup:
    names: tuple[str, ...]
    sort: str
    span: Span = field(default=NO_SPAN, compare=False, repr=False)


@dataclass(frozen=True)
class Parameter:
    """`name = value`, or the entry `name(i, ...) = value` of a table of numbers."""

    name: str
    value: Expression
    span: Span = field(default=NO_SPAN, compare=False, repr=False)
    indices: tuple[Expression, ...] = ()


Statement = Declaration | Law


@dataclass(frozen=True)
class Program:
    statements: tuple[Statement, ...]
    path: str = field(default="<input>", compare=False)
    source: str = field(default="", compare=False, repr=False)
