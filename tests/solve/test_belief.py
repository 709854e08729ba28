"""The factored belief updater is the flat Bayes update, and the belief blocks are refused
where the model correlates variables (an observation or a next value that depends on two
of them, an initial belief that correlates them)."""

from __future__ import annotations

import numpy as np
import pytest

from pbcp_dd.errors import ModelError
from pbcp_dd.model.access import planning_model
from pbcp_dd.model.factored import FactoredPomdp, Parent, Table
from pbcp_dd.solve import initial_beliefs, successors, update
from tests.conftest import ELABORATIONS
from tests.solve.models import (
    BUSY,
    DIALOG_PBCP,
    TIGER_PBCP,
    TWO_TIGERS_PBCP,
    FlatView,
    factored,
    two_questions,
    variable,
)

ENCODINGS = {
    "tiger": ((TIGER_PBCP,), {}),
    "two-tigers": ((TWO_TIGERS_PBCP,), {}),
    "dialog-2i2p2r": ((DIALOG_PBCP,), {}),
    "busy-2i2p2r": (BUSY, {}),
    "dialog-3i2p2r": ((DIALOG_PBCP,), {"n_items": "3"}),
    "busy-3i2p2r": (BUSY, {"n_items": "3"}),
    "noise-2i2p2r": ((DIALOG_PBCP, ELABORATIONS["noise"]), {}),
    "unavailable-3i2p2r": ((DIALOG_PBCP, ELABORATIONS["unavailable"]), {"n_items": "3"}),
    "interchangeable-4i2p2r": ((DIALOG_PBCP, ELABORATIONS["interchangeable"]), {"n_items": "4"}),
}


def assert_updates_are_bayes(view: FlatView, *, seed: int = 0, runs: int = 4, steps: int = 8) -> int:
    """Random action-observation sequences: every outcome of `successors` and the belief
    `update` gives against the flat Bayes update (1e-12); the number of outcomes checked."""
    planning = view.planning
    rng = np.random.default_rng(seed)
    checked = 0
    starts = initial_beliefs(planning)
    # b0: the starts weighted by their probabilities are the flat initial belief
    flat_start = sum(p * view.flat_belief(b) for p, b in starts)
    assert np.max(np.abs(flat_start - view.flat.initial)) <= 1e-12
    for run in range(runs):
        p_start, belief = starts[run % len(starts)]
        assert p_start > 0
        vector = view.flat_belief(belief)
        for _ in range(steps):
            action = int(rng.integers(len(planning.actions)))
            expected = view.bayes(vector, action)
            outcomes = successors(planning, belief, action)
            assert [(o.x, o.observation) for o in outcomes] == sorted(expected), planning.actions[action]
            total = 0.0
            for outcome in outcomes:
                p, posterior = expected[outcome.x, outcome.observation]
                assert abs(outcome.probability - p) <= 1e-12
                assert np.max(np.abs(view.flat_belief(outcome.belief) - posterior)) <= 1e-12
                assert outcome.belief.x == outcome.x
                total += outcome.probability
                checked += 1
            assert abs(total - 1.0) <= 1e-12
            chosen = outcomes[int(rng.choice(len(outcomes), p=[o.probability for o in outcomes]))]
            following = update(planning, belief, action, chosen.x, chosen.observation)
            posterior = expected[chosen.x, chosen.observation][1]
            assert np.max(np.abs(view.flat_belief(following) - posterior)) <= 1e-12
            for block in following.blocks:
                assert abs(float(block.sum()) - 1.0) <= 1e-12
            belief, vector = following, posterior
    return checked


@pytest.mark.parametrize("name", list(ENCODINGS))
def test_updates_on_the_bundled_encodings(name: str) -> None:
    files, constants = ENCODINGS[name]
    view = FlatView(factored(*files, **constants))
    assert assert_updates_are_bayes(view, seed=len(name)) > 0


