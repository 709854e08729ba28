"""Enumerate and compositional agree on random action descriptions (hypothesis)."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings

from pbcp_dd.compile import compile_flat
from pbcp_dd.errors import PbcpError
from pbcp_dd.lang.lpmln import parse_lpmln
from tests.generators import action_descriptions


def compile_or_error(text: str, method: str):
    try:
        return compile_flat(parse_lpmln(text, "generated.lpmln"), 0.9, method)
    except PbcpError as error:
        return error.render()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(action_descriptions())
def test_enumerate_and_compositional_agree(text: str) -> None:
    reference = compile_or_error(text, "enumerate")
    compositional = compile_or_error(text, "compositional")
    if isinstance(reference, str):
        assert compositional == reference
        return
    assert not isinstance(compositional, str), compositional
    assert reference.states == compositional.states
    assert reference.actions == compositional.actions
    assert reference.observations == compositional.observations
    assert reference.filled_observation_rows == compositional.filled_observation_rows
    assert abs(reference.initial - compositional.initial).max() <= 1e-12
    for name in ("trans_a_s_s2", "obs_a_s2_o", "reward_a_s_s2"):
        assert getattr(reference, name).max_abs_difference(getattr(compositional, name)) <= 1e-12, name
