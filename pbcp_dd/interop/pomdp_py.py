"""pomdp-py problems from pbcp-dd models: ``problem(model)`` gives a ``pomdp_py.POMDP``.

The agent gets transition, observation, reward and policy (uniformly random rollouts)
models and an initial belief (a ``Histogram`` of b0, or ``Particles`` drawn from it for
POMCP); the environment gets a true start state drawn from b0.  A flat model samples
rows of T and O; a factored one samples each variable from its CPT row, given its parents,
so nothing is flattened.  The reward is R(s, a, s'), the sum of the reward terms.

Randomness comes from one ``random.Random(seed)`` per problem (pomdp-py's planners draw from
Python's global ``random`` too: seed that as well for a reproducible run).  pomdp-py is
imported here only (the ``interop`` extra); without it, :func:`problem` raises a
:class:`~pbcp_dd.errors.UsageError` that says what to install.
"""

from __future__ import annotations

import bisect
import contextlib
import io
import itertools
import random
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..errors import UsageError
from ..model.factored import FactoredPomdp, Table, check_factored
from ..model.flat import FlatPomdp, render_assignment

Values = tuple[int, ...]
HISTOGRAM_LIMIT = 1 << 20
"""Largest factored state space whose b0 is listed as a Histogram."""


def _pomdp_py() -> Any:
    try:
        import pomdp_py
    except ImportError:
        raise UsageError("pomdp-py is not installed", notes=[
            "install the interop extra: python3 -m pip install '.[interop]' (or: pip install pomdp-py)"]) from None
    return pomdp_py


def _cumulative(row: Any) -> tuple[list[float], list[int], float]:
    """A row as cumulative sums over its support (for sampling by bisection)."""
    support = [int(i) for i in np.nonzero(row)[0]]
    cumulative = list(itertools.accumulate(float(row[i]) for i in support))
    return cumulative, support, cumulative[-1]


class Dynamics:
    """T, O, R and b0 of a model on value tuples (a flat model's states are 1-tuples)."""

    actions: tuple[str, ...]
    discount: float

    def __init__(self, model: FlatPomdp | FactoredPomdp, rng: random.Random) -> None:
        self.model = model
        self.rng = rng
        self.memo: dict[tuple[Any, ...], Any] = {}
        self.actions = model.actions
        self.discount = model.discount
        if isinstance(model, FactoredPomdp):
            check_factored(model)
            self.position = {v.name: i for i, v in enumerate(model.state_variables)}
            by_child = {t.child: t for t in model.transitions}
            self.transition_tables = [by_child[v.name] for v in model.state_variables]
            by_obs = {t.child: t for t in model.observations}
            self.observation_tables = [by_obs[v.name] for v in model.observation_variables]
            by_init = {t.child: t for t in model.initial}
            self.initial_tables = [by_init[v.name] for v in model.state_variables]
            self.initial_order = _initial_order(model)
        else:
            self.trans = [model.trans_a_s_s2.matrix(a) for a in range(len(model.actions))]
            self.obs = [model.obs_a_s2_o.matrix(a) for a in range(len(model.actions))]
            self.rew = [model.reward_a_s_s2.matrix(a) for a in range(len(model.actions))]

    # --- factored rows ---

    def _row(self, table: Table, a: int, s: Values | None, s2: Values | None) -> tuple[tuple[int, ...], Any]:
        index = table.index(a, s, s2, self.position)
        return index, table.values[index]

    # --- the interface ---

    def _draw(self, rows: list[tuple[list[float], list[int], float]]) -> Values:
        random_ = self.rng.random
        out = []
        for cumulative, support, total in rows:
            k = bisect.bisect_right(cumulative, random_() * total)
            out.append(support[k if k < len(support) else -1])
        return tuple(out)

    def sample_next(self, s: Values, a: int) -> Values:
        key = ("T", a, s)
        rows = self.memo.get(key)
        if rows is None:
            if isinstance(self.model, FactoredPomdp):
                rows = [_cumulative(self._row(t, a, s, None)[1]) for t in self.transition_tables]
            else:
                rows = [_cumulative(self.trans[a][s[0]])]
            self.memo[key] = rows
        return self._draw(rows)

    def sample_observation(self, s2: Values, a: int) -> Values:
        key = ("O", a, s2)
        rows = self.memo.get(key)
        if rows is None:
            if isinstance(self.model, FactoredPomdp):
                rows = [_cumulative(self._row(t, a, None, s2)[1]) for t in self.observation_tables]
            else:
                rows = [_cumulative(self.obs[a][s2[0]])]
            self.memo[key] = rows
        return self._draw(rows)

    def transition_probability(self, s2: Values, s: Values, a: int) -> float:
        if isinstance(self.model, FactoredPomdp):
            p = 1.0
            for table, v in zip(self.transition_tables, s2, strict=True):
                p *= float(self._row(table, a, s, None)[1][v])
            return p
        return float(self.trans[a][s[0], s2[0]])

    def observation_probability(self, o: Values, s2: Values, a: int) -> float:
        if isinstance(self.model, FactoredPomdp):
            p = 1.0
            for table, v in zip(self.observation_tables, o, strict=True):
                p *= float(self._row(table, a, None, s2)[1][v])
            return p
        return float(self.obs[a][s2[0], o[0]])

    def reward(self, s: Values, a: int, s2: Values) -> float:
        key = ("R", a, s, s2)
        value = self.memo.get(key)
        if value is None:
            if isinstance(self.model, FactoredPomdp):
                value = sum(float(self._row(t, a, s, s2)[1]) for t in self.model.rewards)
            else:
                value = float(self.rew[a][s[0], s2[0]])
            self.memo[key] = value
        return value

    def sample_initial(self) -> Values:
        if isinstance(self.model, FactoredPomdp):
            values = [0] * len(self.initial_tables)
            for k in self.initial_order:
                _, row = self._row(self.initial_tables[k], 0, tuple(values), None)
                values[k] = self._draw([_cumulative(row)])[0]
            return tuple(values)
        return self._draw([_cumulative(self.model.initial)])

    def initial(self) -> list[tuple[Values, float]]:
        """b0 as (state, probability) pairs with probability > 0."""
        if isinstance(self.model, FactoredPomdp):
            out = []
            for s in itertools.product(*(range(v.size) for v in self.model.state_variables)):
                p = 1.0
                for k, table in enumerate(self.initial_tables):
                    p *= float(self._row(table, 0, s, None)[1][s[k]])
                    if not p:
                        break
                if p:
                    out.append((tuple(s), p))
            return out
        return [((int(s),), float(p)) for s, p in enumerate(self.model.initial) if p > 0]

    def states(self) -> list[Values]:
        if isinstance(self.model, FactoredPomdp):
            return [tuple(s) for s in itertools.product(*(range(v.size) for v in self.model.state_variables))]
        return [(s,) for s in range(len(self.model.states))]

    def observations(self) -> list[Values]:
        if isinstance(self.model, FactoredPomdp):
            return [tuple(o) for o in itertools.product(*(range(v.size) for v in self.model.observation_variables))]
        return [(o,) for o in range(len(self.model.observations))]

    def state_label(self, s: Values) -> str:
        if isinstance(self.model, FactoredPomdp):
            return ", ".join(f"{v.name}={v.values[i]}" for v, i in zip(self.model.state_variables, s, strict=True))
        return render_assignment(self.model.states[s[0]])

    def observation_label(self, o: Values) -> str:
        if isinstance(self.model, FactoredPomdp):
            return ", ".join(f"{v.name}={v.values[i]}" for v, i in zip(self.model.observation_variables, o, strict=True))
        return render_assignment(self.model.observations[o[0]])


