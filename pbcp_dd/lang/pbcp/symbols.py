"""The symbols of a pBC+ description: its constants, sorts, objects, variables and parameters."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from fractions import Fraction

from ..constants import Kind
from ..source import Span

BOOLEAN = "boolean"


class PbcpKind(enum.Enum):
    """What a name of a pBC+ formula stands for: a constant of one of the paper's kinds, or
    an abnormality atom (introduced by `unless`; no constant, but the tables of where names
    may occur list it beside them)."""

    REGULAR = "regular"
    SD = "sd"
    RIGID = "rigid"
    ACTION = "action"
    PF = "pf"
    INITPF = "initpf"
    OBSERVATION = "observation"
    ABNORMALITY = "ab"

    @property
    def lpmln_kind(self) -> Kind:
        """The kind of the constant's LPMLN predicate (its `fl_`, `act_`, ... prefix)."""
        return _LPMLN_KIND[self]

    @property
    def words(self) -> str:
        return _WORDS[self]


_LPMLN_KIND = {
    PbcpKind.REGULAR: Kind.FLUENT, PbcpKind.SD: Kind.FLUENT, PbcpKind.RIGID: Kind.RIGID, PbcpKind.ACTION: Kind.ACTION,
    PbcpKind.PF: Kind.PF, PbcpKind.INITPF: Kind.INITPF, PbcpKind.OBSERVATION: Kind.OBSERVATION,
}
_WORDS = {
    PbcpKind.REGULAR: "regular fluent", PbcpKind.SD: "statically determined fluent", PbcpKind.RIGID: "rigid constant",
    PbcpKind.ACTION: "action", PbcpKind.PF: "pf constant", PbcpKind.INITPF: "initpf constant",
    PbcpKind.OBSERVATION: "observation constant", PbcpKind.ABNORMALITY: "abnormality atom",
}
DECLARED_KINDS = {
    "inertialFluent": PbcpKind.REGULAR, "simpleFluent": PbcpKind.REGULAR, "sdFluent": PbcpKind.SD,
    "rigid": PbcpKind.RIGID, "action": PbcpKind.ACTION, "exogenousAction": PbcpKind.ACTION, "pf": PbcpKind.PF,
    "initpf": PbcpKind.INITPF, "observation": PbcpKind.OBSERVATION,
}
"""The kind words of `:- constants` declarations."""


@dataclass(frozen=True)
class ConstantInfo:
    """A declared constant: its kind, the sorts of its arguments and of its values."""

    name: str
    kind: PbcpKind
    argument_sorts: tuple[str, ...]
    sort: str
    inertial: bool
    span: Span

    @property
    def prefix(self) -> str:
        return self.kind.lpmln_kind.prefix

    @property
    def boolean(self) -> bool:
        return self.sort == BOOLEAN

    def describe(self) -> str:
        return f"{self.kind.words} {self.name}"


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
    left_out: dict[str, tuple[str, str]] = field(default_factory=dict)
    """Objects whose `if` condition is false: written name -> (sort, condition as written)."""

    def domain(self, constant: ConstantInfo) -> list[Value]:
        values: list[Value] = ["t", "f"] if constant.boolean else list(self.sorts[constant.sort])
        if constant.kind is PbcpKind.OBSERVATION:
            values.append("na")
        return values
