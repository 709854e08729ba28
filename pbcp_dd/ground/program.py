"""The ground program as clingo hands it to its solver, in plain frozen data.

Atoms are clingo's program atoms (positive integers); a literal is an atom or its negation
(``-a`` for ``not a``).  Atoms without a symbol are clingo's own auxiliary atoms (introduced
for aggregates and conditional literals).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field

from clingo.symbol import Symbol

Atom = int
Literal = int


@dataclass(frozen=True)
class GroundRule:
    """``head :- body`` (a disjunction if several head atoms, a choice if `choice`)."""

    choice: bool
    head: tuple[Atom, ...]
    body: tuple[Literal, ...]


@dataclass(frozen=True)
class GroundWeightRule:
    """``head :- lower_bound <= #sum{ w1: l1; ...; wn: ln }`` (choice or disjunctive head)."""

    choice: bool
    head: tuple[Atom, ...]
    lower_bound: int
    body: tuple[tuple[Literal, int], ...]


@dataclass(frozen=True)
class GroundProgram:
    """One grounding: D0, D1 or D_init ∪ D0, with the symbols of its atoms.

    `horizon` is the value of `m`.  `symbols` maps every atom that has a symbol; atoms in
    `free_externals` may be true or false freely, other externals are false (clingo's
    default) unless a fact makes them true.
    """

    horizon: int
    rules: tuple[GroundRule, ...]
    weight_rules: tuple[GroundWeightRule, ...]
    symbols: Mapping[Atom, Symbol]
    atom_count: int
    free_externals: frozenset[Atom] = frozenset()
    facts: frozenset[Atom] = frozenset()
    messages: tuple[str, ...] = field(default=(), compare=False)

    def atoms(self) -> range:
        """All program atoms, 1..atom_count."""
        return range(1, self.atom_count + 1)

    def symbol(self, atom: Atom) -> Symbol | None:
        """The symbol of `atom`, or None for clingo's auxiliary atoms."""
        return self.symbols.get(atom)

    def atom_of(self) -> dict[Symbol, Atom]:
        """Map from symbols to their atoms."""
        return {symbol: atom for atom, symbol in self.symbols.items()}

    def all_rules(self) -> Iterator[GroundRule | GroundWeightRule]:
        """Every rule, normal and weight rules."""
        yield from self.rules
        yield from self.weight_rules


