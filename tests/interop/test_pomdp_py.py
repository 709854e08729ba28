"""pomdp-py problems from pbcp-dd models: exact tables, sampling through the CPTs, POMCP on
the tiger against the solver's certified bounds, and one fixed policy simulated by both
pbcp-dd and pomdp-py."""

from __future__ import annotations

import dataclasses
import itertools
import math
import random
import re
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pomdp_py  # the interop extra, part of the test extra
import pytest
from pomdp_py.utils.interfaces.conversion import AlphaVectorPolicy as PomdpPyAlphaVectorPolicy
from scipy import stats

from pbcp_dd.compile import compile_factored, compile_flat
from pbcp_dd.errors import UsageError
from pbcp_dd.frontend import load_program
from pbcp_dd.interop.pomdp_py import Dynamics, problem, run
from pbcp_dd.model.access import planning_model
from pbcp_dd.model.factored import FactoredPomdp, Slice, Table
from pbcp_dd.solve import simulate, solve
from tests.conftest import DIALOG_PBCP, ROOT, TIGER_PBCP

_CACHE: dict[str, object] = {}


def tiger() -> FactoredPomdp:
    if "tiger" not in _CACHE:
        _CACHE["tiger"] = compile_factored(load_program([TIGER_PBCP]), 0.95)
    return _CACHE["tiger"]  # type: ignore[return-value]


def test_the_agent_has_the_models_tables_flat_and_factored() -> None:
    flat = compile_flat(load_program([TIGER_PBCP]), 0.95)
    trans, obs, rew = flat.trans_a_s_s2.to_dense(), flat.obs_a_s2_o.to_dense(), flat.reward_a_s_s2.to_dense()
    for model in (flat, tiger()):
        pomdp = problem(model, seed=1)
        agent = pomdp.agent
        states = sorted(agent.transition_model.get_all_states(), key=lambda s: s.values)
        observations = sorted(agent.observation_model.get_all_observations(), key=lambda o: o.values)
        actions = agent.policy_model.get_all_actions()
        assert [a.name for a in actions] == list(flat.actions)
        # the tiger's factored states are its flat states in the same order (one variable)
        assert len(states) == 2 and len(observations) == 3
        for a, action in enumerate(actions):
            for i, s in enumerate(states):
                for j, s2 in enumerate(states):
                    assert agent.transition_model.probability(s2, s, action) == trans[a, i, j]
                    if trans[a, i, j] > 0:  # the flat R has entries where T has
                        assert agent.reward_model.sample(s, action, s2) == rew[a, i, j]
                for k, o in enumerate(observations):
                    assert agent.observation_model.probability(o, s, action) == obs[a, i, k]
        assert [agent.belief[s] for s in states] == [0.5, 0.5]
        assert pomdp.env.state in states


def test_factored_models_sample_through_their_cpts() -> None:
    """The dialog, factored: samples of the next state and of the observation at one
    (s, a) have the frequencies the CPTs give (chi-square, fixed seed)."""
    model = compile_factored(load_program([DIALOG_PBCP]), 0.95)
    dynamics = Dynamics(model, random.Random(7))
    s = (1, 0, 1, 0)  # ItemReq=coke, PersonReq=alice, RoomReq=r2, Terminated=f
    a = model.actions.index("WhichPerson")
    n = 4000
    nexts = Counter(dynamics.sample_next(s, a) for _ in range(n))
    assert nexts == Counter({s: n})  # the requests stay, nothing is delivered
    observations = Counter(dynamics.sample_observation(s, a) for _ in range(n))
    support = [o for o in itertools.product(*(range(v.size) for v in model.observation_variables))
               if dynamics.observation_probability(o, s, a) > 0]
    assert set(observations) <= set(support) and len(support) == 2
    expected = [dynamics.observation_probability(o, s, a) * n for o in support]
    assert math.isclose(sum(expected), n)
    assert stats.chisquare([observations[o] for o in support], expected).pvalue > 1e-3


