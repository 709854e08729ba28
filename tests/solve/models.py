"""Models for the solver tests: the bundled encodings (compiled once), hand-made and
generated POMDPs (the rooms of the dialog as dense tables, the coin game), the map between
a planning model's (x, y) and the flat states of the flattened factored model, and
`worst_shortfall`, the check that a policy earns what its vectors promise."""

from __future__ import annotations

import functools
import itertools
from collections import deque
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path

import numpy as np
from hypothesis import strategies as st

from pbcp_dd.compile import compile_factored, compile_flat
from pbcp_dd.frontend import load_program
from pbcp_dd.model.access import PlanningModel, planning_model
from pbcp_dd.model.factored import ACTION_PARENT, FactoredPomdp, Parent, Table, Variable, flatten
from pbcp_dd.model.flat import FlatPomdp
from pbcp_dd.model.sparse import SparseTensor3
from pbcp_dd.solve import Belief
from pbcp_dd.solve.belief import initial_beliefs, successors
from tests.conftest import ELABORATIONS, ENCODINGS
from tests.solve.reference import ReferenceValue, Tables, solve_exactly

DIALOG_DIR = ENCODINGS / "dialog"
TIGER_PBCP = ENCODINGS / "tiger" / "tiger.pbcp"
TIGER_LPMLN = ENCODINGS / "tiger" / "tiger.lpmln"
TWO_TIGERS_PBCP = ENCODINGS / "two_tigers" / "two_tigers.pbcp"
DIALOG_PBCP = DIALOG_DIR / "dialog.pbcp"
BUSY = (DIALOG_PBCP, ELABORATIONS["busy"])

TIGER_SARSOP = (19.3711, 19.3721)
"""SARSOP's bounds on the classic tiger at precision 1e-3 (discount 0.95), from DESIGN.md."""


@functools.cache
def _factored(files: tuple[str, ...], discount: float, constants: tuple[tuple[str, str], ...]) -> FactoredPomdp:
    return compile_factored(load_program(list(files), dict(constants)), discount)


@functools.cache
def _flat(files: tuple[str, ...], discount: float, constants: tuple[tuple[str, str], ...]) -> FlatPomdp:
    return compile_flat(load_program(list(files), dict(constants)), discount)


def factored(*files: Path, discount: float = 0.95, **constants: str) -> FactoredPomdp:
    """The factored model of an encoding (compiled once per test session)."""
    return _factored(tuple(str(f) for f in files), discount, tuple(sorted(constants.items())))


def flat(*files: Path, discount: float = 0.95, **constants: str) -> FlatPomdp:
    """The flat model of an encoding (compiled once per test session)."""
    return _flat(tuple(str(f) for f in files), discount, tuple(sorted(constants.items())))


def flat_pomdp(trans: object, obs: object, reward_a_s: object, initial: object, discount: float) -> FlatPomdp:
    """A flat POMDP from dense tables: ``trans[a][s][s2]``, ``obs[a][s2][o]``, expected
    rewards ``reward_a_s[a][s]`` (stored as R(s, a, s2) = R(s, a) on every successor)."""
    t = np.asarray(trans, dtype=np.float64)
    o = np.asarray(obs, dtype=np.float64)
    r = np.asarray(reward_a_s, dtype=np.float64)
    n_a, n_s, _ = t.shape
    n_o = o.shape[2]
    reward = np.where(t > 0, r[:, :, None], 0.0)
    return FlatPomdp(
        discount=discount,
        states=tuple((("S", f"s{i}"),) for i in range(n_s)),
        actions=tuple(f"a{i}" for i in range(n_a)),
        observations=tuple((("O", f"o{i}"),) for i in range(n_o)),
        initial=np.asarray(initial, dtype=np.float64),
        trans_a_s_s2=SparseTensor3.from_dense(t),
        obs_a_s2_o=SparseTensor3.from_dense(o),
        reward_a_s_s2=SparseTensor3.from_dense(reward),
    )


