"""The solver's bounds are certified: lower <= V*(b0) <= upper against the exact references,
the gap closes to the precision asked for, and the policy guarantees the lower bound."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, reject, settings
from hypothesis import strategies as st

from pbcp_dd.model.access import planning_model
from pbcp_dd.model.factored import FactoredPomdp
from pbcp_dd.model.flat import FlatPomdp
from pbcp_dd.solve import Solution, SolverOptions, initial_beliefs, solve
from pbcp_dd.solve.search import STOP_PRECISION
from tests.conftest import examples
from tests.solve.models import (
    TIGER_LPMLN,
    TIGER_PBCP,
    TWO_TIGERS_PBCP,
    FlatView,
    factored,
    factored_pomdps,
    flat,
    flat_pomdp,
    flat_pomdps,
)
from tests.solve.reference import ReferenceValue, TooComplex, belief_graph_value, solve_exactly

TOLERANCE = 1e-6
PRECISION = 1e-3
MAX_VECTORS = 150
"""Generated models whose exact value function needs more vectors are left out (rare; the
reference would take minutes)."""


def assert_certified(solution: Solution, reference: ReferenceValue, precision: float = PRECISION) -> None:
    """lower <= V* + 1e-6, V* <= upper + 1e-6, the gap closed, the policy's value is the lower bound."""
    assert reference.width <= TOLERANCE + 1e-9, reference
    assert solution.lower <= reference.upper + TOLERANCE, (solution.lower, reference)
    assert reference.lower <= solution.upper + TOLERANCE, (solution.upper, reference)
    assert solution.stop == STOP_PRECISION
    assert solution.upper - solution.lower <= precision
    # the value the policy guarantees from b0 is the lower bound reported ...
    starts = initial_beliefs(solution.model)
    assert sum(p * solution.policy.value(b) for p, b in starts) == pytest.approx(solution.lower, abs=1e-12)
    # ... and at least the bound the run kept at its root
    assert solution.lower >= solution.history[-1].lower - 1e-9


def assert_vectors_sound(solution: Solution, view: FlatView, reference: ReferenceValue, seed: int = 0) -> None:
    """Every alpha vector of the policy is the value of a policy tree, so it lies below V*
    at every belief, not only at b0 (checked at the corners and at random beliefs)."""
    rng = np.random.default_rng(seed)
    planning = solution.model
    for x, vectors in solution.policy.vectors.items():
        corners = np.eye(planning.n_hidden)
        randoms = rng.dirichlet(np.ones(planning.n_hidden), size=20)
        for joint in np.vstack([corners, randoms]):
            flat_belief = np.zeros(len(view.flat.states))
            flat_belief[view.index[x]] = joint
            _, upper = reference.bounds_at(flat_belief)
            assert float(np.max(vectors @ joint)) <= upper + TOLERANCE, (x, joint)


# --- the bundled encodings ---------------------------------------------------------------


@pytest.fixture(scope="module")
def tiger_reference() -> ReferenceValue:
    return solve_exactly(flat(TIGER_PBCP))


@pytest.mark.parametrize("path", [TIGER_PBCP, TIGER_LPMLN], ids=["pbcp", "lpmln"])
@pytest.mark.parametrize("form", ["factored", "flat"])
def test_tiger(path, form: str, tiger_reference: ReferenceValue) -> None:
    model = factored(path) if form == "factored" else flat(path)
    solution = solve(model, precision=PRECISION)
    assert_certified(solution, tiger_reference)
    assert_vectors_sound(solution, FlatView(model, solution.model), tiger_reference)


@pytest.mark.slow
def test_two_tigers() -> None:
    """Listening never moves a tiger and opening a door never changes the belief, so the
    reachable beliefs are few: the belief graph bounds V* to 1e-6 (exact value iteration
    over alpha vectors does not get far in six dimensions)."""
    model = factored(TWO_TIGERS_PBCP)
    reference = belief_graph_value(FlatView(model).flat, depth=15)
    solution = solve(model, precision=PRECISION)
    assert_certified(solution, reference)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_other_seeds(seed: int, tiger_reference: ReferenceValue) -> None:
    assert_certified(solve(factored(TIGER_PBCP), precision=PRECISION, seed=seed), tiger_reference)


def test_a_coarser_precision_stops_earlier(tiger_reference: ReferenceValue) -> None:
    coarse = solve(factored(TIGER_PBCP), precision=0.5)
    assert coarse.stop == STOP_PRECISION and coarse.upper - coarse.lower <= 0.5
    assert coarse.lower <= tiger_reference.upper + TOLERANCE and tiger_reference.lower <= coarse.upper + TOLERANCE
    assert coarse.backups < solve(factored(TIGER_PBCP), precision=PRECISION).backups


def test_trivial_models() -> None:
    # one state, one action: V* = r / (1 - γ) exactly, and the bounds start on it
    solution = solve(flat_pomdp([[[1.0]]], [[[1.0]]], [[3.0]], [1.0], 0.75), precision=PRECISION)
    assert solution.lower == pytest.approx(12.0, abs=1e-9) and solution.upper == pytest.approx(12.0, abs=1e-6)
    # the reward only depends on the action: the best action forever, 2 / (1 - 0.5) = 4
    solution = solve(flat_pomdp([np.eye(2), np.eye(2)], [[[0.5, 0.5]] * 2] * 2, [[1, 1], [2, 2]], [0.5, 0.5], 0.5))
    assert abs(solution.lower - 4.0) <= 1e-6 and abs(solution.upper - 4.0) <= PRECISION


# --- generated models ----------------------------------------------------------------


def _check_flat(model: FlatPomdp) -> None:
    try:
        reference = solve_exactly(model, max_vectors=MAX_VECTORS)
    except TooComplex:
        reject()
    solution = solve(model, precision=PRECISION, timeout=20)
    assert_certified(solution, reference)
    assert_vectors_sound(solution, FlatView(model, solution.model), reference)


@settings(max_examples=examples(100), deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(flat_pomdps())
def test_generated_flat_models(model: FlatPomdp) -> None:
    _check_flat(model)


@settings(max_examples=examples(40), deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(factored_pomdps(), st.booleans(), st.booleans(), st.booleans())
def test_generated_factored_models(model: FactoredPomdp, blocks: bool, fibers: bool, symmetries: bool) -> None:
    """Blocks, observed variables (the MOMDP form) and several observation variables: the
    reference is the flat model in which the agent also sees the observed part of the
    next state and of the start.  The planning model is built with and without blocks, the
    solver run with and without fibers and symmetries."""
    view = FlatView(model, planning_model(model, blocks=blocks))
    planning = view.planning
    event(f"{len(planning.blocks)} block(s), {planning.n_observed} observed value(s), "
          f"{len(initial_beliefs(planning))} start(s)")
    try:
        reference = view.reference(max_vectors=60)
    except TooComplex:
        reject()
    options = SolverOptions(precision=PRECISION, timeout=20, fibers=fibers, symmetries=symmetries)
    solution = solve(planning, options=options)
    assert_certified(solution, reference)
