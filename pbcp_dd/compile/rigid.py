"""Assumption 4: every rigid constant has the same value in all stable models.

Rigid constants (``rigid_Name(arguments..., value)`` atoms, without a time step) are not
part of the state; a pf declaration may be conditioned on them because, under the
assumption, the condition is simply true or false.  The check uses clingo's brave and
cautious consequences of D0 and D1 (two solver calls each), the same for every method.
"""

from __future__ import annotations

from collections import defaultdict

from clingo.symbol import Symbol

from ..consequences import consequences
from ..errors import AssumptionViolation
from ..ground.grounder import Grounding
from ..ground.signature import RIGID_PREFIX


def check_rigid_constants(grounding: Grounding, label: str) -> dict[Symbol, bool]:
    """Raise AssumptionViolation(4) if a rigid constant takes two values, or none, across
    the stable models of the grounded program (`label` names it: D0, D1).

    Returns the truth value of every rigid atom (the same in all stable models), which the
    symbolic compiler uses as constants instead of diagram variables.
    """
    control = grounding.control
    atoms = control.symbolic_atoms
    # by signature: looking at every atom's name cost seconds on large groundings
    rigid = [a.symbol for name, arity, positive in atoms.signatures
             if arity >= 1 and name.startswith(RIGID_PREFIX) and len(name) > len(RIGID_PREFIX)
             for a in atoms.by_signature(name, arity, positive)]
    if not rigid:
        return {}
    brave = consequences(control, "brave")
    if brave is None:
        return {}  # no stable model at all: reported by the compilers with more context
    cautious = consequences(control, "cautious") or set()
    by_constant: dict[tuple[str, tuple[Symbol, ...]], set[Symbol]] = defaultdict(set)
    undetermined: set[tuple[str, tuple[Symbol, ...]]] = set()
    for symbol in rigid:
        key = (symbol.name, tuple(symbol.arguments[:-1]))
        if symbol in brave:
            by_constant[key].add(symbol.arguments[-1])
            if symbol not in cautious:
                undetermined.add(key)
    for key in sorted(undetermined):
        name, arguments = key
        constant = name[len(RIGID_PREFIX):] + (f"({','.join(map(str, arguments))})" if arguments else "")
        values = sorted(by_constant[key])
        shown = " and ".join(str(v) for v in values) if len(values) > 1 else f"{values[0]} and no value"
        raise AssumptionViolation(
            4, f"the rigid constant {constant} is not the same in every stable model of {label}: "
               f"it has the values {shown} in different models",
            location=grounding.source.location_of(name, len(arguments) + 1),
            notes=["a rigid constant must be determined by the description: state its value with a law "
                   "(`caused Noise.`, `caused Weight = 3.`) or a default (`default Weight = 0.`)"],
        )
    return {symbol: symbol in brave for symbol in rigid}

