"""The flat POMDP ⟨S, A, T, R, Ω, O, γ⟩ of Definition 1, with named states, actions, observations.

Axis order is in the names: ``trans_a_s_s2[a, s, s2] = T(s, a, s2)``,
``obs_a_s2_o[a, s2, o] = O(s2, a, o)``, ``reward_a_s_s2[a, s, s2] = R(s, a, s2)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .sparse import FloatArray, SparseTensor3

Assignment = tuple[tuple[str, str], ...]
"""A value assignment to constants, as ``((constant, value), ...)`` in the canonical order."""


def render_assignment(assignment: Assignment) -> str:
    """``ItemReq=coffee, Terminated=f`` (``(none)`` for the empty assignment)."""
    return ", ".join(f"{c}={v}" for c, v in assignment) or "(none)"


@dataclass(frozen=True, eq=False)
class FlatPomdp:
    """A POMDP with enumerated states, actions and observations.

    `initial` is b0 as a dense vector over `states`.  `filled_observation_rows` lists the
    ``(action, s2)`` pairs that Definition 1 leaves undefined (``s2`` is not reachable under
    the action) and that were given the observation in which every observation constant
    is NA.
    """

    discount: float
    states: tuple[Assignment, ...]
    actions: tuple[str, ...]
    observations: tuple[Assignment, ...]
    initial: FloatArray
    trans_a_s_s2: SparseTensor3
    obs_a_s2_o: SparseTensor3
    reward_a_s_s2: SparseTensor3
    filled_observation_rows: tuple[tuple[int, int], ...] = ()
    state_constants: tuple[str, ...] = ()
    observation_constants: tuple[str, ...] = ()
    notes: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        self.initial.flags.writeable = False

    @property
    def sizes(self) -> tuple[int, int, int]:
        """(|S|, |A|, |Ω|)."""
        return len(self.states), len(self.actions), len(self.observations)

    def state_name(self, index: int) -> str:
        return render_assignment(self.states[index])

    def observation_name(self, index: int) -> str:
        return render_assignment(self.observations[index])

    def expected_reward_a_s(self) -> FloatArray:
        """Dense (|A|, |S|) array of R(s, a) = Σ_s2 T(s, a, s2) R(s, a, s2)."""
        n_s = len(self.states)
        out = np.zeros(len(self.actions) * n_s, dtype=np.float64)
        reward = self.reward_a_s_s2.as_dict()
        for a, s, s2, p in self.trans_a_s_s2.items():
            out[a * n_s + s] += p * reward.get((a, s, s2), 0.0)
        return out.reshape(len(self.actions), n_s)

    def with_discount(self, discount: float) -> FlatPomdp:
        """The same model with another discount factor."""
        return FlatPomdp(
            discount, self.states, self.actions, self.observations, self.initial,
            self.trans_a_s_s2, self.obs_a_s2_o, self.reward_a_s_s2,
            self.filled_observation_rows, self.state_constants, self.observation_constants, self.notes,
        )
