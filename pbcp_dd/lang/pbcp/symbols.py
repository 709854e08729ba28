"""The symbols of a pBC+ description: its constants, sorts, objects, variables and parameters,
and how ground values are written (in clingo, and as the user wrote them)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction

from ..constants import Kind
from ..source import Span
from .syntax import Name, Number, Term

BOOLEAN = "boolean"
# declared kind -> (pBC+ kind, the kind of its LPMLN predicate)
KINDS = {
    "inertialFluent": ("regular", Kind.FLUENT),
    "simpleFluent": ("regular", Kind.FLUENT),
    "sdFluent": ("sd", Kind.FLUENT),
    "rigid": ("rigid", Kind.RIGID),
    "action": ("action", Kind.ACTION),
    "exogenousAction": ("action", Kind.ACTION),
    "pf": ("pf", Kind.PF),
    "initpf": ("initpf", Kind.INITPF),
    "observation": ("observation", Kind.OBSERVATION),
}
_LPMLN_KIND = {pbcp_kind: kind for pbcp_kind, kind in KINDS.values()}
KIND_WORDS = {
    "regular": "regular fluent", "sd": "statically determined fluent", "rigid": "rigid constant",
    "action": "action", "pf": "pf constant", "initpf": "initpf constant", "observation": "observation constant",
}


@dataclass(frozen=True)
class ConstantInfo:
    """A declared constant: its kind, the sorts of its arguments and of its values."""

    name: str
    kind: str  # regular, sd, rigid, action, pf, initpf, observation
    argument_sorts: tuple[str, ...]
    sort: str
    inertial: bool
    span: Span

    @property
    def prefix(self) -> str:
        return _LPMLN_KIND[self.kind].prefix

    @property
    def boolean(self) -> bool:
        return self.sort == BOOLEAN

    def describe(self) -> str:
        return f"{KIND_WORDS[self.kind]} {self.name}"


Value = str | Fraction
"""A ground object: its clingo text, or a number."""


@dataclass
class Symbols:
    """What the declarations of a description define, filled in by :func:`.signature.collect_symbols`."""

    parameters: dict[str, Fraction] = field(default_factory=dict)
    tables: dict[str, dict[tuple[Fraction, ...], Fraction]] = field(default_factory=dict)  # name -> indices -> value
    sorts: dict[str, list[Value]] = field(default_factory=dict)
    sort_spans: dict[str, Span] = field(default_factory=dict)
    constants: dict[str, ConstantInfo] = field(default_factory=dict)
    variables: dict[str, str] = field(default_factory=dict)
    abnormalities: dict[str, tuple[str, ...]] = field(default_factory=dict)
    object_names: dict[str, str] = field(default_factory=dict)  # written name -> clingo name
    removed: dict[Value, Span | None] = field(default_factory=dict)  # object -> its `:- remove`

    def domain(self, constant: ConstantInfo) -> list[Value]:
        values: list[Value] = ["t", "f"] if constant.boolean else list(self.sorts[constant.sort])
        if constant.kind == "observation":
            values.append("na")
        return values


def clingo_name(name: str) -> str:
    """An object's clingo constant: its name with a lowercase first letter."""
    return name[0].lower() + name[1:] if name[0].isupper() else name


def number_text(value: Fraction) -> str:
    """A number as clingo reads it: an integer, or the string of a fraction ("1/3")."""
    return str(value.numerator) if value.denominator == 1 else f'"{value.numerator}/{value.denominator}"'


def known_note(names: Mapping[str, object] | Sequence[str]) -> str:
    """` (declared: a, b)` for a note that lists what is declared."""
    listed = sorted(names)
    return f" (declared: {', '.join(listed)})" if listed else ""


def shown_value(value: Value, symbols: Symbols) -> str:
    """A value as the user wrote it: true/false, the object's declared name, a number."""
    if isinstance(value, Fraction):
        return str(value)
    if value in ("t", "f"):
        return "true" if value == "t" else "false"
    written = next((w for w, c in symbols.object_names.items() if c == value), None)
    return written if written is not None else value


def value_text(value: Value) -> str:
    """A ground object as clingo text."""
    if isinstance(value, Fraction):
        return number_text(value)
    return value


def written_name(term: Term) -> str:
    """A term as the user wrote it."""
    if isinstance(term, Name):
        return term.name if not term.arguments else f"{term.name}({', '.join(written_name(a) for a in term.arguments)})"
    if isinstance(term, Number):
        return str(term.value)
    return "NA"

