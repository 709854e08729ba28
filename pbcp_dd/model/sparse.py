"""Sparse three-way tables, the storage of flat POMDP tensors.

A flat model of the 10i10p10r dialog domain has 1034 actions and 2000 states: a dense
``T[a, s, s2]`` would take 33 GB, the nonzero entries a few million.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SparseTensor3:
    """Entries ``(i, j, k) -> value`` of a three-way table with shape `shape`.

    `index` has shape (n, 3) and is sorted lexicographically without repetitions;
    `values` has shape (n,).  Zero entries may be dropped; nothing else is implied.
    """

    shape: tuple[int, int, int]
    index: IntArray
    values: FloatArray

    def __post_init__(self) -> None:
        if self.index.ndim != 2 or self.index.shape[1] != 3 or self.values.shape != (self.index.shape[0],):
            raise ValueError("index must have shape (n, 3) and values shape (n,)")
        self.index.flags.writeable = False
        self.values.flags.writeable = False

    @staticmethod
    def from_entries(
        shape: tuple[int, int, int], entries: Mapping[tuple[int, int, int], float], *, keep_zeros: bool = False
    ) -> SparseTensor3:
        """Build from a mapping; zeros are dropped unless `keep_zeros`."""
        items = sorted((key, value) for key, value in entries.items() if keep_zeros or value != 0.0)
        index = np.array([key for key, _ in items], dtype=np.int64).reshape(len(items), 3)
        values = np.array([value for _, value in items], dtype=np.float64)
        return SparseTensor3(shape, index, values)

    @staticmethod
    def from_arrays(shape: tuple[int, int, int], index: IntArray, values: FloatArray) -> SparseTensor3:
        """Build from (possibly unsorted, duplicate-free) coordinate arrays; zeros are dropped."""
        index = np.asarray(index, dtype=np.int64).reshape(-1, 3)
        values = np.asarray(values, dtype=np.float64).reshape(-1)
        keep = values != 0.0
        index, values = index[keep], values[keep]
        order = np.lexsort((index[:, 2], index[:, 1], index[:, 0]))
        return SparseTensor3(shape, index[order].copy(), values[order].copy())

    @staticmethod
    def from_dense(array: npt.ArrayLike) -> SparseTensor3:
        """Build from a dense array of shape (n0, n1, n2)."""
        dense = np.asarray(array, dtype=np.float64)
        if dense.ndim != 3:
            raise ValueError("expected a three-dimensional array")
        nonzero = np.argwhere(dense != 0.0).astype(np.int64)
        return SparseTensor3(
            (int(dense.shape[0]), int(dense.shape[1]), int(dense.shape[2])),
            nonzero, dense[tuple(nonzero.T)].astype(np.float64),
        )

    def __len__(self) -> int:
        return int(self.values.shape[0])

    def to_dense(self) -> FloatArray:
        """The dense array (only for small tables)."""
        dense = np.zeros(self.shape, dtype=np.float64)
        if len(self):
            dense[tuple(self.index.T)] = self.values
        return dense

    def items(self) -> Iterator[tuple[int, int, int, float]]:
        """Iterate ``(i, j, k, value)`` in index order."""
        for (i, j, k), value in zip(self.index.tolist(), self.values.tolist(), strict=True):
            yield i, j, k, value

    def as_dict(self) -> dict[tuple[int, int, int], float]:
        """The entries as a dictionary."""
        return {(i, j, k): v for i, j, k, v in self.items()}

    def sums_over_last(self) -> FloatArray:
        """Dense (n0, n1) array of the sums over the last axis (row sums)."""
        sums = np.zeros(self.shape[0] * self.shape[1], dtype=np.float64)
        if len(self):
            np.add.at(sums, self.index[:, 0] * self.shape[1] + self.index[:, 1], self.values)
        return sums.reshape(self.shape[0], self.shape[1])

    def slice_first(self, i: int) -> tuple[IntArray, IntArray, FloatArray]:
        """Coordinates (j, k) and values of the entries with first index `i`."""
        lo = int(np.searchsorted(self.index[:, 0], i, side="left"))
        hi = int(np.searchsorted(self.index[:, 0], i, side="right"))
        return self.index[lo:hi, 1], self.index[lo:hi, 2], self.values[lo:hi]

    def matrix(self, i: int) -> FloatArray:
        """Dense (n1, n2) matrix of the entries with first index `i`."""
        rows, cols, values = self.slice_first(i)
        dense = np.zeros((self.shape[1], self.shape[2]), dtype=np.float64)
        dense[rows, cols] = values
        return dense

    def max_abs_difference(self, other: SparseTensor3) -> float:
        """Largest absolute entry-wise difference to a table of the same shape."""
        if self.shape != other.shape:
            raise ValueError(f"shapes differ: {self.shape} and {other.shape}")
        mine, theirs = self.as_dict(), other.as_dict()
        keys = set(mine) | set(theirs)
        return max((abs(mine.get(k, 0.0) - theirs.get(k, 0.0)) for k in keys), default=0.0)
