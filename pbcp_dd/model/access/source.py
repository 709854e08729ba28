"""The interface between :class:`~pbcp_dd.model.access.PlanningModel` and what builds its steps.

A *source* turns one kind of model into the records of :mod:`.data`: a flat POMDP
(:mod:`.flat_source`), a factored one with belief blocks (:mod:`.factored_source`), or a
factored one indexed by its reachable hidden states only (:mod:`.reachable_source`).  The
planning model caches and combines what a source gives and never asks what kind it is.
"""

from __future__ import annotations

from collections.abc import Sequence

from ...errors import ModelError
from ..factored import FactoredPomdp, Variable
from ..sparse import IntArray
from .data import ActionClass, Block, InitialState, Step
from .symmetries import renamed_actions


class Source:
    """What every source provides (the attributes are set by the constructors)."""

    discount: float
    actions: tuple[str, ...]
    observed: tuple[Variable, ...]
    hidden: tuple[Variable, ...]
    blocks: tuple[Block, ...]
    observation_variables: tuple[Variable, ...]
    action_classes: tuple[ActionClass, ...]
    initial: tuple[InitialState, ...]

    declared_hidden: tuple[int, ...] = (0,)
    """The hidden variables (indices into `hidden`) in the order the model declares them."""
    restricted = False
    """Whether the hidden index covers only the hidden states reachable from b0."""

    def step(self, action: int, x: int) -> Step:
        raise NotImplementedError

    def symmetries(self) -> tuple[tuple[tuple[int, ...], ...], ...]:
        return tuple(() for _ in self.blocks)

    def action_permutation(self, perms: Sequence[IntArray | None]) -> IntArray:
        """See :meth:`PlanningModel.action_permutation`: by the names of the values."""
        return renamed_actions(self.actions, self.hidden, self.blocks, perms)

    def reward_bounds(self) -> tuple[float, float]:
        raise NotImplementedError

    def reward_at(self, action: int, x: int, y: int) -> float:
        return float(self.step(action, x).reward[y])

    @property
    def factored(self) -> FactoredPomdp | None:
        """The factored model behind the source (None for a flat model)."""
        return None

    def declared_variables(self) -> tuple[Variable, ...]:
        """The hidden variables as the model declares them (before any restriction)."""
        return tuple(self.hidden[v] for v in self.declared_hidden)

    def hidden_state_values(self) -> dict[str, IntArray]:
        """For each hidden state variable of the model (by name), its value index at every
        hidden index y."""
        raise ModelError("a flat model has no state variables")
