"""Every method agrees on random action descriptions (hypothesis).

The symbolic compiler is checked against the enumeration oracle on 300 generated programs
per run, entry by entry within 1e-12; compositional enumeration on 60.
"""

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


def assert_agree(reference, other) -> None:
    if isinstance(reference, str):
        assert other == reference
        return
    assert not isinstance(other, str), other
    assert reference.states == other.states
    assert reference.actions == other.actions
    assert reference.observations == other.observations
    assert reference.filled_observation_rows == other.filled_observation_rows
    assert abs(reference.initial - other.initial).max() <= 1e-12
    for name in ("trans_a_s_s2", "obs_a_s2_o", "reward_a_s_s2"):
        assert getattr(reference, name).max_abs_difference(getattr(other, name)) <= 1e-12, name


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(action_descriptions())
def test_enumerate_and_compositional_agree(text: str) -> None:
    assert_agree(compile_or_error(text, "enumerate"), compile_or_error(text, "compositional"))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(action_descriptions())
def test_symbolic_matches_enumeration(text: str) -> None:
    assert_agree(compile_or_error(text, "enumerate"), compile_or_error(text, "symbolic"))
