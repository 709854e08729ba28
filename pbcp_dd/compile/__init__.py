"""Compilers from an LPMLN program to the POMDP of Definition 1.

* ``symbolic`` (the default): weighted counting on the BDDs of the answer sets;
* ``enumerate``: every stable model of D0, D1 and D_init ∪ D0 (the reference oracle);
* ``compositional``: enumeration per group of actions with only the pf constants that matter.

:func:`compile_action_groups` reads pbcplus2pomdp's grouped layout (a program without
actions, one program per group of actions, D_init in a file) by any of the three.
"""

from __future__ import annotations

from collections.abc import Callable

from ..errors import UsageError
from ..lang.program import LpmlnProgram
from ..memory import guarded
from ..model.factored import FactoredPomdp, check_factored
from ..model.flat import FlatPomdp
from ..progress import QUIET, Progress

METHODS = ("symbolic", "enumerate", "compositional")
__all__ = ["DEFAULT_METHOD", "METHODS", "compile_action_groups", "compile_factored", "compile_flat"]
DEFAULT_METHOD = "symbolic"


@guarded("the compilation")
def compile_flat(
    program: LpmlnProgram,
    discount: float,
    method: str = DEFAULT_METHOD,
    *,
    progress: Progress = QUIET,
    deadline: float | None = None,
    statistics: Callable[[str, int], None] | None = None,
) -> FlatPomdp:
    """The flat POMDP of `program` by the chosen method."""
    if not 0.0 <= discount <= 1.0:
        raise UsageError(f"the discount {discount} is not in [0, 1]")
    if method == "enumerate":
        from .enumerate import compile_enumerate

        return compile_enumerate(program, discount, progress=progress, deadline=deadline, statistics=statistics)
    if method == "compositional":
        from .compositional import compile_compositional

        return compile_compositional(program, discount, progress=progress, deadline=deadline, statistics=statistics)
    if method == "symbolic":
        from .symbolic_flat import compile_symbolic

        return compile_symbolic(program, discount, progress=progress, statistics=statistics)
    raise UsageError(f"unknown method {method!r}", notes=["choose one of " + ", ".join(METHODS)])


@guarded("the compilation of the factored POMDP")
def compile_factored(
    program: LpmlnProgram,
    discount: float,
    *,
    progress: Progress = QUIET,
    statistics: Callable[[str, int], None] | Callable[[str, float], None] | None = None,
) -> FactoredPomdp:
    """The factored POMDP of `program` (state and observation variables, CPTs, reward terms).

    Only the symbolic compiler gives factored models; the result is checked with
    :func:`pbcp_dd.model.factored.check_factored`.
    """
    if not 0.0 <= discount <= 1.0:
        raise UsageError(f"the discount {discount} is not in [0, 1]")
    from .factor import factored_model
    from .symbolic import SymbolicCompilation

    model = factored_model(SymbolicCompilation(program, progress=progress, statistics=statistics), discount)
    check_factored(model)
    return model



from .groups import compile_action_groups  # noqa: E402  (the grouped layout; uses compile_flat)
