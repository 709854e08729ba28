"""What both front ends and the grounder share about constants: the kinds of pBC+ constants
as the LPMLN encodings name them (the prefixes of their predicates), and command-line
constants (``-c NAME=VALUE``): reading an assignment and passing it to clingo."""

from __future__ import annotations

import enum
import re
from collections.abc import Mapping

import clingo

from ..errors import UsageError


class Kind(enum.Enum):
    """The kinds of constants, by the prefix of their predicates (``fl_``, ``act_``, ...), in
    the order they are listed.  pBC+ tells regular and statically determined fluents apart;
    both are FLUENT here."""

    FLUENT = "fl"
    ACTION = "act"
    OBSERVATION = "obs"
    PF = "pf"
    INITPF = "initpf"
    RIGID = "rigid"

    @property
    def prefix(self) -> str:
        return self.value + "_"

    @property
    def description(self) -> str:
        return _DESCRIPTIONS[self]


_DESCRIPTIONS = {
    Kind.FLUENT: "fluent",
    Kind.ACTION: "action",
    Kind.OBSERVATION: "observation constant",
    Kind.PF: "pf constant",
    Kind.INITPF: "initpf constant",
    Kind.RIGID: "rigid constant",
}

SIGNATURE_KINDS = (Kind.FLUENT, Kind.ACTION, Kind.OBSERVATION, Kind.PF, Kind.INITPF)
"""The kinds the signature of a ground program classifies atoms into: rigid constants are
fixed by D0 and read separately (compile/rigid.py)."""

CONSTANT_PREFIXES = tuple(kind.prefix for kind in Kind)
"""The prefixes of every kind's predicates."""

_INTEGER = re.compile(r"[+-]?\d+")
_NUMERIC_CONSTANT = re.compile(r"^\s*[+-]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?(?:\s*/\s*\d+)?\s*$")


def clingo_constant_arguments(constants: Mapping[str, str]) -> list[str]:
    """Return clingo `-c` arguments; numbers that clingo cannot hold become strings.

    clingo terms have no decimals, so ``-c acc=0.7`` is passed as the string ``"0.7"``;
    weights and utility values accept such strings as numbers.
    """
    args: list[str] = []
    for name, value in constants.items():
        text = value.strip()
        if _NUMERIC_CONSTANT.match(text) and not _INTEGER.fullmatch(text):
            text = '"' + text.replace(" ", "") + '"'
        args.extend(["-c", f"{name}={text}"])
    return args


def parse_constant_assignment(text: str) -> tuple[str, str]:
    """Split a command-line `NAME=VALUE` into its parts, checking the name."""
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or not re.fullmatch(r"_*[a-z][A-Za-z0-9_']*", name) or not value.strip():
        raise UsageError(
            f"cannot read constant definition {text!r}",
            notes=["write -c NAME=VALUE with NAME a clingo constant name, e.g. -c n_items=3"],
        )
    if name == "m":
        raise UsageError(
            "the constant m is the maximum time step and is set by pbcp-dd itself",
            notes=["m is 0 when D0 is grounded and 1 for D1; remove -c m=..."],
        )
    term = clingo_constant_arguments({name: value})[1].split("=", 1)[1]
    try:
        clingo.parse_term(term, logger=lambda code, message: None)
    except (RuntimeError, ValueError):
        raise UsageError(
            f"cannot read the value of -c {name}={value.strip()}",
            notes=["write a number (3, 0.85, 1/3), a name (a), a string (\"x\") or a term such as f(1,2)"],
        ) from None
    return name, value.strip()
