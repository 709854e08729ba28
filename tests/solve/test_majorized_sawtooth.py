"""The majorized sawtooth of the upper bound (see :mod:`pbcp_dd.solve.bounds.upper`).

Where values are interchangeable, V*(b) <= V*(b') for every b' that majorizes b within the
classes, and the sawtooth is taken at the best such b'.  Checked here against exact values:
points carrying V* (from the reference solver) bound every random belief from above, on
the rooms (a class beside a fixed state) and on the tiger; the new ratio is never below the
plain one and often above it; and a bound that trusted every point fully (φ = 1) would not
be an upper bound on the same beliefs, so the check has teeth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pbcp_dd.model.access import planning_model
from pbcp_dd.model.flat import FlatPomdp
from pbcp_dd.solve.belief import Belief
from pbcp_dd.solve.bounds.initial import initial_bounds
from pbcp_dd.solve.bounds.upper import PointSet, UpperBound
from tests.solve.models import TIGER_PBCP, flat, model_of, rooms, shuffled
from tests.solve.reference import ReferenceValue, solve_exactly


def tiger() -> FlatPomdp:
    return flat(TIGER_PBCP, discount=0.9)


def random_beliefs(rng: np.random.Generator, n: int, count: int) -> list[np.ndarray]:
    beliefs = []
    for _ in range(count):
        b = rng.dirichlet(np.full(n, rng.choice([0.2, 1.0, 5.0]))) * (rng.random(n) > 0.2)
        if b.sum() == 0:
            b[rng.integers(n)] = 1.0
        beliefs.append(b / b.sum())
    return beliefs


def setting(model: FlatPomdp, tolerance: float, raised: int | None) -> tuple[UpperBound, ReferenceValue]:
    """The upper bound from the model's initial corner values, one of them raised by 40 (still
    an upper bound, but not the same across its class: the bound must even them out)."""
    planning = planning_model(model)
    assert any(planning.symmetries()), "the check needs a model with interchangeable values"
    bounds = initial_bounds(planning, [0], deadline=math.inf)
    corners = {x: c.copy() for x, c in bounds.corners.items()}
    if raised is not None:
        corners[0][raised] += 40.0
    upper = UpperBound(planning, corners, {}, bounds.ceiling)
    upper.distance_on = False  # the sawtooth alone
    exact = solve_exactly(model, tolerance=tolerance)
    return upper, exact


@pytest.mark.parametrize("raised", [None, 0, 1])
@pytest.mark.parametrize("name", ["3 rooms", "3 rooms shuffled", "2 rooms", "tiger"])
def test_points_carrying_the_exact_value_bound_every_belief(name: str, raised: int | None) -> None:
    """(Three rooms at a discount of 0.5: the exact solver needs minutes at 0.9.)"""
    if name == "tiger":
        model, tolerance = tiger(), 1e-3
    elif name == "2 rooms":
        model, tolerance = model_of(rooms(2)), 1e-2
    else:
        tables = rooms(3)
        model, tolerance = model_of(shuffled(tables, 7)[0] if "shuffled" in name else tables, discount=0.5), 1e-2
    upper, exact = setting(model, tolerance, raised)
    n = upper.model.n_hidden
    rng = np.random.default_rng(1)
    for b in random_beliefs(rng, n, 40):
        upper.add(Belief(0, (b,)), exact.bounds_at(b)[1])
    queries = random_beliefs(rng, n, 300)
    bounds = upper.interpolate_many([Belief(0, (b,)) for b in queries])
    truth = np.array([exact.bounds_at(b)[0] for b in queries])
    assert np.all(bounds >= truth - 1e-9)

    # the same points trusted fully (φ = 1) overshoot V* from below: the check can fail
    points = upper.point_set(0)
    alive = slice(0, points.count)
    corner = upper.corner(0)
    trusting = np.array([float(corner @ b) + np.min(points.values[alive] - points.corner_values[alive])
                         for b in queries])
    assert np.any(trusting < truth - 1e-6)


def test_the_ratio_is_never_below_the_plain_one_and_often_above() -> None:
    planning = planning_model(model_of(rooms(4)))
    upper = UpperBound(planning, {}, {}, 20.0)
    rng = np.random.default_rng(3)
    stored = [upper.canonical(Belief(0, (b,))) for b in random_beliefs(rng, planning.n_hidden, 30)]
    plain, majorized = PointSet(planning.block_shape), PointSet(planning.block_shape)
    for blocks in stored:
        plain.add(blocks, 0.0, 0.0, 0.0)
        majorized.add(blocks, 0.0, 0.0, 0.0, upper.features(blocks))
    queries = [upper.canonical(Belief(0, (b,))) for b in random_beliefs(rng, planning.n_hidden, 30)]
    phi_plain = plain.ratios(queries, 0)
    phi = majorized.ratios([upper.features(q) for q in queries], 0)
    assert np.all(phi >= phi_plain - 1e-12)
    assert np.mean(phi > phi_plain + 1e-3) > 0.2


def test_features_are_the_tails_of_each_class_and_the_values_outside() -> None:
    planning = planning_model(model_of(rooms(3)))
    (classes,) = planning.symmetries()
    upper = UpperBound(planning, {}, {}, 20.0)
    block = np.array([0.1, 0.5, 0.3, 0.1])  # rooms 0-2 and `done`
    (canonical,) = upper.canonical(Belief(0, (block,)))
    (features,) = upper.features((canonical,))
    (members,) = classes
    values = canonical[list(members)]
    assert list(values) == sorted(values, reverse=True)
    assert features[list(members)] == pytest.approx(np.cumsum(values[::-1])[::-1])
    outside = [s for s in range(4) if s not in members]
    assert features[outside] == pytest.approx(canonical[outside])
    no_classes = UpperBound(planning, {}, {}, 20.0, symmetries=False)
    assert no_classes.features((canonical,))[0] is canonical


def test_corner_values_are_made_constant_on_each_class() -> None:
    planning = planning_model(model_of(rooms(3)))
    (members,) = planning.symmetries()[0]
    corner = np.array([5.0, 7.0, 6.0, 1.0])
    upper = UpperBound(planning, {0: corner.copy()}, {}, 20.0)
    symmetric = upper.corner(0)
    assert symmetric[list(members)] == pytest.approx([5.0] * 3)
    outside = [s for s in range(4) if s not in members]
    assert symmetric[outside] == pytest.approx(corner[outside])
    upper.lower_corners(0, np.array([9.0, 4.5, 9.0, 9.0]))
    assert upper.corner(0)[list(members)] == pytest.approx([4.5] * 3)
