"""The solver's user errors from the API, each message pinned (the CLI's are in
tests/cli/test_cli_solve.py)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pbcp_dd.errors import ModelError, PbcpError, UsageError
from pbcp_dd.model.access import planning_model
from pbcp_dd.model.flat import FlatPomdp
from pbcp_dd.model.sparse import SparseTensor3
from pbcp_dd.solve import SolverOptions, solve
from tests.solve.models import TIGER_PBCP, factored, flat_pomdp


def one_state() -> FlatPomdp:
    return flat_pomdp([[[1.0]]], [[[1.0]]], [[1.0]], [1.0], 0.5)


def message_of(error: type[PbcpError], call) -> str:
    with pytest.raises(error) as caught:
        call()
    return str(caught.value)


PRECISION = "error: the precision must be a positive number, not {}\n  note: for example --precision 0.01"
TIMEOUT = "error: the timeout must be a non-negative number of seconds, not {}"


@pytest.mark.parametrize("value", [0, -1, -0.0, math.nan, math.inf])
def test_precision(value: float) -> None:
    assert message_of(UsageError, lambda: solve(one_state(), precision=value)) == PRECISION.format(value)
    # the options check themselves, whoever builds them
    assert message_of(UsageError, lambda: solve(one_state(), options=SolverOptions(precision=value))) == \
        PRECISION.format(value)


@pytest.mark.parametrize("value", [-1, -0.5, math.nan, math.inf])
def test_timeout(value: float) -> None:
    assert message_of(UsageError, lambda: solve(one_state(), timeout=value)) == TIMEOUT.format(value)


def test_a_negative_seed() -> None:
    assert message_of(UsageError, lambda: solve(one_state(), seed=-1)).startswith(
        "error: the seed must be a non-negative integer, not -1")


def test_a_zero_timeout_stops_at_once_with_valid_bounds() -> None:
    solution = solve(factored(TIGER_PBCP), timeout=0)
    assert solution.stop == "timeout" and solution.lower <= 19.3713684 <= solution.upper


@pytest.mark.parametrize("value", [1.0, 1.5, -0.1, math.nan])
def test_discount_given_to_solve(value: float) -> None:
    assert message_of(UsageError, lambda: solve(factored(TIGER_PBCP), discount=value)) == \
        f"error: the discount {value} is not in [0, 1)\n  note: the solver needs a discount below 1"


@pytest.mark.parametrize("form", ["factored", "flat"])
def test_a_model_with_discount_one(form: str) -> None:
    model = factored(TIGER_PBCP) if form == "factored" else one_state()
    undiscounted = dataclasses.replace(model, discount=1.0) if form == "factored" else model.with_discount(1.0)
    expected = "error: the discount 1.0 is not below 1: the solver needs a discounted model\n" \
               "  note: give --discount G with G < 1"
    assert message_of(ModelError, lambda: solve(undiscounted)) == expected
    assert message_of(ModelError, lambda: planning_model(undiscounted)) == expected


def test_the_discount_of_a_planning_model_is_its_own() -> None:
    planning = planning_model(factored(TIGER_PBCP))
    assert message_of(UsageError, lambda: solve(planning, discount=0.9)) == \
        "error: give the discount when building the planning model"


def test_improvement_factor() -> None:
    assert message_of(UsageError, lambda: solve(one_state(), options=SolverOptions(improvement=1.0))) == \
        "error: the improvement factor must lie in (0, 1), not 1.0"


def _no_actions_flat() -> FlatPomdp:
    empty = SparseTensor3.from_dense(np.zeros((0, 1, 1)))
    return FlatPomdp(0.9, ((("S", "s0"),),), (), ((("O", "o0"),),), np.array([1.0]), empty, empty, empty)


@pytest.mark.parametrize("form", ["flat", "factored"])
def test_a_model_without_actions(form: str) -> None:
    model = _no_actions_flat() if form == "flat" else dataclasses.replace(factored(TIGER_PBCP), actions=())
    with pytest.raises(ModelError, match="no actions"):
        solve(model)


def coupled_bits(n: int) -> str:
    """POMDPX text: n hidden bits, uniform at the start, each next bit the xor of itself and
    its neighbour's (a ring: one belief block of 2^n states)."""
    states = "".join(f'<StateVar vnamePrev="b{i}_0" vnameCurr="b{i}_1" fullyObs="false"><NumValues>2</NumValues>'
                     "</StateVar>" for i in range(n))
    initial = "".join(f"<CondProb><Var>b{i}_0</Var><Parent>null</Parent><Parameter type=\"TBL\"><Entry>"
                      "<Instance>-</Instance><ProbTable>0.5 0.5</ProbTable></Entry></Parameter></CondProb>"
                      for i in range(n))
    transitions = "".join(
        f"<CondProb><Var>b{i}_1</Var><Parent>b{i}_0 b{(i + 1) % n}_0</Parent><Parameter type=\"TBL\">"
        "<Entry><Instance>s0 s0 -</Instance><ProbTable>1 0</ProbTable></Entry>"
        "<Entry><Instance>s1 s1 -</Instance><ProbTable>1 0</ProbTable></Entry>"
        "<Entry><Instance>s0 s1 -</Instance><ProbTable>0 1</ProbTable></Entry>"
        "<Entry><Instance>s1 s0 -</Instance><ProbTable>0 1</ProbTable></Entry></Parameter></CondProb>"
        for i in range(n))
    return (f'<?xml version="1.0"?><pomdpx version="0.1"><Discount>0.9</Discount><Variable>{states}'
            '<ObsVar vname="o"><NumValues>1</NumValues></ObsVar><ActionVar vname="a"><NumValues>1</NumValues>'
            '</ActionVar><RewardVar vname="r"/></Variable>'
            f"<InitialStateBelief>{initial}</InitialStateBelief><StateTransitionFunction>{transitions}"
            "</StateTransitionFunction><ObsFunction><CondProb><Var>o</Var><Parent>a</Parent><Parameter type=\"TBL\">"
            "<Entry><Instance>* -</Instance><ProbTable>1</ProbTable></Entry></Parameter></CondProb></ObsFunction>"
            "<RewardFunction><Func><Var>r</Var><Parent>b0_0</Parent><Parameter type=\"TBL\"><Entry>"
            "<Instance>-</Instance><ValueTable>0 1</ValueTable></Entry></Parameter></Func></RewardFunction></pomdpx>")


