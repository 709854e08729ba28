"""The initial bounds, and the fully observable MDP's value as an upper bound.

The blind policies (each action forever) give the lower bound; value iteration on the
fully observable MDP and then the fast informed bound (Hauskrecht 2000) the upper one.
Both iterations start on the safe side (the least and the largest possible discounted
reward) and are monotone, so they may stop at any time and remain bounds.  Large factored
models start the MDP iteration from the symbolic value (:func:`symbolic_start`).

Where the observed values are closed under the dynamics, each sweep also applies
MacQueen's bounds: for an operator T that is monotone and shifts with constants
(T(v + c) = Tv + γc: the MDP's, the fast informed bound's and a fixed policy's),
``Tv + γ/(1 − γ) min(Tv − v) <= fixed point <= Tv + γ/(1 − γ) max(Tv − v)``.  At a
discount near 1 the iterates fall (or rise) almost evenly, by δ a sweep, and the shift
takes the γ/(1 − γ) δ that thousands of sweeps would: slotted Aloha (γ = 0.999) gets its
fast informed bound in a second instead of not at all.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse import linalg as splinalg

from ...model.access import FloatArray, IntArray, PlanningModel, Step
from .lower import Vector
from .projection import backproject, plain_successor


@dataclass
class InitialBounds:
    lower: dict[int, list[tuple[Vector, int]]]
    lower_deps: dict[int, list[tuple[tuple[int, int | None], ...]]]
    """Per vector of `lower`: the vectors of the next observed values its policy continues
    with, as (x', position in lower[x']), or (x', None) for the floor (see
    :class:`~.lower.AlphaSet`)."""
    corners: dict[int, Vector]
    fib: dict[int, FloatArray]
    worst: dict[int, Vector]
    """Per observed value, lower bounds of the value of the worst policy of the fully
    observable MDP at each hidden state: no plan's value lies below them (see
    :class:`~.upper.UpperBound`)."""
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


def _closed(steps: Mapping[tuple[int, int], Step], inside: set[int]) -> bool:
    """Whether every successor of every step stays among the observed values computed (then
    the operators shift with constants and MacQueen's bounds apply)."""
    for step in steps.values():
        plain = plain_successor(step)
        if plain is not None:
            if plain not in inside:
                return False
        elif any(successor.x not in inside for successor in step.successors):
            return False
    return True


EXACT_LIMIT = 1500
"""Fully observable states (observed values times hidden states) up to which the blind
values and the MDP bound come from linear systems (policy evaluation, policy iteration)
rather than sweeps alone: a sweep gains a factor γ, so a discount of 0.999 needs thousands,
and MacQueen's shift does not help where some states have converged and others not (a
machine that stays broken unless fixed)."""


def _class_matrix(model: PlanningModel, xs: Sequence[int], steps: Mapping[tuple[int, int], Step],
                  k: int) -> tuple[sparse.csr_matrix, FloatArray]:
    """P(x', y' | x, y) of action class k over the fully observable states of `xs` (row
    (x, y), column (x', y'), in the order of `xs`), and per row the probability of leaving
    `xs`."""
    n_hidden = model.n_hidden
    index = {x: i for i, x in enumerate(xs)}
    rows: list[IntArray] = []
    cols: list[IntArray] = []
    vals: list[FloatArray] = []
    leaving = np.zeros(len(xs) * n_hidden)
    identity = np.eye(n_hidden)
    for x in xs:
        step = steps[k, x]
        base = index[x] * n_hidden
        for i, successor in enumerate(step.successors):
            g = backproject(model, step, i, identity, None)  # g[y', y] = P(x', y' | x, y)
            if successor.x not in index:
                leaving[base:base + n_hidden] += g.sum(axis=0)
                continue
            nxt, now = np.nonzero(g)
            rows.append(base + now)
            cols.append(index[successor.x] * n_hidden + nxt)
            vals.append(g[nxt, now])
    n = len(xs) * n_hidden
    if not rows:
        return sparse.csr_matrix((n, n)), leaving
    matrix = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    return matrix, leaving


def _exact_blind(model: PlanningModel, xs: Sequence[int], rewards: Mapping[tuple[int, int], FloatArray],
                 matrices: Sequence[tuple[sparse.csr_matrix, FloatArray]], floor: float,
                 ) -> dict[tuple[int, int], FloatArray]:
    """The value of each member repeating its action, from (I − γP) A = R, lowered by the
    residual over 1 − γ so that A <= R + γ P A holds exactly (as the policy certificate
    needs) despite rounding."""
    gamma = model.discount
    n_hidden = model.n_hidden
    blind: dict[tuple[int, int], FloatArray] = {}
    for k, (matrix, leaving) in enumerate(matrices):
        reward = np.concatenate([np.atleast_2d(rewards[k, x]).T for x in xs])  # (x·y, members)
        rhs = reward + gamma * floor * leaving[:, None]
        system = (sparse.identity(matrix.shape[0], format="csc") - gamma * matrix).tocsc()
        values = np.asarray(splinalg.splu(system).solve(rhs))
        backed = rhs + gamma * (matrix @ values)
        excess = max(0.0, float(np.max(values - backed)))
        values = np.maximum(values - excess / (1.0 - gamma), floor)
        for i, x in enumerate(xs):
            block = values[i * n_hidden:(i + 1) * n_hidden].T
            blind[k, x] = block.reshape(np.shape(rewards[k, x]))
    return blind


def _exact_mdp(model: PlanningModel, xs: Sequence[int], rewards: Mapping[tuple[int, int], FloatArray],
               matrices: Sequence[tuple[sparse.csr_matrix, FloatArray]], ceiling: float, deadline: float,
               ) -> dict[int, Vector]:
    """V*_MDP over `xs` by policy iteration, raised by the Bellman residual over 1 − γ: an
    upper bound despite rounding (V* <= V + max(TV − V)⁺ / (1 − γ))."""
    gamma = model.discount
    n_hidden = model.n_hidden
    n = len(xs) * n_hidden
    best_reward = [np.concatenate([np.atleast_2d(rewards[k, x]).max(axis=0) for x in xs]) for k in range(len(matrices))]
    offsets = [gamma * ceiling * leaving for _, leaving in matrices]

    def q_values(v: FloatArray) -> FloatArray:
        return np.stack([best_reward[k] + offsets[k] + gamma * (m @ v) for k, (m, _) in enumerate(matrices)])

    value = np.full(n, ceiling)
    policy = np.full(n, -1)
    for _ in range(100):
        chosen = np.argmax(q_values(value), axis=0)
        if np.array_equal(chosen, policy) or time.perf_counter() > deadline:
            break
        policy = chosen
        transition = sum((sparse.diags((policy == k).astype(np.float64)) @ m for k, (m, _) in enumerate(matrices)),
                         start=sparse.csr_matrix((n, n)))
        rhs = (np.stack(best_reward) + np.stack(offsets))[policy, np.arange(n)]  # (np.choose takes 64 at most)
        system = (sparse.identity(n, format="csc") - gamma * transition).tocsc()
        value = np.asarray(splinalg.splu(system).solve(rhs))
    excess = max(0.0, float(np.max(q_values(value).max(axis=0) - value)))
    value = np.minimum(value + excess / (1.0 - gamma), ceiling)
    return {x: value[i * n_hidden:(i + 1) * n_hidden].copy() for i, x in enumerate(xs)}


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
    closed = _closed(steps, inside)

    # blind policies: every member of a class repeats its action (monotone from the floor)
    exact = gamma > 0.0 and len(xs) * model.n_hidden <= EXACT_LIMIT
    matrices = [_class_matrix(model, xs, steps, k) for k in range(len(classes))] if exact else []
    blind = {(k, x): np.full(rewards[k, x].shape, floor) for k in range(len(classes)) for x in xs}
    if exact:
        blind = _exact_blind(model, xs, rewards, matrices, floor)
    for _ in range(10_000 if not exact else 1):
        change = 0.0
        for k in range(len(classes)):
            backed: dict[int, FloatArray] = {}
            for x in xs:
                step = steps[k, x]
                plain = plain_successor(step)
                if plain is not None:
                    target = blind.get((k, plain))
                    nxt = target if target is not None else np.full_like(blind[k, x], floor)
                else:
                    nxt = np.zeros_like(blind[k, x])
                    for i, successor in enumerate(step.successors):
                        if successor.x in inside:
                            nxt += backproject(model, step, i, blind[k, successor.x], None)
                        else:  # beyond the observed values computed: the least discounted reward
                            nxt += backproject(model, step, i, np.full(model.n_hidden, floor), None)[None, :]
                backed[x] = rewards[k, x] + gamma * nxt
            shift: FloatArray | float = 0.0
            if closed and gamma > 0.0:
                # member m repeats its action, a fixed policy: its value is at least its
                # iterate plus γ/(1 − γ) times its least rise (over every x and y), and the
                # shifted vector still satisfies α <= R + γ P α, as the policy needs
                rise = np.min(np.stack([(backed[x] - blind[k, x]).min(axis=-1) for x in xs]), axis=0)
                shift = np.maximum(gamma / (1.0 - gamma) * rise, 0.0)[..., None]
            for x in xs:
                new = np.maximum(blind[k, x], backed[x] + shift)
                change = max(change, float(np.max(np.abs(backed[x] - blind[k, x]))))
                blind[k, x] = new
        if change <= tolerance * max(1.0, abs(floor)) or time.perf_counter() > deadline:
            break
    # each blind vector continues with the same member's vector at the next observed values;
    # one dropped as dominated is stood in for by a kept vector that dominates it
    entries = {x: [(k, m) for k in range(len(classes)) for m in range(len(classes[k].members))] for x in xs}
    lower: dict[int, list[tuple[Vector, int]]] = {}
    kept_entries: dict[int, list[tuple[int, int]]] = {}  # (class, member) of each vector of lower[x]
    position: dict[tuple[int, int, int], int] = {}  # (x, class, member) -> position in lower[x]
    for x in xs:
        vectors = [(blind[k, x][m], classes[k].members[m]) for k, m in entries[x]]
        kept, stand_in = _prune_pointwise(vectors)
        lower[x] = [vectors[i] for i in kept]
        kept_entries[x] = [entries[x][i] for i in kept]
        where = {i: j for j, i in enumerate(kept)}
        for (k, m), i in zip(entries[x], stand_in, strict=True):
            position[x, k, m] = where[i]

    def continued_with(x: int, k: int, m: int) -> tuple[tuple[int, int | None], ...]:
        step = steps[k, x]
        plain = plain_successor(step)
        nexts = [plain] if plain is not None else sorted({s.x for s in step.successors})
        return tuple((nx, position[nx, k, m] if nx in inside else None) for nx in nexts)

    lower_deps = {x: [continued_with(x, k, m) for k, m in kept_entries[x]] for x in xs}

    # the fully observable MDP, from above (from the symbolic value where that is cheaper)
    if exact:
        start: Mapping[int, Vector] | None = _exact_mdp(model, xs, rewards, matrices, ceiling, deadline)
    else:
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
        informed: dict[tuple[int, int], FloatArray] = {}
        for k in range(len(classes)):
            for x in xs:
                cont = _informed_continuation(model, steps[k, x], vmax, stacked, ceiling)
                informed[k, x] = rewards[k, x] + gamma * cont[None, :]
        # MacQueen, as for the MDP: the informed operator shifts with constants too
        shift = gamma / (1.0 - gamma) * max(float(np.max(informed[key] - q[key])) for key in informed) \
            if closed else 0.0
        for key, value in informed.items():
            change = max(change, float(np.max(q[key] - value)))
            q[key] = np.minimum(q[key], value + min(shift, 0.0))
        if change <= tolerance * max(1.0, abs(ceiling)):
            break
    corners = {x: np.max(np.concatenate([q[k, x] for k in range(len(classes))]), axis=0) for x in xs}
    fib = {x: _prune_pointwise_matrix(np.concatenate([q[k, x] for k in range(len(classes))])) for x in xs}
    # the worst policy's value, from below: the best one's for the negated rewards, from above
    worst = {x: np.full(model.n_hidden, floor) for x in xs}
    if len(xs) * model.n_hidden < SYMBOLIC_FROM:
        negated = {key: -value for key, value in rewards.items()}
        worst_start = _exact_mdp(model, xs, negated, matrices, -floor, deadline) if exact else None
        negated_value, _ = mdp_upper(model, xs, steps, negated, -floor, deadline=deadline, tolerance=tolerance,
                                     start=worst_start)
        worst = {x: np.maximum(-negated_value[x], floor) for x in xs}
    seconds = time.perf_counter() - started
    if log is not None:
        log(f"initial bounds in {seconds:.2f} s")
    return InitialBounds(lower, lower_deps, corners, fib, worst, floor, ceiling, seconds)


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
    closed = gamma > 0.0 and _closed(steps, set(xs))
    for _ in range(100_000):
        change = 0.0
        backed = {}
        for x in xs:
            best = np.full(model.n_hidden, -np.inf)
            for k in range(len(classes)):
                cont = _expected_next(model, steps[k, x], value, ceiling)
                continuation[k, x] = cont
                best = np.maximum(best, rewards[k, x].max(axis=0) + gamma * cont)
            backed[x] = best
        # MacQueen: V*_MDP <= Tv + γ/(1 − γ) max(Tv − v)
        shift = gamma / (1.0 - gamma) * max(float(np.max(backed[x] - value[x])) for x in xs) if closed else 0.0
        for x in xs:
            new = np.minimum(value[x], backed[x] + min(shift, 0.0))
            change = max(change, float(np.max(value[x] - backed[x])))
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
    from ..mdp import evaluate, symbolic_mdp_value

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


def _prune_pointwise(vectors: list[tuple[Vector, int]]) -> tuple[list[int], list[int]]:
    """The vectors no other vector dominates everywhere (the first of equals), and for each
    vector the kept one that stands in for it (itself, or one that dominates it)."""
    if len(vectors) <= 1 or len(vectors) > 300:
        return list(range(len(vectors))), list(range(len(vectors)))
    matrix = np.stack([v for v, _ in vectors])
    keep = _undominated(matrix)
    kept, kept_set = matrix[keep], set(keep)
    stand_in = []
    for i in range(len(vectors)):
        if i in kept_set:
            stand_in.append(i)
            continue
        dominating = np.all(kept >= matrix[i], axis=1)  # some kept vector does (dominance is transitive)
        assert dominating.any()
        stand_in.append(keep[int(np.argmax(dominating))])
    return keep, stand_in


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
