"""The lower bound: alpha vectors over the hidden index, one set per observed value.

Each vector is the value of a policy (a fixed action, or an action followed by the vectors
chosen for its successors), so ``max α·b <= V*(b)``.  Vectors are kept in append-only
chunked rows (:class:`Rows`, also used by the policy files) with a log of which are active.

A vector records the vectors its policy continues with (its dependencies, by observed value
and index).  The greedy policy of a set of vectors earns at least the set's value only when
the set holds every vector its members continue with (then each member is at most the
backup of the set), so pruning keeps the dependencies of what it keeps
(:meth:`LowerBound.closure`), and so does the policy the solver writes.
"""

from __future__ import annotations

import builtins
from collections.abc import Iterator, Sequence
from typing import Literal

import numpy as np

from ...model.access import FloatArray, IntArray, PlanningModel
from ..belief import Belief

Vector = FloatArray

Dependencies = tuple[tuple[int, int], ...]
"""(observed value, vector index) pairs."""

DOMINANCE_ENTRIES = 1 << 18
"""The closure drops a dependency that a kept vector dominates while the kept vectors of an
observed value hold at most this many numbers (beyond, it keeps every dependency)."""

FLOOR = 0
"""The index of the floor vector in every set (it continues with the floor of each next
observed value, which every set holds)."""

CHUNK_ENTRIES = 1 << 19
"""Rows are stored in chunks of at most this many numbers: no array of the bounds grows
with the number of vectors or points (a model with 10^5 hidden states keeps 5 rows per
chunk, the dialog domain hundreds)."""


def column_argmax(values: np.ndarray) -> np.ndarray:
    """``np.argmax(values, axis=0)`` (the first maximum of each column) for a 2-d array, four
    times faster at thousands of rows: numpy's argmax goes down a column number by number,
    its max and comparison take whole rows at a time."""
    if values.shape[0] <= 1:
        return np.zeros(values.shape[1], dtype=np.intp)
    return np.argmax(values == values.max(axis=0), axis=0)


