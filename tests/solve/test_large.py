"""Scale: a factored model of 10^7 states and more, solved without flat arrays.

The guard watches every block numpy allocates while the solver runs (tracemalloc traces
numpy's data): none may hold 10^6 numbers or more (8 MB of doubles).
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from pbcp_dd.model.access import planning_model
from pbcp_dd.model.factored import check_factored
from pbcp_dd.solve import SolverOptions, initial_beliefs, solve, successors, update
from tests.solve.large_models import network_repair, target_search

LIMIT_BYTES = 10**6 * 8


def _largest_block() -> int:
    snapshot = tracemalloc.take_snapshot()
    return max((trace.size for trace in snapshot.traces), default=0)


def test_network_repair_has_ten_million_states_and_a_correlated_belief() -> None:
    model = network_repair()
    check_factored(model)
    assert model.state_space_size >= 10**7
    planning = planning_model(model)
    assert planning.restricted
    assert planning.n_hidden < 10**4
    # the belief is not a product of the components' beliefs: two components of one zone
    (_, belief), = initial_beliefs(planning)
    names = [v.name for v in planning.source_hidden_variables()]
    assignments = planning.hidden[0].assignments
    p = belief.joint()

    def probability(**fixed: str) -> float:
        keep = [all(a[names.index(k)] == v for k, v in fixed.items()) for a in assignments]
        return float(p[np.array(keep)].sum())

    joint = probability(comp0="faulty", comp1="faulty")
    assert joint > probability(comp0="faulty") * probability(comp1="faulty") + 0.01


def test_the_restricted_updater_is_exact_on_a_small_instance() -> None:
    """Six components (768 product states of the hidden part, fewer reachable): the updater
    over the reachable states agrees with Bayes on the flattened model."""
    model = network_repair(components=6, zone_size=3)
    planning = planning_model(model, reachable=True)
    dense = planning_model(model, blocks=False, reachable=False)
    assert planning.restricted and not dense.restricted
    rng = np.random.default_rng(3)
    (_, belief), = initial_beliefs(planning)
    (_, reference), = initial_beliefs(dense)
    for _ in range(12):
        action = int(rng.integers(len(planning.actions)))
        outcomes = successors(planning, belief, action)
        expected = successors(dense, reference, action)
        assert sorted((o.x, o.observation) for o in outcomes) == sorted((o.x, o.observation) for o in expected)
        chosen = outcomes[int(rng.integers(len(outcomes)))]
        twin = next(o for o in expected if (o.x, o.observation) == (chosen.x, chosen.observation))
        assert chosen.probability == pytest.approx(twin.probability, abs=1e-12)
        # compare the two beliefs as distributions over named hidden states
        declared = [v.name for v in planning.source_hidden_variables()]
        ours = dict(zip(planning.hidden[0].assignments, chosen.belief.joint().tolist(), strict=True))
        theirs = twin.belief.joint()
        for y in np.nonzero(theirs > 1e-15)[0]:
            values = dense.hidden_values(int(y))
            named = {v.name: v.values[values[i]] for i, v in enumerate(dense.hidden)}
            key = tuple(named[n] for n in declared)
            assert ours.get(key, 0.0) == pytest.approx(float(theirs[y]), abs=1e-12)
        assert sum(ours.values()) == pytest.approx(1.0, abs=1e-12)
        belief = update(planning, belief, action, chosen.x, chosen.observation)
        reference = twin.belief


def test_a_ten_million_state_model_is_solved_without_a_flat_array() -> None:
    model = network_repair()
    tracemalloc.start()
    largest = [0]

    def watch(_progress: object) -> None:
        largest[0] = max(largest[0], _largest_block())

    try:
        solution = solve(model, options=SolverOptions(precision=0.1, timeout=12, progress_interval=2.0),
                         progress=watch)
        largest[0] = max(largest[0], _largest_block())
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert solution.lower <= solution.upper
    assert np.isfinite(solution.gap)
    assert largest[0] < LIMIT_BYTES, f"a block of {largest[0]} bytes"
    assert peak < 2 * 2**30


def test_the_target_search_grid_is_large_and_reads_back() -> None:
    model = target_search(grid=20)
    check_factored(model)
    planning = planning_model(model)
    assert planning.n_hidden == 867
    assert len(planning.blocks) == 1  # the two targets and the bias are correlated


def test_a_policy_over_the_reachable_states_is_refused_before_solving(tmp_path, capsys) -> None:
    """SARSOP's format needs every hidden combination: `solve -o` says so at once."""
    from pbcp_dd.cli import main
    from pbcp_dd.io.pomdpx import save_pomdpx

    path = tmp_path / "network.pomdpx"
    save_pomdpx(network_repair(components=24, zone_size=3), path)  # solved on its reachable states
    code = main(["solve", str(path), "-o", str(tmp_path / "p.policy"), "--timeout", "600", "-q"])
    err = capsys.readouterr().err
    assert code == 1
    assert "error: SARSOP's policy format needs vectors over every combination of the hidden variables" in err
    assert "leave out -o to get the certified bounds" in err
    assert not (tmp_path / "p.policy").exists()
