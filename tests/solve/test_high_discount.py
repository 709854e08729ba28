"""Discounts near 1 (slotted Aloha's 0.999): beliefs that an action keeps (self-loops) and
initial bounds that plain value iteration would need thousands of sweeps for.

The model: a machine is fine (`a`, earning 1 a step when left alone) or broken (`b`,
earning 0), equally likely; `stay` keeps the state and tells nothing, `peek` costs 1 and
shows the state, `fix` costs 10 and makes it fine.  With γ = 0.999,
V(a known) = 1/(1 − γ) = 1000, V(b known) = −10 + γ·1000 = 989 and
V*(b0) = −1 + γ (1000 + 989)/2 = 992.5055 (peek, then fix if broken): `stay` at b0 and at
the known beliefs leads back to the same belief.
"""

from __future__ import annotations

import itertools
import math

import pytest

from pbcp_dd.solve import SolverOptions, planning_model, solve
from pbcp_dd.solve.bounds.initial import initial_bounds
from pbcp_dd.solve.search import STOP_PRECISION, SolverRun
from tests.solve.models import coin, flat_pomdp
from tests.solve.reference import solve_exactly

GAMMA = 0.999
V_STAR = -1.0 + GAMMA * (1000.0 + 989.0) / 2.0


def machine(discount: float = GAMMA):
    stay = [[1, 0], [0, 1]]
    fix = [[1, 0], [1, 0]]
    return flat_pomdp(
        trans=[stay, stay, fix],
        obs=[[[1, 0, 0], [1, 0, 0]], [[0, 1, 0], [0, 0, 1]], [[1, 0, 0], [1, 0, 0]]],
        reward_a_s=[[1, 0], [-1, -1], [-10, -10]],
        initial=[0.5, 0.5],
        discount=discount,
    )


def test_the_gap_closes_at_a_discount_near_one() -> None:
    solution = solve(machine(), precision=1e-3, timeout=120)
    assert solution.stop == STOP_PRECISION
    assert solution.lower - 1e-6 <= V_STAR <= solution.upper + 1e-6
    assert solution.trials <= 50, solution.trials


def test_a_trial_does_not_go_round_a_belief_that_an_action_keeps() -> None:
    run = SolverRun(planning_model(machine()), SolverOptions(precision=1e-3, timeout=60))
    for _, root in run.roots:
        run.backup(root)
    for _ in range(5):
        path = run.trial()
        steps = list(itertools.pairwise(path))
        assert len({(id(a), id(b)) for a, b in steps}) == len(steps)  # no step taken twice
        assert len(path) < 10


def test_trials_come_back_to_a_belief_and_take_its_other_outcomes() -> None:
    model = coin()
    solution = solve(model, precision=0.01, timeout=60)
    assert solution.stop == STOP_PRECISION
    exact = solve_exactly(model, tolerance=1e-4)
    assert solution.lower - 1e-6 <= exact.upper and exact.lower <= solution.upper + 1e-6


def test_initial_bounds_converge_at_a_discount_near_one() -> None:
    """The MDP value (fix when broken: 1000 and 989) and the blind value of staying (1000
    and 0; peeking or fixing forever cost 1000 and 10,000) to 1e-6, on their sides; plain
    sweeps from the ceiling and the floor took thousands of rounds to get there."""
    model = planning_model(machine())
    bounds = initial_bounds(model, [0], deadline=math.inf)
    assert bounds.corners[0] == pytest.approx([1000.0, 989.0], abs=1e-6)
    assert all(bounds.corners[0] >= [1000.0 - 1e-12, 989.0 - 1e-12])
    blind = {model.actions[action]: vector for vector, action in bounds.lower[0]}
    assert set(blind) == {"a0"}  # the other blind vectors are dominated
    assert blind["a0"] == pytest.approx([1000.0, 0.0], abs=1e-6)
    assert blind["a0"][0] <= 1000.0 + 1e-12


def test_exact_initial_bounds_with_many_action_classes() -> None:
    """70 actions of different dynamics (more than numpy's choose takes, 64): the machine with
    extra fixes that cost more, and bounds that stay the same."""
    stay = [[1, 0], [0, 1]]
    fix = [[1, 0], [1, 0]]
    extra = 67
    model = planning_model(flat_pomdp(
        trans=[stay, stay, fix] + [[[1 - 0.01 * i, 0.01 * i], [1 - 0.01 * i, 0.01 * i]] for i in range(1, extra + 1)],
        obs=[[[1, 0, 0], [1, 0, 0]], [[0, 1, 0], [0, 0, 1]], [[1, 0, 0], [1, 0, 0]]] + [[[1, 0, 0], [1, 0, 0]]] * extra,
        reward_a_s=[[1, 0], [-1, -1], [-10, -10]] + [[-20, -20]] * extra,
        initial=[0.5, 0.5], discount=GAMMA))
    assert len(model.action_classes) == 70
    bounds = initial_bounds(model, [0], deadline=math.inf)
    assert bounds.corners[0] == pytest.approx([1000.0, 989.0], abs=1e-6)
