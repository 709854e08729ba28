"""`check_model`: the well-formedness check every writer runs before it writes.

A model passes if all probabilities are finite and non-negative, every row of T and O and
the initial belief sums to one within `tolerance`, indices are in range, rewards are
finite and the discount lies in [0, 1].  The first violation raises :class:`ModelError`
naming the action and state at fault.
"""

from __future__ import annotations

import numpy as np

from ..errors import ModelError
from .flat import FlatPomdp
from .sparse import SparseTensor3

ROW_TOLERANCE = 1e-9


class RowSumError(ModelError):
    """A row of T or O that does not sum to one: which (`table` "T" or "O", `action` and
    `state` indices), its sum and how many rows are off, for readers that locate it."""

    def __init__(self, message: str, notes: list[str], *, table: str, action: int, state: int, total: float,
                 count: int) -> None:
        super().__init__(message, notes=notes)
        self.table, self.action, self.state, self.total, self.count = table, action, state, total, count


def check_model(model: FlatPomdp, tolerance: float = ROW_TOLERANCE) -> None:
    """Raise :class:`ModelError` unless `model` is a well-formed POMDP."""
    n_s, n_a, n_o = model.sizes
    if n_s == 0:
        raise ModelError("the model has no states")
    if n_a == 0:
        raise ModelError("the model has no actions")
    if n_o == 0:
        raise ModelError("the model has no observations")
    if len(set(model.actions)) != n_a:
        raise ModelError("two actions have the same name")
    if not (0.0 <= model.discount <= 1.0) or not np.isfinite(model.discount):
        raise ModelError(f"the discount {model.discount} is not in [0, 1]")

    _check_tensor(model, "T", model.trans_a_s_s2, (n_a, n_s, n_s), probabilities=True)
    _check_tensor(model, "O", model.obs_a_s2_o, (n_a, n_s, n_o), probabilities=True)
    _check_tensor(model, "R", model.reward_a_s_s2, (n_a, n_s, n_s), probabilities=False)

    for name, table, state_role in (("T", model.trans_a_s_s2, "state"), ("O", model.obs_a_s2_o, "next state")):
        sums = table.sums_over_last()
        bad = np.argwhere(np.abs(sums - 1.0) > tolerance)
        if len(bad):
            a, s = (int(x) for x in bad[0])
            raise RowSumError(
                f"the {name} row of action {model.actions[a]} in {state_role} "
                f"{{{model.state_name(s)}}} sums to {float(sums[a, s])!r}, not 1",
                notes=[f"{len(bad)} row(s) of {name} are off by more than {tolerance}"],
                table=name, action=a, state=s, total=float(sums[a, s]), count=len(bad),
            )

    initial = model.initial
    if initial.shape != (n_s,):
        raise ModelError(f"the initial belief has shape {initial.shape}, expected ({n_s},)")
    if not np.all(np.isfinite(initial)) or np.any(initial < 0):
        s = int(np.argmax(~np.isfinite(initial) | (initial < 0)))
        raise ModelError(f"the initial belief of state {{{model.state_name(s)}}} is {float(initial[s])!r}")
    total = float(initial.sum())
    if abs(total - 1.0) > tolerance:
        raise ModelError(f"the initial belief sums to {total!r}, not 1")
    for a, s2 in model.filled_observation_rows:
        if not (0 <= a < n_a and 0 <= s2 < n_s):
            raise ModelError(f"filled observation row ({a}, {s2}) is out of range")


def _check_tensor(
    model: FlatPomdp, name: str, table: SparseTensor3, shape: tuple[int, int, int], *, probabilities: bool
) -> None:
    if table.shape != shape:
        raise ModelError(f"{name} has shape {table.shape}, expected {shape}")
    if len(table) == 0:
        return
    index = table.index
    out_of_range = np.any((index < 0) | (index >= np.array(shape)), axis=1)
    if np.any(out_of_range):
        i = int(np.argmax(out_of_range))
        raise ModelError(f"{name} entry {tuple(int(x) for x in index[i])} is out of range for shape {shape}")
    values = table.values
    bad = ~np.isfinite(values) | ((values < 0) if probabilities else np.zeros_like(values, dtype=bool))
    if np.any(bad):
        i = int(np.argmax(bad))
        a, s, t = (int(x) for x in index[i])
        what = "state" if name != "O" else "next state"
        last = model.observation_name(t) if name == "O" else model.state_name(t)
        raise ModelError(
            f"{name}[{model.actions[a]}, {{{model.state_name(s)}}}, {{{last}}}] = {float(values[i])!r} "
            + ("is not a probability" if probabilities else "is not finite"),
            notes=[f"action {model.actions[a]}, {what} {{{model.state_name(s)}}}"],
        )
