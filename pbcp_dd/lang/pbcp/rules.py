"""The rules the translation of a description consists of."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Rule:
    """A rule of the translation: head (None for a constraint), body literals, the weight of
    pf and initpf declarations, and whether it belongs to D_init."""

    head: str | None
    body: Sequence[str]
    weight: str | None = None  # `@log(...)` for pf and initpf declarations
    init: bool = False

    def text(self) -> str:
        body = ", ".join(self.body)
        prefix = f"{self.weight} " if self.weight else ""
        if self.head is None:
            return f"{prefix}:- {body}."
        return f"{prefix}{self.head} :- {body}." if body else f"{prefix}{self.head}."
