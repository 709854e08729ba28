"""An exact reference solver for tiny flat POMDPs (a test helper, not part of the package).

Finite-horizon value iteration over alpha vectors: V_0 = 0, V_{n+1} = H V_n, each backup
computed by the linear support method (Cheng 1988).  The backup of V at one belief b is
cheap: for every action a and observation o the projection of V that is best at b,

    β_b = R_a + Σ_o argmax_{α ∈ V} γ T_a diag(O_a(·, o)) α  (the best action a at b),

and (H V)(b) = β_b · b.  The exact H V is the maximum of the finitely many such vectors.
Starting from the vectors at a few beliefs, the set U is grown: for a vector β of H V the
function β·b − U(b) is concave and piecewise linear, so its maximum over the simplex lies
at a vertex of the pieces of U (the vertices of {(b, v) : b in the simplex, v >= α·b for
α in U}, computed with Qhull); so is the maximum of (H V − U)(b) = max_β (β·b − U(b)).
Each round backs up at those vertices and adds every vector that gains more than ε; when
none does, sup_b (H V − U)(b) <= ε, certified at the vertices, and U <= H V (its vectors
belong to H V).

With e_n = γ e_{n-1} + ε_n (ε_n the certified loss of backup n) the computed V_n satisfies
``computed <= exact <= computed + e_n``.  By monotonicity of H and H(V + c) = H(V) + γc,
``V_H + γ^H Rmin/(1−γ) <= V* <= V_H + γ^H Rmax/(1−γ)``, so with the horizon H chosen such
that γ^H (Rmax − Rmin)/(1 − γ) <= tolerance / 2 and ε = (1 − γ) tolerance / 2,
:func:`solve_exactly` returns an interval around V*(b0) of width at most `tolerance`.

The only numbers trusted from elsewhere are Qhull's vertices (double precision); the
gains are evaluated here, at the vertices, against the vectors themselves.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
from scipy.spatial import HalfspaceIntersection, QhullError

from pbcp_dd.model.flat import FlatPomdp

FloatArray = npt.NDArray[np.float64]

ROUNDING = 1e-12
"""Relative slack for floating-point rounding, times the largest |value| (Rmax / (1 − γ)),
added to both ends of every interval: the bounds are exact in real arithmetic only."""


def _rounding(tables: Tables) -> float:
    return ROUNDING * max(1.0, float(np.max(np.abs(tables.reward))) / (1.0 - tables.discount))


class TooComplex(Exception):
    """The value function needs more vectors than the caller allowed."""


@dataclass(frozen=True)
class ReferenceValue:
    """V*(b) lies in [lower, upper] for the belief b it was computed at."""

    lower: float
    upper: float
    horizon: int
    vectors: FloatArray
    """The alpha vectors of the computed V_H, shape (k, |S|) (none for the belief graph)."""
    pruning_loss: float
    """e_H: how far the computed V_H may lie below the exact one (for the belief graph:
    what merging nearby beliefs may cost)."""
    tail: tuple[float, float] = (0.0, 0.0)
    """γ^H Rmin/(1−γ) and γ^H Rmax/(1−γ): V* − V_H lies between them."""

    @property
    def width(self) -> float:
        return self.upper - self.lower

    def bounds_at(self, belief: FloatArray) -> tuple[float, float]:
        """The interval around V*(b) at another belief (value iteration only)."""
        if len(self.vectors) == 0:
            raise ValueError("the belief graph bounds V* only at its root")
        value = float(np.max(self.vectors @ belief))
        return value + self.tail[0], value + self.pruning_loss + self.tail[1]


@dataclass(frozen=True)
class Tables:
    """Dense tables: ``trans[a, s, s2]``, ``obs[a, s2, o]``, ``reward[a, s]`` (expected)."""

    trans: FloatArray
    obs: FloatArray
    reward: FloatArray
    discount: float

    @staticmethod
    def of(model: FlatPomdp) -> Tables:
        return Tables(model.trans_a_s_s2.to_dense(), model.obs_a_s2_o.to_dense(), model.expected_reward_a_s(),
                      model.discount)

    def projections(self, vectors: FloatArray) -> FloatArray:
        """``g[a, o, k, s] = γ Σ_s2 T(s, a, s2) O(s2, a, o) α_k(s2)``."""
        return self.discount * np.einsum("ast,ato,kt->aoks", self.trans, self.obs, vectors, optimize=True)


def horizon_for(discount: float, reward_span: float, tolerance: float) -> int:
    """The least H >= 1 with γ^H · span / (1 − γ) <= tolerance."""
    if reward_span <= 0 or discount == 0.0:
        return 1
    tail = reward_span / (1.0 - discount)
    return max(1, math.ceil(math.log(tolerance / tail) / math.log(discount)))


def solve_exactly(model: FlatPomdp | Tables, belief: FloatArray | None = None, *,
                  tolerance: float = 1e-6, horizon: int | None = None, max_vectors: int = 10_000) -> ReferenceValue:
    """An interval of width at most `tolerance` around V*(belief) (b0 by default).

    With `horizon` given, the interval is around the `horizon`-step value instead (no tail).
    Raises :class:`TooComplex` when a V_n needs more than `max_vectors` vectors."""
    tables = model if isinstance(model, Tables) else Tables.of(model)
    if belief is None:
        assert isinstance(model, FlatPomdp)
        belief = np.asarray(model.initial, dtype=np.float64)
    gamma = tables.discount
    r_min, r_max = float(tables.reward.min()), float(tables.reward.max())
    steps = horizon_for(gamma, r_max - r_min, tolerance / 2) if horizon is None else horizon
    epsilon = (1.0 - gamma) * tolerance / 2
    vectors = np.zeros((1, tables.trans.shape[1]))
    error = 0.0
    probes = np.zeros((0, tables.trans.shape[1]))
    for _ in range(steps):
        vectors, loss, probes = backup(tables, vectors, epsilon, probes, max_vectors)
        error = gamma * error + loss
    tail = 0.0 if horizon is not None else gamma ** steps / (1.0 - gamma)
    rounding = _rounding(tables)
    result = ReferenceValue(0.0, 0.0, steps, vectors, error + rounding, (tail * r_min - rounding, tail * r_max))
    lower, upper = result.bounds_at(belief)
    return ReferenceValue(lower, upper, steps, vectors, error, result.tail)


def point_backup(tables: Tables, projections: FloatArray, beliefs: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(H V)(b) and the backup vector β_b for each belief (rows of `beliefs`)."""
    batch = max(1, (1 << 24) // projections[..., 0].size)
    if len(beliefs) > batch:
        parts = [point_backup(tables, projections, beliefs[i:i + batch]) for i in range(0, len(beliefs), batch)]
        return np.concatenate([v for v, _ in parts]), np.concatenate([b for _, b in parts])
    values = np.einsum("aoks,ms->aokm", projections, beliefs, optimize=True)
    best = np.argmax(values, axis=2)  # (a, o, m)
    n_a, n_o = best.shape[:2]
    chosen = projections[np.arange(n_a)[:, None, None], np.arange(n_o)[None, :, None], best]  # (a, o, m, s)
    vectors = tables.reward[:, None, :] + chosen.sum(axis=1)  # (a, m, s)
    q = np.einsum("ams,ms->am", vectors, beliefs)
    action = np.argmax(q, axis=0)
    m = np.arange(len(beliefs))
    return q[action, m], vectors[action, m]


def backup(tables: Tables, vectors: FloatArray, epsilon: float, probes: FloatArray,
           max_vectors: int = 10_000) -> tuple[FloatArray, float, FloatArray]:
    """H V within `epsilon` (certified), the loss, and the vertices of its pieces (the
    probes of the next backup)."""
    n = tables.trans.shape[1]
    projections = tables.projections(vectors)
    start = np.vstack([np.eye(n), np.full((1, n), 1.0 / n)])
    _, found = point_backup(tables, projections, start)
    kept = np.unique(found, axis=0)
    for _ in range(10_000):
        points = vertices(kept)
        values, candidates = point_backup(tables, projections, points)
        gains = values - np.max(points @ kept.T, axis=1)
        loss = max(0.0, float(gains.max()))
        if loss <= epsilon:
            return kept, loss, points
        kept = np.unique(np.vstack([kept, candidates[gains > epsilon]]), axis=0)
        if len(kept) > max_vectors:
            raise TooComplex(f"more than {max_vectors} vectors")
    raise AssertionError("the linear support method did not converge")


def vertices(vectors: FloatArray) -> FloatArray:
    """The vertices of the pieces of b -> max_k α_k·b on the simplex, as beliefs (with the
    simplex's corners; a superset is harmless)."""
    n = vectors.shape[1]
    corners = np.eye(n)
    if n == 1 or len(vectors) == 1:
        return corners
    if n == 2:
        return _vertices_2(vectors)
    # coordinates z = (b_1 .. b_{n-1}, v / scale), b_n = 1 - Σ b_i
    scale = float(np.max(np.abs(vectors))) + 1.0
    w = vectors / scale
    slopes = w[:, :-1] - w[:, -1:]
    rows = [np.hstack([slopes, -np.ones((len(w), 1)), w[:, -1:]])]  # α·b - v <= 0
    rows.append(np.hstack([-np.eye(n - 1), np.zeros((n - 1, 1)), np.zeros((n - 1, 1))]))  # -b_i <= 0
    rows.append(np.hstack([np.ones((1, n - 1)), np.zeros((1, 1)), -np.ones((1, 1))]))  # Σ b_i - 1 <= 0
    cap = float(np.max(w)) + 1.0
    rows.append(np.hstack([np.zeros((1, n - 1)), np.ones((1, 1)), -np.full((1, 1), cap)]))  # v - cap <= 0
    halfspaces = np.vstack(rows)
    centre = np.full(n, 1.0 / n)
    inside = np.r_[centre[:-1], 0.5 * (float(np.max(w @ centre)) + cap)]
    try:
        points = HalfspaceIntersection(halfspaces, inside).intersections
    except QhullError:
        points = HalfspaceIntersection(halfspaces, inside, qhull_options="QJ").intersections
    beliefs = np.hstack([points[:, :-1], 1.0 - points[:, :-1].sum(axis=1, keepdims=True)])
    beliefs = np.clip(beliefs, 0.0, None)
    beliefs /= beliefs.sum(axis=1, keepdims=True)
    return np.vstack([corners, beliefs])


def _vertices_2(vectors: FloatArray) -> FloatArray:
    """Two states: the corners and the breakpoints of the upper envelope of the lines
    v(p) = α0 + p (α1 − α0) on [0, 1] (the convex hull trick)."""
    slopes = vectors[:, 1] - vectors[:, 0]
    order = np.lexsort((vectors[:, 0], slopes))
    hull: list[int] = []

    def crossing(i: int, j: int) -> float:
        # where line j (the larger slope) overtakes line i
        return float((vectors[i, 0] - vectors[j, 0]) / (slopes[j] - slopes[i]))

    for j in order.tolist():
        if hull and slopes[j] == slopes[hull[-1]]:
            hull.pop()  # parallel: the later one (lexsort) is the higher one
        while hull:
            start = crossing(hull[-1], j)
            if start <= 0.0 or (len(hull) >= 2 and start <= crossing(hull[-2], hull[-1])):
                hull.pop()  # the last line is the best nowhere (at most at one point)
                continue
            break
        if not hull or crossing(hull[-1], j) < 1.0:
            hull.append(j)
    p = np.array([0.0, *(crossing(i, j) for i, j in itertools.pairwise(hull)), 1.0])
    return np.stack([1.0 - p, p], axis=1)


def tree_value(tables: Tables, belief: FloatArray, horizon: int) -> float:
    """The optimal `horizon`-step value at `belief` by full expectimax over the belief tree
    (every action, every observation): an independent check of the backups."""
    if horizon == 0:
        return 0.0
    best = -math.inf
    for a in range(tables.trans.shape[0]):
        value = float(tables.reward[a] @ belief)
        predicted = belief @ tables.trans[a]
        for o in range(tables.obs.shape[2]):
            joint = predicted * tables.obs[a, :, o]
            p = float(joint.sum())
            if p > 0:
                value += tables.discount * p * tree_value(tables, joint / p, horizon - 1)
        best = max(best, value)
    return best


# ---------------------------------------------------------------------------------------
# Models whose reachable beliefs are few: value iteration on the belief graph
# ---------------------------------------------------------------------------------------


def blind_lower(tables: Tables) -> FloatArray:
    """The value of each blind policy (one action forever), shape (|A|, |S|): exact,
    ``α_a = (I − γ T_a)^{-1} R_a``, so max_a α_a·b <= V*(b)."""
    n = tables.trans.shape[1]
    return np.stack([np.linalg.solve(np.eye(n) - tables.discount * tables.trans[a], tables.reward[a])
                     for a in range(tables.trans.shape[0])])


def informed_upper(tables: Tables, iterations: int = 5000) -> FloatArray:
    """The fast informed bound (Hauskrecht 2000) as Q-vectors, shape (|A|, |S|), iterated
    down from Rmax/(1−γ): ``Q(s, a) = R(s, a) + γ Σ_o max_a' Σ_s' T(s, a, s') O(s', a, o)
    Q(s', a')``.  The iteration is monotone and starts above V*, so every iterate bounds
    V* from above (max_a Q_a·b >= V*(b))."""
    gamma = tables.discount
    q = np.full(tables.reward.shape, float(tables.reward.max()) / (1.0 - gamma))
    # m[a, o, s, s2] = T(s, a, s2) O(s2, a, o)
    m = np.einsum("ast,ato->aost", tables.trans, tables.obs)
    for _ in range(iterations):
        inner = np.einsum("aost,bt->aosb", m, q)  # (a, o, s, a')
        new = np.minimum(q, tables.reward + gamma * inner.max(axis=3).sum(axis=1))
        if np.max(q - new) <= 1e-13 * max(1.0, float(np.max(np.abs(q)))):
            return new
        q = new
    return q


def belief_graph_value(model: FlatPomdp | Tables, belief: FloatArray | None = None, *, depth: int = 40,
                       max_beliefs: int = 300_000) -> ReferenceValue:
    """V*(belief) bounded on the graph of the beliefs reachable within `depth` steps.

    Equal beliefs (to 13 digits) are one node, so a model whose beliefs recur (the tiger
    after opening a door, any belief that an action leaves as it is) gives a small graph
    with cycles.  Beliefs at the frontier get the blind policies' value from below and
    the fast informed bound from above; value iteration on the graph from those bounds
    stays a bound at every iterate (H is monotone and V* is its fixed point).  The merging
    of nearby beliefs is paid for: |V*(b) − V*(b')| <= max|α| · ||b − b'||_1 for the vectors
    of V*, whose entries lie in [Rmin, Rmax] / (1 − γ), and the error of a node spreads at
    most by 1 / (1 − γ)."""
    tables = model if isinstance(model, Tables) else Tables.of(model)
    if belief is None:
        assert isinstance(model, FlatPomdp)
        belief = np.asarray(model.initial, dtype=np.float64)
    gamma = tables.discount
    n_a, n_s, _ = tables.obs.shape
    nodes: list[FloatArray] = [np.asarray(belief, dtype=np.float64)]
    index: dict[bytes, int] = {np.round(nodes[0], 13).tobytes(): 0}
    worst_merge = 0.0
    rows: list[list[int]] = [[] for _ in range(n_a)]
    cols: list[list[int]] = [[] for _ in range(n_a)]
    probs: list[list[float]] = [[] for _ in range(n_a)]
    expanded: list[int] = []
    frontier = np.array([0])
    for _ in range(depth):
        if len(frontier) == 0:
            break
        expanded.extend(frontier.tolist())
        beliefs = np.stack([nodes[i] for i in frontier])
        fresh: list[int] = []
        for a in range(n_a):
            joint = (beliefs @ tables.trans[a])[:, None, :] * tables.obs[a].T[None, :, :]  # (m, o, s)
            p = joint.sum(axis=2)
            where = np.argwhere(p > 0)
            children = joint[where[:, 0], where[:, 1]] / p[where[:, 0], where[:, 1]][:, None]
            keys = np.round(children, 13)
            for (m, _o), child, key in zip(where.tolist(), children, keys, strict=True):
                k = key.tobytes()
                found = index.get(k)
                if found is None:
                    if len(nodes) >= max_beliefs:
                        raise AssertionError(f"more than {max_beliefs} beliefs within depth {depth}")
                    found = index[k] = len(nodes)
                    nodes.append(child)
                    fresh.append(found)
                else:
                    worst_merge = max(worst_merge, float(np.abs(nodes[found] - child).sum()))
                rows[a].append(int(frontier[m]))
                cols[a].append(found)
                probs[a].append(float(p[m, _o]))
        frontier = np.array(fresh, dtype=np.int64)
    count = len(nodes)
    beliefs = np.stack(nodes)
    inner = np.zeros(count, dtype=bool)
    inner[expanded] = True
    matrices = [sp.csr_matrix((probs[a], (rows[a], cols[a])), shape=(count, count)) for a in range(n_a)]
    rewards = beliefs @ tables.reward.T  # (nodes, a)
    lower = np.max(beliefs @ blind_lower(tables).T, axis=1)
    upper = np.max(beliefs @ informed_upper(tables).T, axis=1)
    for _ in range(1_000_000):
        lo = np.max(np.stack([rewards[:, a] + gamma * (matrices[a] @ lower) for a in range(n_a)]), axis=0)
        hi = np.max(np.stack([rewards[:, a] + gamma * (matrices[a] @ upper) for a in range(n_a)]), axis=0)
        lo = np.where(inner, np.maximum(lo, lower), lower)
        hi = np.where(inner, np.minimum(hi, upper), upper)
        change = max(float(np.max(lo - lower)), float(np.max(upper - hi)))
        lower, upper = lo, hi
        if change <= 1e-13 * max(1.0, float(np.max(np.abs(upper)))):
            break
    scale = max(abs(float(tables.reward.min())), abs(float(tables.reward.max()))) / (1 - gamma)
    slack = scale * worst_merge / (1 - gamma) + _rounding(tables)
    return ReferenceValue(float(lower[0]) - slack, float(upper[0]) + slack, depth, np.zeros((0, n_s)), slack)
