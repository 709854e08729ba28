"""Invariants on every bundled encoding, the paper's sizes, and method agreement."""

from __future__ import annotations

import pytest

from pbcp_dd.compile import compile_flat
from pbcp_dd.lang.lpmln import load_lpmln
from pbcp_dd.model.check import check_model
from tests.compile.same_models import assert_same_flat_models
from tests.conftest import DIALOG, TIGER, TWO_TIGERS

# the paper's Table 1: (items, persons, rooms) -> (|S|, |A|, |Ω|)
TABLE_1 = {
    (2, 2, 2): (16, 18, 9),
    (2, 3, 2): (24, 23, 10),
    (3, 3, 2): (36, 30, 11),
    (4, 3, 2): (48, 37, 12),
}


def dialog(items: int, persons: int, rooms: int):
    return load_lpmln([DIALOG], {"n_items": str(items), "n_persons": str(persons), "n_rooms": str(rooms)})


@pytest.mark.parametrize("size", sorted(TABLE_1))
def test_dialog_sizes_match_table_1(size: tuple[int, int, int]) -> None:
    model = compile_flat(dialog(*size), 0.9, "compositional")
    assert model.sizes == TABLE_1[size]
    check_model(model)


def test_two_tigers_sizes() -> None:
    model = compile_flat(load_lpmln([TWO_TIGERS]), 0.95, "compositional")
    # six ordered pairs of distinct doors; none, listen, three doors; 4 x 4 observations
    assert model.sizes == (6, 5, 16)
    assert model.actions == ("none", "Listen", "OpenDoor(left)", "OpenDoor(middle)", "OpenDoor(right)")


@pytest.mark.parametrize("path", [TIGER, TWO_TIGERS])
def test_enumerate_and_compositional_agree(path) -> None:
    program = load_lpmln([path])
    assert_same_flat_models(compile_flat(program, 0.9, "enumerate"), compile_flat(program, 0.9, "compositional"))


@pytest.mark.slow
def test_enumerate_and_compositional_agree_on_dialog() -> None:
    program = dialog(2, 2, 2)
    assert_same_flat_models(compile_flat(program, 0.9, "enumerate"), compile_flat(program, 0.9, "compositional"))


def test_dialog_semantics() -> None:
    model = compile_flat(dialog(2, 2, 2), 0.9, "compositional")
    states = {s: i for i, s in enumerate(model.states)}
    actions = {a: i for i, a in enumerate(model.actions)}
    observations = {o: i for i, o in enumerate(model.observations)}
    start = states[(("ItemReq", "coffee"), ("PersonReq", "alice"), ("RoomReq", "r1"), ("Terminated", "f"))]
    done = states[(("ItemReq", "coffee"), ("PersonReq", "alice"), ("RoomReq", "r1"), ("Terminated", "t"))]
    # b0: uniform over the 8 requests, never terminated
    assert model.initial[start] == pytest.approx(1 / 8, abs=1e-12)
    assert model.initial[done] == 0.0
    deliver = actions["Deliver(coffee,alice,r1)"]
    assert model.trans_a_s_s2.as_dict()[deliver, start, done] == pytest.approx(1.0, abs=1e-12)
    assert model.reward_a_s_s2.as_dict()[deliver, start, done] == pytest.approx(20.0, abs=1e-12)
    wrong = actions["Deliver(coke,bob,r2)"]
    assert model.reward_a_s_s2.as_dict()[wrong, start, done] == pytest.approx(-60.0, abs=1e-12)
    # delivering again after the end pays nothing (the prototype kept paying)
    assert (deliver, done, done) not in model.reward_a_s_s2.as_dict()
    which = actions["WhichItem"]
    heard_coffee = observations[(("Confirmed", "na"), ("ItemObs", "coffee"), ("PersonObs", "na"), ("RoomObs", "na"))]
    heard_coke = observations[(("Confirmed", "na"), ("ItemObs", "coke"), ("PersonObs", "na"), ("RoomObs", "na"))]
    o = model.obs_a_s2_o.as_dict()
    assert o[which, start, heard_coffee] == pytest.approx(7 / 8, abs=1e-12)  # odds 7 : 1
    assert o[which, start, heard_coke] == pytest.approx(1 / 8, abs=1e-12)
    confirm = actions["ConfirmItem(coke)"]
    yes = observations[(("Confirmed", "yes"), ("ItemObs", "na"), ("PersonObs", "na"), ("RoomObs", "na"))]
    assert o[confirm, start, yes] == pytest.approx(0.2, abs=1e-12)
    assert model.reward_a_s_s2.as_dict()[which, start, start] == pytest.approx(-4.0, abs=1e-12)
    # Deliver never leads to a non-terminated state: those observation rows are filled with NA
    assert (deliver, start) in model.filled_observation_rows


@pytest.mark.parametrize("path", [TIGER, TWO_TIGERS, DIALOG])
def test_invariants(path) -> None:
    model = compile_flat(load_lpmln([path]), 0.95, "compositional")
    check_model(model)
    assert len(set(model.states)) == len(model.states)
    # states in the canonical order: sorted by their assignments (every method lists them so)
    assert list(model.states) == sorted(model.states)
    assert list(model.observations) == sorted(model.observations)
    sums = model.trans_a_s_s2.sums_over_last()
    assert abs(sums - 1).max() <= 1e-12
    assert abs(model.obs_a_s2_o.sums_over_last() - 1).max() <= 1e-12
    assert abs(model.initial.sum() - 1) <= 1e-12
