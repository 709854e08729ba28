"""The JSON model dump: the flat POMDP with named states, actions and observations.

Keys, exactly: ``discount``, ``states`` (list of {constant: value}), ``actions`` (list of
names), ``observations`` (list of {constant: value}), ``initial`` (list of probabilities),
``T`` ([[action name, s, s2, p], ...]), ``O`` ([[action name, s2, o, p], ...]), ``R``
([[action name, s, s2, r], ...]) with indices into those lists and only nonzero entries,
and ``filled_observation_rows`` ([[action name, s2], ...]).  Floats are written with full
(shortest round-trip) precision.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from ..errors import FormatError
from ..model.check import check_model
from ..model.flat import FlatPomdp
from ..model.sparse import SparseTensor3
from .files import read_text

KEYS = ("discount", "states", "actions", "observations", "initial", "T", "O", "R", "filled_observation_rows")


def model_to_json(model: FlatPomdp) -> dict[str, Any]:
    """The JSON object of a model (after :func:`check_model`)."""
    check_model(model)
    names = model.actions
    return {
        "discount": model.discount,
        "states": [dict(state) for state in model.states],
        "actions": list(names),
        "observations": [dict(observation) for observation in model.observations],
        "initial": [float(p) for p in model.initial],
        "T": [[names[a], s, s2, p] for a, s, s2, p in model.trans_a_s_s2.items()],
        "O": [[names[a], s2, o, p] for a, s2, o, p in model.obs_a_s2_o.items()],
        "R": [[names[a], s, s2, r] for a, s, s2, r in model.reward_a_s_s2.items()],
        "filled_observation_rows": [[names[a], s2] for a, s2 in model.filled_observation_rows],
    }


def write_json(model: FlatPomdp, out: TextIO) -> None:
    """Write the JSON dump of `model`, one list item per line."""
    data = model_to_json(model)
    out.write("{\n")
    for position, key in enumerate(KEYS):
        value = data[key]
        out.write(f" {json.dumps(key)}: ")
        if isinstance(value, list) and value:
            out.write("[\n")
            out.write(",\n".join("  " + json.dumps(item, ensure_ascii=False) for item in value))
            out.write("\n ]")
        else:
            out.write(json.dumps(value))
        out.write(",\n" if position + 1 < len(KEYS) else "\n")
    out.write("}\n")


def save_json(model: FlatPomdp, path: str | Path) -> None:
    """Write the JSON dump to a file."""
    with open(path, "w", encoding="utf-8") as out:
        write_json(model, out)


def model_from_json(data: Any, path: str = "<json>") -> FlatPomdp:
    """Rebuild a model from its JSON object (checked with :func:`check_model`)."""
    if not isinstance(data, dict) or set(data) != set(KEYS):
        found = sorted(data) if isinstance(data, dict) else type(data).__name__
        raise FormatError(f"{path}: not a pbcp-dd model dump (keys {found})",
                          notes=["expected exactly the keys " + ", ".join(KEYS)])
    try:
        actions = tuple(str(a) for a in data["actions"])
        index = {a: i for i, a in enumerate(actions)}
        states = tuple(tuple((str(c), str(v)) for c, v in s.items()) for s in data["states"])
        observations = tuple(tuple((str(c), str(v)) for c, v in o.items()) for o in data["observations"])
        n_s, n_a, n_o = len(states), len(actions), len(observations)

        def table(key: str, shape: tuple[int, int, int]) -> SparseTensor3:
            entries = {(index[a], int(i), int(j)): float(v) for a, i, j, v in data[key]}
            return SparseTensor3.from_entries(shape, entries)

        model = FlatPomdp(
            discount=float(data["discount"]),
            states=states,
            actions=actions,
            observations=observations,
            initial=np.array([float(p) for p in data["initial"]], dtype=np.float64),
            trans_a_s_s2=table("T", (n_a, n_s, n_s)),
            obs_a_s2_o=table("O", (n_a, n_s, n_o)),
            reward_a_s_s2=table("R", (n_a, n_s, n_s)),
            filled_observation_rows=tuple((index[a], int(s2)) for a, s2 in data["filled_observation_rows"]),
        )
    except (KeyError, TypeError, ValueError, AttributeError) as error:
        raise FormatError(f"{path}: malformed model dump ({error})") from None
    check_model(model)
    return model


def load_json(path: str | Path) -> FlatPomdp:
    """Read a JSON model dump."""
    text = read_text(path)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise FormatError(f"{path}:{error.lineno}:{error.colno}: invalid JSON: {error.msg}") from None
    return model_from_json(data, str(path))