def test_a_start_over_too_many_coupled_hidden_states_is_refused_at_once() -> None:
    """2^40 coupled states held 6 GB and no message after 200 s: the initial support is now
    counted as it grows, against the dense limit of the solver."""
    import time

    from pbcp_dd.io.pomdpx import read_pomdpx
    from pbcp_dd.model.access.data import HIDDEN_LIMIT

    model = read_pomdpx(coupled_bits(40), "ring.pomdpx")
    started = time.process_time()
    message = message_of(ModelError, lambda: planning_model(model))
    assert message.startswith(f"error: the initial belief gives more than {HIDDEN_LIMIT:,} hidden states a positive "
                              "probability, more than the solver keeps dense vectors for")
    assert "1.1e+12 states" in message
    assert time.process_time() - started < 60
    small = solve(read_pomdpx(coupled_bits(3), "ring.pomdpx"), precision=1e-3)
    # b0 uniform over 8 states, reward 1 when b0 = s1; the ring keeps half the mass there
    assert small.lower <= 5.0 + 1e-6 and small.upper >= 5.0 - 1e-6


@pytest.mark.parametrize(("options", "message"), [
    ({"seed": 1.5}, "error: the seed must be a non-negative integer, not 1.5"),
    ({"seed": True}, "error: the seed must be a non-negative integer, not True"),
    ({"precision": "0.1"}, "error: the precision must be a number, not '0.1'"),
    ({"timeout": "5"}, "error: the timeout must be a number, not '5'"),
])
def test_arguments_of_the_wrong_type(options: dict, message: str) -> None:
    """The API gets a message of its own, not a TypeError from deep inside."""
    assert message_of(UsageError, lambda: solve(one_state(), **options)).splitlines()[0] == message


def test_numpy_numbers_are_accepted() -> None:
    solution = solve(one_state(), precision=np.float64(0.01), seed=np.int64(3), timeout=np.float32(10))
    assert solution.stop == "precision reached"
