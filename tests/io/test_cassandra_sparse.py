"""The `.pomdp` reader on large and sparse models: overwriting with wildcards, 10^5 states, SARSOP's examples."""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import pytest

from pbcp_dd.errors import FormatError
from pbcp_dd.io.cassandra import read_cassandra, write_cassandra


def ring(n: int) -> str:
    """A ring of `n` states: `cw` moves one step clockwise with 0.9 and back with 0.1, `ccw`
    the other way; the observation says whether the robot is in state 0."""
    lines = ["discount: 0.95", "values: reward", f"states: {n}", "actions: cw ccw", "observations: far home",
             "start: uniform"]
    for action, step in (("cw", 1), ("ccw", -1)):
        lines.extend(f"T: {action} : {s} : {(s + step) % n} 0.9\nT: {action} : {s} : {(s - step) % n} 0.1"
                     for s in range(n))
    lines.extend(f"O: * : {s} : {'home' if s == 0 else 'far'} 1" for s in range(n))
    lines += [
        "R: * : * : * : * -1",
        "R: * : * : 0 : * 10",       # arriving home
        "R: * : * : 1 : far 3",      # depends on the observation (which is certain there)
    ]
    return "\n".join(lines) + "\n"


def test_a_ring_of_100000_states_loads_sparse() -> None:
    n = 100_000
    model = read_cassandra(ring(n), "ring.pomdp")
    assert model.sizes == (n, 2, 2)
    assert len(model.trans_a_s_s2) == 4 * n and len(model.obs_a_s2_o) == n * 2
    np.testing.assert_allclose(model.trans_a_s_s2.sums_over_last(), 1.0)
    np.testing.assert_allclose(model.obs_a_s2_o.sums_over_last(), 1.0)
    reward = model.reward_a_s_s2
    assert len(reward) == 4 * n
    rewards = reward.as_dict()
    assert rewards[(0, n - 1, 0)] == 10 and rewards[(0, 0, 1)] == 3 and rewards[(1, 2, 1)] == 3
    assert rewards[(0, 5, 6)] == -1 and rewards[(1, 1, 0)] == 10
    expected = model.expected_reward_a_s()
    assert expected.shape == (2, n)
    assert expected[0, n - 1] == pytest.approx(0.9 * 10 + 0.1 * -1)
    assert expected[0, 0] == pytest.approx(0.9 * 3 + 0.1 * -1)
    assert expected[1, 1] == pytest.approx(0.9 * 10 + 0.1 * -1)
    assert expected[0, 7] == pytest.approx(-1)


def test_a_written_ring_reads_back() -> None:
    model = read_cassandra(ring(10_000), "ring.pomdp")
    out = io.StringIO()
    write_cassandra(model, out)
    again = read_cassandra(out.getvalue(), "written.pomdp")
    assert again.states == model.states and again.observations == model.observations
    for name in ("trans_a_s_s2", "obs_a_s2_o", "reward_a_s_s2"):
        assert getattr(again, name).as_dict() == getattr(model, name).as_dict(), name


# Later entries overwrite earlier ones cell by cell, wildcards over exactly their cells.
OVERWRITES = """
discount: 0.9
values: reward
states: 3
actions: a0 a1
observations: 2
T: a0 identity
T: a1 uniform
T: * : 1 : * 0
T: * : 1 : 2 0.5
T: * : 1 : 1 0.5
T: a1 : 0
0 1 0
T: a1 : 2 : 2 0
T: a1 : 2 : 0 0.5
T: a1 : 2 : 1 0.5
O: * uniform
O: a0 : * : 0 1
O: a0 : * : 1 0
O: a0 : 2
0.25 0.75
O: a1
1 0
0 1
0.5 0.5
O: * : 1 : * 0
O: * : 1 : 1 1
R: * : * : * : * -1
R: a0 : * : 2 : * 10
R: a0 : 2 : 2 : 1 4
R: a1 : 0
1 2
3 3
5 6
R: a1 : 2 : 0
7 8
R: * : 1 : * : * 2
R: a0 : 0 : 0 : * 0
"""

