"""Near the memory limit the solver drops its belief graph and goes on from its bounds."""

from __future__ import annotations

from pbcp_dd.memory import resident_bytes
from pbcp_dd.model.access import planning_model
from pbcp_dd.solve import SolverOptions
from pbcp_dd.solve.search import STOP_PRECISION, SolverRun
from tests.solve.models import BUSY, factored


def test_a_run_that_drops_its_belief_graph_still_reaches_the_precision() -> None:
    model = planning_model(factored(*BUSY, discount=0.9))
    reference = SolverRun(model, SolverOptions(precision=0.1))
    assert reference.run() == STOP_PRECISION
    # a limit just above what the process uses: past 70% of it the graph is dropped, again
    # and again, but the limit itself is never reached
    limit = int(resident_bytes() / 0.8)
    run = SolverRun(model, SolverOptions(precision=0.1, memory_limit=limit, timeout=120))
    assert run.run() == STOP_PRECISION
    assert run.shrinks >= 1
    lower, upper = run.bounds()
    ref_lower, ref_upper = reference.bounds()
    # both bracket V*(b0): the intervals overlap
    assert lower <= ref_upper + 1e-9 and ref_lower <= upper + 1e-9
    assert upper - lower <= 0.1
