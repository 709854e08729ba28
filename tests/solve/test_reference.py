"""The reference solvers of the tests are right: SARSOP's tiger value, closed forms, the
full belief tree for short horizons, and the two references against each other."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, reject, settings

from pbcp_dd.model.flat import FlatPomdp
from tests.conftest import examples
from tests.solve.models import TIGER_PBCP, TIGER_SARSOP, flat, flat_pomdp, flat_pomdps
from tests.solve.reference import (
    Tables,
    TooComplex,
    belief_graph_value,
    blind_lower,
    horizon_for,
    informed_upper,
    solve_exactly,
    tree_value,
)


def tiger(accuracy: float, discount: float = 0.95) -> FlatPomdp:
    """The classic tiger: listen (-1, the side heard right with `accuracy`), open a door
    (+10 without the tiger, -100 with it), after which the tiger is placed again at random."""
    listen = [[accuracy, 1 - accuracy, 0.0], [1 - accuracy, accuracy, 0.0]]
    opened = [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
    return flat_pomdp([np.eye(2), [[0.5, 0.5]] * 2, [[0.5, 0.5]] * 2], [listen, opened, opened],
                      [[-1, -1], [-100, 10], [10, -100]], [0.5, 0.5], discount)


def test_tiger_agrees_with_sarsop() -> None:
    result = solve_exactly(tiger(0.85))
    assert result.width <= 1e-6
    low, high = TIGER_SARSOP
    assert low <= result.lower and result.upper <= high
    # the compiled tiger is the same POMDP
    compiled = solve_exactly(flat(TIGER_PBCP))
    assert abs(compiled.lower - result.lower) <= 1e-9 and abs(compiled.upper - result.upper) <= 1e-9


def test_tiger_with_a_perfect_ear_has_a_closed_form() -> None:
    """Listening tells where the tiger is: listen, open the other door, start again, so
    V* = (-1 + 10 γ) / (1 - γ²) = 3400/39 at γ = 19/20."""
    exact = float(Fraction(-1 + 10 * Fraction(19, 20)) / (1 - Fraction(19, 20) ** 2))
    assert exact == pytest.approx(3400 / 39, abs=1e-12)
    for result in (solve_exactly(tiger(1.0)), belief_graph_value(tiger(1.0), depth=4)):
        assert result.lower <= exact <= result.upper
        assert result.width <= 1e-6


def test_a_blind_model_is_worth_its_best_action_forever() -> None:
    """Observations that say nothing and a state that never changes: V*(b) is the best
    expected reward, forever: max(0.3 * 4 - 0.7, 0.5) / (1 - 0.9) = 5."""
    model = flat_pomdp([np.eye(2)] * 2, [[[0.5, 0.5]] * 2] * 2, [[4, -1], [0.5, 0.5]], [0.3, 0.7], 0.9)
    result = solve_exactly(model)
    assert result.lower <= 5.0 <= result.upper and result.width <= 1e-6


def test_the_horizon_makes_the_tail_small_enough() -> None:
    h = horizon_for(0.95, 110, 1e-6)
    assert 0.95 ** h * 110 / 0.05 <= 1e-6 < 0.95 ** (h - 1) * 110 / 0.05
    assert horizon_for(0.0, 5, 1e-6) == 1 and horizon_for(0.5, 0, 1e-6) == 1


@settings(max_examples=examples(30), deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(flat_pomdps())
def test_finite_horizons_agree_with_the_full_belief_tree(model: FlatPomdp) -> None:
    """The alpha-vector backups against expectimax over every action and observation."""
    tables = Tables.of(model)
    for horizon in (1, 2, 3):
        expected = tree_value(tables, model.initial, horizon)
        result = solve_exactly(model, horizon=horizon)
        assert result.lower - 1e-9 <= expected <= result.upper + 1e-9, horizon


@settings(max_examples=examples(15), deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(flat_pomdps())
def test_the_simple_bounds_hold(model: FlatPomdp) -> None:
    """The blind policies and the fast informed bound bracket the exact value everywhere."""
    tables = Tables.of(model)
    try:
        result = solve_exactly(model, max_vectors=60)
    except TooComplex:
        reject()
    rng = np.random.default_rng(0)
    blind, informed = blind_lower(tables), informed_upper(tables)
    for belief in [model.initial, *rng.dirichlet(np.ones(len(model.states)), size=10)]:
        lower, upper = result.bounds_at(belief)
        assert float(np.max(blind @ belief)) <= upper + 1e-9
        assert lower <= float(np.max(informed @ belief)) + 1e-9


def test_the_belief_graph_agrees_with_value_iteration_on_the_tiger() -> None:
    exact = solve_exactly(tiger(0.85))
    graph = belief_graph_value(tiger(0.85), depth=40)
    assert graph.width <= 1e-6
    assert graph.lower <= exact.upper and exact.lower <= graph.upper


def test_a_shallow_belief_graph_still_bounds_the_value() -> None:
    exact = solve_exactly(tiger(0.85))
    shallow = belief_graph_value(tiger(0.85), depth=2)
    assert shallow.lower <= exact.lower and exact.upper <= shallow.upper
    assert shallow.width > 1.0  # two steps are not enough to know