T_OVERWRITTEN = [
    [[1, 0, 0], [0, 0.5, 0.5], [0, 0, 1]],
    [[0, 1, 0], [0, 0.5, 0.5], [0.5, 0.5, 0]],
]
O_OVERWRITTEN = [
    [[1, 0], [0, 1], [0.25, 0.75]],
    [[1, 0], [0, 1], [0.5, 0.5]],
]
# on the transitions with T > 0: R(a0, 2, 2) = 0.25 * 10 + 0.75 * 4; R(a1, 0, 1) is 3 for
# either observation; R(a1, 2, 0) = 7 as observation 0 is certain in state 0
R_OVERWRITTEN = [
    [[0, 0, 0], [0, 2, 2], [0, 0, 5.5]],
    [[0, 3, 0], [0, 2, 2], [7, -1, 0]],
]


def test_overwrites_with_wildcards_are_exact() -> None:
    model = read_cassandra(OVERWRITES, "overwrites.pomdp")
    np.testing.assert_array_equal(model.trans_a_s_s2.to_dense(), T_OVERWRITTEN)
    np.testing.assert_array_equal(model.obs_a_s2_o.to_dense(), O_OVERWRITTEN)
    np.testing.assert_array_equal(model.reward_a_s_s2.to_dense(), R_OVERWRITTEN)
    assert (0, 0, 0) not in model.reward_a_s_s2.as_dict()  # zeros are not stored
    np.testing.assert_allclose(model.expected_reward_a_s(), [[0, 2, 5.5], [3, 2, 3]])
    cost = read_cassandra(OVERWRITES.replace("values: reward", "values: cost"))
    np.testing.assert_array_equal(cost.reward_a_s_s2.to_dense(), -np.array(R_OVERWRITTEN))


def test_an_identity_after_cells_and_cells_after_a_matrix() -> None:
    text = OVERWRITES.split("T: a0 identity")[0] + (
        "T: a0 : 0 : 2 1\nT: a0 identity\n"  # the identity clears the earlier cell
        "T: a1\n0 1 0\n0 0 1\n1 0 0\nT: a1 : 2 : 0 0\nT: a1 : 2 : 2 1\n"
        "O: * : * : 0 1\n"
    )
    model = read_cassandra(text)
    np.testing.assert_array_equal(model.trans_a_s_s2.to_dense(), [np.eye(3), [[0, 1, 0], [0, 0, 1], [0, 0, 1]]])
    np.testing.assert_array_equal(model.obs_a_s2_o.to_dense(), np.tile([1.0, 0.0], (2, 3, 1)))


def test_errors_keep_their_locations() -> None:
    base = OVERWRITES.split("T: a0 identity")[0] + "T: * uniform\nO: * uniform\n"
    with pytest.raises(FormatError, match=r"x.pomdp:9:13: error: unknown state 's9'"):
        read_cassandra(base + "T: a0 : 0 : s9 1\n", "x.pomdp")
    with pytest.raises(FormatError, match=r"x.pomdp:9:17: error: observation index 2 is out of range"):
        read_cassandra(base + "R: a0 : 0 : 0 : 2 1\n", "x.pomdp")
    with pytest.raises(FormatError, match=r"x.pomdp:10:1: error: expected a number but found 'R'"):
        read_cassandra(base + "T: a0 : 0 : 0\nR: * : * : * : * 1\n", "x.pomdp")


ROWS = "discount: 0.9\nstates: a b\nactions: go stay\nobservations: x y\nT: stay identity\n"


