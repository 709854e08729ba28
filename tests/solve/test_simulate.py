"""The simulator: reproducible with a seed, a fixed true start, pinned errors, and the mean
discounted reward of a solved policy beside its guaranteed value; the policy graph."""

from __future__ import annotations

import re

import numpy as np
import pytest

from pbcp_dd.errors import UsageError
from pbcp_dd.model.access import planning_model
from pbcp_dd.solve import Solution, simulate, solve
from pbcp_dd.solve.graph import policy_graph
from tests.solve.models import BUSY, TIGER_PBCP, factored, tiny_momdp


@pytest.fixture(scope="module")
def tiger() -> Solution:
    return solve(factored(TIGER_PBCP), precision=1e-3)


@pytest.fixture(scope="module")
def busy() -> Solution:
    return solve(factored(*BUSY, discount=0.9), precision=1e-3)


def test_a_seed_makes_runs_reproducible(busy: Solution) -> None:
    first = simulate(busy.model, busy.policy, trials=200, seed=7)
    again = simulate(busy.model, busy.policy, trials=200, seed=7)
    other = simulate(busy.model, busy.policy, trials=200, seed=8)
    assert first == again
    assert first != other


def test_the_mean_reward_of_the_tiger_policy_is_its_value(tiger: Solution) -> None:
    """The policy guarantees its lower bound and can do no better than V* <= upper; 200
    steps leave out at most 0.95^200 * 100 / 0.05 = 0.07 of the discounted reward."""
    result = simulate(tiger.model, tiger.policy, trials=300, steps=200, seed=1)
    tail = 0.95 ** 200 * 100 / 0.05
    assert result.ended_absorbing == 0 and result.steps.mean == 200
    assert tiger.lower - 3 * result.discounted.half_width - tail <= result.discounted.mean
    assert result.discounted.mean <= tiger.upper + 3 * result.discounted.half_width + tail
    assert set(result.action_counts) == {"Listen", "Open(left)", "Open(right)"}


def test_the_mean_reward_of_the_busy_dialog_policy_is_its_value(busy: Solution) -> None:
    result = simulate(busy.model, busy.policy, trials=1000, steps=100, seed=1)
    assert result.ended_absorbing == 1000  # every trial delivers and ends: no truncation
    assert busy.lower - 3 * result.discounted.half_width <= result.discounted.mean
    assert result.discounted.mean <= busy.upper + 3 * result.discounted.half_width
    # each trial delivers exactly once, then the dialog is over
    assert sum(n for a, n in result.action_counts.items() if a.startswith("Deliver(")) == 1000


def test_a_fixed_start_fixes_the_true_state_only(busy: Solution, monkeypatch) -> None:
    model = busy.model
    seen: list[int] = []
    original = model.sample_step

    def recording(rng, x, y, action):
        seen.append(y)
        return original(rng, x, y, action)

    monkeypatch.setattr(model, "sample_step", recording)
    result = simulate(model, busy.policy, trials=300, seed=3, start={"ItemReq": "coke"})
    item = [v.name for v in model.hidden].index("ItemReq")
    coke = model.hidden[item].values.index("coke")
    assert seen and all(model.hidden_values(y)[item] == coke for y in seen)
    # the agent still starts from b0: it asks, and may deliver the wrong item; coffee never
    # earns the delivery reward (20), only the penalty of the wrong item (-10) and perhaps more
    coffee = {a: r for a, r in result.reward_by_action.items() if a.startswith("Deliver(coffee")}
    coke_deliveries = {a: r for a, r in result.reward_by_action.items() if a.startswith("Deliver(coke")}
    assert coffee and coke_deliveries
    for action, mean in coffee.items():
        assert mean * result.trials <= -10 * result.action_counts[action] + 1e-9
    assert sum(result.action_counts[a] for a in coke_deliveries) > sum(result.action_counts[a] for a in coffee)


def test_a_fixed_start_of_an_observed_variable() -> None:
    model = planning_model(tiny_momdp())
    solution = solve(model)
    result = simulate(model, solution.policy, trials=50, seed=0, start={"Done": "f", "Coin": "tails"})
    assert result.trials == 50
    with pytest.raises(UsageError) as caught:
        simulate(model, solution.policy, trials=5, start={"Done": "t"})
    assert str(caught.value).splitlines()[0] == \
        "error: the initial belief gives Done=t probability 0: no start state has these values"