def test_the_dialog_keeps_one_block_per_request_variable() -> None:
    planning = FlatView(factored(*BUSY)).planning
    assert [planning.hidden[b.variables[0]].name for b in planning.blocks] == ["ItemReq", "PersonReq", "RoomReq"]
    assert [v.name for v in planning.observed] == ["Terminated"]


def test_an_impossible_observation_is_an_error() -> None:
    planning = FlatView(factored(TIGER_PBCP)).planning
    (_, b0), = initial_beliefs(planning)
    listen = planning.actions.index("Listen")
    heard = [v.name for v in planning.observation_variables].index("Heard")
    na = planning.observation_variables[heard].values.index("na")
    with pytest.raises(ModelError) as caught:
        update(planning, b0, listen, 0, na)
    assert str(caught.value) == "error: the observation Heard=na with no observed state is impossible after Listen " \
        "at this belief"


# --- blocks ----------------------------------------------------------------------------


def block_names(model: FactoredPomdp, **options: bool) -> list[list[str]]:
    planning = planning_model(model, **options)
    return [[planning.hidden[v].name for v in block.variables] for block in planning.blocks]


def test_separate_questions_keep_separate_blocks() -> None:
    model = two_questions(joint_question=False)
    assert block_names(model) == [["A"], ["B"]]
    assert_updates_are_bayes(FlatView(model))


def test_a_question_about_two_variables_merges_their_blocks() -> None:
    model = two_questions(joint_question=True)
    assert block_names(model) == [["A", "B"]]
    assert_updates_are_bayes(FlatView(model), steps=10)


def test_a_correlated_start_merges_the_blocks() -> None:
    model = two_questions(joint_question=False, correlated_start=True)
    assert block_names(model) == [["A", "B"]]
    view = FlatView(model)
    (_, b0), = initial_beliefs(view.planning)
    # P(A = a0, B = b2) = 0.6 * 0.2 and P(A = a1, B = b2) = 0.4 * 0.8: not a product
    assert b0.blocks[0].reshape(2, 3)[:, 2] == pytest.approx([0.12, 0.32], abs=1e-15)
    assert_updates_are_bayes(view)


def test_blocks_out_of_declaration_order() -> None:
    """C (declared last) is correlated with A from the start: the blocks are {A, C} and {B},
    so the hidden index runs A, C, B; the declaration order maps it back."""
    model = two_questions(joint_question=False, third=True)
    assert block_names(model) == [["A", "C"], ["B"]]
    planning = planning_model(model)
    order = planning.declaration_order()
    for j, (a, b, c) in enumerate(np.ndindex(2, 3, 2)):
        assert planning.hidden_values(int(order[j])) == (a, c, b)
    assert_updates_are_bayes(FlatView(model))


def test_without_blocks_everything_is_one_block() -> None:
    model = two_questions(joint_question=False)
    assert block_names(model, blocks=False) == [["A", "B"]]
    assert_updates_are_bayes(FlatView(model, planning_model(model, blocks=False)))


def test_an_observed_value_that_depends_on_two_blocks_merges_them() -> None:
    """A fully observable Done whose next value depends on A and B at once (the agent sees
    whether they are equal)."""
    base = two_questions(joint_question=False)
    done = variable("Done", 2, observable=True)
    same = np.zeros((2, 3, 2))
    for i in range(2):
        for j in range(3):
            same[i, j] = [0.0, 1.0] if i == j else [1.0, 0.0]
    model = FactoredPomdp(
        base.discount, base.actions, (*base.state_variables, done), base.observation_variables,
        (*base.initial, Table((), [1.0, 0.0], "Done")),
        (*base.transitions, Table((Parent.state("A"), Parent.state("B")), same, "Done")),
        base.observations, base.rewards)
    assert block_names(model) == [["A", "B"]]
    assert [v.name for v in planning_model(model).observed] == ["Done"]
    assert_updates_are_bayes(FlatView(model))
