"""The policy earns what the solver says it guarantees: the greedy policy of its vectors is
at least the value of its best vector wherever it acts.

That holds when every vector is at most the one-step backup of the policy's own vectors
(the policy holds the vectors each vector's policy tree continues with), checked here at
every belief the policy reaches; a pruning that drops such vectors (SARSOP's TagAvoid lost
3 of its -6 this way) breaks it.  Also: the policy written in SARSOP's format from a policy
over canonical beliefs keeps its guarantee at the start."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from pbcp_dd.model.access import planning_model
from pbcp_dd.solve import SolverOptions, solve
from pbcp_dd.solve.belief import Belief, initial_beliefs
from tests.solve.models import (
    BUSY,
    ENCODINGS,
    factored,
    factored_pomdps,
    tiny_momdp,
    worst_shortfall,
)

ROCKSAMPLE = (ENCODINGS / "rocksample" / "rocksample.pbcp", ENCODINGS / "rocksample" / "map_3_2.pbcp")


@pytest.mark.parametrize("files", [ROCKSAMPLE, BUSY], ids=["rocksample-3-2", "busy-dialog"])
def test_the_policy_is_at_most_its_own_backup_where_it_goes(files) -> None:
    # many trials with pruning in between (every 500 backups at least)
    solution = solve(factored(*files, discount=0.95), options=SolverOptions(precision=1e-6, max_trials=600))
    assert solution.backups > 200  # pruned at least once
    assert worst_shortfall(solution) <= 1e-9 * max(1.0, abs(solution.lower))


def test_the_policy_of_a_large_search_keeps_its_guarantee(monkeypatch) -> None:
    """Past its budget, the policy keeps each belief's recorded best vector instead of
    comparing every belief with every vector: still at most its own backup, and the
    reported lower bound is its value at b0."""
    import pbcp_dd.solve as solve_package

    monkeypatch.setattr(solve_package, "EXTRACTION_ENTRIES", 0)
    solution = solve(factored(*BUSY, discount=0.95), options=SolverOptions(precision=1e-6, max_trials=300))
    assert worst_shortfall(solution) <= 1e-9 * max(1.0, abs(solution.lower))
    start = initial_beliefs(solution.model)
    assert sum(p * solution.policy.value(b) for p, b in start) == pytest.approx(solution.lower, abs=1e-12)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(factored_pomdps())
def test_generated_policies_are_at_most_their_own_backup(model) -> None:
    solution = solve(model, options=SolverOptions(precision=1e-6, max_trials=300))
    assert worst_shortfall(solution, beliefs=150) <= 1e-9 * max(1.0, abs(solution.lower), abs(solution.upper))


def test_the_expanded_policy_keeps_the_guarantee_at_the_start() -> None:
    solution = solve(factored(*BUSY, discount=0.9), precision=1e-2)
    assert solution.policy.canonical is not None
    expanded = solution.policy.expanded()
    assert expanded.canonical is None
    for _, belief in initial_beliefs(solution.model):
        assert expanded.value(belief) >= solution.policy.value(belief) - 1e-9


def test_a_small_symmetry_group_is_expanded_in_every_frame() -> None:
    planning = planning_model(tiny_momdp())
    solution = solve(planning, precision=1e-3)
    expanded = solution.policy.expanded()
    # every belief, not only those the policy reaches: at least the canonical policy's value
    rng = np.random.default_rng(0)
    for x in expanded.vectors:
        for _ in range(50):
            belief = Belief(x, tuple(rng.dirichlet(np.ones(b.size)) for b in planning.blocks))
            if solution.policy.canonical is not None:
                assert expanded.value(belief) >= solution.policy.value(belief) - 1e-9


@pytest.mark.skipif(not os.environ.get("SARSOP_DIR"), reason="$SARSOP_DIR (SARSOP's sources, for its examples) is not set")
def test_sarsops_tag_avoid_policy_is_at_most_its_own_backup() -> None:
    """TagAvoid (mixed observability, 29 robot cells): without the vectors that pruning had
    dropped, the policy fell 2 short of its own value at some robot cells."""
    from pbcp_dd.io.pomdpx import load_pomdpx

    path = Path(os.environ["SARSOP_DIR"], "examples", "POMDPX", "TagAvoid.pomdpx")
    solution = solve(load_pomdpx(path), options=SolverOptions(precision=1e-6, max_trials=1000))
    assert worst_shortfall(solution) <= 1e-9 * max(1.0, abs(solution.lower))
