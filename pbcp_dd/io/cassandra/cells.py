"""Sparse tables resolved with "last writer wins", as Cassandra's and SARSOP's parsers do.

The reader records the entries of a table in order (single cells, blocks, and for T and O
the patterns an entry sets to zero, :class:`Writes`) and resolves them per cell with numpy;
rewards are resolved only on the transitions T(s, a, s2) > 0 (:func:`expected_rewards`), so
`R: * : * : * : * -1` costs one pattern, not |A| |S|² |Ω| cells.
"""

from __future__ import annotations

import numpy as np

from ...model.sparse import FloatArray, IntArray, SparseTensor3


def mixed_key(coordinates: IntArray, dims: tuple[int, ...], axes: list[int]) -> IntArray:
    """Mixed-radix key of the columns `axes` of `coordinates` (order-preserving)."""
    key = np.zeros(coordinates.shape[0], dtype=np.int64)
    for axis in axes:
        key = key * dims[axis] + coordinates[:, axis]
    return key


def last_per_key(key: IntArray, order: IntArray) -> tuple[IntArray, IntArray]:
    """Distinct keys, sorted, each with the largest `order` it comes with."""
    by_key = np.lexsort((order, key))
    key, order = key[by_key], order[by_key]
    last = np.ones(len(key), dtype=bool)
    last[:-1] = key[1:] != key[:-1]
    return key[last], order[last]


def lookup(keys: IntArray, found: IntArray, queries: IntArray) -> IntArray:
    """`found` of each query's key among the sorted `keys`, -1 where it is absent."""
    if len(keys) == 0:
        return np.full(len(queries), -1, dtype=np.int64)
    position = np.minimum(np.searchsorted(keys, queries), len(keys) - 1)
    return np.where(keys[position] == queries, found[position], -1)


def index_product(ranges: list[IntArray]) -> IntArray:
    """All combinations of the index ranges, in lexicographic order, as rows."""
    grids = np.meshgrid(*ranges, indexing="ij")
    return np.stack([grid.ravel() for grid in grids], axis=1).astype(np.int64, copy=False)


class Writes:
    """The entries of one table in the order they were given, resolved with "last writer wins".

    Entries are cells ``(index, value)`` (`run_index` and `run_values` collect single cells as
    they are read; `block` adds arrays) and, for T and O, clears of a pattern (an index or
    `-1` for `*` per axis) that set the whole pattern to zero.  A cell counts unless a later
    cell has the same index or a later clear covers it.
    """

    def __init__(self, dims: tuple[int, ...]) -> None:
        self.dims = dims
        self.run_index: list[int] = []
        self.run_values: list[float] = []
        self.index_chunks: list[IntArray] = []
        self.value_chunks: list[FloatArray] = []
        self.count = 0
        self.clears: list[tuple[int, ...]] = []

    def _flush(self) -> None:
        if self.run_values:
            self.index_chunks.append(np.array(self.run_index, dtype=np.int64).reshape(-1, len(self.dims)))
            self.value_chunks.append(np.array(self.run_values, dtype=np.float64))
            self.count += len(self.run_values)
            self.run_index.clear()
            self.run_values.clear()

    def block(self, index: IntArray, values: FloatArray) -> None:
        self._flush()
        self.index_chunks.append(index)
        self.value_chunks.append(np.broadcast_to(np.asarray(values, dtype=np.float64), (len(index),)))
        self.count += len(index)

    def clear(self, pattern: tuple[int, ...]) -> None:
        """Set every cell matching `pattern` to zero (cells written so far are overwritten)."""
        self.clears.append((*pattern, self.count + len(self.run_values)))

    def ranges(self, pattern: tuple[int, ...]) -> list[IntArray]:
        return [np.arange(n, dtype=np.int64) if p < 0 else np.array([p], dtype=np.int64)
                for p, n in zip(pattern, self.dims, strict=True)]

    def cells(self) -> tuple[IntArray, FloatArray, IntArray]:
        """All cells written (index, value, write number), before resolution."""
        self._flush()
        if not self.index_chunks:
            return (np.zeros((0, len(self.dims)), dtype=np.int64), np.zeros(0), np.zeros(0, dtype=np.int64))
        return (np.concatenate(self.index_chunks), np.concatenate(self.value_chunks),
                np.arange(self.count, dtype=np.int64))

    def resolve(self) -> SparseTensor3:
        """The table after every write (three axes): its nonzero cells."""
        index, values, order = self.cells()
        dims = self.dims
        if self.clears and len(index):
            clears = np.array(self.clears, dtype=np.int64)
            alive = np.ones(len(index), dtype=bool)
            shapes = (clears[:, 0] < 0) | (clears[:, 1] < 0) << 1 | (clears[:, 2] < 0) << 2
            for shape in np.unique(shapes).tolist():
                chosen = clears[shapes == shape]
                fixed = [axis for axis in range(3) if not shape >> axis & 1]
                if not fixed:
                    alive &= order >= chosen[:, 3].max()
                    continue
                keys, limits = last_per_key(mixed_key(chosen, dims, fixed), chosen[:, 3])
                alive &= order >= lookup(keys, limits, mixed_key(index, dims, fixed))
            index, values = index[alive], values[alive]
        key = mixed_key(index, dims, [0, 1, 2])
        by_key = np.argsort(key, kind="stable")
        key = key[by_key]
        last = np.ones(len(key), dtype=bool)
        last[:-1] = key[1:] != key[:-1]
        chosen_cells = by_key[last]
        chosen_cells = chosen_cells[values[chosen_cells] != 0.0]
        return SparseTensor3((dims[0], dims[1], dims[2]), index[chosen_cells], values[chosen_cells])


