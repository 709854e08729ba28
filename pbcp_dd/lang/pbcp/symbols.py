"""The symbols of a pBC+ description: its constants, sorts, objects, variables and parameters."""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

from ..constants import Kind
from ..source import Span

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
