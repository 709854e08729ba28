"""`check_model` catches corrupted models and names the action and state at fault."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pbcp_dd.compile import compile_flat
from pbcp_dd.errors import ModelError
from pbcp_dd.lang.lpmln import load_lpmln
from pbcp_dd.model.check import check_model
from pbcp_dd.model.sparse import SparseTensor3
from tests.conftest import TIGER


@pytest.fixture(scope="module")
def tiger():
    return compile_flat(load_lpmln([TIGER]), 0.95, "enumerate")


def corrupt(model, name: str, key: tuple[int, int, int], value: float):
    entries = getattr(model, name).as_dict()
    entries[key] = value
    table = SparseTensor3.from_entries(getattr(model, name).shape, entries, keep_zeros=True)
    return dataclasses.replace(model, **{name: table})


def test_the_compiled_model_passes(tiger) -> None:
    check_model(tiger)


CASES = [
    ("trans_a_s_s2", (1, 0, 1), 0.6, "the T row of action Open(left) in state {TigerPosition=left} sums to 1.1, not 1"),
    ("trans_a_s_s2", (0, 1, 1), 0.0, "the T row of action Listen in state {TigerPosition=right} sums to 0.0, not 1"),
    ("trans_a_s_s2", (0, 0, 0), -1.0, "T[Listen, {TigerPosition=left}, {TigerPosition=left}] = -1.0 is not a probability"),
    ("trans_a_s_s2", (0, 0, 0), float("nan"), "T[Listen, {TigerPosition=left}, {TigerPosition=left}] = nan is not a probability"),
    ("obs_a_s2_o", (2, 1, 1), 0.5, "the O row of action Open(right) in next state {TigerPosition=right} sums to 0.5, not 1"),
    ("reward_a_s_s2", (0, 0, 0), float("inf"), "R[Listen, {TigerPosition=left}, {TigerPosition=left}] = inf is not finite"),
]


@pytest.mark.parametrize(("name", "key", "value", "message"), CASES)
def test_corruptions_are_caught(tiger, name: str, key, value: float, message: str) -> None:
    with pytest.raises(ModelError) as info:
        check_model(corrupt(tiger, name, key, value))
    assert info.value.message == message


def test_out_of_range_index(tiger) -> None:
    table = tiger.trans_a_s_s2
    bad = SparseTensor3(table.shape, np.vstack([table.index, [[0, 0, 5]]]), np.append(table.values, 0.0))
    with pytest.raises(ModelError, match=r"T entry \(0, 0, 5\) is out of range"):
        check_model(dataclasses.replace(tiger, trans_a_s_s2=bad))


def test_initial_belief_and_discount(tiger) -> None:
    with pytest.raises(ModelError, match=r"the initial belief sums to 0\.75, not 1"):
        check_model(dataclasses.replace(tiger, initial=np.array([0.5, 0.25])))
    with pytest.raises(ModelError, match=r"the initial belief of state \{TigerPosition=right\} is -0.5"):
        check_model(dataclasses.replace(tiger, initial=np.array([1.5, -0.5])))
    with pytest.raises(ModelError, match=r"the discount 1.5 is not in \[0, 1\]"):
        check_model(dataclasses.replace(tiger, discount=1.5))


def test_tolerance_is_one_in_a_billion(tiger) -> None:
    check_model(corrupt(tiger, "trans_a_s_s2", (1, 0, 1), 0.5 + 5e-10))
    with pytest.raises(ModelError):
        check_model(corrupt(tiger, "trans_a_s_s2", (1, 0, 1), 0.5 + 5e-9))
