"""Planning with the POMDP: an anytime solver with certified bounds, policies, simulation.

The solver sees only the access layer of :mod:`pbcp_dd.model` (never the compiler), so it
runs on compiled models and on ``.pomdpx`` / ``.pomdp`` files that other tools wrote::

    from pbcp_dd.solve import solve, simulate
    solution = solve(model, precision=0.1, timeout=60)
    solution.lower, solution.upper          # V*(b0) lies between them
    solution.policy.write("dialog.policy")  # SARSOP's format
    simulate(solution.model, solution.policy, trials=1000)

Modules: :mod:`.belief` (beliefs, the exact updater), :mod:`.bounds` (alpha vectors, belief
points, initial bounds), :mod:`.search` (the solver run), :mod:`.policy` (alpha-vector
policies), :mod:`.simulate` (the simulator).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import UsageError
from ..model.access import PlanningModel, planning_model
from ..model.factored import FactoredPomdp
from ..model.flat import FlatPomdp
from .belief import Belief, Outcome, initial_belief, initial_beliefs, successors, update
from .bounds import CHUNK_ENTRIES, Rows, column_argmax
from .policy import AlphaVectorPolicy, Expansion, read_policy
from .search import JsonLog, Progress, SolverOptions, SolverRun
from .simulate import Estimate, SimulationResult, simulate


@dataclass(frozen=True, eq=False)
class Solution:
    """The result of a solver run: bounds on V*(b0), the policy, the run's record."""

    lower: float
    """The value the policy guarantees from b0 (a lower bound on V*(b0))."""
    upper: float
    """An upper bound on V*(b0)."""
    stop: str
    """Why the run stopped: precision reached, timeout, memory limit, interrupted."""
    seconds: float
    cpu_seconds: float
    trials: int
    backups: int
    policy: AlphaVectorPolicy
    model: PlanningModel
    history: tuple[Progress, ...]
    notes: tuple[str, ...] = ()

    @property
    def gap(self) -> float:
        return self.upper - self.lower


def solve(
    model: FlatPomdp | FactoredPomdp | PlanningModel,
    *,
    precision: float = 1e-3,
    timeout: float | None = None,
    seed: int = 0,
    discount: float | None = None,
    progress: Callable[[Progress], None] | None = None,
    note: Callable[[str], None] | None = None,
    options: SolverOptions | None = None,
) -> Solution:
    """Solve `model` from its initial belief until the gap between the bounds at b0 is at
    most `precision`, `timeout` seconds have passed (wall clock, initial bounds included),
    or memory runs out.  `discount` replaces the model's own."""
    if isinstance(model, PlanningModel):
        if discount is not None:
            raise UsageError("give the discount when building the planning model")
        planning = model
    else:
        if discount is not None:
            if not 0.0 <= discount < 1.0:
                raise UsageError(f"the discount {discount} is not in [0, 1)", notes=["the solver needs a discount below 1"])
            model = dataclasses.replace(model, discount=discount) if isinstance(model, FactoredPomdp) else \
                model.with_discount(discount)
        planning = planning_model(model)
    chosen = options or SolverOptions(precision=precision, timeout=timeout, seed=seed)
    run = SolverRun(planning, chosen, report=progress, note=note)
    stop = run.run()
    policy = extract_policy(run)
    lower = sum(p * policy.value(node.belief) for p, node in run.roots)
    _, upper = run.bounds()
    final = run.history[-1]
    return Solution(lower=lower, upper=upper, stop=stop,
                    seconds=final.seconds, cpu_seconds=final.cpu_seconds, trials=run.trials, backups=run.backups,
                    policy=policy, model=planning, history=tuple(run.history))


EXTRACTION_ENTRIES = 2 * 10**9
"""Beliefs times vectors times hidden states beyond which the policy keeps each belief's
recorded best vector instead of comparing every belief with every vector again (a second
or so of numpy work: at 600,000 beliefs and 20,000 vectors that comparison took a minute
past the timeout)."""


def extract_policy(run: SolverRun) -> AlphaVectorPolicy:
    """The alpha vectors that are best at some belief of the search graph (the others
    cannot change the action anywhere the search has been), per observed value, with the
    vectors their policies continue with: the greedy policy of the set then earns at least
    the set's value at every belief (see :mod:`.bounds.lower`)."""
    lower = run.lower
    run.refresh_roots()
    by_x: dict[int, list[Belief]] = {}
    recorded: dict[int, set[int]] = {}
    for node in run.nodes.values():
        by_x.setdefault(node.belief.x, []).append(node.belief)
        recorded.setdefault(node.belief.x, set()).add(node.alpha)
    best: dict[int, set[int]] = {}
    for x, alphas in lower.sets.items():
        active = alphas.active
        beliefs = by_x.get(x, [])
        if len(beliefs) * len(active) * run.model.n_hidden > EXTRACTION_ENTRIES:
            # past the budget, each belief's best vector as last refreshed (the policy stays
            # certified: the closure below keeps what those vectors continue with)
            best[x] = recorded[x] | set(range(max(0, alphas.size - 32), alphas.size)) & {int(i) for i in active}
        elif beliefs and len(active) > 1:
            keep: set[int] = set()
            for start in range(0, len(beliefs), 64):
                joints = np.stack([b.joint() for b in beliefs[start:start + 64]])
                values, index = alphas.active_values(joints.T)
                keep.update(int(index[k]) for k in column_argmax(values))
            best[x] = keep
        else:
            best[x] = {int(i) for i in active}
    vectors: dict[int, np.ndarray | Rows] = {}
    actions: dict[int, np.ndarray] = {}
    for x, indices in lower.closure(best).items():
        alphas = lower.set(x)
        chosen: list[int] = sorted(indices)
        if len(chosen) * run.model.n_hidden < CHUNK_ENTRIES:
            vectors[x] = np.stack([alphas.vector(i) for i in chosen])
        else:
            rows = Rows(run.model.n_hidden)
            for i in chosen:
                rows.append(alphas.vector(i))
            vectors[x] = rows
        actions[x] = np.array([alphas.action(i) for i in chosen], dtype=np.int64)
    return AlphaVectorPolicy(run.model, vectors, actions, run.canonical if run.merge else None)


__all__ = [
    "AlphaVectorPolicy",
    "Belief",
    "Estimate",
    "Expansion",
    "JsonLog",
    "Outcome",
    "PlanningModel",
    "Progress",
    "SimulationResult",
    "Solution",
    "SolverOptions",
    "SolverRun",
    "extract_policy",
    "initial_belief",
    "initial_beliefs",
    "planning_model",
    "read_policy",
    "simulate",
    "solve",
    "successors",
    "update",
]
