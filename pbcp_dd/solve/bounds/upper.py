"""The upper bound: corner values, fast-informed-bound vectors and sawtooth points.

Per observed value, corner values ``c(y) >= V*(x, y)`` (from the fully observable MDP
improved by the fast informed bound), the fast informed bound's vector per action class,
and belief points with upper values.  Between points the bound is the sawtooth
interpolation (Hauskrecht 2000; HSVI2): by convexity of V*,
``V*(b) <= c·b + min_i φ_i (v_i − c·b_i)`` with ``φ_i = min_y b(y)/b_i(y)``.  For product
beliefs ``φ_i`` is the product over the blocks of the blockwise minima, so a point costs
the sum of the block sizes, not their product.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...model.access import FloatArray, PlanningModel
from ..belief import Belief
from .canonical import Canonical
from .lower import CHUNK_ENTRIES, Rows, Vector

COLUMN_WIDTH = 128
"""Blocks of at most this many values keep their points as columns of memory (Fortran order):
the minimum over a block's values is then taken across rows, which numpy does with whole
rows at a time; over a short last axis it goes number by number (measured: 9x faster at
30 values and 2000 points, slower beyond about 256 values)."""


def _store(width: int) -> Rows:
    return Rows(width, np.float32, order="F" if width <= COLUMN_WIDTH else "C")


class PointSet:
    """Belief points of one observed value with their upper values, blockwise (rows).

    A point is kept as the reciprocals of its blocks in single precision (infinite where it
    has no mass): that is all the ratios φ need, at a quarter of the memory.  Rounding could
    make a ratio too large by a relative 2^-24; φ is shrunk by 10^-6, so the bound stays an
    upper bound."""

    def __init__(self, block_sizes: Sequence[int]) -> None:
        self.block_sizes = tuple(block_sizes)
        self.count = 0
        self.inverse = [_store(n) for n in self.block_sizes]
        self.values = np.zeros(16)
        self.corner_values = np.zeros(16)
        self.alive = np.zeros(16, dtype=bool)

    def add(self, blocks: Sequence[FloatArray], value: float, corner_value: float) -> int:
        if self.count == len(self.values):
            self.values = np.resize(self.values, 2 * self.count)
            self.corner_values = np.resize(self.corner_values, 2 * self.count)
            self.alive = np.resize(self.alive, 2 * self.count)
        i = self.count
        for b, block in enumerate(blocks):
            with np.errstate(divide="ignore", over="ignore"):
                self.inverse[b].append(np.where(block > 0, 1.0 / block, np.inf).astype(np.float32))
        self.values[i] = value
        self.corner_values[i] = corner_value
        self.alive[i] = True
        self.count += 1
        return i

    def compact(self) -> dict[int, int]:
        """Forget the dead points; returns old index -> new index."""
        mapping: dict[int, int] = {}
        inverse = [_store(n) for n in self.block_sizes]
        alive = np.nonzero(self.alive[:self.count])[0]
        for new, old in enumerate(alive):
            for b in range(len(self.block_sizes)):
                inverse[b].append(self.inverse[b].row(int(old)))
            mapping[int(old)] = new
        self.values = np.resize(self.values[alive], max(16, len(alive)))
        self.corner_values = np.resize(self.corner_values[alive], max(16, len(alive)))
        self.alive = np.zeros(max(16, len(alive)), dtype=bool)
        self.alive[:len(alive)] = True
        self.inverse, self.count = inverse, len(alive)
        return mapping

    def ratios(self, beliefs: Sequence[Sequence[FloatArray]], since: int) -> FloatArray:
        """φ[j, i] for the beliefs j (given by their blocks) and the points i from `since` on,
        rounded down."""
        phi = np.ones((len(beliefs), self.count - since))
        for b, width in enumerate(self.block_sizes):
            stacked = np.stack([blocks[b] for blocks in beliefs]).astype(np.float32)  # (beliefs, n_B)
            step = max(1, CHUNK_ENTRIES // max(1, width * len(beliefs)))
            store = self.inverse[b]
            # 0 * inf (neither has mass there) is NaN, which fmin skips
            if store.order == "F":
                for first, rows in store.ranges(since, self.count):
                    inverse = rows.T  # (n_B, points), each value's row contiguous
                    for lo in range(0, inverse.shape[1], step):
                        part = inverse[:, lo:lo + step]
                        with np.errstate(invalid="ignore", over="ignore"):
                            ratio = stacked[:, :, None] * part[None, :, :]
                        column = first - since + lo
                        phi[:, column:column + part.shape[1]] *= np.fmin.reduce(ratio, axis=1)
            else:
                for first, inverse in store.ranges(since, self.count):  # (points, n_B)
                    for lo in range(0, len(inverse), step):
                        part = inverse[lo:lo + step]
                        with np.errstate(invalid="ignore", over="ignore"):
                            ratio = stacked[:, None, :] * part[None, :, :]
                        column = first - since + lo
                        phi[:, column:column + len(part)] *= np.fmin.reduce(ratio, axis=2)
        phi *= 1.0 - 1e-6
        return np.minimum(phi, 1.0)


class UpperBound:
    """Corner values, fast-informed-bound vectors and sawtooth points per observed value.

    Points are kept in the canonical form of :class:`Canonical`, and beliefs are compared
    in that form: a point then bounds every belief a symmetry maps onto it."""

    def __init__(self, model: PlanningModel, corners: dict[int, Vector], fib: dict[int, FloatArray],
                 ceiling: float, *, symmetries: bool = True) -> None:
        self.model = model
        self.canonical = Canonical(model, symmetries)
        self.corners = corners
        self.fib = fib
        self.ceiling = ceiling
        """A constant upper bound (the largest discounted reward), for observed values the
        initial bound did not reach."""
        self.points: dict[int, PointSet] = {}
        self.fib_used: dict[int, set[int]] = {}

    def corner(self, x: int) -> Vector:
        c = self.corners.get(x)
        if c is None:
            c = np.full(self.model.n_hidden, self.ceiling)
            self.corners[x] = c
        return c

    def point_set(self, x: int) -> PointSet:
        points = self.points.get(x)
        if points is None:
            points = PointSet(self.model.block_shape)
            self.points[x] = points
        return points

    def base(self, belief: Belief) -> float:
        """The bound without points: the corners, and the fast informed bound."""
        joint = belief.joint()
        value = float(self.corner(belief.x) @ joint)
        fib = self.fib.get(belief.x)
        if fib is not None and len(fib):
            values = fib @ joint
            k = int(np.argmax(values))
            self.fib_used.setdefault(belief.x, set()).add(k)
            value = min(value, float(values[k]))
        return value

    def prune_fib(self) -> None:
        """Keep the fast-informed-bound vectors that gave some belief its bound (any subset
        of them is still an upper bound)."""
        for x, used in self.fib_used.items():
            fib = self.fib.get(x)
            if fib is not None and len(used) < len(fib):
                self.fib[x] = fib[sorted(used)]
        self.fib_used = {}

    def interpolate_many(self, beliefs: Sequence[Belief], seen: Sequence[int] | None = None) -> FloatArray:
        """The sawtooth bound of beliefs of one observed value, belief j over the points from
        ``seen[j]`` on (all points by default)."""
        x = beliefs[0].x
        points = self.point_set(x)
        since = 0 if seen is None else min(seen)
        if points.count <= since:
            return np.full(len(beliefs), np.inf)
        phi = points.ratios([self.canonical(b) for b in beliefs], since)
        corner_values = np.stack([b.joint() for b in beliefs]) @ self.corner(x)
        gains = phi * (points.values[since:points.count] - points.corner_values[since:points.count])[None, :]
        gains[:, ~points.alive[since:points.count]] = np.inf
        if seen is not None:
            offsets = np.asarray(seen) - since
            gains[np.arange(gains.shape[1])[None, :] < offsets[:, None]] = np.inf
        return corner_values + gains.min(axis=1)

    def add(self, belief: Belief, value: float) -> int:
        points = self.point_set(belief.x)
        return points.add(self.canonical(belief), value, float(self.corner(belief.x) @ belief.joint()))

    def count(self) -> int:
        return sum(int(p.alive[:p.count].sum()) for p in self.points.values())