def expected_rewards(reward: Writes, trans: SparseTensor3, obs: SparseTensor3, *, cost: bool) -> SparseTensor3:
    """R(s, a, s2) on the transitions T(s, a, s2) > 0 from the R entries of `reward` (over
    (a, s, s2, o), -1 for `*`; the last one wins), negated for `values: cost`.

    Where the reward depends on the observation, R(s, a, s2) = Σ_o O(s2, a, o) R(s, a, s2, o)
    over the observations O gives; where it does not, the reward itself (exactly).
    """
    n_a, n_s, n_o = reward.dims[0], reward.dims[1], reward.dims[3]
    positive = trans.values > 0
    cells = trans.index[positive]
    patterns, values, _ = reward.cells()
    result = np.zeros(len(cells), dtype=np.float64)
    if len(patterns) and len(cells):
        by_observation = bool(np.any(patterns[:, 3] >= 0))
        if by_observation:
            # one query per (transition, observation with O(s2, a, o) > 0)
            rows = obs.index[:, 0] * n_s + obs.index[:, 1]
            wanted = cells[:, 0] * n_s + cells[:, 2]
            low = np.searchsorted(rows, wanted, side="left")
            counts = np.searchsorted(rows, wanted, side="right") - low
            owner = np.repeat(np.arange(len(cells)), counts)
            firsts = np.cumsum(counts) - counts
            position = np.repeat(low - firsts, counts) + np.arange(int(counts.sum()))
            queries = np.concatenate([cells[owner], obs.index[position, 2:3]], axis=1)
            probabilities = obs.values[position]
        else:
            queries = np.concatenate([cells, np.full((len(cells), 1), -1, dtype=np.int64)], axis=1)
        best = _last_reward_entry(patterns, queries, (n_a, n_s, n_s, n_o))
        rewards = np.where(best >= 0, values[np.maximum(best, 0)], 0.0)
        if by_observation:
            some = counts > 0
            if np.any(some):
                starts = firsts[some]
                low_r = np.minimum.reduceat(rewards, starts)
                high_r = np.maximum.reduceat(rewards, starts)
                with np.errstate(invalid="ignore", over="ignore"):  # check_model reports inf and nan
                    expected = np.add.reduceat(probabilities * rewards, starts)
                result[some] = np.where(low_r == high_r, low_r, expected)
        else:
            result = rewards
    if cost:
        result = -result
    keep = result != 0.0
    return SparseTensor3(trans.shape, cells[keep], result[keep].astype(np.float64, copy=False))


def _last_reward_entry(patterns: IntArray, queries: IntArray, dims: tuple[int, ...]) -> IntArray:
    """For each query (a, s, s2, o), the number of the last pattern matching it, or -1."""
    best = np.full(len(queries), -1, dtype=np.int64)
    wild = patterns < 0
    shapes = wild[:, 0] | wild[:, 1] << 1 | wild[:, 2] << 2 | wild[:, 3] << 3
    numbers = np.arange(len(patterns), dtype=np.int64)
    for shape in np.unique(shapes).tolist():
        chosen = shapes == shape
        fixed = [axis for axis in range(4) if not shape >> axis & 1]
        if not fixed:
            best = np.maximum(best, numbers[chosen].max())
            continue
        keys, last = last_per_key(mixed_key(patterns[chosen], dims, fixed), numbers[chosen])
        best = np.maximum(best, lookup(keys, last, mixed_key(queries, dims, fixed)))
    return best
