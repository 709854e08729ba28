"""Bounds on the optimal value function V*.

* :class:`LowerBound`: alpha vectors over the hidden index, one set per observed value x
  (the MOMDP form).  Each vector is the value of a policy (a fixed action, or an action
  followed by the vectors chosen for its successors), so ``max α·b <= V*(b)``.
* :class:`UpperBound`: per observed value, corner values ``c(y) >= V*(x, y)`` (from the
  fully observable MDP improved by the fast informed bound), the fast informed bound's
  vector per action class, and belief points with upper values.  Between points the bound
  is the sawtooth interpolation (Hauskrecht 2000; HSVI2): by convexity of V*,
  ``V*(b) <= c·b + min_i φ_i (v_i − c·b_i)`` with ``φ_i = min_y b(y)/b_i(y)``.  For product
  beliefs ``φ_i`` is the product over the blocks of the blockwise minima, so a point costs
  the sum of the block sizes, not their product.

Initial bounds come from :func:`initial_bounds`: the blind policies (each action forever)
for the lower bound, value iteration on the fully observable MDP and then the fast
informed bound (Hauskrecht 2000) for the upper one.  Both iterations start on the safe
side (the least and the largest possible discounted reward) and are monotone, so they
may stop at any time and remain bounds.
"""

from __future__ import annotations

import itertools
import re
import time
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..model.access import FloatArray, IntArray, PlanningModel, Step
from .belief import Belief

Vector = FloatArray


# ---------------------------------------------------------------------------------------
# Linear algebra on the block-shaped hidden space
# ---------------------------------------------------------------------------------------


def along(matrix: object, tensor: FloatArray, axis: int) -> FloatArray:
    """``matrix @ tensor`` along one axis (matrix rows replace that axis)."""
    moved = np.moveaxis(tensor, axis, 0)
    flat = moved.reshape(moved.shape[0], -1)
    product = np.asarray(matrix @ flat)  # type: ignore[operator]
    return np.moveaxis(product.reshape((product.shape[0], *moved.shape[1:])), 0, axis)


def _expand(vector: FloatArray, axis: int, ndim: int) -> FloatArray:
    shape = [1] * ndim
    shape[axis] = -1
    return vector.reshape(shape)


def backproject(model: PlanningModel, step: Step, successor_index: int, value: FloatArray,
                columns: Sequence[int] | None) -> FloatArray:
    """``g(y) = Σ_{y'} P(x', y' | x, y, a) P(o | x', y', a) value(y')`` for the successor x'
    of `step` and the observation made of the factor columns `columns` (None: summed over
    every observation, which is 1).  `value` is a vector over y or a matrix of such rows."""
    successor = step.successors[successor_index]
    shape = model.block_shape
    batch = value.ndim == 2
    f = value.reshape((-1, *shape))
    ndim = len(shape) + 1
    scale = successor.weight
    if columns is not None:
        for factor, k in zip(successor.observation, columns, strict=True):
            if factor.block is None:
                scale *= float(factor.likelihood[0, k])
            else:
                f = f * _expand(factor.likelihood[:, k], factor.block + 1, ndim)
    for b, transition in enumerate(step.transitions):
        if transition is not None:
            f = along(transition, f, b + 1)
    for b, weights in successor.state_weights:
        f = f * _expand(weights, b + 1, ndim)
    result: FloatArray = np.asarray(f, dtype=np.float64)
    result = result.reshape(len(result), -1) * scale
    return result if batch else result[0]


def plain_successor(step: Step) -> int | None:
    """The next observed value of a step that changes nothing hidden and has one outcome
    for the observed part (a move, a question), else None: its expectations are lookups."""
    if len(step.successors) != 1:
        return None
    successor = step.successors[0]
    if successor.weight != 1.0 or successor.state_weights or any(t is not None for t in step.transitions):
        return None
    return successor.x


