"""The classic tiger, derived by hand: every entry of T, O, R and b0 as an exact fraction."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from pbcp_dd.compile import compile_flat
from pbcp_dd.lang.lpmln import load_lpmln
from tests.conftest import TIGER

LEFT, RIGHT = 0, 1
LISTEN, OPEN_LEFT, OPEN_RIGHT = 0, 1, 2
HEARD_LEFT, HEARD_NA, HEARD_RIGHT = 0, 1, 2

# T[a][s][s2]
EXPECTED_T = {
    LISTEN: [[1, 0], [0, 1]],
    OPEN_LEFT: [[Fraction(1, 2)] * 2] * 2,
    OPEN_RIGHT: [[Fraction(1, 2)] * 2] * 2,
}
# O[a][s2][o]: listening is right with 17/20; after opening nothing is heard (NA)
EXPECTED_O = {
    LISTEN: [[Fraction(17, 20), 0, Fraction(3, 20)], [Fraction(3, 20), 0, Fraction(17, 20)]],
    OPEN_LEFT: [[0, 1, 0], [0, 1, 0]],
    OPEN_RIGHT: [[0, 1, 0], [0, 1, 0]],
}
# R[a][s][s2], defined where T > 0
EXPECTED_R = {
    LISTEN: [[-1, 0], [0, -1]],
    OPEN_LEFT: [[-100, -100], [10, 10]],
    OPEN_RIGHT: [[10, 10], [-100, -100]],
}


@pytest.fixture(scope="module", params=["enumerate", "compositional", "symbolic"])
def tiger(request: pytest.FixtureRequest):
    return compile_flat(load_lpmln([TIGER]), 0.95, request.param)


def test_names_and_order(tiger) -> None:
    assert tiger.states == ((("TigerPosition", "left"),), (("TigerPosition", "right"),))
    assert tiger.actions == ("Listen", "Open(left)", "Open(right)")
    assert tiger.observations == ((("Heard", "left"),), (("Heard", "na"),), (("Heard", "right"),))
    assert tiger.discount == 0.95


def test_initial_belief(tiger) -> None:
    np.testing.assert_allclose(tiger.initial, [0.5, 0.5], atol=1e-12, rtol=0)


@pytest.mark.parametrize("action", [LISTEN, OPEN_LEFT, OPEN_RIGHT])
def test_transition(tiger, action: int) -> None:
    expected = np.array([[float(x) for x in row] for row in EXPECTED_T[action]])
    np.testing.assert_allclose(tiger.trans_a_s_s2.matrix(action), expected, atol=1e-12, rtol=0)


@pytest.mark.parametrize("action", [LISTEN, OPEN_LEFT, OPEN_RIGHT])
def test_observation(tiger, action: int) -> None:
    expected = np.array([[float(x) for x in row] for row in EXPECTED_O[action]])
    np.testing.assert_allclose(tiger.obs_a_s2_o.matrix(action), expected, atol=1e-12, rtol=0)


@pytest.mark.parametrize("action", [LISTEN, OPEN_LEFT, OPEN_RIGHT])
def test_reward(tiger, action: int) -> None:
    expected = np.array([[float(x) for x in row] for row in EXPECTED_R[action]])
    np.testing.assert_allclose(tiger.reward_a_s_s2.matrix(action), expected, atol=1e-12, rtol=0)


def test_no_filled_rows(tiger) -> None:
    assert tiger.filled_observation_rows == ()


def test_expected_reward(tiger) -> None:
    np.testing.assert_allclose(tiger.expected_reward_a_s(), [[-1, -1], [-100, 10], [10, -100]], atol=1e-12)
