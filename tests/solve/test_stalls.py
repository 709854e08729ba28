"""Runs that stall: beliefs whose upper bounds rest on each other round a cycle, at a
discount near 1, and corner values far above V* (a state known now is not known after the
next step).  The search then settles the bounds of its graph on each other, backs up the
corners and refines the unexpanded belief that weighs most on the start (`SolverRun._escape`);
each of those steps must keep every bound on its side of V*."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, reject, settings

from pbcp_dd.model.access import planning_model
from pbcp_dd.model.flat import FlatPomdp
from pbcp_dd.solve import SolverOptions, solve
from pbcp_dd.solve.belief import Belief
from pbcp_dd.solve.search import STOP_PRECISION, SolverRun
from tests.conftest import examples
from tests.solve.models import FlatView, coin, flat_pomdps
from tests.solve.reference import ReferenceValue, TooComplex, solve_exactly

TOLERANCE = 1e-6


def test_a_coin_game_at_a_discount_near_one_closes() -> None:
    """The coin game of test_high_discount at γ = 0.999 (a probe's x17): the bounds stayed at
    [23.6, 445.6] for as long as the solver ran, while SARSOP certified [65.80, 73.17] after
    30 s.  The corners (the coin known: 450 from the fast informed bound, which keeps the
    coin known after a bet that draws a new one) and the cycle b0 -> flips -> bet -> b0 held
    every upper bound up."""
    solution = solve(coin(0.999), precision=1.0, timeout=600)
    assert solution.stop == STOP_PRECISION
    assert solution.upper - solution.lower <= 1.0
    assert solution.lower <= 73.17 + TOLERANCE and solution.upper >= 65.80 - TOLERANCE  # SARSOP's interval


def _referenced_run(model: FlatPomdp, max_trials: int | None = None) -> tuple[ReferenceValue, FlatView, SolverRun]:
    """The exact value of a generated model (rejected when too complex) and a solver run on it."""
    try:
        reference = solve_exactly(model, max_vectors=150)
    except TooComplex:
        reject()
    view = FlatView(model, planning_model(model))
    return reference, view, SolverRun(view.planning, SolverOptions(precision=1e-3, timeout=20, max_trials=max_trials))


def _flat_belief(view: FlatView, belief: Belief) -> np.ndarray:
    flat = np.zeros(len(view.flat.states))
    flat[view.index[belief.x]] = belief.joint()
    return flat


@settings(max_examples=examples(25), deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(flat_pomdps())
def test_escapes_from_a_stall_keep_every_bound_on_its_side(model: FlatPomdp) -> None:
    reference, view, run = _referenced_run(model)
    planning = view.planning
    for _, root in run.roots:
        run.backup(root)
    for _ in range(5):
        run.trial()
        run._escape()  # as if the trial had stalled
        for node in run.nodes.values():
            low, high = reference.bounds_at(_flat_belief(view, node.belief))
            assert node.ub >= low - TOLERANCE, (node.ub, low)
            assert node.lb <= high + TOLERANCE, (node.lb, high)
        for x, corner in run.upper.corners.items():
            for y in range(planning.n_hidden):
                joint = np.zeros(planning.n_hidden)
                joint[y] = 1.0
                low, _ = reference.bounds_at(_flat_belief(view, Belief(x, (joint,))))
                assert corner[y] >= low - TOLERANCE, (x, y, corner[y], low)
        lower, upper = run.bounds()
        assert lower <= reference.upper + TOLERANCE and reference.lower <= upper + TOLERANCE


@settings(max_examples=examples(30), deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(flat_pomdps())
def test_the_upper_bound_holds_between_the_points(model: FlatPomdp) -> None:
    """The sawtooth and the distance bound at beliefs that are not points: random ones and
    ones near the points (where the distance bound is the tighter one)."""
    reference, view, run = _referenced_run(model, max_trials=30)
    planning = view.planning
    run.run()
    rng = np.random.default_rng(0)
    nodes = list(run.nodes.values())
    for x in {node.belief.x for node in nodes}:
        near = [n.belief.joint() for n in nodes if n.belief.x == x]
        joints = [rng.dirichlet(np.ones(planning.n_hidden)) for _ in range(10)]
        for joint in near[:10]:
            moved = np.clip(joint + rng.normal(scale=1e-3, size=joint.shape) * (joint > 0), 0.0, None)
            joints.append(moved / moved.sum())
        beliefs = [Belief(x, (np.asarray(j),)) for j in joints]
        values = run.upper.interpolate_many(beliefs)
        for belief, value in zip(beliefs, values.tolist(), strict=True):
            low, _ = reference.bounds_at(_flat_belief(view, belief))
            assert value >= low - TOLERANCE, (value, low)


def test_the_escapes_and_the_distance_bound_can_be_switched_off() -> None:
    model = planning_model(coin(0.999))
    plain = SolverRun(model, SolverOptions(precision=1.0, max_trials=300, escapes=False, distance=False))
    plain.run()
    assert plain.escapes == 0 and not plain.upper.distance_on
    full = SolverRun(model, SolverOptions(precision=1.0, max_trials=300))
    full.run()
    assert full.escapes > 0
    assert full.bounds()[1] < plain.bounds()[1]  # the corners and the cycle settle the upper bound


def test_the_corner_backups_stop_at_the_deadline() -> None:
    """Backing up every corner (870 on TagAvoid) ran past a 5 s timeout by 4 s: past the
    deadline it stops within 16 corners, and the corners lowered so far are kept."""
    from tests.solve.models import model_of, rooms

    model = planning_model(model_of(rooms(40)))
    run = SolverRun(model, SolverOptions(precision=1e-3))
    before = run.upper.corner(0).copy()
    run.deadline = -math.inf
    backups = run.backups
    run.back_up_corners()
    assert 0 < run.backups - backups <= 16 < model.n_hidden
    assert np.all(run.upper.corner(0) <= before)
    run.deadline = math.inf
    run.back_up_corners()
    assert run.backups - backups > model.n_hidden
