"""Definition 1 from weighted counts: the part every compiler shares.

A compiler provides the weights (sums of LPMLN model weights) of

* ``w_sa[s, a]``        = W(0:s ∧ 0:a)                  in D1,
* ``w_sas[s, a, s2]``   = W(0:s ∧ 0:a ∧ 1:s2),
* ``wu_sas[s, a, s2]``  = Σ_I W(I) U(I) over those models (U the step-1 utility),
* ``w_as2[a, s2]``      = W(0:a ∧ 1:s2),
* ``w_as2o[a, s2, o]``  = W(0:a ∧ 1:s2 ∧ 1:o),
* ``w_init[s]``         = W(0:s) in D_init ∪ D0,

and :func:`assemble` divides: T = w_sas / w_sa, R = wu_sas / w_sas, O = w_as2o / w_as2,
b0 = w_init / Σ w_init.  Rows that Definition 1 leaves undefined (``w_as2 = 0``: s2 is
never reached under a) get the all-NA observation and are listed.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from ..errors import AssumptionViolation, InputError, ModelError
from ..model.flat import FlatPomdp
from ..model.sparse import SparseTensor3
from .vocabulary import Vocabulary, action_name

Key2 = tuple[int, int]
Key3 = tuple[int, int, int]


Number = Fraction | float
"""Weights are exact fractions when every soft rule is @log of a rational, floats otherwise."""


@dataclass
class TransitionWeights:
    """Accumulated model weights of D1 (indices into the vocabulary)."""

    w_sa: defaultdict[Key2, Number] = field(default_factory=lambda: defaultdict(int))
    w_sas: defaultdict[Key3, Number] = field(default_factory=lambda: defaultdict(int))
    wu_sas: defaultdict[Key3, Number] = field(default_factory=lambda: defaultdict(int))
    w_as2: defaultdict[Key2, Number] = field(default_factory=lambda: defaultdict(int))
    w_as2o: defaultdict[Key3, Number] = field(default_factory=lambda: defaultdict(int))

    def add(self, s: int, a: int, s2: int, o: int, weight: Number, weighted_utility: Number) -> None:
        """Add models of D1 with one projection: their weight and Σ weight·utility."""
        self.w_sa[s, a] += weight
        self.w_sas[s, a, s2] += weight
        if weighted_utility:
            self.wu_sas[s, a, s2] += weighted_utility
        self.w_as2[a, s2] += weight
        self.w_as2o[a, s2, o] += weight


def weights_underflow(action: str, state: str) -> InputError:
    """Stable models exist but their weights are all 0.0 in double precision."""
    return InputError(
        f"the weights of the stable models of D1 with action {action} in state {{{state}}} underflow to 0 "
        "in double precision",
        notes=["soft rules with large weights that cannot all hold (two values of one constant, each "
               "with a weight of 100) leave every model a tiny weight; write the distribution as "
               "@log(p) probabilities, or make the weights smaller"])



def assemble(
    vocabulary: Vocabulary,
    weights: TransitionWeights,
    initial_weights: dict[int, Number],
    discount: float,
    notes: tuple[str, ...] = (),
) -> FlatPomdp:
    """Divide the weighted counts into T, O, R and b0 (see the module docstring)."""
    n_s, n_a, n_o = len(vocabulary.states), len(vocabulary.actions), len(vocabulary.observations)
    for a in range(n_a):
        for s in range(n_s):
            if (s, a) in weights.w_sa and weights.w_sa[s, a] <= 0:
                raise weights_underflow(action_name(vocabulary.actions[a]),
                                        vocabulary.describe_state(vocabulary.states[s]))
            if weights.w_sa.get((s, a), 0) <= 0:
                raise AssumptionViolation(
                    2,
                    f"action {action_name(vocabulary.actions[a])} has no successor in state "
                    f"{{{vocabulary.describe_state(vocabulary.states[s])}}}",
                    notes=["every action must be executable in every state: for each pf assignment "
                           "exactly one successor state"],
                )
    trans = {(a, s, s2): float(w / weights.w_sa[s, a]) for (s, a, s2), w in weights.w_sas.items() if w > 0}
    reward = {
        (a, s, s2): float(wu / weights.w_sas[s, a, s2])
        for (s, a, s2), wu in weights.wu_sas.items()
        if weights.w_sas.get((s, a, s2), 0) > 0
    }
    observation = {
        (a, s2, o): float(w / weights.w_as2[a, s2]) for (a, s2, o), w in weights.w_as2o.items() if w > 0
    }
    filled, na = undefined_observation_rows(vocabulary, lambda a, s2: weights.w_as2.get((a, s2), 0) > 0)
    for a, s2 in filled:
        observation[a, s2, na] = 1.0
    total = sum(initial_weights.values())
    if total <= 0:
        raise AssumptionViolation(3, "D_init ∪ D0 has no stable model: there is no initial state")
    initial = np.zeros(n_s, dtype=np.float64)
    for s, w in initial_weights.items():
        initial[s] += float(w / total)
    return flat_from_vocabulary(
        vocabulary, discount, initial,
        SparseTensor3.from_entries((n_a, n_s, n_s), trans),
        SparseTensor3.from_entries((n_a, n_s, n_o), observation),
        SparseTensor3.from_entries((n_a, n_s, n_s), reward),
        filled, notes,
    )


def undefined_observation_rows(vocabulary: Vocabulary, defined: Callable[[int, int], bool]) -> tuple[list[tuple[int, int]], int]:
    """The rows (a, s2) Definition 1 leaves undefined (s2 is never reached under a), in order,
    and the index of the all-NA observation that fills them; an error names the first such
    row when that observation is not in Ω."""
    n_s, n_a = len(vocabulary.states), len(vocabulary.actions)
    na = vocabulary.all_na_observation()
    rows = [(a, s2) for a in range(n_a) for s2 in range(n_s) if not defined(a, s2)]
    if rows and (na is None or na not in vocabulary.observation_index):
        a, s2 = rows[0]
        raise ModelError(
            f"the observation of next state {{{vocabulary.describe_state(vocabulary.states[s2])}}} "
            f"under action {action_name(vocabulary.actions[a])} is undefined (the state is not "
            "reachable by the action), and the all-NA observation that fills such rows is not in Ω",
            notes=["allow every observation constant to be NA at once in D0"],
        )
    return rows, (vocabulary.observation_index[na] if na is not None and na in vocabulary.observation_index else -1)


def flat_from_vocabulary(vocabulary: Vocabulary, discount: float, initial: np.ndarray, trans: SparseTensor3,
                         observation: SparseTensor3, reward: SparseTensor3, filled: Sequence[tuple[int, int]],
                         notes: tuple[str, ...]) -> FlatPomdp:
    """The flat POMDP of a compiled vocabulary (states, actions and observations named by it)."""
    return FlatPomdp(
        discount=discount,
        states=tuple(vocabulary.state_assignment(i) for i in range(len(vocabulary.states))),
        actions=vocabulary.action_names(),
        observations=tuple(vocabulary.observation_assignment(i) for i in range(len(vocabulary.observations))),
        initial=initial,
        trans_a_s_s2=trans,
        obs_a_s2_o=observation,
        reward_a_s_s2=reward,
        filled_observation_rows=tuple(sorted(filled)),
        state_constants=tuple(str(c) for c in vocabulary.fluents),
        observation_constants=tuple(str(c) for c in vocabulary.observation_constants),
        notes=notes,
    )