def _geometric_pomcp_returns(model: FactoredPomdp, *, trials: int, sims: int, depth: int, seed: int) -> tuple[np.ndarray, int]:
    """Undiscounted rewards of trials that stop after each step with probability 1 - γ: their
    mean estimates the discounted value V(b0) without bias (no horizon to truncate)."""
    random.seed(seed)  # pomdp-py's POMCP draws from Python's random module
    lengths = np.random.default_rng(seed).geometric(1 - model.discount, size=trials)
    returns = []
    for trial, length in enumerate(lengths):
        pomdp = problem(model, seed=seed * 1000 + trial, particles=500)
        planner = pomdp_py.POMCP(max_depth=depth, discount_factor=model.discount, num_sims=sims,
                                 exploration_const=50, rollout_policy=pomdp.agent.policy_model)
        returns.append(sum(run(pomdp, planner, steps=int(length))))
    return np.array(returns), int(lengths.sum())


def _discounted_pomcp_returns(model: FactoredPomdp, *, trials: int, steps: int, sims: int, depth: int,
                              seed: int) -> np.ndarray:
    """Discounted returns of `trials` runs of `steps` steps (the rest of the horizon is
    bounded by the caller)."""
    random.seed(seed)  # pomdp-py's POMCP draws from Python's random module
    returns = []
    for trial in range(trials):
        pomdp = problem(model, seed=seed * 1000 + trial, particles=1000)
        planner = pomdp_py.POMCP(max_depth=depth, discount_factor=model.discount, num_sims=sims,
                                 exploration_const=50, rollout_policy=pomdp.agent.policy_model)
        rewards = run(pomdp, planner, steps=steps)
        returns.append(sum(r * model.discount ** t for t, r in enumerate(rewards)))
    return np.array(returns)


def test_pomcp_on_the_tiger_against_the_solvers_certified_bounds() -> None:
    """POMCP (pomdp-py, 300 simulations per step, depth 3, random rollouts) on the tiger at
    discount 0.95: the 95% confidence interval of its discounted return over 40 runs of 100
    steps, widened by what the steps after 100 can add or take (γ^100 · 100 / (1 - γ)),
    meets the solver's certified bounds.  (A wrong observation or reward in the adapter
    drops POMCP far below: at 1000 simulations and depth 25 both this adapter and pomdp-py's
    own tiger problem score about -40, see the README.)"""
    model = tiger()
    solution = solve(model, precision=0.01, timeout=60)
    assert solution.upper - solution.lower <= 0.01
    steps = 100
    returns = _discounted_pomcp_returns(model, trials=40, steps=steps, sims=300, depth=3, seed=1)
    mean = float(returns.mean())
    half = 1.96 * float(returns.std(ddof=1)) / math.sqrt(len(returns))
    low, high = planning_model(model).reward_bounds()
    tail = model.discount ** steps * max(abs(low), abs(high)) / (1 - model.discount)
    print(f"POMCP on the tiger: {mean:.3f} ± {half:.3f} (+- {tail:.3f} beyond step {steps}) over {len(returns)} "
          f"runs; solver: lower {solution.lower:.4f}, upper {solution.upper:.4f}")
    assert mean - half - tail <= solution.upper
    assert mean + half + tail >= solution.lower


def _tiger_with_listening_accuracy(accuracy: float) -> FactoredPomdp:
    model = tiger()
    table = model.observations[0]
    values = table.values.copy()
    listen = model.actions.index("Listen")
    assert table.parents[0].slice is Slice.ACTION
    for position in range(2):
        row = values[listen, position]
        right = int(np.argmax(row))
        wrong = next(i for i in range(row.size) if row[i] > 0 and i != right)
        row[right], row[wrong] = accuracy, 1 - accuracy
    return dataclasses.replace(model, observations=(Table(table.parents, values, table.child),))


def _pomdp_py_returns(model: FactoredPomdp, policy_path: Path, *, trials: int, steps: int, seed: int) -> tuple[list[float], Counter]:
    """pomdp-py runs SARSOP-format alpha vectors (its own reader) with its exact Histogram update."""
    returns = []
    actions: Counter = Counter()
    for trial in range(trials):
        pomdp = problem(model, seed=seed * 100_000 + trial)
        states = sorted(pomdp.agent.transition_model.get_all_states(), key=lambda s: s.values)
        policy = PomdpPyAlphaVectorPolicy.construct(str(policy_path), states, pomdp.agent.policy_model.get_all_actions())
        total = 0.0
        for _ in range(steps):
            action = policy.plan(pomdp.agent)
            actions[action.name] += 1
            total += run_one(pomdp, action)
        returns.append(total)
    return returns, actions


