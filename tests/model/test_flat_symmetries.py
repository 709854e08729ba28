"""Symmetries of flat models, found from the tables alone (states, actions and observations
without telling names): every reported class is checked here by brute force — for random
reorderings inside the classes, the action permutation the access layer gives and some
permutation of the observations map every table onto itself — and symmetries that a
perturbation breaks are not reported."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pbcp_dd.model.access import planning_model
from pbcp_dd.model.access.symmetries import flat_symmetries
from pbcp_dd.model.flat import FlatPomdp
from tests.conftest import examples
from tests.solve.models import (
    TIGER_PBCP,
    assert_symmetries_hold,
    flat,
    flat_pomdps,
    model_of,
    rooms,
    shuffled,
)


def test_the_rooms_are_interchangeable() -> None:
    model = model_of(rooms(6))
    assert planning_model(model).symmetries() == (((0, 1, 2, 3, 4, 5),),)
    assert_symmetries_hold(model, np.random.default_rng(1))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_rooms_are_found_whatever_the_numbering(seed: int) -> None:
    tables, ps = shuffled(rooms(5), seed)
    model = model_of(tables)
    (classes,) = planning_model(model).symmetries()
    rooms_now = sorted(int(np.nonzero(ps == r)[0][0]) for r in range(5))
    assert [sorted(c) for c in classes] == [rooms_now]
    assert_symmetries_hold(model, np.random.default_rng(seed))


def test_a_room_answered_differently_leaves_its_class() -> None:
    model = model_of(rooms(5, confirm_accuracy={2: 0.75}))
    assert planning_model(model).symmetries() == (((0, 1, 3, 4),),)
    assert_symmetries_hold(model, np.random.default_rng(2))


def test_a_start_that_favours_a_room_breaks_its_symmetry() -> None:
    trans, obs, reward, initial = rooms(4)
    initial = np.array([0.4, 0.2, 0.2, 0.2, 0.0])
    assert planning_model(model_of((trans, obs, reward, initial))).symmetries() == (((1, 2, 3),),)


def test_the_flat_tiger_is_symmetric_under_left_and_right() -> None:
    model = flat(TIGER_PBCP)
    assert planning_model(model).symmetries() == (((0, 1),),)
    assert_symmetries_hold(model, np.random.default_rng(3))


def test_the_budget_keeps_only_verified_classes() -> None:
    trans, obs, reward, initial = rooms(5)
    found = flat_symmetries([m for m in trans], [m for m in obs], reward, initial, budget=0)
    assert found.classes == ()


@st.composite
def symmetrized(draw: st.DrawFn) -> FlatPomdp:
    """A generated model made invariant under swapping states 0 and 1 together with an
    involution of the actions and one of the observations (averaging each table with its
    image), numbered at random."""
    model = draw(flat_pomdps())
    trans = model.trans_a_s_s2.to_dense()
    obs = model.obs_a_s2_o.to_dense()
    reward = model.expected_reward_a_s()
    n_a, n_s, _ = trans.shape
    n_o = obs.shape[2]
    sigma = np.arange(n_s)
    sigma[[0, 1]] = [1, 0]
    pi = np.arange(n_a)
    if draw(st.booleans()):
        pi[[0, 1]] = [1, 0]
    tau = np.arange(n_o)
    if draw(st.booleans()):
        tau[[0, 1]] = [1, 0]
    trans = (trans + trans[np.ix_(pi, sigma, sigma)]) / 2
    obs = (obs + obs[np.ix_(pi, sigma, tau)]) / 2
    reward = (reward + reward[np.ix_(pi, sigma)]) / 2
    initial = (model.initial + model.initial[sigma]) / 2
    seed = draw(st.integers(0, 1000))
    tables, _ = shuffled((trans, obs, reward, initial), seed)
    return model_of(tables, model.discount)


@settings(max_examples=examples(60), deadline=None)
@given(symmetrized())
def test_constructed_symmetries_are_found_and_hold(model: FlatPomdp) -> None:
    (classes,) = planning_model(model).symmetries()
    assert classes  # states 0 and 1 of the construction, wherever they went
    assert_symmetries_hold(model, np.random.default_rng(0), draws=5)


@settings(max_examples=examples(60), deadline=None)
@given(flat_pomdps())
def test_whatever_is_reported_on_generated_models_holds(model: FlatPomdp) -> None:
    assert_symmetries_hold(model, np.random.default_rng(0), draws=5)
