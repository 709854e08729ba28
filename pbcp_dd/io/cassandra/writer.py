"""The writer of Cassandra's `.pomdp` format.

Named states, actions and observations, sparse `T:`/`O:`/`R:` entries with probabilities
printed in full (shortest round-trip) precision, and `values: reward` (SARSOP ignores
`values: cost` and would maximize costs).  Comments starting with :data:`MARK` carry each
state's and observation's assignment as JSON (read back by :mod:`.marks`).
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import TextIO

import numpy as np

from ... import __version__
from ...model.check import check_model
from ...model.flat import Assignment, FlatPomdp
from ..names import unique_identifiers

MARK = "# pbcp-dd:"


def format_number(value: float) -> str:
    """Shortest text that reads back as the same double."""
    if value == int(value) and abs(value) < 1e15:
        return str(int(value)) if value != 0 else "0"
    return repr(float(value))


def format_numbers(values: np.ndarray) -> str:
    """``" ".join(format_number(v) for v in values)`` for an array, without a Python call per
    number but repr's: the shortest text that reads back as the same double, integers
    without a fraction.  Only -0 and integers of 15 digits or more, which repr prints
    otherwise, go number by number.  (repr itself, about 1.5 µs a number, is most of it.)"""
    values = np.asarray(values, dtype=np.float64).reshape(-1)  # compared in double precision, as format_number
    if not values.size:
        return ""
    if np.any((np.abs(values) >= 1e15) | ((values == 0) & np.signbit(values))):
        return " ".join(format_number(v) for v in values.tolist())
    return _INTEGRAL.sub("", " ".join(map(repr, values.tolist())))


_INTEGRAL = re.compile(r"\.0(?= |$)")
"""The fraction of an integral float's repr (below 10^15 repr prints them as 12.0)."""


def write_cassandra(model: FlatPomdp, out: TextIO, *, source: str | None = None) -> None:
    """Write `model` in Cassandra's format (after :func:`check_model`)."""
    check_model(model)
    state_names = unique_identifiers((_render(s) for s in model.states), "s")
    action_names = unique_identifiers(model.actions, "a")
    observation_names = unique_identifiers((_render(o) for o in model.observations), "o")
    write = out.write
    write(f"# POMDP of Definition 1 (Wang, Zhang and Lee 2019), written by pbcp-dd {__version__}\n")
    if source:
        write(f"# from {source}\n")
    write(f"# |S| = {len(model.states)}, |A| = {len(model.actions)}, |O| = {len(model.observations)}\n")
    for i, state in enumerate(model.states):
        write(f"{MARK} state {i} {json.dumps([list(p) for p in state])}\n")
    for i, action in enumerate(model.actions):
        write(f"{MARK} action {i} {json.dumps(action)}\n")
    for i, observation in enumerate(model.observations):
        write(f"{MARK} observation {i} {json.dumps([list(p) for p in observation])}\n")
    if model.filled_observation_rows:
        write("# Observation rows left undefined by Definition 1 (the next state is not reachable by the\n")
        write("# action) were given the all-NA observation:\n")
        for a, s2 in model.filled_observation_rows:
            write(f"{MARK} filled {a} {s2}\n")
    write(f"discount: {format_number(model.discount)}\n")
    write("values: reward\n")
    write("states: " + " ".join(state_names) + "\n")
    write("actions: " + " ".join(action_names) + "\n")
    write("observations: " + " ".join(observation_names) + "\n")
    write("start: " + " ".join(format_number(float(p)) for p in model.initial) + "\n\n")
    for a, s, s2, p in model.trans_a_s_s2.items():
        write(f"T: {action_names[a]} : {state_names[s]} : {state_names[s2]} {format_number(p)}\n")
    write("\n")
    for a, s2, o, p in model.obs_a_s2_o.items():
        write(f"O: {action_names[a]} : {state_names[s2]} : {observation_names[o]} {format_number(p)}\n")
    write("\n")
    written = False
    for a, s, s2, r in model.reward_a_s_s2.items():
        write(f"R: {action_names[a]} : {state_names[s]} : {state_names[s2]} : * {format_number(r)}\n")
        written = True
    if not written:
        # SARSOP's parser fails on a file without R: lines (an assertion in its decision tree)
        write("R: * : * : * : * 0\n")


def save_cassandra(model: FlatPomdp, path: str | Path, *, source: str | None = None) -> None:
    """Write `model` to a `.pomdp` file."""
    check_model(model)
    with open(path, "w", encoding="utf-8") as out:
        write_cassandra(model, out, source=source)


def _render(assignment: Assignment) -> str:
    return ", ".join(f"{c}={v}" for c, v in assignment) or "empty"