def run_one(pomdp: object, action: object) -> float:
    agent, env = pomdp.agent, pomdp.env  # type: ignore[attr-defined]
    reward = float(env.state_transition(action, execute=True))
    observation = agent.observation_model.sample(env.state, action)
    agent.update_history(action, observation)
    agent.set_belief(pomdp_py.update_histogram_belief(agent.cur_belief, action, observation,
                                                      agent.observation_model, agent.transition_model))
    return reward


def _same_distribution(a: list[float], b: list[float]) -> float:
    """The p-value of a two-sample chi-square test on the values (rare values pooled)."""
    counts_a, counts_b = Counter(a), Counter(b)
    keys = sorted(set(counts_a) | set(counts_b))
    rows = [[counts_a[k], counts_b[k]] for k in keys]
    big = [r for r in rows if r[0] + r[1] >= 10]
    small = [r for r in rows if r[0] + r[1] < 10]
    if small:
        big.append([sum(r[0] for r in small), sum(r[1] for r in small)])
    return float(stats.chi2_contingency(np.array(big)).pvalue)


def test_our_simulator_and_pomdp_py_agree_on_the_reward_distribution_of_a_fixed_policy(tmp_path: Path) -> None:
    """The solver's tiger policy, run for 10 steps by pbcp-dd's simulator and by pomdp-py
    (2000 trials each): the same distribution of the trials' rewards and of the actions; the
    same policy in a tiger that hears right 75% of the time instead is told apart."""
    model = tiger()
    solution = solve(model, precision=0.01, timeout=60)
    path = tmp_path / "tiger.policy"
    solution.policy.write(path)
    ours = simulate(solution.model, solution.policy, trials=2000, steps=10, seed=3)
    theirs, actions = _pomdp_py_returns(model, path, trials=2000, steps=10, seed=4)
    p_returns = _same_distribution(list(ours.returns), theirs)
    p_actions = float(stats.chi2_contingency(np.array(
        [[ours.action_counts.get(a, 0) for a in model.actions], [actions[a] for a in model.actions]])).pvalue)
    print(f"fixed policy: pbcp-dd {ours.undiscounted}, pomdp-py {np.mean(theirs):.4f}; "
          f"p (rewards) = {p_returns:.3g}, p (actions) = {p_actions:.3g}")
    assert p_returns > 1e-3 and p_actions > 1e-3
    wrong, _ = _pomdp_py_returns(_tiger_with_listening_accuracy(0.75), path, trials=2000, steps=10, seed=4)
    assert _same_distribution(list(ours.returns), wrong) < 1e-6


def test_without_pomdp_py_the_error_says_what_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pomdp_py", None)
    with pytest.raises(UsageError, match=r"pomdp-py is not installed") as caught:
        problem(tiger())
    assert "'.[interop]'" in caught.value.render()


def test_a_histogram_of_a_huge_state_space_is_refused_with_what_to_do() -> None:
    model = compile_factored(load_program([DIALOG_PBCP]), 0.95)
    assert model.state_space_size == 16
    import pbcp_dd.interop.pomdp_py as adapter

    limit = adapter.HISTOGRAM_LIMIT
    try:
        adapter.HISTOGRAM_LIMIT = 10
        with pytest.raises(UsageError, match=r"b0 as a Histogram would list 16 states") as caught:
            problem(model)
        assert "particles=N" in caught.value.render()
        assert len(problem(model, particles=10).agent.belief.particles) == 10
    finally:
        adapter.HISTOGRAM_LIMIT = limit


def test_the_readme_example_runs_as_written() -> None:
    """The README's POMCP example on dialog.pbcp (its ten lines, run from the project root)."""
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Export to RDDL and pomdp-py", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S)
    assert code is not None
    lines = code.group(1).strip().splitlines()
    assert len(lines) <= 10, lines
    import os

    here = os.getcwd()
    try:
        os.chdir(ROOT)
        namespace: dict[str, object] = {}
        exec(compile(code.group(1), "README.md", "exec"), namespace)
    finally:
        os.chdir(here)
    rewards = namespace["rewards"]
    assert isinstance(rewards, list) and len(rewards) == 5 and all(math.isfinite(r) for r in rewards)
