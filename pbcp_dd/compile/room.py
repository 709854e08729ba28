"""Sizes known before a stage builds anything: the flat model lists every state, so a
model whose states cannot fit is refused with their number (a lower bound on the memory)."""

from __future__ import annotations

from collections.abc import Sequence

from ..diagrams.add import AddManager, Node
from ..memory import room

STATE_BYTES = 64
"""Memory per state of a flat model, at least: its value tuple (the state index, the
vocabulary, T, O and R take more)."""


def check_flat_room(manager: AddManager, states: Node, variables: Sequence[int], fluents: Sequence[object]) -> None:
    """Refuse a flat model whose states do not fit in what the memory limit leaves."""
    count = manager.value(manager.sum_out(states, list(variables)))
    size = count * (STATE_BYTES + 8 * len(variables))
    if size < 2**27:  # quick models never pay for the check below
        return
    names = ", ".join(str(f) for f in fluents[:4]) + (", ..." if len(fluents) > 4 else "")
    shown = f"{count:,.0f}" if count < 2**53 else f"about {count:.3e}"  # exact below 2^53
    room(size, "the flat POMDP", f"it has {shown} states, the combinations of {len(fluents)} fluents "
         f"({names})", notes=[
             "the factored model keeps the fluents apart (the flat one lists every combination): "
             "`pbcp-dd compile FILE --factored -o MODEL.pomdpx`",
             "or make the state space smaller: fewer fluents, or fewer values for them"])
