"""The upper bound: corner values, fast-informed-bound vectors and sawtooth points.

Per observed value, corner values ``c(y) >= V*(x, y)`` (from the fully observable MDP
improved by the fast informed bound), the fast informed bound's vector per action class,
and belief points with upper values.  Between points the bound is the sawtooth
interpolation (Hauskrecht 2000; HSVI2): by convexity of V*,
``V*(b) <= c·b + min_i φ_i (v_i − c·b_i)`` with ``φ_i = min_y b(y)/b_i(y)``.  For product
beliefs ``φ_i`` is the product over the blocks of the blockwise minima, so a point costs
the sum of the block sizes, not their product.

Beside it the distance bound: ``V*(b) <= v_i + w·(b − b_i) + (W/2) Σ_B ||b_B − b_{i,B}||_1``
with w the worst-plan values and W = max(c − w) (see :meth:`UpperBound.interpolate_many`).
The sawtooth is loose where b and b_i differ by large ratios in states of little mass (the
posteriors of a needle in ten rooms); the distance bound is tight there.  Together they
closed that ten-room problem to 0.1 in a prototype where the sawtooth alone was at 0.28
after twice the time.

Where the model has interchangeable values (:meth:`PlanningModel.symmetries`), V* is
convex and invariant under their permutations, so V*(b) <= V*(b') for every b' that
majorizes b within each class (b is then a mixture of permutations of b').  The sawtooth
is taken at the best such b' = φ b_i + (1 − φ) r: r puts its mass on the top value of each
class, and φ is the least ratio of the *tails* of the classes (the sums of their smallest
k values, k = 1..|C|) and of the values in no class.  A tail's ratio is at least the least
ratio of its values, so this φ is never below the plain one; over ten items, answered
noisily, it is often 1 where the plain one is 0.6.  The term c·b' equals c·b because the
corner values are made constant on each class (the least over the class bounds V* at all
of its states).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...model.access import FloatArray, PlanningModel
from ..belief import Belief, product
from .canonical import Canonical
from .lower import CHUNK_ENTRIES, Rows, Vector

COLUMN_WIDTH = 128
"""Blocks of at most this many values keep their points as columns of memory (Fortran order):
the minimum over a block's values is then taken across rows, which numpy does with whole
rows at a time; over a short last axis it goes number by number (measured: 9x faster at
30 values and 2000 points, slower beyond about 256 values)."""


DISTANCE_WINDOW = 5000
"""Beliefs bounded between two judgements of the distance bound's use."""

