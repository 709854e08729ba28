"""encodings/dialog/authors.pbcp: the authors' dialog models from dialog.pbcp (no prototype
checkout needed; tests/peers/test_prototype.py compares with their files entry by entry)."""

from __future__ import annotations

import functools
from fractions import Fraction

import pytest

from pbcp_dd.compile import compile_flat
from pbcp_dd.frontend import load_program
from pbcp_dd.model.flat import FlatPomdp
from tests.conftest import DIALOG_PBCP, ENCODINGS

AUTHORS = ENCODINGS / "dialog" / "authors.pbcp"


@functools.cache
def _model(*constants: tuple[str, str], authors: bool = True) -> FlatPomdp:
    files = [DIALOG_PBCP, AUTHORS] if authors else [DIALOG_PBCP]
    return compile_flat(load_program(files, dict(constants)), 0.95)


def _state(item: str, person: str, room: str, ended: str) -> tuple[tuple[str, str], ...]:
    return (("ItemReq", item), ("PersonReq", person), ("RoomReq", room), ("Terminated", ended))


def _reward(model: FlatPomdp, action: str, state: tuple[tuple[str, str], ...]) -> float:
    return float(model.expected_reward_a_s()[model.actions.index(action), model.states.index(state)])


def test_sizes_and_a_start_over_all_states() -> None:
    model = _model()
    assert model.sizes == (16, 18, 9)
    assert model.initial.tolist() == [1 / 16] * 16


@pytest.mark.parametrize(("action", "expected"), [
    ("Deliver(coke,alice,r1)", 20.0),     # right
    ("Deliver(coffee,alice,r1)", -20.0),  # wrong item
    ("Deliver(coke,bob,r1)", -20.0),      # wrong person
    ("Deliver(coke,alice,r2)", -30.0),    # wrong room
    ("Deliver(coffee,bob,r1)", -20.0),    # wrong item and person: one atom in their files
    ("Deliver(coffee,bob,r2)", -50.0),
    ("WhichItem", 0.0), ("ConfirmItem(coke)", 0.0),  # questions are free in their naive files
])
def test_their_rewards_before_and_after_the_end(action: str, expected: float) -> None:
    model = _model()
    for ended in ("f", "t"):  # their deliveries pay after the end too
        assert _reward(model, action, _state("coke", "alice", "r1", ended)) == expected


def test_unequal_penalties_are_two_atoms_and_both_count() -> None:
    model = _model(("p2", "30"))
    assert _reward(model, "Deliver(coffee,bob,r1)", _state("coke", "alice", "r1", "f")) == -50.0


def test_their_answers_are_right_with_0_8() -> None:
    model = _model()
    a = model.actions.index("WhichItem")
    s2 = model.states.index(_state("coke", "alice", "r1", "f"))
    heard = {model.observations[o]: v for (x, y, o), v in
             zip(model.obs_a_s2_o.index.tolist(), model.obs_a_s2_o.values.tolist(), strict=True) if (x, y) == (a, s2)}
    assert heard == {(("Confirmed", "na"), ("ItemObs", "coke"), ("PersonObs", "na"), ("RoomObs", "na")): 0.8,
                     (("Confirmed", "na"), ("ItemObs", "coffee"), ("PersonObs", "na"), ("RoomObs", "na")):
                         float(Fraction(1, 5))}


def test_the_paper_s_text_is_unchanged_by_the_new_parameters() -> None:
    model = _model(authors=False)
    assert _reward(model, "Deliver(coke,alice,r1)", _state("coke", "alice", "r1", "t")) == 0.0
    assert _reward(model, "Deliver(coffee,bob,r1)", _state("coke", "alice", "r1", "f")) == -30.0
    assert model.initial[model.states.index(_state("coke", "alice", "r1", "t"))] == 0.0
