"""What changes between two POMDPs: sizes, named states, actions and observations, rows.

States, actions and observations are matched by name (their value assignments), so two
models compiled from a description and its elaboration can be compared although their
index orders differ.  A row is T(s, a, ·), O(a, s2, ·), the rewards R(s, a, ·) or b0(s);
rows of states or actions that exist in only one model are counted apart, not as changes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from .flat import Assignment, FlatPomdp, render_assignment

TOLERANCE = 1e-12


@dataclass(frozen=True)
class RowChange:
    """One row that differs: its function, key, and the entries (name, value in A, in B)."""

    function: str  # "T", "O", "R" or "b0"
    key: str
    entries: tuple[tuple[str, float, float], ...]


@dataclass(frozen=True)
class ModelDiff:
    sizes_a: tuple[int, int, int]
    sizes_b: tuple[int, int, int]
    states_only_a: tuple[str, ...]
    states_only_b: tuple[str, ...]
    actions_only_a: tuple[str, ...]
    actions_only_b: tuple[str, ...]
    observations_only_a: tuple[str, ...]
    observations_only_b: tuple[str, ...]
    changes: tuple[RowChange, ...]
    rows_compared: Mapping[str, int]
    discounts: tuple[float, float]

    @property
    def identical(self) -> bool:
        return (not self.changes and self.sizes_a == self.sizes_b and not self.states_only_a
                and not self.states_only_b and not self.actions_only_a and not self.actions_only_b
                and not self.observations_only_a and not self.observations_only_b
                and self.discounts[0] == self.discounts[1])


def diff_models(a: FlatPomdp, b: FlatPomdp, tolerance: float = TOLERANCE) -> ModelDiff:
    """Compare two models by names; entries closer than `tolerance` are equal."""
    states_a, states_b = _index(a.states), _index(b.states)
    actions_a, actions_b = {n: i for i, n in enumerate(a.actions)}, {n: i for i, n in enumerate(b.actions)}
    observations_a, observations_b = _index(a.observations), _index(b.observations)
    common_states = [s for s in a.states if s in states_b]
    common_actions = [x for x in a.actions if x in actions_b]

    rows_a, rows_b = _rows(a), _rows(b)
    changes: list[RowChange] = []
    compared: dict[str, int] = {"T": 0, "O": 0, "R": 0, "b0": 0}
    for function in ("T", "O", "R"):
        for action in common_actions:
            for state in common_states:
                key = (action, state)
                compared[function] += 1
                left = rows_a[function].get(key, {})
                right = rows_b[function].get(key, {})
                entries = _differences(left, right, tolerance)
                if entries:
                    where = "s2" if function == "O" else "s"
                    changes.append(RowChange(function, f"a={action}, {where}={{{render_assignment(state)}}}", entries))
    left_b0 = {render_assignment(s): float(a.initial[states_a[s]]) for s in common_states}
    right_b0 = {render_assignment(s): float(b.initial[states_b[s]]) for s in common_states}
    compared["b0"] = 1
    entries = _differences(left_b0, right_b0, tolerance)
    if entries:
        changes.append(RowChange("b0", "initial belief", entries))
    return ModelDiff(
        sizes_a=a.sizes, sizes_b=b.sizes,
        states_only_a=tuple(_braced(s) for s in a.states if s not in states_b),
        states_only_b=tuple(_braced(s) for s in b.states if s not in states_a),
        actions_only_a=tuple(x for x in a.actions if x not in actions_b),
        actions_only_b=tuple(x for x in b.actions if x not in actions_a),
        observations_only_a=tuple(_braced(o) for o in a.observations if o not in observations_b),
        observations_only_b=tuple(_braced(o) for o in b.observations if o not in observations_a),
        changes=tuple(changes), rows_compared=compared, discounts=(a.discount, b.discount),
    )


def _braced(assignment: Assignment) -> str:
    return "{" + render_assignment(assignment) + "}"


def _index(assignments: tuple[Assignment, ...]) -> dict[Assignment, int]:
    return {assignment: i for i, assignment in enumerate(assignments)}


def _rows(model: FlatPomdp) -> dict[str, dict[tuple[str, Assignment], dict[str, float]]]:
    """T, O and R rows keyed by (action name, state assignment), entries by name."""
    rows: dict[str, dict[tuple[str, Assignment], dict[str, float]]] = {"T": {}, "O": {}, "R": {}}
    for function, tensor, targets in (("T", model.trans_a_s_s2, model.states),
                                      ("O", model.obs_a_s2_o, model.observations),
                                      ("R", model.reward_a_s_s2, model.states)):
        table = rows[function]
        for action, state, target, value in tensor.items():
            key = (model.actions[action], model.states[state])
            table.setdefault(key, {})[render_assignment(targets[target])] = value
    return rows


def _differences(left: Mapping[str, float], right: Mapping[str, float],
                 tolerance: float) -> tuple[tuple[str, float, float], ...]:
    names = sorted(set(left) | set(right))
    return tuple((n, left.get(n, 0.0), right.get(n, 0.0)) for n in names
                 if abs(left.get(n, 0.0) - right.get(n, 0.0)) > tolerance)


def format_diff(diff: ModelDiff, label_a: str, label_b: str, limit: int = 10) -> str:
    """A readable report; at most `limit` changed rows and names of each kind are listed."""
    lines = [f"A: {label_a}", f"B: {label_b}", ""]
    width = max(len(label) for label in ("observations", "states", "actions"))
    lines.append(f"{'':{width}}  {'A':>8}  {'B':>8}")
    for label, x, y in zip(("states", "actions", "observations"), diff.sizes_a, diff.sizes_b, strict=True):
        change = f"  ({y - x:+d})" if x != y else ""
        lines.append(f"{label:{width}}  {x:>8}  {y:>8}{change}")
    if diff.discounts[0] != diff.discounts[1]:
        lines.append(f"discount: {diff.discounts[0]} -> {diff.discounts[1]}")
    for kind, only_a, only_b in (("states", diff.states_only_a, diff.states_only_b),
                                 ("actions", diff.actions_only_a, diff.actions_only_b),
                                 ("observations", diff.observations_only_a, diff.observations_only_b)):
        for side, names in (("A", only_a), ("B", only_b)):
            if names:
                lines.append(f"{kind} only in {side} ({len(names)}): " + _some(names, limit))
    lines.append("")
    if not diff.changes:
        lines.append("the models are identical" if diff.identical else
                     "no differences in the rows of T, O, R and b0 over the common states and actions")
        return "\n".join(lines)
    by_function: dict[str, list[RowChange]] = {}
    for row in diff.changes:
        by_function.setdefault(row.function, []).append(row)
    titles = {"T": "transition rows T(s, a, ·)", "O": "observation rows O(a, s2, ·)",
              "R": "reward rows R(s, a, ·)", "b0": "initial belief"}
    for function in ("T", "O", "R", "b0"):
        changed = by_function.get(function, [])
        if not changed:
            continue
        total = diff.rows_compared[function]
        lines.append(f"{titles[function]}: {len(changed)} of {total} common rows differ")
        for row in changed[:limit]:
            lines.append(f"  {row.key}")
            for name, before, after in row.entries[:limit]:
                lines.append(f"      {name}: {before:.6g} -> {after:.6g}")
            if len(row.entries) > limit:
                lines.append(f"      ... {len(row.entries) - limit} more entries")
        if len(changed) > limit:
            lines.append(f"  ... {len(changed) - limit} more rows (use --limit)")
    return "\n".join(lines)


def _some(names: tuple[str, ...], limit: int) -> str:
    shown = "; ".join(names[:limit])
    return shown + (f"; ... {len(names) - limit} more" if len(names) > limit else "")