def _initial_order(model: FactoredPomdp) -> list[int]:
    """The state variables in an order where each initial table's parents come first."""
    position = {v.name: i for i, v in enumerate(model.state_variables)}
    by_child = {t.child: t for t in model.initial}
    order: list[int] = []
    placed: set[int] = set()
    while len(order) < len(model.state_variables):
        progress = False
        for v in model.state_variables:
            k = position[v.name]
            if k in placed:
                continue
            if all(position[p.variable] in placed for p in by_child[v.name].parents):
                order.append(k)
                placed.add(k)
                progress = True
        if not progress:
            raise UsageError("the initial tables of the model read each other in a cycle")
    return order


def _interned(make: Callable[[Values, Callable[[Values], str]], Any],
              label: Callable[[Values], str]) -> Callable[[Values], Any]:
    """One object per value tuple (states and observations are compared often, built once)."""
    made: dict[Values, Any] = {}

    def get(values: Values) -> Any:
        found = made.get(values)
        if found is None:
            found = made[values] = make(values, label)
        return found

    return get


def problem(model: FlatPomdp | FactoredPomdp, *, seed: int = 0, particles: int | None = None,
            name: str = "pbcp-dd") -> Any:
    """A ``pomdp_py.POMDP`` of `model`: the agent's belief is b0 as a ``Histogram``, or as
    ``Particles`` (`particles` draws, what POMCP needs); the environment's state is drawn from b0."""
    pp: Any = _pomdp_py()
    rng = random.Random(seed)
    dynamics = Dynamics(model, rng)
    classes = _classes(pp)
    actions = [classes.Action(a, text) for a, text in enumerate(dynamics.actions)]

    state = _interned(classes.State, dynamics.state_label)
    observation = _interned(classes.Observation, dynamics.observation_label)

    class TransitionModel(pp.TransitionModel):
        def probability(self, next_state: Any, state_: Any, action: Any) -> float:
            return dynamics.transition_probability(next_state.values, state_.values, action.index)

        def sample(self, state_: Any, action: Any) -> Any:
            return state(dynamics.sample_next(state_.values, action.index))

        def get_all_states(self) -> list[Any]:
            return [state(s) for s in dynamics.states()]

    class ObservationModel(pp.ObservationModel):
        def probability(self, observation_: Any, next_state: Any, action: Any) -> float:
            return dynamics.observation_probability(observation_.values, next_state.values, action.index)

        def sample(self, next_state: Any, action: Any) -> Any:
            return observation(dynamics.sample_observation(next_state.values, action.index))

        def get_all_observations(self) -> list[Any]:
            return [observation(o) for o in dynamics.observations()]

    class RewardModel(pp.RewardModel):
        def sample(self, state_: Any, action: Any, next_state: Any) -> float:
            return dynamics.reward(state_.values, action.index, next_state.values)

    class PolicyModel(pp.RolloutPolicy):
        """Uniformly random actions (POMCP's rollouts), from the problem's generator."""

        def sample(self, state_: Any) -> Any:
            return actions[rng.randrange(len(actions))]

        def rollout(self, state_: Any, history: Any = None) -> Any:
            return actions[rng.randrange(len(actions))]

        def get_all_actions(self, state: Any = None, history: Any = None) -> list[Any]:
            return actions

    if particles is None:
        if isinstance(model, FactoredPomdp) and model.state_space_size > HISTOGRAM_LIMIT:
            raise UsageError(f"b0 as a Histogram would list {model.state_space_size:,} states",
                             notes=["give particles=N for a belief of N states drawn from b0 (what POMCP needs)"])
        belief = pp.Histogram({state(s): p for s, p in dynamics.initial()})
    else:
        if particles < 1:
            raise UsageError(f"particles must be at least 1, not {particles}")
        belief = pp.Particles([state(dynamics.sample_initial()) for _ in range(particles)])
    agent = pp.Agent(belief, PolicyModel(), TransitionModel(), ObservationModel(), RewardModel())
    environment = pp.Environment(state(dynamics.sample_initial()), TransitionModel(), RewardModel())
    return pp.POMDP(agent, environment, name=name)