def observed_reachable(model: PlanningModel, starts: Sequence[int], limit: int = 1 << 20) -> tuple[list[int], bool]:
    """The observed values reachable from `starts`, breadth first (the nearest first), at
    most `limit` of them; and whether that is all of them."""
    seen = dict.fromkeys(starts)
    queue = deque(starts)
    while queue:
        x = queue.popleft()
        for klass in model.action_classes:
            for successor in model.step(klass.representative, x).successors:
                if successor.x not in seen:
                    if len(seen) >= limit:
                        return list(seen), False
                    seen[successor.x] = None
                    queue.append(successor.x)
    return list(seen), True


# ---------------------------------------------------------------------------------------
# Lower bound
# ---------------------------------------------------------------------------------------


CHUNK_ENTRIES = 1 << 19
"""Rows are stored in chunks of at most this many numbers: no array of the bounds grows
with the number of vectors or points (a model with 10^5 hidden states keeps 5 rows per
chunk, the dialog domain hundreds)."""


class Rows:
    """Append-only rows of a fixed width, in chunks of at most :data:`CHUNK_ENTRIES`."""

    def __init__(self, width: int, dtype: type = np.float64) -> None:
        self.width = width
        self.per_chunk = max(1, CHUNK_ENTRIES // max(1, width))
        self.dtype = dtype
        self.chunks: list[np.ndarray] = []
        self.size = 0

    def append(self, row: np.ndarray) -> int:
        slot = self.size % self.per_chunk
        if slot == 0:
            self.chunks.append(np.zeros((min(self.per_chunk, max(8, self.size)), self.width), dtype=self.dtype))
        chunk = self.chunks[-1]
        if slot >= len(chunk):
            grown: np.ndarray = np.zeros((min(self.per_chunk, 2 * len(chunk)), self.width), dtype=self.dtype)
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
        self.active_mask = np.zeros(8, dtype=bool)
        self._compact: tuple[Rows, IntArray, int] | None = None

    @property
    def size(self) -> int:
        return self._log.size

    def add(self, vector: Vector, action: int) -> int:
        if self.size == len(self.active_mask):
            self.active_mask = np.resize(self.active_mask, 2 * len(self.active_mask))
        valid = self._compact is not None and self._compact[2] == self.size
        i = self._log.append(vector)
        self._log_actions.append(int(action))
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
        for i in self.active:
            mapping[int(i)] = rows.append(self._log.row(int(i)))
            actions.append(self._log_actions[int(i)])
        self._log = rows
        self._log_actions = actions
        self.active_mask = np.ones(max(8, rows.size), dtype=bool)
        self.active_mask[rows.size:] = False
        self._compact = None
        return mapping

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

    def value(self, belief: Belief) -> float:
        values, _ = self.set(belief.x).active_values(belief.joint()[:, None])
        return float(values.max())

    def count(self) -> int:
        return sum(len(s) for s in self.sets.values())


_NO_ACTION = 0
"""The action of the constant floor vector: any action is worth at least the floor."""


# ---------------------------------------------------------------------------------------
# Upper bound
# ---------------------------------------------------------------------------------------


class PointSet:
    """Belief points of one observed value with their upper values, blockwise (rows).

    A point is kept as the reciprocals of its blocks in single precision (infinite where it
    has no mass): that is all the ratios φ need, at a quarter of the memory.  Rounding could
    make a ratio too large by a relative 2^-24; φ is shrunk by 10^-6, so the bound stays an
    upper bound."""

    def __init__(self, block_sizes: Sequence[int]) -> None:
        self.block_sizes = tuple(block_sizes)
        self.count = 0
        self.inverse = [Rows(n, np.float32) for n in self.block_sizes]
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
        inverse = [Rows(n, np.float32) for n in self.block_sizes]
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
            for first, inverse in self.inverse[b].ranges(since, self.count):
                for lo in range(0, len(inverse), step):
                    part = inverse[lo:lo + step]
                    with np.errstate(invalid="ignore", over="ignore"):
                        ratio = stacked[:, None, :] * part[None, :, :]
                    # 0 * inf (neither has mass there) is NaN, which fmin skips
                    column = first - since + lo
                    phi[:, column:column + len(part)] *= np.fmin.reduce(ratio, axis=2)
        phi *= 1.0 - 1e-6
        return np.minimum(phi, 1.0)


class Canonical:
    """Sorts each class of interchangeable values of a block (:meth:`PlanningModel.symmetries`):
    beliefs that a symmetry of the model maps onto each other get one form, and V* is the
    same on both."""

    def __init__(self, model: PlanningModel, enabled: bool = True) -> None:
        self.classes = model.symmetries() if enabled else tuple(() for _ in model.blocks)
        self.active = any(self.classes)

    def __call__(self, belief: Belief) -> tuple[FloatArray, ...]:
        return self.form(belief)[0]

    def form(self, belief: Belief) -> tuple[tuple[FloatArray, ...], tuple[IntArray | None, ...]]:
        """The canonical blocks and, per block, the permutation with
        ``canonical[i] = block[perm[i]]`` (None where nothing moves)."""
        if not self.active:
            return belief.blocks, tuple(None for _ in belief.blocks)
        cached = belief.cache.get("canonical")
        if cached is None:
            blocks: list[FloatArray] = []
            perms: list[IntArray | None] = []
            for block, classes in zip(belief.blocks, self.classes, strict=True):
                perm: IntArray | None = None
                if classes:
                    order = np.arange(len(block))
                    for members in classes:
                        index = np.array(members)
                        order[index] = index[np.argsort(-block[index], kind="stable")]
                    if not np.array_equal(order, np.arange(len(block))):
                        perm = order
                        block = block[order]
                        block.flags.writeable = False
                blocks.append(block)
                perms.append(perm)
            cached = (tuple(blocks), tuple(perms))
            belief.cache["canonical"] = cached
        return cached  # type: ignore[return-value]

    def tie_signature(self, model: PlanningModel, belief: Belief) -> Callable[[str], str] | None:
        """At a canonical belief with equal probabilities inside a class of interchangeable
        values, actions that swap such values (ConfirmItem(coffee) and ConfirmItem(coke) at
        a uniform belief) have the same value: a function naming each action's orbit, or
        None when the belief has no such ties."""
        if not self.active:
            return None
        groups: dict[str, int] = {}
        for b, (block, classes) in enumerate(zip(belief.blocks, self.classes, strict=True)):
            if not classes:
                continue
            variable = model.hidden[model.blocks[b].variables[0]]
            for members in classes:
                values = block[list(members)]
                start = 0
                for i in range(1, len(members) + 1):
                    if i == len(members) or abs(values[i] - values[start]) > 1e-12:
                        if i - start > 1:
                            gid = len(set(groups.values()))
                            for j in range(start, i):
                                name = variable.values[members[j]]
                                if name in groups:
                                    return None  # a name in two groups: no renaming is safe
                                groups[name] = gid
                        start = i
        if not groups:
            return None
        word = re.compile(r"(?<![A-Za-z0-9'])(" + "|".join(re.escape(n) for n in sorted(groups, key=len, reverse=True))
                          + r")(?![A-Za-z0-9'])")

        def signature(name: str) -> str:
            seen: dict[str, str] = {}

            def rename(match: re.Match[str]) -> str:
                value = match.group(0)
                if value not in seen:
                    gid = groups[value]
                    seen[value] = f"\x00{gid}.{sum(1 for v in seen if groups[v] == gid)}"
                return seen[value]

            return word.sub(rename, name)

        return signature

    def canonical_belief(self, belief: Belief) -> tuple[Belief, tuple[IntArray | None, ...]]:
        """The belief in canonical form (itself when nothing moves) and the permutations."""
        blocks, perms = self.form(belief)
        if all(p is None for p in perms):
            return belief, perms
        result = Belief(belief.x, blocks)
        result.cache["canonical"] = (blocks, tuple(None for _ in blocks))
        return result, perms

    def unpermute(self, vector: FloatArray, perms: Sequence[IntArray | None], shape: Sequence[int]) -> FloatArray:
        """The vector α over the original frame whose value at a belief equals the value of
        `vector` at its canonical form: ``α[..., perm[i], ...] = vector[..., i, ...]``."""
        if all(p is None for p in perms):
            return vector
        tensor = vector.reshape(tuple(shape))
        for axis, perm in enumerate(perms):
            if perm is not None:
                tensor = np.take(tensor, np.argsort(perm), axis=axis)
        return np.ascontiguousarray(tensor).reshape(-1)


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


# ---------------------------------------------------------------------------------------
# Initial bounds
# ---------------------------------------------------------------------------------------


@dataclass
class InitialBounds:
    lower: dict[int, list[tuple[Vector, int]]]
    corners: dict[int, Vector]
    fib: dict[int, FloatArray]
    floor: float
    ceiling: float
    seconds: float


def _expected_next(model: PlanningModel, step: Step, values: dict[int, FloatArray], outside: float) -> FloatArray:
    """Σ_{x', y'} P(x', y' | x, y, a) values[x'](y') over y (observations summed out);
    observed values without values count as `outside`."""
    plain = plain_successor(step)
    if plain is not None:
        found = values.get(plain)
        return np.full(model.n_hidden, outside) if found is None else found
    total = np.zeros(model.n_hidden)
    for i, successor in enumerate(step.successors):
        value = values.get(successor.x)
        total += backproject(model, step, i, np.full(model.n_hidden, outside) if value is None else value, None)
    return total


def initial_bounds(model: PlanningModel, xs: Sequence[int], *, deadline: float,
                   tolerance: float = 1e-6, log: Callable[[str], None] | None = None) -> InitialBounds:
    """Blind-policy lower bounds, MDP and fast-informed upper bounds on the observed values
    `xs` (closed under the dynamics), each iteration stopped at convergence or `deadline`."""
    started = time.perf_counter()
    gamma = model.discount
    low, high = model.reward_bounds()
    floor, ceiling = low / (1 - gamma), high / (1 - gamma)
    inside = set(xs)
    classes = model.action_classes
    steps = {(k, x): model.step(klass.representative, x) for k, klass in enumerate(classes) for x in xs}
    rewards = {(k, x): model.class_rewards(k, x) for k in range(len(classes)) for x in xs}

    # blind policies: every member of a class repeats its action (monotone from the floor)
    blind = {(k, x): np.full(rewards[k, x].shape, floor) for k in range(len(classes)) for x in xs}
    for _ in range(10_000):
        change = 0.0
        for k in range(len(classes)):
            for x in xs:
                step = steps[k, x]
                plain = plain_successor(step)
                if plain is not None:
                    target = blind.get((k, plain))
                    nxt = target if target is not None else np.full_like(blind[k, x], floor)
                    new = np.maximum(blind[k, x], rewards[k, x] + gamma * nxt)
                    change = max(change, float(np.max(new - blind[k, x])))
                    blind[k, x] = new
                    continue
                nxt = np.zeros_like(blind[k, x])
                for i, successor in enumerate(step.successors):
                    if successor.x in inside:
                        nxt += backproject(model, step, i, blind[k, successor.x], None)
                    else:  # beyond the observed values computed: the least discounted reward
                        nxt += backproject(model, step, i, np.full(model.n_hidden, floor), None)[None, :]
                new = np.maximum(blind[k, x], rewards[k, x] + gamma * nxt)
                change = max(change, float(np.max(np.abs(new - blind[k, x]))))
                blind[k, x] = new
        if change <= tolerance * max(1.0, abs(floor)) or time.perf_counter() > deadline:
            break
    lower: dict[int, list[tuple[Vector, int]]] = {x: [] for x in xs}
    for k, klass in enumerate(classes):
        for x in xs:
            for row, a in zip(blind[k, x], klass.members, strict=True):
                lower[x].append((row, a))
    for x in xs:
        lower[x] = _prune_pointwise(lower[x])

    # the fully observable MDP, from above (from the symbolic value where that is cheaper)
    start = symbolic_start(model, xs, ceiling, deadline=deadline, tolerance=tolerance, log=log)
    _, continuation = mdp_upper(model, xs, steps, rewards, ceiling, deadline=deadline, tolerance=tolerance,
                                start=start)
    # the fast informed bound, from the MDP's Q-values (a smaller upper bound)
    q = {(k, x): rewards[k, x] + gamma * continuation[k, x][None, :] for k in range(len(classes)) for x in xs}
    for _ in range(10_000):
        if time.perf_counter() > deadline:
            break
        change = 0.0
        vmax = {x: np.max(np.concatenate([q[k, x] for k in range(len(classes))]), axis=0) for x in xs}
        stacked = {x: np.concatenate([q[k, x] for k in range(len(classes))]) for x in xs}
        for k in range(len(classes)):
            for x in xs:
                cont = _informed_continuation(model, steps[k, x], vmax, stacked, ceiling)
                new = np.minimum(q[k, x], rewards[k, x] + gamma * cont[None, :])
                change = max(change, float(np.max(q[k, x] - new)))
                q[k, x] = new
        if change <= tolerance * max(1.0, abs(ceiling)):
            break
    corners = {x: np.max(np.concatenate([q[k, x] for k in range(len(classes))]), axis=0) for x in xs}
    fib = {x: _prune_pointwise_matrix(np.concatenate([q[k, x] for k in range(len(classes))])) for x in xs}
    seconds = time.perf_counter() - started
    if log is not None:
        log(f"initial bounds in {seconds:.2f} s")
    return InitialBounds(lower, corners, fib, floor, ceiling, seconds)


def mdp_upper(model: PlanningModel, xs: Sequence[int], steps: Mapping[tuple[int, int], Step],
              rewards: Mapping[tuple[int, int], FloatArray], ceiling: float, *, deadline: float,
              tolerance: float = 1e-6, start: Mapping[int, Vector] | None = None,
              ) -> tuple[dict[int, Vector], dict[tuple[int, int], FloatArray]]:
    """Value iteration on the fully observable MDP over (x in `xs`, y), from above: from the
    ceiling, or from `start` (upper bounds of V*_MDP, such as the symbolic value).  Returns
    the values per x and the expected next values per (action class, x) of the last sweep."""
    gamma = model.discount
    classes = model.action_classes
    value = {x: np.full(model.n_hidden, ceiling) if start is None or x not in start else np.minimum(start[x], ceiling)
             for x in xs}
    continuation: dict[tuple[int, int], FloatArray] = {}
    for _ in range(100_000):
        change = 0.0
        for x in xs:
            best = np.full(model.n_hidden, -np.inf)
            for k in range(len(classes)):
                cont = _expected_next(model, steps[k, x], value, ceiling)
                continuation[k, x] = cont
                best = np.maximum(best, rewards[k, x].max(axis=0) + gamma * cont)
            new = np.minimum(value[x], best)
            change = max(change, float(np.max(value[x] - new)))
            value[x] = new
        if change <= tolerance * max(1.0, abs(ceiling)) or time.perf_counter() > deadline:
            break
    return value, continuation


SYMBOLIC_FROM = 1 << 20
"""Fully observable states (observed values times hidden states) from which the MDP bound
starts from the symbolic value iterator's (:mod:`pbcp_dd.solve.mdp`) instead of the ceiling.
Below it the flat sweeps are faster: 0.55 s against 3.6 s on the 10x10x10 busy dialog
(2000 states), 2.3 s against minutes on RockSample_7_8 (12,800) and 0.75 s against minutes
on the network of ``tests/solve/large_models.py`` (24 x 3777), whose value diagrams grow to
10^4 nodes and more."""

SYMBOLIC_SHARE = 0.25
"""The share of the time left before the deadline the symbolic iterator may use; the flat
sweeps go on from wherever it stopped (every iterate is an upper bound)."""


def symbolic_start(model: PlanningModel, xs: Sequence[int], ceiling: float, *, deadline: float,
                   tolerance: float = 1e-6, log: Callable[[str], None] | None = None) -> dict[int, Vector] | None:
    """Upper bounds of V*_MDP at every (x in `xs`, y) from value iteration on ADDs over all
    state variables (none for flat models or small state spaces): certified, since every
    iterate of the symbolic iterator is, so the flat iteration may start from it."""
    factored = model.factored
    if factored is None or len(xs) * model.n_hidden < SYMBOLIC_FROM:
        return None
    from .mdp import evaluate, symbolic_mdp_value

    # a grid of width w leaves the fixed point at most w / (1 − γ) above V*: as fine as the flat rule
    now = time.perf_counter()
    result = symbolic_mdp_value(factored, tolerance=tolerance * (1.0 - model.discount),
                                deadline=now + SYMBOLIC_SHARE * max(0.0, deadline - now))
    hidden = model.hidden_state_values()
    start: dict[int, Vector] = {}
    for x in xs:
        values: dict[str, IntArray] = dict(hidden)
        for variable, k in zip(model.observed, model.observed_values(x), strict=True):
            values[variable.name] = np.full(model.n_hidden, k, dtype=np.int64)
        start[x] = np.minimum(evaluate(result, values), ceiling)
    if log is not None:
        log(f"symbolic MDP value: {result.iterations} iterations, residual {result.residual:.3g}, "
            f"{result.nodes} nodes, {result.seconds:.2f} s")
    return start


def _informed_continuation(model: PlanningModel, step: Step, vmax: dict[int, FloatArray],
                           stacked: dict[int, FloatArray], outside: float) -> FloatArray:
    """Σ_{x', o} max_{a'} Σ_{y'} P(x', y', o | x, y, a) Q(x', y', a') over y.

    Where each hidden state has one successor the maximum moves inside the sum (the
    bound is then the MDP's); observations made of several factors whose combinations
    are many are summed out (the MDP's bound, still an upper bound)."""
    plain = plain_successor(step)
    if plain is not None:
        found = vmax.get(plain)
        return np.full(model.n_hidden, outside) if found is None else found
    total = np.zeros(model.n_hidden)
    deterministic = step.deterministic
    for i, successor in enumerate(step.successors):
        if successor.x not in vmax:
            total += backproject(model, step, i, np.full(model.n_hidden, outside), None)
            continue
        if deterministic:
            total += backproject(model, step, i, vmax[successor.x], None)
            continue
        combos = 1
        for factor in successor.observation:
            combos *= len(factor.codes)
        q = stacked[successor.x]
        if combos > 64 or q.shape[0] * model.n_hidden * combos > 5e7:
            total += backproject(model, step, i, vmax[successor.x], None)
            continue
        for columns in itertools.product(*(range(len(f.codes)) for f in successor.observation)):
            total += backproject(model, step, i, q, columns).max(axis=0)
    return total


def _prune_pointwise(vectors: list[tuple[Vector, int]]) -> list[tuple[Vector, int]]:
    """Drop vectors that another vector dominates everywhere (keeps the first of equals)."""
    if len(vectors) <= 1 or len(vectors) > 300:
        return vectors
    matrix = np.stack([v for v, _ in vectors])
    keep = _undominated(matrix)
    return [vectors[i] for i in keep]


def _prune_pointwise_matrix(matrix: FloatArray) -> FloatArray:
    if len(matrix) <= 1 or len(matrix) > 300:
        return matrix
    return matrix[_undominated(matrix)]


def _undominated(matrix: FloatArray) -> list[int]:
    keep: list[int] = []
    for i in range(len(matrix)):
        geq = np.all(matrix >= matrix[i], axis=1)
        gt = np.any(matrix > matrix[i], axis=1)
        geq[i] = False
        dominated = geq & (gt | (np.arange(len(matrix)) < i))
        if not dominated.any():
            keep.append(i)
    return keep
