"""Identifiers for file formats whose names are restricted.

Cassandra's grammar (and SARSOP's parser) accepts names matching
``[A-Za-z][A-Za-z0-9_-]*`` that are not keywords; POMDPX values are XML tokens without
spaces.  Names are derived from the readable ones and made unique.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable

CASSANDRA_KEYWORDS = frozenset({
    "discount", "values", "states", "actions", "observations", "T", "O", "R",
    "uniform", "identity", "reward", "cost", "start", "include", "exclude", "reset",
})

_INVALID = re.compile(r"[^A-Za-z0-9_-]+")


def identifier(text: str, prefix: str = "x") -> str:
    """A Cassandra identifier for `text`: invalid characters become `_`."""
    name = text.replace("=", "-").replace(", ", "__")
    name = _INVALID.sub("_", name).strip("_") or prefix
    if not name[0].isalpha():
        name = prefix + name
    return name


def unique_identifiers(texts: Iterable[str], prefix: str = "x", reserved: frozenset[str] = CASSANDRA_KEYWORDS,
                       *, make: Callable[[str, str], str] | None = None, used: set[str] | None = None) -> list[str]:
    """Identifiers for `texts`, one each, distinct and not reserved (nor in `used`, which
    the new names join); `make` turns a text into an identifier (Cassandra's by default)."""
    result: list[str] = []
    used = set() if used is None else used
    for text in texts:
        base = (make or identifier)(text, prefix)
        name = base
        counter = 1
        while name in used or name in reserved:
            counter += 1
            name = f"{base}_{counter}"
        used.add(name)
        result.append(name)
    return result