class Rows:
    """Append-only rows of a fixed width, in chunks of at most :data:`CHUNK_ENTRIES`.

    With `order` "F" a chunk keeps its rows as columns of memory (the transpose of a view
    from :meth:`ranges` is then row-contiguous: see :mod:`.upper`)."""

    def __init__(self, width: int, dtype: type = np.float64, order: Literal["C", "F"] = "C") -> None:
        self.width = width
        self.per_chunk = max(1, CHUNK_ENTRIES // max(1, width))
        self.dtype = dtype
        self.order = order
        self.chunks: list[np.ndarray] = []
        self.size = 0

    def _zeros(self, rows: int) -> np.ndarray:
        return np.zeros((rows, self.width), dtype=self.dtype, order=self.order)

    def append(self, row: np.ndarray) -> int:
        slot = self.size % self.per_chunk
        if slot == 0:
            self.chunks.append(self._zeros(min(self.per_chunk, max(8, self.size))))
        chunk = self.chunks[-1]
        if slot >= len(chunk):
            grown = self._zeros(min(self.per_chunk, 2 * len(chunk)))
            grown[:len(chunk)] = chunk
            self.chunks[-1] = chunk = grown
        chunk[slot] = row
        self.size += 1
        return self.size - 1

    def row(self, i: int) -> np.ndarray:
        return self.chunks[i // self.per_chunk][i % self.per_chunk]

    def ranges(self, start: int = 0, stop: int | None = None) -> Iterator[tuple[int, np.ndarray]]:
        """(first index, view) for the rows from `start` to `stop`, chunk by chunk."""
        stop = self.size if stop is None else stop
        i = start
        while i < stop:
            c, offset = divmod(i, self.per_chunk)
            end = min(stop, (c + 1) * self.per_chunk)
            yield i, self.chunks[c][offset:offset + (end - i)]
            i = end

    def product(self, matrix: np.ndarray, start: int = 0) -> np.ndarray:
        """``rows[start:] @ matrix`` (the result has one row per stored row)."""
        parts = [view @ matrix for _, view in self.ranges(start)]
        return np.concatenate(parts) if parts else np.zeros((0, *matrix.shape[1:]))

    def take(self, index: Sequence[int] | np.ndarray) -> np.ndarray:
        """The rows at `index` as one array (only for a few rows)."""
        return np.stack([self.row(int(i)) for i in index]) if len(index) else np.zeros((0, self.width))


class AlphaSet:
    """The alpha vectors of one observed value: an append-only log (so that a belief can
    be compared with the vectors added since it last looked) and the active subset, which
    pruning shrinks and which the policy uses."""

    def __init__(self, n_hidden: int) -> None:
        self.n_hidden = n_hidden
        self._log = Rows(n_hidden)
        self._log_actions: list[int] = []
        self._log_deps: list[Dependencies] = []
        self.active_mask = np.zeros(8, dtype=bool)
        self._compact: tuple[Rows, IntArray, int] | None = None

    @property
    def size(self) -> int:
        return self._log.size

    def add(self, vector: Vector, action: int, deps: Dependencies = ()) -> int:
        if self.size == len(self.active_mask):
            self.active_mask = np.resize(self.active_mask, 2 * len(self.active_mask))
        valid = self._compact is not None and self._compact[2] == self.size
        i = self._log.append(vector)
        self._log_actions.append(int(action))
        self._log_deps.append(deps)
        self.active_mask[i] = True
        if valid and self._compact is not None:
            rows, index, _ = self._compact
            rows.append(vector)
            self._compact = (rows, np.append(index, i), self.size)
        return i

    def vector(self, i: int) -> Vector:
        return self._log.row(i)

    def action(self, i: int) -> int:
        return self._log_actions[i]

    def deps(self, i: int) -> Dependencies:
        """The (observed value, index) of the vectors the policy of vector i continues with."""
        return self._log_deps[i]

    def since(self, start: int, joints: FloatArray) -> FloatArray:
        """Values ``log[start:] @ joints`` (one row per vector, one column per belief)."""
        return self._log.product(joints, start)

    def compact(self) -> tuple[Rows, IntArray]:
        """The active vectors (rows) and their log indices, cached until changed."""
        if self._compact is None or self._compact[2] != self.size:
            index = self.active
            rows = Rows(self.n_hidden)
            for i in index:
                rows.append(self._log.row(int(i)))
            self._compact = (rows, index, self.size)
        return self._compact[0], self._compact[1]

    @property
    def active(self) -> np.ndarray:
        return np.nonzero(self.active_mask[:self.size])[0]

    def active_values(self, joints: FloatArray) -> tuple[FloatArray, IntArray]:
        """Values of the active vectors at beliefs (columns of `joints`), and their log indices."""
        rows, index = self.compact()
        return rows.product(joints), index

    @property
    def matrix(self) -> FloatArray:
        """The active vectors as one array (for policies and small models)."""
        return self._log.take(self.active)

    @property
    def actions(self) -> np.ndarray:
        return np.array(self._log_actions, dtype=np.int64)[self.active]

    def keep(self, indices: Sequence[int]) -> None:
        """Keep only these log entries active."""
        self.active_mask[:] = False
        self.active_mask[np.asarray(sorted(indices), dtype=np.int64)] = True
        self._compact = None

    def compact_log(self) -> dict[int, int]:
        """Forget the inactive vectors (their memory too); returns old index -> new index."""
        mapping: dict[int, int] = {}
        rows = Rows(self.n_hidden)
        actions: list[int] = []
        deps: list[Dependencies] = []
        for i in self.active:
            mapping[int(i)] = rows.append(self._log.row(int(i)))
            actions.append(self._log_actions[int(i)])
            deps.append(self._log_deps[int(i)])
        self._log = rows
        self._log_actions = actions
        self._log_deps = deps
        self.active_mask = np.ones(max(8, rows.size), dtype=bool)
        self.active_mask[rows.size:] = False
        self._compact = None
        return mapping

    def replace_dep(self, i: int, old: tuple[int, int], new: tuple[int, int]) -> None:
        """Vector i continues with `new` where it continued with `old` (which `new` dominates)."""
        self._log_deps[i] = tuple(sorted({new if dep == old else dep for dep in self._log_deps[i]}))

    def remap_deps(self, mappings: dict[int, dict[int, int]]) -> None:
        """Renumber the dependencies after the sets were compacted (old -> new per observed value)."""
        self._log_deps = [tuple((x, mappings[x][j] if x in mappings else j) for x, j in deps)
                          for deps in self._log_deps]

    def __len__(self) -> int:
        return int(self.active_mask[:self.size].sum())


class LowerBound:
    """Alpha vectors per observed value."""

    def __init__(self, model: PlanningModel) -> None:
        self.model = model
        self.sets: dict[int, AlphaSet] = {}
        self.floor = 0.0
        """A constant lower bound (the least discounted reward), for observed values
        without vectors."""

    def set(self, x: int) -> AlphaSet:
        alphas = self.sets.get(x)
        if alphas is None:
            alphas = AlphaSet(self.model.n_hidden)
            alphas.add(np.full(self.model.n_hidden, self.floor), _NO_ACTION)
            self.sets[x] = alphas
        return alphas

    def closure(self, chosen: dict[int, builtins.set[int]]) -> dict[int, builtins.set[int]]:
        """`chosen` (indices per observed value) with every vector their policies continue
        with, transitively, and the floor of each set (which continues with itself)."""
        closed = {x: set(indices) | {FLOOR} for x, indices in chosen.items()}
        stack = [(x, i) for x, indices in closed.items() for i in indices]
        kept: dict[int, tuple[FloatArray, list[int]]] = {}  # closed[x]'s vectors as rows, and their indices
        stand_in: dict[tuple[int, int], int] = {}

        def dominating(x: int, j: int) -> int | None:
            """A vector kept at x that is at least vector j everywhere (then j need not stay:
            the set's maximum is at least j at every belief), tested while the kept vectors
            of x hold at most DOMINANCE_ENTRIES numbers; None if there is none."""
            if (x, j) in stand_in:
                return stand_in[x, j]
            if len(closed[x]) * self.model.n_hidden > DOMINANCE_ENTRIES:
                return None
            alphas = self.set(x)
            matrix, rows = kept.get(x, (np.zeros((0, self.model.n_hidden)), []))
            present = set(rows)
            missing = [i for i in closed[x] if i not in present]
            if missing:
                matrix = np.concatenate([matrix, np.stack([alphas.vector(i) for i in missing])])
                rows = rows + missing
                kept[x] = (matrix, rows)
            above = np.all(matrix >= alphas.vector(j)[None, :], axis=1)
            if not above.any():
                return None
            stand_in[x, j] = rows[int(np.argmax(above))]
            return stand_in[x, j]

        while stack:
            x, i = stack.pop()
            alphas = self.set(x)
            for nx, j in alphas.deps(i):
                found = closed.setdefault(nx, {FLOOR})
                if j in found:
                    continue
                other = dominating(nx, j)
                if other is not None:
                    alphas.replace_dep(i, (nx, j), (nx, other))  # the dependency is the kept one from now on
                    continue
                found.add(j)
                stack.append((nx, j))
        return closed

    def value(self, belief: Belief) -> float:
        values, _ = self.set(belief.x).active_values(belief.joint()[:, None])
        return float(values.max())

    def count(self) -> int:
        return sum(len(s) for s in self.sets.values())


_NO_ACTION = 0
"""The action of the constant floor vector: any action is worth at least the floor."""
