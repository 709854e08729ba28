"""A helper shared by the compiler tests: two flat models of one description are the same."""

from __future__ import annotations

from pbcp_dd.model.flat import FlatPomdp


def assert_same_flat_models(a: FlatPomdp, b: FlatPomdp) -> None:
    """Same states, actions and observations in the same order, and tables within 1e-12."""
    assert a.states == b.states and a.actions == b.actions and a.observations == b.observations
    assert a.filled_observation_rows == b.filled_observation_rows
    assert (a.initial == b.initial).all()
    for name in ("trans_a_s_s2", "obs_a_s2_o", "reward_a_s_s2"):
        assert getattr(a, name).max_abs_difference(getattr(b, name)) <= 1e-12, name