class _Classes:
    State: Any
    Action: Any
    Observation: Any


_CLASSES: _Classes | None = None


class _Immutable:
    """What states, actions and observations share: they are immutable (pomdp-py copies
    particles, a copy is the object itself) and hashed and compared by `_key`, within
    their class."""

    _key: object

    def __hash__(self) -> int:
        return hash(self._key)

    def __copy__(self) -> _Immutable:
        return self

    def __deepcopy__(self, memo: dict[int, object]) -> _Immutable:
        return self

    def __eq__(self, other: object) -> bool:
        return isinstance(other, type(self)) and self._key == other._key


def _classes(pp: Any) -> _Classes:
    """State, Action and Observation classes (built once: pomdp_py's bases are only known here)."""
    global _CLASSES
    if _CLASSES is not None:
        return _CLASSES

    class State(_Immutable, pp.State):
        """A state: the value index of each state variable (a flat model's state index)."""

        def __init__(self, values: Values, label: Callable[[Values], str]) -> None:
            self.values = values
            self._key = values
            self._label = label

        def __repr__(self) -> str:
            return f"State({self._label(self.values)})"

    class Action(_Immutable, pp.Action):
        """An action of A, by its index and name."""

        def __init__(self, index: int, name: str) -> None:
            self.index = index
            self.name = name
            self._key = index

        def __repr__(self) -> str:
            return f"Action({self.name})"

    class Observation(_Immutable, pp.Observation):
        """An observation: the value index of each observation variable."""

        def __init__(self, values: Values, label: Callable[[Values], str]) -> None:
            self.values = values
            self._key = values
            self._label = label

        def __repr__(self) -> str:
            return f"Observation({self._label(self.values)})"

    classes = _Classes()
    classes.State, classes.Action, classes.Observation = State, Action, Observation
    _CLASSES = classes
    return classes


def run(pomdp: Any, planner: Any, *, steps: int) -> list[float]:
    """Plan and act `steps` times; the rewards received (pomdp-py's loop: plan, execute,
    observe, update the history and the planner; a Histogram belief is updated exactly)."""
    pp = _pomdp_py()
    agent, env = pomdp.agent, pomdp.env
    rewards = []
    for _ in range(steps):
        action = planner.plan(agent)
        rewards.append(float(env.state_transition(action, execute=True)))
        observation = agent.observation_model.sample(env.state, action)
        agent.update_history(action, observation)
        with contextlib.redirect_stdout(io.StringIO()):  # POMCP prints each particle reinvigoration
            planner.update(agent, action, observation)
        if isinstance(agent.cur_belief, pp.Histogram):
            agent.set_belief(pp.update_histogram_belief(
                agent.cur_belief, action, observation, agent.observation_model, agent.transition_model))
    return rewards


__all__: Sequence[str] = ("Dynamics", "problem", "run")
