"""Exact LPMLN inference by enumeration: the probability of every atom.

P(atom) = Σ_{I ∋ atom} W(I) / Σ_I W(I) over the stable models I (those satisfying every
hard rule), with W(I) = exp(Σ of the weights of the soft rules I satisfies).  The
tests cross-check it against other LPMLN systems (plingo); it lists models, so it is for
small programs only.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from fractions import Fraction

from clingo.symbol import Symbol

from ..errors import InputError
from ..ground.grounder import Grounding
from ..lang.program import UNSAT_PREDICATE, LpmlnProgram
from ..progress import QUIET, Progress
from .decoder import symbol_rep
from .engine import solve_models


@dataclass(frozen=True)
class Marginals:
    """Atom probabilities of a program (atoms that are never true are absent)."""

    probabilities: Mapping[Symbol, float]
    model_count: int

    def __getitem__(self, atom: Symbol) -> float:
        return self.probabilities.get(atom, 0.0)


def marginals(
    program: LpmlnProgram,
    horizon: int = 0,
    *,
    evidence: Iterable[tuple[Symbol, bool]] = (),
    progress: Progress = QUIET,
) -> Marginals:
    """P(atom | evidence) for every atom of the grounding with `m = horizon`.

    `evidence` fixes atoms true or false (conditioning, as plingo's --evid).
    """
    grounding = Grounding(program, horizon)
    soft = program.soft_rules
    exact = all(rule.probability is not None for rule in soft)
    atom_of = {symbol: atom for atom, symbol in grounding.program.symbols.items()}
    assumptions: list[int] = []
    for symbol, value in evidence:
        atom = atom_of.get(symbol)
        if atom is None:
            if value:
                raise InputError(f"evidence atom {symbol} cannot be true: it has no ground rule")
            continue
        assumptions.append(atom if value else -atom)
    symbol_of = {symbol_rep(symbol): symbol for symbol in grounding.program.symbols.values()}
    unsat_atoms = {
        rep: int(symbol.arguments[0].number)
        for rep, symbol in symbol_of.items()
        if symbol.name == UNSAT_PREDICATE
    }
    base_exact = Fraction(1)
    base_float = 1.0
    for index in unsat_atoms.values():
        factors = soft[index].exact_factors()
        if exact and factors is not None:
            base_exact *= factors[0]
        base_float *= soft[index].factor_satisfied()
    totals: dict[int, Fraction | float] = {}
    total: Fraction | float = 0
    count = 0
    for reps in solve_models(grounding.control, progress, "models", assumptions=assumptions):
        weight: Fraction | float
        if exact:
            weight = base_exact
            for rep in reps:
                rule = unsat_atoms.get(rep)
                if rule is not None:
                    factors = soft[rule].exact_factors()
                    assert factors is not None
                    weight = weight * factors[1] / factors[0]
        else:
            weight = base_float
            for rep in reps:
                rule = unsat_atoms.get(rep)
                if rule is not None:
                    weight = weight * soft[rule].factor_violated() / soft[rule].factor_satisfied()
        total += weight
        count += 1
        for rep in reps:
            if rep not in unsat_atoms:
                totals[rep] = totals.get(rep, 0) + weight
    if count == 0:
        raise InputError("the program has no stable model that satisfies its hard rules"
                         + (" and the evidence" if assumptions else ""))
    return Marginals({symbol_of[rep]: float(w / total) for rep, w in totals.items() if rep in symbol_of}, count)