def rooms(n: int, *, accuracy: float = 0.8, odds: float = 8.0, discount: float = 0.9,
          confirm_accuracy: dict[int, float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The dialog's room part as dense tables: n rooms and `done`; `which` (cost 4) hears
    the right room with odds `odds` : 1, `confirm i` (cost 2) is answered right with
    `accuracy`, `deliver i` earns 20 or costs 30 and ends the dialog."""
    n_s, done = n + 1, n
    actions = 1 + 2 * n
    n_o = n + 3  # heard i, yes, no, none
    trans = np.zeros((actions, n_s, n_s))
    obs = np.zeros((actions, n_s, n_o))
    reward = np.zeros((actions, n_s))
    for a in range(actions):
        trans[a] = np.eye(n_s)
    for a in range(1 + n, actions):
        trans[a, :, :] = 0.0
        trans[a, :, done] = 1.0
    for s in range(n):
        obs[0, s, :n] = 1.0 / (odds + n - 1)
        obs[0, s, s] = odds / (odds + n - 1)
        for i in range(n):
            acc = (confirm_accuracy or {}).get(i, accuracy)
            right = acc if s == i else 1 - acc
            obs[1 + i, s, n], obs[1 + i, s, n + 1] = right, 1 - right
            reward[1 + n + i, s] = 20.0 if s == i else -30.0
    obs[:, done, :] = 0.0
    obs[:, done, n + 2] = 1.0
    obs[1 + n:, :, :] = 0.0
    obs[1 + n:, :, n + 2] = 1.0
    reward[0, :n] = -4.0
    reward[1:1 + n, :n] = -2.0
    initial = np.array([1.0 / n] * n + [0.0])
    return trans, obs, reward, initial


def shuffled(tables, seed: int):
    """The same model with its states, actions and observations numbered at random."""
    trans, obs, reward, initial = tables
    rng = np.random.default_rng(seed)
    ps, pa, po = (rng.permutation(k) for k in (trans.shape[1], trans.shape[0], obs.shape[2]))
    return (trans[np.ix_(pa, ps, ps)], obs[np.ix_(pa, ps, po)], reward[np.ix_(pa, ps)], initial[ps]), ps


def model_of(tables, discount: float = 0.9) -> FlatPomdp:
    return flat_pomdp(*tables, discount)


def worst_shortfall(solution, *, beliefs: int = 400, weight: float = 1e-4) -> float:
    """The largest value(b) - Q(b, policy action) (one step on the policy's own values) over
    the beliefs the policy reaches from b0 (breadth first, probability above `weight`)."""
    model, policy = solution.model, solution.policy
    worst = -np.inf
    queue = deque((b, p) for p, b in initial_beliefs(model))
    seen: set[bytes] = set()
    while queue and len(seen) < beliefs:
        belief, mass = queue.popleft()
        if belief.key in seen:
            continue
        seen.add(belief.key)
        action = policy.action(belief)
        outcomes = successors(model, belief, action)
        reward = float(model.step(action, belief.x).reward @ belief.joint())
        q = reward + model.discount * sum(o.probability * policy.value(o.belief) for o in outcomes)
        worst = max(worst, policy.value(belief) - q)
        queue.extend((o.belief, mass * o.probability) for o in outcomes if mass * o.probability > weight)
    return worst


def coin(discount: float = 0.95):
    """A coin, fair or biased (90% heads), equally likely; `flip` shows a face (cost 0.1),
    the bets pay 1 when right and cost 2 when wrong, and draw a new coin.  A bet at the
    belief after heads leads back to b0: trials go round b0 -> flip -> b_h -> bet -> b0, and
    the bounds of that cycle rest on the other outcome b_t, which they must visit.  Found
    by a probe: the bounds froze at [-1.54, 7.06] (SARSOP: [1.1468, 1.1547] in 0.04 s)."""
    states = ["fh", "ft", "bh", "bt"]
    flip = [[0.5, 0.5, 0, 0], [0.5, 0.5, 0, 0], [0, 0, 0.9, 0.1], [0, 0, 0.9, 0.1]]
    bet = [[0.5, 0, 0.5, 0], [0, 0.5, 0, 0.5], [0.5, 0, 0.5, 0], [0, 0.5, 0, 0.5]]
    face = [[1, 0], [0, 1], [1, 0], [0, 1]]
    assert len(states) == 4
    return flat_pomdp([flip, bet, bet], [face] * 3,
                      [[-0.1] * 4, [1, 1, -2, -2], [-2, -2, 1, 1]], [0.5, 0, 0.5, 0], discount)


def observation_map(obs: np.ndarray, states: np.ndarray, actions: np.ndarray) -> np.ndarray | None:
    """Some τ with obs[actions[a], states[s], τ[o]] = obs[a, s, o] for all a, s, o."""
    n_o = obs.shape[2]
    image = obs[np.ix_(actions, states)]  # image[a, s, o'] = obs[π(a), f(s), o']
    tau = np.full(n_o, -1)
    taken: set[int] = set()
    for o in range(n_o):
        for candidate in range(n_o):
            if candidate not in taken and np.allclose(image[:, :, candidate], obs[:, :, o], atol=1e-12, rtol=0):
                tau[o] = candidate
                taken.add(candidate)
                break
        else:
            return None
    return tau


def assert_symmetries_hold(model: FlatPomdp, rng: np.random.Generator, draws: int = 20,
                           planning: PlanningModel | None = None) -> None:
    """Random reorderings inside the reported classes, with the reported action maps, are
    automorphisms of every table (checked densely, independently of the detection).  A
    factored model of one state variable is checked on its flattening, with its own
    `planning` model."""
    planning = planning or planning_model(model)
    (classes,) = planning.symmetries()
    trans = model.trans_a_s_s2.to_dense()
    obs = model.obs_a_s2_o.to_dense()
    reward = model.expected_reward_a_s()
    n_s = trans.shape[1]
    for _ in range(draws):
        perm = np.arange(n_s)
        for members in classes:
            index = np.array(members)
            perm[index] = index[rng.permutation(len(index))]
        actions = planning.action_permutation((perm,))
        # canonical state i is actual state perm[i]; canonical action a is actual actions[a]
        assert np.allclose(trans[np.ix_(actions, perm, perm)], trans, atol=1e-12, rtol=0)
        assert np.allclose(reward[np.ix_(actions, perm)], reward, atol=1e-12, rtol=0)
        assert np.allclose(model.initial[perm], model.initial, atol=1e-12, rtol=0)
        assert observation_map(obs, perm, actions) is not None


def variable(name: str, size: int, *, observable: bool = False, values: Sequence[str] | None = None) -> Variable:
    names = tuple(values) if values is not None else tuple(f"{name.lower()}{k}" for k in range(size))
    return Variable(name, names, (name,), tuple((v,) for v in names), fully_observable=observable)


def two_questions(*, joint_question: bool, correlated_start: bool = False, third: bool = False) -> FactoredPomdp:
    """Hidden A (2 values) and B (3), never changing, and with `third` a C correlated with A
    through the start (then the blocks are {A, C} and {B}, not in declaration order);
    questions about A and about B (cost 1), with `joint_question` also whether A equals B,
    whose answer depends on both; bets on A = a0 (+3 / -3) and on B = b0 (+2 / -2)."""
    names = ["AskA", "AskB", *(["AskSame"] if joint_question else []), "BetA", "BetB"]
    n = len(names)
    variables = [variable("A", 2), variable("B", 3), *([variable("C", 2)] if third else [])]
    answer = variable("Answer", 3, values=["yes", "no", "na"])
    table = np.zeros((n, 2, 3, 3))
    table[:, :, :, 2] = 1.0  # bets: no answer
    for i in range(2):
        for j in range(3):
            table[0, i, j] = [0.8, 0.2, 0] if i == 0 else [0.2, 0.8, 0]  # AskA: is A a0?
            table[1, i, j] = [0.7, 0.3, 0] if j == 0 else [0.1, 0.9, 0]  # AskB: is B b0?
            if joint_question:
                table[2, i, j] = [0.9, 0.1, 0] if i == j else [0.3, 0.7, 0]
    observations = [Table((ACTION_PARENT, Parent.next("A"), Parent.next("B")), table, "Answer")]
    transitions = [Table((Parent.state(v.name),), np.eye(v.size), v.name) for v in variables]
    reward = np.zeros((n, 2, 3))
    reward[: n - 2] = -1.0
    reward[n - 2] = [[3.0] * 3, [-3.0] * 3]
    reward[n - 1] = [[2.0, -2.0, -2.0]] * 2
    rewards = [Table((ACTION_PARENT, Parent.state("A"), Parent.state("B")), reward)]
    initial = [Table((), [0.6, 0.4], "A"),
               Table((Parent.state("A"),), [[0.5, 0.3, 0.2], [0.1, 0.1, 0.8]], "B") if correlated_start
               else Table((), [0.2, 0.3, 0.5], "B")]
    observation_variables = [answer]
    if third:
        initial.append(Table((Parent.state("A"),), [[0.9, 0.1], [0.25, 0.75]], "C"))
        observations.append(Table((ACTION_PARENT, Parent.next("C")), np.tile([[0.6, 0.4], [0.4, 0.6]], (n, 1, 1)),
                                  "Noise"))
        observation_variables.append(variable("Noise", 2))
    return FactoredPomdp(0.9, tuple(names), tuple(variables), tuple(observation_variables), tuple(initial),
                         tuple(transitions), tuple(observations), tuple(rewards))


def tiny_momdp() -> FactoredPomdp:
    """A hidden Coin (heads, tails) and a fully observable Done: Peek (cost 1) shows the coin
    right with 3/4, Call(heads) and Call(tails) pay 10 when right and -10 when wrong and
    set Done, after which nothing pays."""
    coin = variable("Coin", 2, values=["heads", "tails"])
    done = variable("Done", 2, observable=True, values=["f", "t"])
    seen = variable("Seen", 3, values=["heads", "tails", "na"])
    actions = ("Peek", "Call(heads)", "Call(tails)")
    done_next = np.zeros((3, 2, 2))
    done_next[0] = np.eye(2)
    done_next[1:, :, 1] = 1.0
    observation = np.zeros((3, 2, 2, 3))
    observation[:, :, :, 2] = 1.0
    observation[0, :, 0] = [[0.75, 0.25, 0], [0.25, 0.75, 0]]
    reward = np.zeros((3, 2, 2))
    reward[0, :, 0] = -1
    reward[1, 0, 0], reward[1, 1, 0], reward[2, 0, 0], reward[2, 1, 0] = 10, -10, -10, 10
    return FactoredPomdp(
        0.9, actions, (coin, done), (seen,),
        (Table((), [0.5, 0.5], "Coin"), Table((), [1.0, 0.0], "Done")),
        (Table((Parent.state("Coin"),), np.eye(2), "Coin"), Table((ACTION_PARENT, Parent.state("Done")), done_next, "Done")),
        (Table((ACTION_PARENT, Parent.next("Coin"), Parent.next("Done")), observation, "Seen"),),
        (Table((ACTION_PARENT, Parent.state("Coin"), Parent.state("Done")), reward),))


# ---------------------------------------------------------------------------------------
# The flat view of a factored model
# ---------------------------------------------------------------------------------------


class FlatView:
    """`flatten(model)` beside `planning_model(model)`, with the map between their states.

    The flat states are every combination of the state variables' values in declaration
    order (the last varying fastest); the planning model indexes the observed variables by
    x and the hidden ones by y in block order.  Its joint observation index is the flat
    one (mixed radix over the observation variables in order)."""

    def __init__(self, model: FactoredPomdp | FlatPomdp, planning: PlanningModel | None = None) -> None:
        self.planning = planning or planning_model(model)
        if isinstance(model, FlatPomdp):
            self.flat = model
            self.index = np.arange(len(model.states)).reshape(1, -1)
        else:
            self.flat = flatten(model)
            sizes = [v.size for v in model.state_variables]
            position = {v.name: i for i, v in enumerate(model.state_variables)}
            p = self.planning
            self.index = np.zeros((p.n_observed, p.n_hidden), dtype=np.int64)
            for x in range(p.n_observed):
                for y in range(p.n_hidden):
                    values = [0] * len(sizes)
                    for v, k in zip(p.observed, p.observed_values(x), strict=True):
                        values[position[v.name]] = k
                    for v, k in zip(p.hidden, p.hidden_values(y), strict=True):
                        values[position[v.name]] = k
                    self.index[x, y] = int(np.ravel_multi_index(values, sizes))
        self.x_of = np.zeros(len(self.flat.states), dtype=np.int64)
        for x in range(self.index.shape[0]):
            self.x_of[self.index[x]] = x
        self.trans = self.flat.trans_a_s_s2.to_dense()
        self.obs = self.flat.obs_a_s2_o.to_dense()

    def flat_belief(self, belief: Belief) -> np.ndarray:
        """The belief as a distribution over the flat states."""
        vector = np.zeros(len(self.flat.states))
        vector[self.index[belief.x]] = belief.joint()
        return vector

    def bayes(self, vector: np.ndarray, action: int) -> dict[tuple[int, int], tuple[float, np.ndarray]]:
        """Flat Bayes: for each (x', o) of positive probability, P(x', o | b, a) and the
        posterior over the flat states."""
        predicted = vector @ self.trans[action]
        result = {}
        for o in range(self.obs.shape[2]):
            joint = predicted * self.obs[action, :, o]
            for x in np.unique(self.x_of[joint > 0]):
                part = np.where(self.x_of == x, joint, 0.0)
                p = float(part.sum())
                if p > 0:
                    result[int(x), o] = (p, part / p)
        return result

    def momdp_tables(self) -> Tables:
        """The flat tables with the observed part of the next state added to the observation
        (what the agent of the MOMDP sees): ``o' = x' · |O| + o``."""
        n_a, n_s, n_o = self.obs.shape
        n_x = self.index.shape[0]
        obs = np.zeros((n_a, n_s, n_x * n_o))
        for s2 in range(n_s):
            obs[:, s2, self.x_of[s2] * n_o:(self.x_of[s2] + 1) * n_o] = self.obs[:, s2, :]
        return Tables(self.trans, obs, self.flat.expected_reward_a_s(), self.flat.discount)

    def reference(self, tolerance: float = 1e-6, max_vectors: int = 10_000) -> ReferenceValue:
        """V*(b0) of the planning model (the observed start known, as in SARSOP's MOMDP):
        the probability-weighted intervals of the start values."""
        from pbcp_dd.solve import initial_beliefs

        tables = self.momdp_tables()
        lower = upper = 0.0
        result = None
        for p, belief in initial_beliefs(self.planning):
            result = solve_exactly(tables, self.flat_belief(belief), tolerance=tolerance, max_vectors=max_vectors)
            lower += p * result.lower
            upper += p * result.upper
        assert result is not None
        return ReferenceValue(lower, upper, result.horizon, result.vectors, result.pruning_loss, result.tail)


# ---------------------------------------------------------------------------------------
# Generated models
# ---------------------------------------------------------------------------------------


def _row(draw: st.DrawFn, size: int, *, low: int, high: int = 3) -> list[float]:
    """A distribution with weights in low..high (low 0: some zeros; low 1: every value possible)."""
    weights = [draw(st.integers(low, high)) for _ in range(size)]
    if not any(weights):
        weights[draw(st.integers(0, size - 1))] = 1
    total = sum(weights)
    return [float(Fraction(w, total)) for w in weights]


def _rows(draw: st.DrawFn, shape: Sequence[int], size: int, *, low: int, high: int = 3) -> np.ndarray:
    count = int(np.prod(shape, dtype=np.int64)) if shape else 1
    return np.array([_row(draw, size, low=low, high=high) for _ in range(count)]).reshape((*shape, size))


_REWARDS = st.integers(-4, 4)
"""Rewards in units of (1 − γ) / 2: the values lie in [-2, 2] whatever the discount, so
a precision of 1e-3 means the same at every discount."""
_DISCOUNTS = st.integers(50, 95).map(lambda k: k / 100)


def _discount(draw: st.DrawFn, states: int) -> float:
    """0.5-0.95 up to three states, 0.5-0.8 beyond: with four or five states and a discount
    near 0.95 the upper bound of a point-based solver (SARSOP's too) may take minutes to come
    within 1e-3, and exact value iteration needs hundreds of vectors."""
    return draw(_DISCOUNTS if states <= 3 else st.integers(50, 80).map(lambda k: k / 100))


@st.composite
def flat_pomdps(draw: st.DrawFn) -> FlatPomdp:
    """2-5 states, 2-3 actions, 2-3 observations; transitions with zeros, observations
    noisy (every observation possible), rewards in units of (1 − γ) / 2 from -4 to 4."""
    n_s, n_a, n_o = draw(st.integers(2, 5)), draw(st.integers(2, 3)), draw(st.integers(2, 3))
    trans = _rows(draw, (n_a, n_s), n_s, low=0)
    obs = _rows(draw, (n_a, n_s), n_o, low=1)
    discount = _discount(draw, n_s)
    reward = np.array([[draw(_REWARDS) for _ in range(n_s)] for _ in range(n_a)]) * (1 - discount) / 2
    return flat_pomdp(trans, obs, reward, _row(draw, n_s, low=0), discount)


@st.composite
def factored_pomdps(draw: st.DrawFn) -> FactoredPomdp:
    """2-3 state variables of 2-3 values (at most 6 states, or three Boolean ones), one of
    them fully observable sometimes; 2-3 actions; CPTs over random parents (a hidden
    variable may depend on others, correlating them; the observations on one or several
    next values); reward terms over the action and current or next values."""
    n_vars = draw(st.integers(2, 3))
    sizes = [2, 2, 2] if n_vars == 3 else draw(st.sampled_from([[2, 2], [2, 3], [3, 2]]))
    observable = draw(st.sampled_from([None, None, *range(n_vars)]))
    names = ["A", "B", "C"][:n_vars]
    variables = tuple(variable(n, k, observable=i == observable) for i, (n, k) in enumerate(zip(names, sizes, strict=True)))
    n_a = draw(st.integers(2, 3))
    actions = tuple(f"act{k}" for k in range(n_a))
    discount = _discount(draw, int(np.prod(sizes)))
    size_of = {v.name: v.size for v in variables}

    def rarely() -> bool:
        return draw(st.integers(0, 3)) == 0

    transitions = []
    for v in variables:
        # the variable itself often, another one rarely (which correlates them: one block)
        parents = [ACTION_PARENT] if draw(st.booleans()) else []
        parents += [Parent.state(n) for n in names if (draw(st.booleans()) if n == v.name else rarely())]
        shape = [n_a if p.slice.value == "action" else size_of[p.variable] for p in parents]
        transitions.append(Table(tuple(parents), _rows(draw, shape, v.size, low=0), v.name))
    observation_sizes = draw(st.sampled_from([[2], [3], [2, 2]]))
    observation_variables = tuple(variable(f"O{k}", size) for k, size in enumerate(observation_sizes))
    observations = []
    for o in observation_variables:
        # about one next value, sometimes about two at once
        seen = [draw(st.sampled_from(names))]
        if rarely():
            seen.append(draw(st.sampled_from([n for n in names if n != seen[0]])))
        parents = [ACTION_PARENT, *(Parent.next(n) for n in sorted(seen))]
        shape = [n_a if p.slice.value == "action" else size_of[p.variable] for p in parents]
        observations.append(Table(tuple(parents), _rows(draw, shape, o.size, low=1), o.name))
    rewards = []
    terms = draw(st.integers(1, 2))
    for _ in range(terms):
        parents = [ACTION_PARENT]
        parents += [Parent.state(draw(st.sampled_from(names)))] if draw(st.booleans()) else []
        parents += [Parent.next(draw(st.sampled_from(names)))] if draw(st.booleans()) else []
        shape = [n_a if p.slice.value == "action" else size_of[p.variable] for p in parents]
        units = np.array([draw(_REWARDS) for _ in range(int(np.prod(shape)))]).reshape(shape)
        values = units * (1 - discount) / 2 / terms
        rewards.append(Table(tuple(parents), values))
    initial = []
    for i, v in enumerate(variables):
        earlier = [w.name for w in variables[:i] if w.fully_observable or not v.fully_observable]
        parents = [Parent.state(draw(st.sampled_from(earlier)))] if earlier and rarely() else []
        shape = [size_of[p.variable] for p in parents]
        initial.append(Table(tuple(parents), _rows(draw, shape, v.size, low=0), v.name))
    return FactoredPomdp(discount, actions, variables, observation_variables, tuple(initial),
                         tuple(transitions), tuple(observations), tuple(rewards))


def product_belief(planning: PlanningModel, x: int, blocks: Sequence[Sequence[float]]) -> Belief:
    """A belief from explicit block vectors (frozen, as the updater makes them)."""
    frozen = []
    for block in blocks:
        array = np.array(block, dtype=np.float64)
        array.flags.writeable = False
        frozen.append(array)
    assert len(frozen) == len(planning.blocks)
    return Belief(x, tuple(frozen))


def all_combinations(sizes: Sequence[int]) -> list[tuple[int, ...]]:
    return list(itertools.product(*(range(k) for k in sizes)))
