"""The policy as a graph: the beliefs it reaches from b0 (like SARSOP's ``polgraph``)."""

from __future__ import annotations

from collections import deque

import numpy as np

from ..model.access import PlanningModel
from .belief import Belief, initial_beliefs, successors
from .policy import AlphaVectorPolicy


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _summary(model: PlanningModel, belief: Belief) -> list[str]:
    """The most likely value of each hidden variable, with its probability."""
    lines = []
    for variable in model.hidden:
        marginal = belief.marginal(model, variable.name)
        k = int(np.argmax(marginal))
        lines.append(f"{variable.name}={variable.values[k]} ({marginal[k]:.2f})")
    return lines


def policy_graph(model: PlanningModel, policy: AlphaVectorPolicy, *, depth: int = 5, min_probability: float = 0.0,
                 max_nodes: int = 200) -> str:
    """DOT text: nodes are beliefs (action, value, likely values), edges outcomes."""
    ids: dict[bytes, int] = {}
    lines = ["digraph policy {", "  node [shape=box, fontname=Helvetica];", "  edge [fontname=Helvetica];"]
    queue: deque[tuple[Belief, int]] = deque()

    def node(belief: Belief, level: int) -> int:
        key = belief.key
        if key not in ids:
            ids[key] = len(ids)
            action = policy.action(belief)
            label = [model.actions[action], f"value >= {policy.value(belief):.4g}"]
            if model.observed:
                label.append(model.observed_name(belief.x))
            label.extend(_summary(model, belief))
            lines.append(f"  n{ids[key]} [label={_quote(chr(10).join(label))}];")
            queue.append((belief, level))
        return ids[key]

    for p, belief in initial_beliefs(model):
        root = node(belief, 0)
        lines.append(f"  start{root} [shape=point]; start{root} -> n{root} [label={_quote(f'{p:.3g}')}];")
    truncated = False
    while queue:
        belief, level = queue.popleft()
        if level >= depth:
            continue
        source = ids[belief.key]
        action = policy.action(belief)
        for outcome in successors(model, belief, action):
            if outcome.probability < min_probability:
                continue
            if outcome.belief.key not in ids and len(ids) >= max_nodes:
                truncated = True
                continue
            target = node(outcome.belief, level + 1)
            label = model.observation_name(outcome.observation)
            if model.observed:
                label = model.observed_name(outcome.x) + "; " + label
            lines.append(f"  n{source} -> n{target} [label={_quote(f'{label} ({outcome.probability:.3g})')}];")
    if truncated:
        lines.append(f"  // stopped at {max_nodes} beliefs (--max-nodes)")
    lines.append("}")
    return "\n".join(lines) + "\n"