@pytest.mark.parametrize(("entries", "expected"), [
    # the second statement is the last to touch row (go, a); the third does not
    ("T: go : a : b 0.5\nT: go : * : a 0.4\nT: go : b : b 0.6\nO: * uniform\n",
     r"x.pomdp:7:1: error: the T row of action go in state a sums to 0.9, not 1"),
    ("T: go\n0.5 0.5\n0.2 0.7\nO: * uniform\n",
     r"x.pomdp:6:1: error: the T row of action go in state b sums to 0.9, not 1"),
    ("T: go identity\nO: * : a : x 0.3\nO: go : b uniform\nO: stay : b : y 1\n",
     r"x.pomdp:7:1: error: the O row of action go in next state a sums to 0.3, not 1"),
    # a negative entry that the row's other entries make up for: the row sums to 1
    ("T: go identity\nO: * uniform\nO: go\n0.5 0.5\n1.25 -0.25\n",
     r"x.pomdp:8:1: error: the O entry of action go, next state b, observation x is 1.25, not a probability"),
    ("T: go\n1 0\n-0.5 1.5\nO: * uniform\n",
     r"x.pomdp:6:1: error: the T entry of action go, state b, next state a is -0.5, not a probability"),
])
def test_a_row_that_does_not_sum_to_one_is_located(entries: str, expected: str) -> None:
    with pytest.raises(FormatError, match=expected) as error:
        read_cassandra(ROWS + entries, "x.pomdp")
    assert "never renormalizes" in error.value.render()


def test_a_dense_wildcard_on_a_huge_model_is_refused() -> None:
    text = "states: 20000\nactions: 1\nobservations: 1\nT: * : * : * 0.5\n"
    with pytest.raises(FormatError, match=r"x.pomdp:4:1: error: this entry sets 400000000 entries of T"):
        read_cassandra(text, "x.pomdp")


# --- SARSOP's examples (SARSOP_DIR is a SARSOP checkout) ---------------------------------

SARSOP_EXAMPLES = {
    "Tiger.pomdp": (2, 3, 2),
    "Hallway.pomdp": (60, 5, 21),
    "Hallway2.pomdp": (92, 5, 17),
    "TagAvoid.pomdp": (870, 5, 30),
}


def sarsop_example(name: str) -> Path:
    directory = os.environ.get("SARSOP_DIR")
    if not directory:
        pytest.skip("SARSOP_DIR (a SARSOP checkout) is not set")
    path = Path(directory) / "examples" / "POMDP" / name
    if not path.is_file():
        pytest.skip(f"{path} does not exist")
    return path


@pytest.mark.parametrize("name", sorted(SARSOP_EXAMPLES))
def test_sarsop_examples_load(name: str) -> None:
    path = sarsop_example(name)
    model = read_cassandra(path.read_text(encoding="utf-8"), str(path))
    assert model.sizes == SARSOP_EXAMPLES[name]
    assert np.all(np.abs(model.trans_a_s_s2.sums_over_last() - 1) <= 1e-5)
    assert np.all(np.abs(model.obs_a_s2_o.sums_over_last() - 1) <= 1e-5)
    assert model.initial.sum() == pytest.approx(1, abs=1e-5)


def test_sarsop_tag_avoid_rewards() -> None:
    model = read_cassandra(sarsop_example("TagAvoid.pomdp").read_text(encoding="utf-8"))
    assert model.actions == ("North", "South", "East", "West", "Catch")
    assert model.states[29] == (("state", "s29"),)
    expected = model.expected_reward_a_s()
    np.testing.assert_allclose(expected[:4], -1, rtol=1e-5)  # some rows sum to 1.000001
    assert expected[4, 0] == pytest.approx(10) and expected[4, 29] == 0 and expected[4, 1] == pytest.approx(-10)


def test_sarsop_hallway_rewards_only_at_the_goal() -> None:
    model = read_cassandra(sarsop_example("Hallway.pomdp").read_text(encoding="utf-8"))
    # R: * : * : 56 : * 1.0 (and 57-59): only transitions into the goal states are rewarded
    assert {s2 for _, _, s2, _ in model.reward_a_s_s2.items()} <= {56, 57, 58, 59}
    assert len(model.reward_a_s_s2) > 0 and set(model.reward_a_s_s2.values.tolist()) == {1.0}