ERRORS = [
    ({"start": {"Color": "red"}}, "error: 'Color' is not a state constant of the model\n"
                                  "  note: state constants: Terminated, ItemReq, PersonReq, RoomReq"),
    ({"start": {"ItemReq": "tea"}}, "error: 'tea' is not a value of ItemReq\n  note: values: coffee, coke"),
    ({"start": {"Terminated": "maybe"}}, "error: 'maybe' is not a value of Terminated\n  note: values: f, t"),
    ({"trials": 0}, "error: --trials must be at least 1, not 0"),
    ({"steps": 0}, "error: --steps must be at least 1, not 0"),
]


@pytest.mark.parametrize(("options", "message"), ERRORS, ids=["constant", "value", "observed value", "trials", "steps"])
def test_errors(options: dict, message: str, busy: Solution) -> None:
    with pytest.raises(UsageError) as caught:
        simulate(busy.model, busy.policy, **options)
    assert str(caught.value) == message


def test_a_policy_of_another_model(busy: Solution) -> None:
    with pytest.raises(UsageError) as caught:
        simulate(planning_model(factored(*BUSY, discount=0.9)), busy.policy, trials=1)
    assert str(caught.value) == "error: the policy belongs to another model"


# --- the policy graph ---------------------------------------------------------------------


def test_the_tiger_policy_graph(tiger: Solution) -> None:
    text = policy_graph(tiger.model, tiger.policy, depth=2)
    assert text.startswith("digraph policy {\n") and text.endswith("}\n")
    nodes = re.findall(r'^  n(\d+) \[label="([^"]*)"\];$', text, re.M)
    edges = re.findall(r'^  n(\d+) -> n(\d+) \[label="([^"]*) \(([\d.]+)\)"\];$', text, re.M)
    # b0, the two beliefs after one answer, the two confident ones that open a door
    assert [label.split("\n")[0] for _, label in nodes] == ["Listen", "Listen", "Listen", "Open(right)", "Open(left)"]
    assert ("0", "1", "Heard=left", "0.5") in edges and ("0", "2", "Heard=right", "0.5") in edges
    # one answer each way leads back to b0: the same belief is the same node
    assert ("1", "0", "Heard=right", "0.255") in edges
    # the probabilities out of each expanded node sum to one
    for source in ("0", "1", "2"):
        assert sum(float(p) for s, _, _, p in edges if s == source) == pytest.approx(1.0, abs=2e-3)


def test_the_policy_graph_limits(tiger: Solution) -> None:
    only_root = policy_graph(tiger.model, tiger.policy, depth=0)
    assert len(re.findall(r"^  n\d+ \[", only_root, re.M)) == 1 and " -> n" not in only_root.replace("start0 -> n0", "")
    small = policy_graph(tiger.model, tiger.policy, depth=5, max_nodes=3)
    assert len(re.findall(r"^  n\d+ \[", small, re.M)) == 3
    assert small.rstrip().endswith("// stopped at 3 beliefs (--max-nodes)\n}")
    likely = policy_graph(tiger.model, tiger.policy, depth=2, min_probability=0.3)
    assert "(0.255)" not in likely and "(0.745)" in likely


def test_the_graph_of_a_momdp_names_the_observed_values() -> None:
    model = planning_model(tiny_momdp())
    solution = solve(model)
    text = policy_graph(model, solution.policy, depth=2)
    assert "Done=f; Seen=heads (0.5)" in text and "Done=f" in text
    labels = re.findall(r'label="([^"]*)"', text)
    assert any(label.startswith("Peek\n") for label in labels)
    assert np.isclose(solution.lower, 3.5, atol=1e-3)


def test_a_fixed_start_on_a_flat_model() -> None:
    from tests.solve.models import flat

    model = planning_model(flat(TIGER_PBCP))
    solution = solve(model, precision=0.1)
    result = simulate(model, solution.policy, trials=20, steps=5, seed=0, start={"TigerPosition": "left"})
    assert result.trials == 20


def test_a_fixed_start_of_a_hidden_value_that_b0_excludes_is_named() -> None:
    from tests.solve.models import flat_pomdp

    stay = [[1, 0], [0, 1]]
    model = planning_model(flat_pomdp([stay], [[[1.0], [1.0]]], [[1, 0]], [1.0, 0.0], 0.9))
    solution = solve(model, precision=0.01)
    with pytest.raises(UsageError) as caught:
        simulate(model, solution.policy, trials=5, start={"S": "s1"})
    assert str(caught.value).splitlines()[0] == \
        "error: the initial belief gives S=s1 probability 0: no start state has these values"
    one = simulate(model, solution.policy, trials=1, steps=3)
    assert str(one.discounted) == "2.7100 (one trial: no confidence interval)"
