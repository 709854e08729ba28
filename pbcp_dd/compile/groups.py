"""The prototype's grouped layout: a program without actions and one program per action group.

``pbcplus2pomdp_compositional.py NOACTION ACTION_DIR DISCOUNT [INIT]`` reads

* NOACTION, whose D0 gives S and Ω (its D1 has no action: the action ``none`` only);
* every ``*.lpmln`` file of ACTION_DIR (others, such as ``out.txt``, are ignored), each a
  complete program (it repeats the base laws) for one group of actions, compiled on its own
  with "at most one action" (C(m) of the paper's Section 5);
* INIT, the D_init program, read with NOACTION as its `#program init.` part (without it,
  b0 comes from D0 alone: uniform when D0 has no soft rules).

The POMDP has the states, observations and b0 of NOACTION and the actions of all groups,
``none`` first and then the groups in file-name order, each group's actions in its canonical
order.  Every group must have exactly NOACTION's S and Ω; an action that two groups define
must have the same T, O and R in both.  Each group is compiled by the chosen method, so every
method gives the same model; nothing is renormalized (the prototype's
``makeTransitionsStochastic`` filled rows that did not sum to 1).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, UsageError
from ..lang.lpmln import load_lpmln
from ..lang.program import LpmlnProgram
from ..model.flat import Assignment, FlatPomdp, render_assignment
from ..model.sparse import SparseTensor3
from ..progress import QUIET, Progress
from .vocabulary import NO_ACTION_NAME

GROUP_SUFFIX = ".lpmln"


@dataclass(frozen=True)
class ActionGroups:
    """The programs of the grouped layout, loaded: the base (NOACTION with D_init) and the groups."""

    base: LpmlnProgram
    groups: tuple[tuple[str, LpmlnProgram], ...]
    """(file, program) for each action group, in file-name order."""


def group_files(action_dir: str | Path) -> list[Path]:
    """The `*.lpmln` files of ACTION_DIR, sorted by name (other files are ignored)."""
    directory = Path(action_dir)
    if not directory.is_dir():
        raise UsageError(f"the action directory {directory} is not a directory",
                         notes=["--action-dir names a folder with one .lpmln program per group of actions"])
    files = sorted(p for p in directory.iterdir() if p.is_file() and p.suffix.lower() == GROUP_SUFFIX)
    if not files:
        raise UsageError(f"the action directory {directory} holds no {GROUP_SUFFIX} file",
                         notes=["each group of actions is a complete LPMLN program in its own .lpmln file"])
    return files


def load_action_groups(
    noaction: str | Path,
    action_dir: str | Path,
    init: str | Path | None = None,
    constants: Mapping[str, str] | None = None,
) -> ActionGroups:
    """Load NOACTION (with INIT as D_init) and every group program of ACTION_DIR (with C(m))."""
    base = load_lpmln([noaction], constants, init=[init] if init is not None else [])
    groups = tuple((str(path), load_lpmln([path], constants, at_most_one_action=True))
                   for path in group_files(action_dir))
    return ActionGroups(base, groups)


def compile_action_groups(
    noaction: str | Path,
    action_dir: str | Path,
    discount: float,
    *,
    init: str | Path | None = None,
    method: str | None = None,
    constants: Mapping[str, str] | None = None,
    progress: Progress = QUIET,
) -> FlatPomdp:
    """The flat POMDP of the prototype's grouped layout (see the module docstring).

    The same result type as :func:`pbcp_dd.compile.compile_flat`, by the same methods.
    """
    return join_action_groups(load_action_groups(noaction, action_dir, init, constants), discount,
                              method=method, progress=progress)


def join_action_groups(loaded: ActionGroups, discount: float, *, method: str | None = None,
                       progress: Progress = QUIET) -> FlatPomdp:
    """Compile the base and each group by `method` and join them into one POMDP."""
    from . import DEFAULT_METHOD, compile_flat

    chosen = method or DEFAULT_METHOD
    base = compile_flat(loaded.base, discount, chosen, progress=progress)
    state_index = {s: i for i, s in enumerate(base.states)}
    observation_index = {o: i for i, o in enumerate(base.observations)}
    n_s, n_o = len(base.states), len(base.observations)
    actions: list[str] = []
    origin: dict[str, str] = {}
    rows: dict[str, tuple[dict[tuple[int, int], float], dict[tuple[int, int], float], dict[tuple[int, int], float]]] = {}
    filled: dict[str, set[int]] = {}
    notes: list[str] = []
    for path, program in loaded.groups:
        model = compile_flat(program, discount, chosen, progress=progress)
        states = _mapping(model.states, state_index, "state", path, loaded.base, base.states)
        observations = _mapping(model.observations, observation_index, "observation", path, loaded.base,
                                base.observations)
        trans = _by_action(model.trans_a_s_s2, states, states)
        obs = _by_action(model.obs_a_s2_o, states, observations)
        reward = _by_action(model.reward_a_s_s2, states, states)
        unfilled: dict[int, set[int]] = {}
        for a, s2 in model.filled_observation_rows:
            unfilled.setdefault(a, set()).add(int(states[s2]))
        for a, name in enumerate(model.actions):
            entry = (trans.get(a, {}), obs.get(a, {}), reward.get(a, {}))
            if name in rows:
                if rows[name] != entry:
                    raise InputError(
                        f"action {name} is defined by two action groups with different transitions, "
                        f"observations or rewards: {origin[name]} and {path}",
                        notes=["each action belongs to one group; an action both define must have the "
                               "same model in both (the prototype would have listed it twice)"])
                continue
            rows[name] = entry
            origin[name] = path
            filled[name] = unfilled.get(a, set())
            actions.append(name)
        notes.extend(f"{Path(path).name}: {note}" for note in model.notes)
    if not actions:
        raise InputError("no action group has an action", notes=["every group program must allow an action"])
    order = ([NO_ACTION_NAME] if NO_ACTION_NAME in rows else []) + [a for a in actions if a != NO_ACTION_NAME]
    n_a = len(order)
    trans_entries: dict[tuple[int, int, int], float] = {}
    obs_entries: dict[tuple[int, int, int], float] = {}
    reward_entries: dict[tuple[int, int, int], float] = {}
    filled_rows: list[tuple[int, int]] = []
    for a, name in enumerate(order):
        t, o, r = rows[name]
        trans_entries.update({(a, i, j): v for (i, j), v in t.items()})
        obs_entries.update({(a, i, j): v for (i, j), v in o.items()})
        reward_entries.update({(a, i, j): v for (i, j), v in r.items()})
        filled_rows.extend((a, s2) for s2 in sorted(filled[name]))
    return FlatPomdp(
        discount=discount,
        states=base.states,
        actions=tuple(order),
        observations=base.observations,
        initial=np.array(base.initial, dtype=np.float64),
        trans_a_s_s2=SparseTensor3.from_entries((n_a, n_s, n_s), trans_entries),
        obs_a_s2_o=SparseTensor3.from_entries((n_a, n_s, n_o), obs_entries),
        reward_a_s_s2=SparseTensor3.from_entries((n_a, n_s, n_s), reward_entries),
        filled_observation_rows=tuple(filled_rows),
        state_constants=base.state_constants,
        observation_constants=base.observation_constants,
        notes=(*base.notes, *notes),
    )


def _mapping(names: Sequence[Assignment], index: Mapping[Assignment, int], what: str, path: str,
             base: LpmlnProgram, base_names: Sequence[Assignment]) -> np.ndarray:
    """Positions of a group's states (observations) among the base's; they must be the same set."""
    extra = [n for n in names if n not in index]
    missing = sorted(set(base_names) - set(names))
    if extra or missing:
        first = extra[0] if extra else missing[0]
        where = "not" if extra else "only"
        raise InputError(
            f"the {what}s of the action group {path} differ from those of {', '.join(base.sources)}: "
            f"{what} {{{render_assignment(first)}}} is {where} in the program without actions",
            notes=[f"every group program repeats the base laws, so that its D0 gives the same {what}s "
                   "(S and Ω come from the program without actions)"])
    return np.array([index[n] for n in names], dtype=np.int64)


def _by_action(tensor: SparseTensor3, first: np.ndarray, second: np.ndarray) -> dict[int, dict[tuple[int, int], float]]:
    """A sparse (a, x, y) tensor as {a: {(x', y'): value}} with x, y renumbered."""
    out: dict[int, dict[tuple[int, int], float]] = {}
    for (a, x, y), value in zip(tensor.index.tolist(), tensor.values.tolist(), strict=True):
        out.setdefault(a, {})[int(first[x]), int(second[y])] = float(value)
    return out
