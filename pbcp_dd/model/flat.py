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
        n_a, n_s = len(self.actions), len(self.states)
        trans, reward = self.trans_a_s_s2, self.reward_a_s_s2
        if len(trans) == 0 or len(reward) == 0:
            return np.zeros((n_a, n_s), dtype=np.float64)
        # both index arrays are sorted, so their flat keys are sorted: match R to T by search
        t_key = (trans.index[:, 0] * n_s + trans.index[:, 1]) * n_s + trans.index[:, 2]
        r_key = (reward.index[:, 0] * n_s + reward.index[:, 1]) * n_s + reward.index[:, 2]
        position = np.minimum(np.searchsorted(r_key, t_key), len(r_key) - 1)
        r = np.where(r_key[position] == t_key, reward.values[position], 0.0)
        # bincount adds in index order, as a loop over the entries of T would
        out = np.bincount(trans.index[:, 0] * n_s + trans.index[:, 1], weights=trans.values * r,
                          minlength=n_a * n_s)
        return np.asarray(out, dtype=np.float64).reshape(n_a, n_s)

    def with_discount(self, discount: float) -> FlatPomdp:
        """The same model with another discount factor."""
        return FlatPomdp(
            discount, self.states, self.actions, self.observations, self.initial,
            self.trans_a_s_s2, self.obs_a_s2_o, self.reward_a_s_s2,
            self.filled_observation_rows, self.state_constants, self.observation_constants, self.notes,
        )