DISTANCE_SHARE = 0.01
"""The distance bound is dropped when it is the tighter one for fewer of the beliefs."""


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
        self.blocks = [_store(n) for n in self.block_sizes]
        """The blocks themselves (single precision), for the distance bound."""
        self.values = np.zeros(16)
        self.corner_values = np.zeros(16)
        self.worst_values = np.zeros(16)
        """``w·b_i`` for the worst-plan values w (see :meth:`UpperBound.interpolate_many`)."""
        self.alive = np.zeros(16, dtype=bool)

    def add(self, blocks: Sequence[FloatArray], value: float, corner_value: float, worst_value: float,
            features: Sequence[FloatArray] | None = None) -> int:
        """A point by its canonical blocks and their features (:meth:`UpperBound.features`,
        the blocks themselves by default): the ratios φ are taken between features, the
        distances between blocks."""
        if self.count == len(self.values):
            self.values = np.resize(self.values, 2 * self.count)
            self.corner_values = np.resize(self.corner_values, 2 * self.count)
            self.worst_values = np.resize(self.worst_values, 2 * self.count)
            self.alive = np.resize(self.alive, 2 * self.count)
        i = self.count
        for b, (block, feature) in enumerate(zip(blocks, blocks if features is None else features, strict=True)):
            with np.errstate(divide="ignore", over="ignore"):
                self.inverse[b].append(np.where(feature > 0, 1.0 / feature, np.inf).astype(np.float32))
            self.blocks[b].append(np.asarray(block, dtype=np.float32))
        self.values[i] = value
        self.corner_values[i] = corner_value
        self.worst_values[i] = worst_value
        self.alive[i] = True
        self.count += 1
        return i

    def compact(self) -> dict[int, int]:
        """Forget the dead points; returns old index -> new index."""
        mapping: dict[int, int] = {}
        inverse = [_store(n) for n in self.block_sizes]
        blocks = [_store(n) for n in self.block_sizes]
        alive = np.nonzero(self.alive[:self.count])[0]
        for new, old in enumerate(alive):
            for b in range(len(self.block_sizes)):
                inverse[b].append(self.inverse[b].row(int(old)))
                blocks[b].append(self.blocks[b].row(int(old)))
            mapping[int(old)] = new
        size = max(16, len(alive))
        self.values = np.resize(self.values[alive], size)
        self.corner_values = np.resize(self.corner_values[alive], size)
        self.worst_values = np.resize(self.worst_values[alive], size)
        self.alive = np.zeros(size, dtype=bool)
        self.alive[:len(alive)] = True
        self.inverse, self.blocks, self.count = inverse, blocks, len(alive)
        return mapping

    def distances(self, beliefs: Sequence[Sequence[FloatArray]], since: int) -> FloatArray:
        """Σ_B ||b_B − p_B||_1 for the beliefs (by their blocks) and the points from `since`
        on, rounded up.

        In single precision, value by value across whole rows of points where the block is
        stored as columns (9x faster than one three-dimensional difference in double
        precision); the worst rounding of the beliefs, the points, the differences and the
        sums is added."""
        total = np.zeros((len(beliefs), self.count - since))
        for b, width in enumerate(self.block_sizes):
            stacked = np.stack([blocks[b] for blocks in beliefs]).astype(np.float32)  # (beliefs, n_B)
            store = self.blocks[b]
            for first, rows in store.ranges(since, self.count):
                column = first - since
                if store.order == "F":
                    columns = rows.T  # (n_B, points), each value's row contiguous
                    gap = np.zeros((len(beliefs), columns.shape[1]), dtype=np.float32)
                    for value in range(width):
                        gap += np.abs(stacked[:, value, None] - columns[value][None, :])
                    total[:, column:column + gap.shape[1]] += gap
                else:
                    step = max(1, CHUNK_ENTRIES // max(1, width * len(beliefs)))
                    for lo in range(0, len(rows), step):
                        part = rows[lo:lo + step]  # (points, n_B)
                        gap64 = np.abs(stacked[:, None, :] - part[None, :, :]).sum(axis=2, dtype=np.float64)
                        total[:, column + lo:column + lo + len(part)] += gap64
            total += 2.4e-7 * (width + 2)  # 2^-22 (n_B + 2) >= 2^-24 (3 n_B + 2), the worst rounding
        return total

    def recompute_corner_values(self, corner: FloatArray) -> None:
        """``c·b_i`` of every point for new corner values c (lowered by the search).

        The points keep their blocks in single precision, so ``c·b_i`` is recomputed from
        them and lowered by (K + 10) 10^-7 of the largest |c| (K blocks, each rounded by at
        most 2^-24): a value of c·b_i too small only loosens the bound
        ``c·b + φ (v_i − c·b_i)``, never breaks it."""
        if self.count == 0:
            return
        shape = self.block_sizes
        tensor = np.asarray(corner, dtype=np.float64).reshape(shape) if shape else np.asarray(corner)
        blocks = [np.concatenate([np.array(view, dtype=np.float64) for _, view in self.blocks[b].ranges(0, self.count)])
                  for b in range(len(shape))]
        if not blocks:
            values = np.full(self.count, float(tensor.reshape(-1)[0]))
        else:
            current = blocks[0] @ tensor.reshape(shape[0], -1)  # (points, rest)
            for b in range(1, len(shape)):
                current = current.reshape(self.count, shape[b], -1)
                current = np.einsum("pi,pir->pr", blocks[b], current)
            values = current.reshape(self.count)
        margin = 1e-7 * (len(shape) + 10) * max(1.0, float(np.max(np.abs(corner))))  # >= K 2^-24 |c|
        self.corner_values[:self.count] = values - margin

    def ratios(self, beliefs: Sequence[Sequence[FloatArray]], since: int) -> FloatArray:
        """φ[j, i] for the beliefs j (given by the features of their blocks) and the points i
        from `since` on, rounded down."""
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
                 ceiling: float, *, symmetries: bool = True, worst: dict[int, Vector] | None = None,
                 floor: float | None = None) -> None:
        self.model = model
        self.canonical = Canonical(model, symmetries)
        self.classes = self.canonical.classes
        self.corners = corners
        for x in list(corners):
            corners[x] = self.symmetric(corners[x])
        self.fib = fib
        self.ceiling = ceiling
        self.worst = worst if worst is not None else {}
        self.distance_on = True
        """Whether beliefs get the distance bound (see :meth:`interpolate_many`)."""
        self.distance_tries = 0
        self.distance_wins = 0
        self.floor = floor
        """The least discounted reward: the worst-plan values of observed values without
        their own (None: no distance bound)."""
        """A constant upper bound (the largest discounted reward), for observed values the
        initial bound did not reach."""
        self.points: dict[int, PointSet] = {}
        self.fib_used: dict[int, set[int]] = {}

    def symmetric(self, corner: Vector) -> Vector:
        """The corner values made constant on every class of interchangeable values: the least
        over a class is still at least V* at each of its states (V* is the same on them),
        and the majorized sawtooth needs c·b' = c·b (see the module)."""
        if not any(self.classes):
            return corner
        tensor = np.array(corner, dtype=np.float64).reshape(self.model.block_shape)
        for axis, classes in enumerate(self.classes):
            for members in classes:
                index = np.array(members)
                least = np.take(tensor, index, axis=axis).min(axis=axis, keepdims=True)
                slicer: list[slice | FloatArray] = [slice(None)] * tensor.ndim
                slicer[axis] = index
                tensor[tuple(slicer)] = np.broadcast_to(least, tensor[tuple(slicer)].shape)
        return tensor.reshape(-1)

    def features(self, blocks: Sequence[FloatArray]) -> tuple[FloatArray, ...]:
        """Canonical blocks with each class of interchangeable values replaced by its tails
        (the value at a class's k-th member is the sum of the class from that member on, the
        class being sorted downwards): the plain ratios between features are the ratios of
        the majorized sawtooth (see the module)."""
        if not any(self.classes):
            return tuple(blocks)
        features: list[FloatArray] = []
        for block, classes in zip(blocks, self.classes, strict=True):
            if classes:
                block = np.array(block, dtype=np.float64)
                for members in classes:
                    index = np.array(members)
                    block[index] = np.cumsum(block[index][::-1])[::-1]
            features.append(block)
        return tuple(features)

    def _features_of(self, belief: Belief) -> tuple[FloatArray, ...]:
        """:meth:`features` of the belief's canonical form, kept with the belief for these
        classes (a belief is bounded again after every batch of new points; a run without
        symmetries may meet the same belief object)."""
        cached = belief.cache.get("features")
        if cached is None or cached[0] != self.classes:  # type: ignore[index]
            cached = (self.classes, self.features(self.canonical(belief)))
            belief.cache["features"] = cached
        return cached[1]  # type: ignore[index]

    def corner(self, x: int) -> Vector:
        c = self.corners.get(x)
        if c is None:
            c = np.full(self.model.n_hidden, self.ceiling)
            self.corners[x] = c
        return c

    def _count_distance(self, tries: int, wins: int) -> None:
        """Keep the distance bound while it is the tighter one for at least
        `DISTANCE_SHARE` of the beliefs it bounds (judged every `DISTANCE_WINDOW`): on
        RockSample it never is, and its cost took a fifth of the trials."""
        self.distance_tries += tries
        self.distance_wins += wins
        if self.distance_tries >= DISTANCE_WINDOW:
            if self.distance_wins < DISTANCE_SHARE * self.distance_tries:
                self.distance_on = False
            self.distance_tries = self.distance_wins = 0

    def worst_values(self, x: int) -> Vector | None:
        """Lower bounds of every plan's value at each hidden state of x (None: unknown)."""
        w = self.worst.get(x)
        if w is None and self.floor is not None:
            w = np.full(self.model.n_hidden, self.floor)
            self.worst[x] = w
        return w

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
        canonical = [self.canonical(b) for b in beliefs]
        phi = points.ratios([self._features_of(b) for b in beliefs], since)
        corner = self.corner(x)
        corner_values = np.stack([b.joint() for b in beliefs]) @ corner
        gains = phi * (points.values[since:points.count] - points.corner_values[since:points.count])[None, :]
        values = corner_values[:, None] + gains
        worst = self.worst_values(x)
        if worst is not None and self.distance_on:
            # V*(b) = α·b for a plan's vector α, and V*(b_i) >= α·b_i, so
            # V*(b) <= v_i + α·(b − b_i) <= v_i + w·(b − b_i) + (W / 2) ||b − b_i||_1, with
            # w <= α <= c (the worst-plan values and the corners) and W = max(c − w); for
            # products ||b − b_i||_1 <= Σ_B ||b_B − b_{i,B}||_1.  Tight where b is near b_i
            # in every state, which the ratio φ is not: a needle's posteriors differ from
            # each other little, but in states of little mass by large ratios.
            spread = float(np.max(corner - worst))
            worst_of = np.array([float(product(c) @ worst) for c in canonical])
            distance = points.distances(canonical, since)
            near = (points.values[since:points.count] - points.worst_values[since:points.count])[None, :] \
                + worst_of[:, None] + 0.5 * spread * distance
            # dead points (a belief's older values) still bound V*: no need to leave them out here
            wins = near.min(axis=1) < values.min(axis=1) - 1e-9 * (1.0 + abs(spread))
            self._count_distance(len(beliefs), int(wins.sum()))
            values = np.minimum(values, near)
        values[:, ~points.alive[since:points.count]] = np.inf
        if seen is not None:
            offsets = np.asarray(seen) - since
            values[np.arange(values.shape[1])[None, :] < offsets[:, None]] = np.inf
        return values.min(axis=1)

    def lower_corners(self, x: int, corner: FloatArray) -> None:
        """Replace the corner values of observed value x by lower ones (each still an upper
        bound of V* at its corner); the points' interpolations follow."""
        current = self.corner(x)
        assert corner.shape == current.shape
        self.corners[x] = self.symmetric(np.minimum(current, corner))
        points = self.points.get(x)
        if points is not None:
            points.recompute_corner_values(self.corners[x])

    def add(self, belief: Belief, value: float) -> int:
        points = self.point_set(belief.x)
        worst = self.worst_values(belief.x)
        canonical = self.canonical(belief)
        worst_value = 0.0 if worst is None else float(product(canonical) @ worst)
        return points.add(canonical, value, float(self.corner(belief.x) @ belief.joint()), worst_value,
                          self._features_of(belief))

    def count(self) -> int:
        return sum(int(p.alive[:p.count].sum()) for p in self.points.values())
