"""The symbolic value iterator against flat value iteration on the flattened MDP, and the
MDP bound that starts from it: certified from above, equal to the flat one."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

import pbcp_dd.solve.bounds.initial as initial_bounds_module
from pbcp_dd.model.access import planning_model
from pbcp_dd.model.factored import FactoredPomdp, flatten
from pbcp_dd.solve.bounds import initial_bounds, observed_reachable
from pbcp_dd.solve.mdp import SymbolicValue, evaluate, symbolic_mdp_value
from pbcp_dd.solve.search import initial_beliefs
from tests.conftest import examples
from tests.solve.models import BUSY, TIGER_PBCP, TWO_TIGERS_PBCP, factored, factored_pomdps

EXACT = 1e-6


def flat_value(model: FactoredPomdp) -> np.ndarray:
    """V*_MDP over the flat states (declaration order, the last variable fastest), by value
    iteration to 1e-12 on the dense flattened tables."""
    flat = flatten(model)
    trans = flat.trans_a_s_s2.to_dense()
    reward = flat.expected_reward_a_s()
    value = np.zeros(len(flat.states))
    for _ in range(100_000):
        new = np.max(reward + model.discount * trans @ value, axis=0)
        if np.max(np.abs(new - value)) <= 1e-12 * max(1.0, float(np.max(np.abs(new)))):
            return new
        value = new
    raise AssertionError("flat value iteration did not converge")


def symbolic_on_flat_states(model: FactoredPomdp, result: SymbolicValue) -> np.ndarray:
    sizes = [v.size for v in model.state_variables]
    digits = np.unravel_index(np.arange(int(np.prod(sizes))), sizes)
    return evaluate(result, {v.name: d for v, d in zip(model.state_variables, digits, strict=True)})


def check(model: FactoredPomdp) -> None:
    """Exact (no merging) equals the flat value; merged stays above it, by at most the
    grid's width summed over the horizon; every iterate cut short stays above it."""
    expected = flat_value(model)
    exact = symbolic_mdp_value(model, tolerance=0.0, epsilon=1e-12)
    assert exact.converged
    np.testing.assert_allclose(symbolic_on_flat_states(model, exact), expected, atol=EXACT, rtol=0)
    for tolerance in (1e-6, 1e-2):
        merged = symbolic_mdp_value(model, tolerance=tolerance)
        values = symbolic_on_flat_states(model, merged)
        assert np.all(values >= expected - 1e-9)
        slack = (merged.tolerance + merged.residual) / (1 - model.discount)
        assert np.all(values <= expected + slack + 1e-9)
    short = symbolic_mdp_value(model, tolerance=1e-2, max_iterations=3)
    assert short.iterations <= 3
    assert np.all(symbolic_on_flat_states(model, short) >= expected - 1e-9)


@pytest.mark.parametrize("files, discount", [((TIGER_PBCP,), 0.95), ((TWO_TIGERS_PBCP,), 0.95), (BUSY, 0.9)],
                         ids=["tiger", "two_tigers", "dialog_busy"])
def test_bundled_encodings(files: tuple, discount: float) -> None:
    check(factored(*files, discount=discount))


@settings(max_examples=examples(60), deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(factored_pomdps())
def test_generated_factored_models(model: FactoredPomdp) -> None:
    check(model)


def test_deadline_and_groups() -> None:
    model = factored(*BUSY, discount=0.9)
    result = symbolic_mdp_value(model, deadline=time.perf_counter() - 1.0)
    assert result.iterations == 0 and not result.converged
    assert np.all(symbolic_on_flat_states(model, result) >= flat_value(model) - 1e-9)
    # the busy dialog's 17 actions move the state in two ways (a delivery ends, the rest keep it)
    assert symbolic_mdp_value(model).backups == 2


def test_evaluate_needs_every_tested_variable() -> None:
    model = factored(*BUSY, discount=0.9)
    result = symbolic_mdp_value(model)
    assert manager_support(result)
    with pytest.raises(ValueError, match="which the states do not give"):
        evaluate(result, {})


def manager_support(result: SymbolicValue) -> set[int]:
    return result.manager.support(result.value)


@pytest.mark.parametrize("reachable", [False, True])
def test_hidden_state_values_map_back_to_the_variables(reachable: bool) -> None:
    model = factored(TWO_TIGERS_PBCP)
    planning = planning_model(model, reachable=reachable)
    values = planning.hidden_state_values()
    hidden = [v for v in model.state_variables if not v.fully_observable]
    assert sorted(values) == sorted(v.name for v in hidden)
    for y in range(planning.n_hidden):
        named = dict(part.split("=", 1) for part in planning.state_name(0, y).split(", ")) if not reachable else None
        for variable in hidden:
            value = variable.values[int(values[variable.name][y])]
            if named is not None:
                assert named[variable.name] == value
            else:
                assignment = dict(zip(planning.hidden[0].constants, planning.hidden[0].assignments[y], strict=True))
                assert assignment[variable.name] == value


def _corners(model: FactoredPomdp, threshold: int, monkeypatch: pytest.MonkeyPatch) -> dict[int, np.ndarray]:
    monkeypatch.setattr(initial_bounds_module, "SYMBOLIC_FROM", threshold)
    planning = planning_model(model)
    xs, _ = observed_reachable(planning, [b.x for _, b in initial_beliefs(planning)])
    return initial_bounds(planning, xs, deadline=time.perf_counter() + 60).corners


@pytest.mark.parametrize("files, discount", [((TWO_TIGERS_PBCP,), 0.95), (BUSY, 0.9)], ids=["two_tigers", "dialog_busy"])
def test_initial_bounds_from_the_symbolic_value(files: tuple, discount: float, monkeypatch: pytest.MonkeyPatch) -> None:
    """The corners (the fast informed bound refined from the MDP's) started from the
    symbolic value equal those from the ceiling, to the flat stopping rule's precision."""
    model = factored(*files, discount=discount)
    symbolic = _corners(model, 0, monkeypatch)
    plain = _corners(model, 1 << 60, monkeypatch)
    ceiling = planning_model(model).reward_bounds()[1] / (1 - discount)
    atol = 1e-6 * max(1.0, abs(ceiling)) / (1 - discount)
    assert sorted(symbolic) == sorted(plain)
    for x, corner in symbolic.items():
        np.testing.assert_allclose(corner, plain[x], atol=atol, rtol=0)
