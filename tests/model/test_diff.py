"""Comparing two flat models by names."""

from __future__ import annotations

import numpy as np

from pbcp_dd.model.diff import diff_models, format_diff
from pbcp_dd.model.flat import FlatPomdp
from pbcp_dd.model.sparse import SparseTensor3


def model(p_stay: float, actions: tuple[str, ...] = ("a",), reward: float = 1.0) -> FlatPomdp:
    states = ((("F", "x"),), (("F", "y"),))
    observations = ((("O", "na"),),)
    n_a = len(actions)
    trans = np.zeros((n_a, 2, 2))
    trans[:, 0, 0], trans[:, 0, 1], trans[:, 1, 1] = p_stay, 1 - p_stay, 1.0
    obs = np.ones((n_a, 2, 1))
    rewards = np.zeros((n_a, 2, 2))
    rewards[:, 0, 1] = reward
    return FlatPomdp(0.9, states, actions, observations, np.array([0.5, 0.5]), SparseTensor3.from_dense(trans),
                     SparseTensor3.from_dense(obs), SparseTensor3.from_dense(rewards))


def test_identical_models() -> None:
    diff = diff_models(model(0.5), model(0.5))
    assert diff.identical and not diff.changes
    assert "the models are identical" in format_diff(diff, "A", "B")


def test_changed_rows_and_new_actions() -> None:
    diff = diff_models(model(0.5), model(0.25, ("a", "b"), reward=2.0))
    assert not diff.identical
    assert diff.actions_only_b == ("b",)
    functions = sorted(change.function for change in diff.changes)
    assert functions == ["R", "T"]
    transition = next(c for c in diff.changes if c.function == "T")
    assert transition.key == "a=a, s={F=x}"
    assert transition.entries == (("F=x", 0.5, 0.25), ("F=y", 0.5, 0.75))
    text = format_diff(diff, "A", "B")
    assert "actions only in B (1): b" in text and "F=x: 0.5 -> 0.25" in text


def test_tolerance() -> None:
    assert diff_models(model(0.5), model(0.5 + 1e-14)).identical
    assert not diff_models(model(0.5), model(0.5 + 1e-9)).identical
