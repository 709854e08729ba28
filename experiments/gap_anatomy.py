"""Where the gap at b0 lives: a diagnostic of a solver run, for work on the solver itself.

After `--seconds` of solving, follow from b0 the actions best for the upper bound (the
greedy graph the trials refine) and split the start's gap over the unexpanded beliefs it
rests on, each weighted by its probability times the discount: by depth, and the heaviest
ones with the actions that lead to them.  Then the faces of b0's fibers (a block's value
known, two levels down), whose bounds every fiber and information bound leans on.

    python experiments/gap_anatomy.py dialog:10i10p10r --discount 0.9 --seconds 100
    python experiments/gap_anatomy.py $SARSOP_DIR/examples/POMDPX/Tiger.pomdpx --seconds 1

On 10i10p10r after 100 s this showed the gap on 5-7 unexpanded beliefs at depths 1-4 (the
outcomes the trials never take), and b0's faces with two blocks known at gaps of 5 after 3-5
backups.  It reads the run's belief graph (`SolverRun.nodes`, `.fibers`), not only its
bounds, so it follows the solver's internals as they change.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import re
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pbcp_dd.model.access import PlanningModel, planning_model
from pbcp_dd.solve import SolverOptions, SolverRun
from pbcp_dd.solve.nodes import Node

ROOT = Path(__file__).resolve().parent.parent


def load(source: str, discount: float | None) -> PlanningModel:
    """A planning model from a model file or ``dialog:NiNpNr`` (the busy dialog, compiled)."""
    match = re.fullmatch(r"dialog:(\d+)i(\d+)p(\d+)r", source)
    if match:
        from pbcp_dd.compile import compile_factored
        from pbcp_dd.frontend import load_program

        dialog = ROOT / "encodings" / "dialog"
        constants = dict(zip(("n_items", "n_persons", "n_rooms"), match.groups(), strict=True))
        program = load_program([str(dialog / "dialog.pbcp"), str(dialog / "busy.pbcp")], constants)
        return planning_model(compile_factored(program, 0.9 if discount is None else discount))
    from pbcp_dd.io.cassandra import load_cassandra
    from pbcp_dd.io.pomdpx import load_pomdpx

    model = load_pomdpx(source) if source.lower().endswith(".pomdpx") else load_cassandra(source)
    if discount is not None:
        model = dataclasses.replace(model, discount=discount) if hasattr(model, "transitions") else \
            model.with_discount(discount)
    return planning_model(model)


def anatomy(run: SolverRun, *, heaviest: int = 8) -> list[str]:
    """The report of a finished run, as lines."""
    model, gamma = run.model, run.gamma
    lower, upper = run.bounds()
    lines = [f"b0: lower {lower:.4f}, upper {upper:.4f}, gap {upper - lower:.4f}; "
             f"{len(run.nodes):,} beliefs, {run.backups:,} backups, {run.trials:,} trials"]
    by_depth: dict[int, list[float]] = collections.defaultdict(lambda: [0.0, 0.0])
    frontier: list[tuple[float, float, Node, list[str]]] = []
    stack: list[tuple[Node, float, int, list[str]]] = [(node, p, 0, []) for p, node in run.roots if p > 0]
    seen = 0
    while stack and seen < 200_000:
        node, weight, depth, path = stack.pop()
        seen += 1
        if weight < 1e-9:
            continue
        if node.children is None or node.q_ub is None:
            by_depth[depth][0] += weight * (node.ub - node.lb)
            by_depth[depth][1] += 1
            frontier.append((weight * (node.ub - node.lb), weight, node, path))
            continue
        k = int(np.argmax(node.q_ub))
        name = model.actions[node.best_member[k]]
        for child in node.children[k]:
            if child.node is not node:
                stack.append((child.node, weight * child.probability * gamma, depth + 1, [*path, name]))
    total = sum(v for v, _ in by_depth.values())
    lines.append(f"unexpanded beliefs of the greedy graph: weighted gap {total:.4f} over "
                 f"{sum(int(c) for _, c in by_depth.values()):,} beliefs")
    for depth in sorted(by_depth):
        gap, count = by_depth[depth]
        lines.append(f"  depth {depth:3d}: {gap:9.4f} over {int(count):,}")
    merged: dict[int, tuple[float, float, Node, list[str]]] = {}  # outcomes alike by symmetry: one belief
    for share, weight, node, path in frontier:
        before = merged.get(id(node))
        merged[id(node)] = (share, weight, node, path) if before is None else \
            (before[0] + share, before[1] + weight, node, before[3])
    lines.append("heaviest:")
    for share, weight, node, path in sorted(merged.values(), key=lambda f: -f[0])[:heaviest]:
        tops = [np.round(np.sort(b)[::-1][:3], 3).tolist() for b in node.belief.blocks]
        lines.append(f"  {share:8.4f} = {weight:.4f} x [{node.lb:.3f}, {node.ub:.3f}]  "
                     f"after {' / '.join(path) or 'b0'}; blocks' top values {tops}")
    if run.contexts_enabled:
        lines.append("faces of b0 (a block's value known):")
        for _, root in run.roots:
            lines.extend(_faces(run, root, 0, "b0"))
    return lines


def _faces(run: SolverRun, node: Node, depth: int, label: str) -> list[str]:
    lines = [f"{'  ' * (depth + 1)}{label}: [{node.lb:.4f}, {node.ub:.4f}], {node.backups} backups"]
    if depth < 2:
        for k, block in enumerate(run.model.blocks):
            context = run.fibers.context(node, k)
            if context is not None:
                names = ", ".join(run.model.hidden[v].name for v in block.variables)
                lines.extend(_faces(run, context.faces[0], depth + 1, f"{names} known"))
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("source", help="a .pomdpx or .pomdp file, or dialog:NiNpNr (the busy dialog)")
    parser.add_argument("--discount", type=float, default=None)
    parser.add_argument("--seconds", type=float, default=60.0, help="solving time before the report")
    parser.add_argument("--precision", type=float, default=0.1)
    parser.add_argument("--seed", type=int, default=1)
    arguments = parser.parse_args(argv)
    planning = load(arguments.source, arguments.discount)
    run = SolverRun(planning, SolverOptions(precision=arguments.precision, timeout=arguments.seconds,
                                            seed=arguments.seed))
    print(f"stop: {run.run()}")
    for line in anatomy(run):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
