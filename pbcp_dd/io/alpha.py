"""pomdp-solve's ``.alpha`` files: alpha vectors of a flat POMDP, each with its action.

The format (written by ``writeAlphaList``, read by ``readAlphaList`` in pomdp-solve's
src/alpha.c) is a plain sequence of numbers: for each vector, the 0-based index of its
action on a line, then one number per state in the order of the ``.pomdp`` file, then an
empty line::

    0
    -81.5975 28.4025

    2
    28.4025 -81.5975

There are no comments and no header; pomdp-solve itself checks nothing but that a vector
is complete.  This reader checks the counts against the model and names the line and
column of what is wrong.  A vector set is a policy only for a model without fully
observable variables (pomdp-solve's models are flat): others are refused with a note.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import numpy as np

from ..errors import FormatError
from .cassandra import format_numbers
from .files import read_text

if TYPE_CHECKING:
    from ..model.access import PlanningModel
    from ..solve.policy import AlphaVectorPolicy

_TOKEN = re.compile(r"\S+")


def check_alpha_model(model: PlanningModel, path: str) -> None:
    """Refuse a model that pomdp-solve's vectors cannot describe."""
    if model.n_observed != 1 or model.restricted:
        raise FormatError(
            f"{path}: pomdp-solve's .alpha vectors are over the states of a flat model, and this model "
            + ("has fully observable variables" if model.n_observed != 1 else "is solved on its reachable states"),
            notes=["write the model as a flat .pomdp file (pbcp-dd compile ... -o model.pomdp) and use that "
                   "file as the model, or use SARSOP's .policy format"])


def read_alpha_text(text: str, model: PlanningModel, path: str = "<alpha>") -> AlphaVectorPolicy:
    """Parse pomdp-solve's alpha vectors for `model` (a flat model: one observed value)."""
    from ..solve.policy import AlphaVectorPolicy

    check_alpha_model(model, path)
    n = model.n_hidden
    order = model.declaration_order()
    line_starts = [0] + [m.end() for m in re.finditer("\n", text)]

    def where(offset: int) -> str:
        line = int(np.searchsorted(line_starts, offset, side="right"))
        return f"{path}:{line}:{offset - line_starts[line - 1] + 1}"

    tokens = list(_TOKEN.finditer(text))
    _check_line_layout(text, n, where)
    if not tokens:
        raise FormatError(f"{path}:1:1: the .alpha file holds no vectors",
                          notes=["pomdp-solve writes each vector as its action, then one number per state"])
    vectors: list[np.ndarray] = []
    actions: list[int] = []
    for start in range(0, len(tokens), n + 1):
        head = tokens[start]
        try:
            action = int(head.group(0))
        except ValueError:
            raise FormatError(
                f"{where(head.start())}: expected the action of vector {len(vectors) + 1} (an integer), "
                f"found {head.group(0)[:40]!r}",
                notes=[f"each vector is its action and {n} numbers (one per state of the model)"]) from None
        if not 0 <= action < len(model.actions):
            raise FormatError(f"{where(head.start())}: vector {len(vectors) + 1} has action {action}; "
                              f"the model has {len(model.actions)} actions (0 to {len(model.actions) - 1})",
                              notes=["was the policy computed for this model?"])
        body = tokens[start + 1:start + 1 + n]
        if len(body) < n:
            raise FormatError(f"{where(len(text))}: vector {len(vectors) + 1} ends after {len(body)} of its {n} numbers",
                              notes=["the file is truncated, or it was computed for a model with other states"])
        vector = np.empty(n)
        for i, token in enumerate(body):
            try:
                vector[i] = float(token.group(0))
            except ValueError:
                raise FormatError(f"{where(token.start())}: expected a number, found {token.group(0)[:40]!r}") from None
        if not np.all(np.isfinite(vector)):
            raise FormatError(f"{where(head.start())}: vector {len(vectors) + 1} has a value that is not finite")
        reordered = np.empty(n)
        reordered[order] = vector
        vectors.append(reordered)
        actions.append(action)
    return AlphaVectorPolicy(model, {0: np.stack(vectors)}, {0: np.array(actions, dtype=np.int64)})


def _check_line_layout(text: str, n: int, where: Callable[[int], str]) -> None:
    """Where the file has pomdp-solve's layout (the action alone on a line, the vector on the
    next), a vector of another length is named as such: read as one stream of numbers, its
    extra or missing numbers would shift every action after it."""
    lines = [(m.start(), m.group(0).split()) for m in re.finditer(r"[^\n]*\S[^\n]*", text)]
    if len(lines) < 2 or len(lines) % 2 or not all(
            len(head) == 1 and re.fullmatch(r"[+-]?\d+", head[0]) for _, head in lines[::2]):
        return
    for k, (offset, numbers) in enumerate(lines[1::2]):
        if len(numbers) != n:
            raise FormatError(f"{where(offset)}: vector {k + 1} has {len(numbers)} number{'' if len(numbers) == 1 else 's'}; "
                              f"the model has {n} states",
                              notes=["was the policy computed for this model?"])


def load_alpha(path: str | Path, model: PlanningModel) -> AlphaVectorPolicy:
    return read_alpha_text(read_text(path), model, str(path))


def write_alpha(policy: AlphaVectorPolicy, out: TextIO) -> None:
    """Write `policy` as pomdp-solve's alpha vectors (states in the model's declaration order)."""
    model = policy.model
    check_alpha_model(model, "the policy")
    order = model.declaration_order()
    for vector, action in zip(policy.rows(0), policy.actions.get(0, ()), strict=True):
        out.write(f"{int(action)}\n")
        out.write(format_numbers(np.asarray(vector, dtype=np.float64)[order]) + " \n\n")


def save_alpha(policy: AlphaVectorPolicy, path: str | Path) -> None:
    try:
        with open(path, "w", encoding="utf-8") as out:
            write_alpha(policy, out)
    except OSError as error:
        raise FormatError(f"cannot write {str(path)!r}: {error.strerror or error}") from None
