"""What the access layer hands to solvers: belief blocks, steps and their parts.

These frozen records are all a consumer of :class:`~pbcp_dd.model.access.PlanningModel`
sees of a model's dynamics (the module docstring of :mod:`pbcp_dd.model.access` gives the
index conventions); the sources that build them live in their own modules, so that the
records can be imported without the machinery behind them.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, TypeAlias

import numpy as np

from ..sparse import FloatArray, IntArray

Matrix: TypeAlias = Any
"""A ``scipy.sparse.csr_matrix``."""

HIDDEN_LIMIT = 1 << 17
"""Largest hidden space (product of the hidden variables' sizes) with dense vectors over y."""


@dataclass(frozen=True)
class Block:
    """A belief block: hidden variables (indices into ``PlanningModel.hidden``) whose joint
    belief is kept as one vector of `size` entries (mixed radix, last variable fastest)."""

    variables: tuple[int, ...]
    sizes: tuple[int, ...]

    @property
    def size(self) -> int:
        return int(np.prod(self.sizes, dtype=np.int64))


@dataclass(frozen=True, eq=False)
class ObservationFactor:
    """The part of the observation explained by one block (or by nothing hidden).

    ``likelihood[y_B, k]`` is the probability of the k-th partial observation given the
    block's next value (a single row when `block` is None); ``codes[k]`` is what that partial
    observation adds to the joint observation index.
    """

    block: int | None
    likelihood: FloatArray
    codes: IntArray
    variables: tuple[int, ...] = ()
    """The observation variables (indices) this factor explains."""


@dataclass(frozen=True, eq=False)
class Successor:
    """A next observed value x' of a step.

    Its probability given the hidden state y is ``weight * prod_B state_weights[B][y_B]``
    (`state_weights` lists only the blocks the observed next value depends on).
    """

    x: int
    weight: float
    state_weights: tuple[tuple[int, FloatArray], ...]
    observation: tuple[ObservationFactor, ...]


@dataclass(frozen=True, eq=False)
class Step:
    """Action `action` at observed value `x`."""

    action: int
    x: int
    transitions: tuple[Matrix | None, ...]
    """Per block: ``T[y_B, y2_B]`` as a CSR matrix, or None where the block stays as it is."""
    successors: tuple[Successor, ...]
    reward: FloatArray
    """Expected immediate reward R(x, y, a) over y (dense, only for hidden spaces up to
    :data:`HIDDEN_LIMIT`)."""

    @property
    def deterministic(self) -> bool:
        """Every hidden state has exactly one successor hidden state."""
        return all(t is None or bool(np.all(np.diff(t.indptr) == 1)) for t in self.transitions)


@dataclass(frozen=True)
class ActionClass:
    """Actions with the same transition and observation functions (they differ in reward)."""

    members: tuple[int, ...]

    @property
    def representative(self) -> int:
        return self.members[0]


@dataclass(frozen=True)
class InitialState:
    """One observed start value with its probability and the product belief over the blocks."""

    x: int
    probability: float
    blocks: tuple[FloatArray, ...]


def iterate_outcomes(step: Step) -> Iterator[tuple[Successor, ObservationFactor]]:
    """Each successor's observation factors (convenience for tests)."""
    for successor in step.successors:
        for factor in successor.observation:
            yield successor, factor
