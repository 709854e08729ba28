"""clingo's brave and cautious consequences: the atoms of some, or of every, stable model.

The front end (which pf declarations apply) and the compiler (which constants are rigid)
both ask them of a ground program; one solver call each, the configuration restored.
"""

from __future__ import annotations

import clingo
from clingo.symbol import Symbol


def consequences(control: clingo.Control, mode: str) -> set[Symbol] | None:
    """The `mode` ("brave" or "cautious") consequences as symbols, or None without a stable model."""
    configuration = control.configuration.solve
    previous_mode, previous_models = configuration.enum_mode, configuration.models  # type: ignore[union-attr]
    configuration.enum_mode = mode  # type: ignore[union-attr]
    configuration.models = 0  # type: ignore[union-attr]
    last: set[Symbol] | None = None
    try:
        with control.solve(yield_=True) as handle:
            for model in handle:
                last = set(model.symbols(atoms=True))
    finally:
        configuration.enum_mode = previous_mode  # type: ignore[union-attr]
        configuration.models = previous_models  # type: ignore[union-attr]
    return last
