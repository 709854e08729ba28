"""pbcp-dd's annotations of a `.pomdp` file, read back: comments starting with
``# pbcp-dd:`` (:data:`~.writer.MARK`) carry each state's and observation's assignment and
each action's name as JSON, and the observation rows Definition 1 left undefined, so that
reading a file pbcp-dd wrote gives back the same model."""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence

from ...model.flat import Assignment


def _marked(marks: Sequence[str], kind: str) -> dict[int, str]:
    """The payload of each mark `kind INDEX PAYLOAD`, by index."""
    found: dict[int, str] = {}
    prefix = kind + " "
    for mark in marks:
        if not mark.startswith(prefix):
            continue
        parts = mark.split(" ", 2)
        if len(parts) == 3 and parts[0] == kind and parts[1].isdigit():
            found[int(parts[1])] = parts[2]
    return found


def assignments(marks: Sequence[str], kind: str, names: list[str]) -> Iterator[Assignment]:
    """The assignment of each state (observation) `kind` as written, else ``((kind, name),)``."""
    marked = _marked(marks, kind)
    for i, name in enumerate(names):
        payload = marked.get(i)
        if payload is not None:
            try:
                yield tuple((str(c), str(v)) for c, v in json.loads(payload))
                continue
            except (ValueError, TypeError):
                pass
        yield ((kind, name),)


def action_names(marks: Sequence[str], actions: list[str]) -> Iterator[str]:
    """Each action's name as written (a name the format cannot hold), else its identifier."""
    marked = _marked(marks, "action")
    for i, name in enumerate(actions):
        payload = marked.get(i)
        try:
            yield str(json.loads(payload)) if payload is not None else name
        except ValueError:
            yield name


def filled_rows(marks: Sequence[str]) -> tuple[tuple[int, int], ...]:
    """The observation rows (a, s2) the writer marked as given the all-NA observation."""
    rows = []
    for mark in marks:
        if not mark.startswith("filled"):
            continue
        parts = mark.split()
        if len(parts) == 3 and parts[0] == "filled" and parts[1].isdigit() and parts[2].isdigit():
            rows.append((int(parts[1]), int(parts[2])))
    return tuple(rows)
