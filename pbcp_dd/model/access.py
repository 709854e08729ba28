"""The access layer: what solvers, belief updaters and simulators ask of a POMDP.

:func:`planning_model` turns a :class:`~pbcp_dd.model.flat.FlatPomdp` or a
:class:`~pbcp_dd.model.factored.FactoredPomdp` (compiled, or read from a file another tool
wrote) into a :class:`PlanningModel`; consumers never look at tables or parents themselves.

Indices (the axis order is in the names):

``x``
    the *observed* part of the state: a mixed-radix index over the fully observable state
    variables in declaration order, the last varying fastest (SARSOP's ``obsValue``).
    A model without such variables has one observed value, 0.
``y``
    the *hidden* part: a mixed-radix index over the hidden variables in **block order**, so
    that a dense vector over ``y`` reshaped to ``block_shape`` has one axis per belief block.
``o``
    the joint observation: a mixed-radix index over the observation variables.

Belief blocks partition the hidden variables so that the belief stays a product over the
blocks whatever the agent does: the initial belief is a product over them, under every
action each block's next value depends only on the block itself and on observed variables,
and every observation variable and every observed next value depends (under that action)
on at most one block.  :func:`belief_blocks` computes the finest such partition from the
tables, action by action; a model that allows none has one block of all hidden variables.

For an action ``a`` at an observed value ``x``, :meth:`PlanningModel.step` gives a
:class:`Step`: per block a transition matrix (``None`` where nothing changes), the possible
next observed values with their weights, the observation factors per block and the
expected reward R(x, y, a) as a vector over ``y``.  Actions with the same transition and
observation functions (they differ in reward only) form an :class:`ActionClass`: only the
member with the largest expected reward at a belief can be optimal there, so solvers
compute one successor set per class.
"""

from __future__ import annotations

import functools
import itertools
import re
import string
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from ..errors import ModelError
from .factored import ACTION_PARENT, FactoredPomdp, Parent, Slice, Table, Variable
from .flat import Assignment, FlatPomdp

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
Matrix: TypeAlias = Any
"""A ``scipy.sparse.csr_matrix``."""

HIDDEN_LIMIT = 1 << 17
"""Largest hidden space (product of the hidden variables' sizes) with dense vectors over y."""

_ATOL = 1e-12


# ---------------------------------------------------------------------------------------
# Public data
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Block:
    """A belief block: hidden variables (indices into ``PlanningModel.hidden``) whose joint
    belief is kept as one vector of `size` entries (mixed radix, last variable fastest)."""

    variables: tuple[int, ...]
    sizes: tuple[int, ...]

    @property
    def size(self) -> int:
        return int(np.prod(self.sizes, dtype=np.int64))


@dataclass(frozen=True, eq=False)
class ObservationFactor:
    """The part of the observation explained by one block (or by nothing hidden).

    ``likelihood[y_B, k]`` is the probability of the k-th partial observation given the
    block's next value (a single row when `block` is None); ``codes[k]`` is what that partial
    observation adds to the joint observation index.
    """

    block: int | None
    likelihood: FloatArray
    codes: IntArray
    variables: tuple[int, ...] = ()
    """The observation variables (indices) this factor explains."""


@dataclass(frozen=True, eq=False)
class Successor:
    """A next observed value x' of a step.

    Its probability given the hidden state y is ``weight * prod_B state_weights[B][y_B]``
    (`state_weights` lists only the blocks the observed next value depends on).
    """

    x: int
    weight: float
    state_weights: tuple[tuple[int, FloatArray], ...]
    observation: tuple[ObservationFactor, ...]


@dataclass(frozen=True, eq=False)
class Step:
    """Action `action` at observed value `x`."""

    action: int
    x: int
    transitions: tuple[Matrix | None, ...]
    """Per block: ``T[y_B, y2_B]`` as a CSR matrix, or None where the block stays as it is."""
    successors: tuple[Successor, ...]
    reward: FloatArray
    """Expected immediate reward R(x, y, a) over y (dense, only for hidden spaces up to
    :data:`HIDDEN_LIMIT`)."""

    @property
    def deterministic(self) -> bool:
        """Every hidden state has exactly one successor hidden state."""
        return all(t is None or bool(np.all(np.diff(t.indptr) == 1)) for t in self.transitions)


@dataclass(frozen=True)
class ActionClass:
    """Actions with the same transition and observation functions (they differ in reward)."""

    members: tuple[int, ...]

    @property
    def representative(self) -> int:
        return self.members[0]


@dataclass(frozen=True)
class InitialState:
    """One observed start value with its probability and the product belief over the blocks."""

    x: int
    probability: float
    blocks: tuple[FloatArray, ...]


# ---------------------------------------------------------------------------------------
# The model
# ---------------------------------------------------------------------------------------


class PlanningModel:
    """A POMDP as solvers see it (see the module docstring).  Steps are built on demand and
    cached, so models with many observed values cost only what is visited."""

    def __init__(self, source: _Source) -> None:
        self._source = source
        self.discount = source.discount
        self.actions = source.actions
        self.observed = source.observed
        self.hidden = source.hidden
        self.blocks = source.blocks
        self.observation_variables = source.observation_variables
        self.observed_sizes = tuple(v.size for v in self.observed)
        self.n_observed = int(np.prod(self.observed_sizes, dtype=np.int64)) if self.observed else 1
        self.n_hidden = int(np.prod([b.size for b in self.blocks], dtype=np.int64)) if self.blocks else 1
        self.block_shape = tuple(b.size for b in self.blocks)
        self.observation_sizes = tuple(v.size for v in self.observation_variables)
        self.n_observations = int(np.prod(self.observation_sizes, dtype=np.int64)) if self.observation_variables else 1
        self.action_classes = source.action_classes
        self.class_of = {a: c for c, klass in enumerate(self.action_classes) for a in klass.members}
        self.initial = source.initial
        self.restricted = source.restricted
        self._symmetries: tuple[tuple[tuple[int, ...], ...], ...] | None = None
        self._action_perms: dict[tuple[bytes | None, ...], IntArray] = {}
        self._steps: dict[tuple[int, int], Step] = {}
        self._class_rewards: dict[tuple[int, int], FloatArray] = {}
        self._cached = 0
        self.cache_limit = 1 << 25
        """Numbers the step cache may hold before the oldest steps are dropped (256 MiB)."""

    # --- names -------------------------------------------------------------------------

    @property
    def dense(self) -> bool:
        """Whether vectors over the hidden space are small enough to be dense."""
        return self.n_hidden <= HIDDEN_LIMIT

    @property
    def state_space_size(self) -> int:
        return self.n_observed * self.n_hidden

    def observed_values(self, x: int) -> tuple[int, ...]:
        """The value index of each observed variable at observed index `x`."""
        if not self.observed:
            return ()
        return tuple(int(v) for v in np.unravel_index(x, self.observed_sizes))

    def observed_index(self, values: Sequence[int]) -> int:
        if not self.observed:
            return 0
        return int(np.ravel_multi_index(tuple(values), self.observed_sizes))

    def hidden_values(self, y: int) -> tuple[int, ...]:
        """The value index of each hidden variable (in the order of `hidden`) at index `y`."""
        values = [0] * len(self.hidden)
        block_values = np.unravel_index(y, self.block_shape) if self.blocks else ()
        for block, yb in zip(self.blocks, block_values, strict=True):
            for var, v in zip(block.variables, np.unravel_index(int(yb), block.sizes), strict=True):
                values[var] = int(v)
        return tuple(values)

    def hidden_index(self, values: Sequence[int]) -> int:
        block_values = [int(np.ravel_multi_index(tuple(values[v] for v in b.variables), b.sizes)) for b in self.blocks]
        return int(np.ravel_multi_index(tuple(block_values), self.block_shape)) if self.blocks else 0

    def declaration_order(self) -> IntArray:
        """``order[j]`` is the hidden index y of the j-th hidden state in declaration order
        (mixed radix over the hidden variables as the model declares them, the last varying
        fastest): the state order of SARSOP's alpha vectors."""
        declared = self._source.declared_hidden
        sizes = [self.hidden[v].size for v in declared]
        count = int(np.prod(sizes, dtype=np.int64)) if sizes else 1
        digits = np.unravel_index(np.arange(count), sizes) if sizes else ()
        values = [np.zeros(count, dtype=np.int64) for _ in self.hidden]
        for position, v in enumerate(declared):
            values[v] = np.asarray(digits[position], dtype=np.int64)
        order = np.zeros(count, dtype=np.int64)
        for block in self.blocks:
            local = np.zeros(count, dtype=np.int64)
            for v in block.variables:
                local = local * self.hidden[v].size + values[v]
            order = order * block.size + local
        return order

    def observation_values(self, o: int) -> tuple[int, ...]:
        if not self.observation_variables:
            return ()
        return tuple(int(v) for v in np.unravel_index(o, self.observation_sizes))

    def state_name(self, x: int, y: int) -> str:
        """``Var=value, ...`` in the model's vocabulary."""
        parts = [f"{v.name}={v.values[i]}" for v, i in zip(self.observed, self.observed_values(x), strict=True)]
        parts += [f"{v.name}={v.values[i]}" for v, i in zip(self.hidden, self.hidden_values(y), strict=True)]
        return ", ".join(parts)

    def observed_name(self, x: int) -> str:
        return ", ".join(f"{v.name}={v.values[i]}" for v, i in zip(self.observed, self.observed_values(x), strict=True))

    def observation_name(self, o: int) -> str:
        values = self.observation_values(o)
        return ", ".join(f"{v.name}={v.values[i]}" for v, i in zip(self.observation_variables, values, strict=True)) or "(none)"

    # --- dynamics ----------------------------------------------------------------------

    def step(self, action: int, x: int) -> Step:
        """The transition, observation and expected reward of `action` at observed `x`."""
        key = (action, x)
        step = self._steps.get(key)
        if step is None:
            step = self._source.step(action, x)
            self._steps[key] = step
            self._cached += _step_entries(step)
            while self._cached > self.cache_limit and len(self._steps) > 1:
                oldest = next(iter(self._steps))
                self._cached -= _step_entries(self._steps.pop(oldest))
                self._class_rewards.pop((self.class_of[oldest[0]], oldest[1]), None)
        return step

    def class_rewards(self, klass: int, x: int) -> FloatArray:
        """Expected rewards of the members of an action class at `x`, shape (members, n_hidden)."""
        key = (klass, x)
        table = self._class_rewards.get(key)
        if table is None:
            table = np.stack([self.step(a, x).reward for a in self.action_classes[klass].members])
            table.flags.writeable = False
            self._class_rewards[key] = table
        return table

    def reward_bounds(self) -> tuple[float, float]:
        """The least and the largest expected immediate reward of any state and action."""
        return self._source.reward_bounds()

    def clear_cache(self) -> None:
        """Forget the steps built so far (they are rebuilt when asked for again)."""
        self._steps.clear()
        self._class_rewards.clear()
        self._cached = 0

    def cached_entries(self) -> int:
        """Numbers held by the step cache (for memory accounting)."""
        return self._cached

    # --- structure queries ------------------------------------------------------------

    def is_absorbing(self, x: int, y: int) -> bool:
        """Whether no action leaves the state (x, y): each keeps it with probability 1."""
        values = np.unravel_index(y, self.block_shape) if self.blocks else ()
        for a in range(len(self.actions)):
            step = self.step(a, x)
            for transition, yb in zip(step.transitions, values, strict=True):
                if transition is not None:
                    row = transition.getrow(int(yb))
                    if row.nnz != 1 or int(row.indices[0]) != int(yb) or abs(float(row.data[0]) - 1.0) > 1e-9:
                        return False
            stay = 0.0
            for successor in step.successors:
                if successor.x == x:
                    p = successor.weight
                    for b, weights in successor.state_weights:
                        p *= float(weights[int(values[b])])
                    stay += p
            if abs(stay - 1.0) > 1e-9:
                return False
        return True

    def dominated_actions(self) -> dict[int, int]:
        """Actions that can never be better than another: same transitions and observations
        and a reward no larger in any state (checked on the observed values of the initial
        states and where models are small, on all).  Maps each to the action dominating it."""
        result: dict[int, int] = {}
        xs = range(self.n_observed) if self.n_observed * self.n_hidden <= 1 << 20 else sorted({s.x for s in self.initial})
        for klass_index, klass in enumerate(self.action_classes):
            if len(klass.members) < 2:
                continue
            tables = np.concatenate([self.class_rewards(klass_index, x) for x in xs], axis=1)
            for i, a in enumerate(klass.members):
                for j, b in enumerate(klass.members):
                    if i != j and b not in result and np.all(tables[i] <= tables[j] + _ATOL) and (
                        np.any(tables[i] < tables[j] - _ATOL) or j < i
                    ):
                        result[a] = b
                        break
        return result

    def action_permutation(self, perms: Sequence[IntArray | None]) -> IntArray:
        """For value permutations of the symmetric blocks (``canonical[i] = actual[perm[i]]``,
        see :meth:`symmetries`), the action of the actual frame for each action of the
        canonical frame: names are rewritten value by value (``ConfirmItem(coffee)`` becomes
        ``ConfirmItem(coke)`` where coke stands at coffee's place)."""
        key = tuple(None if p is None else p.tobytes() for p in perms)
        cached = self._action_perms.get(key)
        if cached is not None:
            return cached
        rename: dict[str, str] = {}
        for block, perm in zip(self.blocks, perms, strict=True):
            if perm is None:
                continue
            variable = self.hidden[block.variables[0]]
            for i, j in enumerate(perm):
                if i != int(j):
                    rename[variable.values[i]] = variable.values[int(j)]
        if not rename:
            result = np.arange(len(self.actions), dtype=np.int64)
        else:
            word = re.compile(r"(?<![A-Za-z0-9'])(" + "|".join(re.escape(n) for n in sorted(rename, key=len, reverse=True))
                              + r")(?![A-Za-z0-9'])")
            index = {name: k for k, name in enumerate(self.actions)}
            result = np.array([index[word.sub(lambda m: rename[m.group(0)], name)] for name in self.actions],
                              dtype=np.int64)
        self._action_perms[key] = result
        return result

    def source_hidden_variables(self) -> tuple[Variable, ...]:
        """The hidden variables as the model declares them (before any restriction)."""
        source = self._source
        return tuple(source._decl) if isinstance(source, _ReachableSource) else tuple(
            self.hidden[v] for v in source.declared_hidden)

    @property
    def factored(self) -> FactoredPomdp | None:
        """The factored model behind this one (None for a flat model)."""
        source = self._source
        return source.model if isinstance(source, _FactoredSource) else None

    def hidden_state_values(self) -> dict[str, IntArray]:
        """For each hidden state variable of the factored model (by name), its value index at
        every hidden index y (arrays of `n_hidden` entries): how y maps back to the model's
        variables, also where y covers only the hidden states reachable from b0."""
        source = self._source
        if isinstance(source, _ReachableSource):
            return {name: values.copy() for name, values in source._values.items()}
        if not isinstance(source, _FactoredSource):
            raise ModelError("a flat model has no state variables")
        result: dict[str, IntArray] = {}
        ys = np.arange(self.n_hidden, dtype=np.int64)
        digits = np.unravel_index(ys, self.block_shape) if self.blocks else ()
        for block, yb in zip(self.blocks, digits, strict=True):
            for v, values in zip(block.variables, np.unravel_index(yb, block.sizes), strict=True):
                result[self.hidden[v].name] = np.asarray(values, dtype=np.int64)
        return result

    def symmetries(self) -> tuple[tuple[tuple[int, ...], ...], ...]:
        """Per belief block, classes of interchangeable values (each of at least two).

        Values i and j of a hidden variable are interchangeable when swapping them, together
        with the actions and observation values named after them (``ConfirmItem(coffee)``
        and ``ConfirmItem(coke)``), leaves every table of the model unchanged: then
        V*(b) = V*(σ b) for the swap σ, and a belief may be sorted within each class.
        Only blocks of one variable are considered; flat models have none."""
        if self._symmetries is None:
            self._symmetries = self._source.symmetries()
        return self._symmetries

    def describe(self) -> list[str]:
        """Lines describing the structure the solvers use."""
        lines = [f"{len(self.actions)} actions in {len(self.action_classes)} classes of equal dynamics"]
        if self.observed:
            lines.append(f"observed: {', '.join(v.name for v in self.observed)} ({self.n_observed} values)")
        names = [" * ".join(self.hidden[v].name for v in b.variables) + f" ({b.size})" for b in self.blocks]
        lines.append(f"hidden: {self.n_hidden} values in {len(self.blocks)} belief block(s): " + "; ".join(names))
        return lines

    # --- sampling ----------------------------------------------------------------------

    def sample_initial(self, rng: np.random.Generator) -> tuple[int, int]:
        """A start state (x, y) drawn from b0."""
        p = np.array([s.probability for s in self.initial])
        start = self.initial[int(rng.choice(len(p), p=p / p.sum()))]
        values = [int(rng.choice(len(b), p=b)) for b in start.blocks]
        y = int(np.ravel_multi_index(tuple(values), self.block_shape)) if self.blocks else 0
        return start.x, y

    def sample_step(self, rng: np.random.Generator, x: int, y: int, action: int) -> tuple[int, int, int, float]:
        """Draw (x', y', o, r) for `action` in state (x, y); r is the expected reward R(x, y, a)."""
        step = self.step(action, x)
        values = [int(v) for v in np.unravel_index(y, self.block_shape)] if self.blocks else []
        weights = []
        for successor in step.successors:
            p = successor.weight
            for b, w in successor.state_weights:
                p *= float(w[values[b]])
            weights.append(p)
        w = np.array(weights)
        if w.sum() <= 0:
            raise ModelError(f"no successor of {self.state_name(x, y)} under {self.actions[action]}")
        successor = step.successors[int(rng.choice(len(w), p=w / w.sum()))]
        next_values = []
        for b, transition in enumerate(step.transitions):
            if transition is None:
                next_values.append(values[b])
            else:
                row = transition.getrow(values[b])
                next_values.append(int(row.indices[int(rng.choice(row.nnz, p=row.data / row.data.sum()))]))
        o = 0
        for factor in successor.observation:
            row = factor.likelihood[0 if factor.block is None else next_values[factor.block]]
            if row.sum() <= 0:
                raise ModelError(f"no observation after {self.actions[action]} in {self.state_name(x, y)}")
            o += int(factor.codes[int(rng.choice(len(row), p=row / row.sum()))])
        y2 = int(np.ravel_multi_index(tuple(next_values), self.block_shape)) if self.blocks else 0
        return successor.x, y2, o, float(step.reward[y]) if self.dense else self._source.reward_at(action, x, y)


def _step_entries(step: Step) -> int:
    total = step.reward.size
    total += sum(2 * t.nnz for t in step.transitions if t is not None)
    for successor in step.successors:
        total += sum(f.likelihood.size for f in successor.observation)
        total += sum(w.size for _, w in successor.state_weights)
    return total


def planning_model(model: FlatPomdp | FactoredPomdp, *, blocks: bool = True,
                   reachable: bool | None = None) -> PlanningModel:
    """The access layer of a flat or factored model.

    With `blocks` False the hidden variables form one block (the joint belief).  With
    `reachable` True the hidden index covers only the hidden states reachable from b0 (in
    one block); None decides by size: hidden spaces too large for dense vectors, or belief
    blocks of more than :data:`REACHABLE_FROM` states of which at most half are reachable.
    """
    if not model.actions:
        raise ModelError("the model has no actions: there is nothing to plan",
                         notes=["a POMDP needs at least one action (declare one, or an idle action)"])
    if model.discount >= 1.0:
        raise ModelError(f"the discount {model.discount} is not below 1: the solver needs a discounted model",
                         notes=["give --discount G with G < 1"])
    if isinstance(model, FlatPomdp):
        return PlanningModel(_FlatSource(model))
    if reachable:
        return PlanningModel(_ReachableSource(model))
    hidden_product = 1
    for variable in model.state_variables:
        if not variable.fully_observable:
            hidden_product *= variable.size
    if reachable is None and hidden_product > REACHABLE_FROM:
        # one belief block of many states, or too many for dense vectors at all: if far fewer
        # hidden states are reachable from b0, index only those
        source = _FactoredSource(model, use_blocks=blocks, with_initial=False)
        if hidden_product > HIDDEN_LIMIT or max(b.size for b in source.blocks) > REACHABLE_FROM:
            try:
                restricted = _ReachableSource(model)
            except ModelError:
                if hidden_product > HIDDEN_LIMIT:
                    raise
            else:
                if hidden_product > HIDDEN_LIMIT or 2 * restricted.n_hidden <= hidden_product:
                    return PlanningModel(restricted)
    return PlanningModel(_FactoredSource(model, use_blocks=blocks))


# ---------------------------------------------------------------------------------------
# Sources: flat
# ---------------------------------------------------------------------------------------


def _flat_variable(name: str, items: Sequence[Assignment], constants: tuple[str, ...],
                   names: tuple[str, ...]) -> Variable:
    """The flat states (or observations) as one variable; where every item assigns the
    model's constants, the variable carries them, so that a start can be fixed, or a query
    asked, by constant."""
    if constants:
        rows = []
        for item in items:
            values = dict(item)
            if len(values) != len(constants) or any(c not in values for c in constants):
                break
            rows.append(tuple(values[c] for c in constants))
        else:
            return Variable(name, names, tuple(constants), tuple(rows))
    return Variable(name, names, (name,), tuple((n,) for n in names))


class _Source:
    discount: float
    actions: tuple[str, ...]
    observed: tuple[Variable, ...]
    hidden: tuple[Variable, ...]
    blocks: tuple[Block, ...]
    observation_variables: tuple[Variable, ...]
    action_classes: tuple[ActionClass, ...]
    initial: tuple[InitialState, ...]

    declared_hidden: tuple[int, ...] = (0,)
    restricted = False
    """Whether the hidden index covers only the hidden states reachable from b0."""
    """The hidden variables (indices into `hidden`) in the order the model declares them."""

    def step(self, action: int, x: int) -> Step:
        raise NotImplementedError

    def symmetries(self) -> tuple[tuple[tuple[int, ...], ...], ...]:
        return tuple(() for _ in self.blocks)

    def reward_bounds(self) -> tuple[float, float]:
        raise NotImplementedError

    def reward_at(self, action: int, x: int, y: int) -> float:
        return float(self.step(action, x).reward[y])


class _FlatSource(_Source):
    """A flat POMDP: one hidden variable (the state), one observation variable."""

    def __init__(self, model: FlatPomdp) -> None:
        n_s, n_a, n_o = model.sizes
        self.discount = model.discount
        self.actions = model.actions
        self.observed = ()
        names = tuple(model.state_name(s) for s in range(n_s))
        self.hidden = (_flat_variable("state", model.states, model.state_constants, names),)
        self.blocks = (Block((0,), (n_s,)),)
        onames = tuple(model.observation_name(o) for o in range(n_o))
        self.observation_variables = (_flat_variable("observation", model.observations, model.observation_constants,
                                                     onames),)
        self._trans = [_csr(model.trans_a_s_s2, a, n_s, n_s) for a in range(n_a)]
        self._obs = [_csr(model.obs_a_s2_o, a, n_s, n_o) for a in range(n_a)]
        self._reward = model.expected_reward_a_s()
        fingerprints: dict[tuple[bytes, ...], list[int]] = {}
        for a in range(n_a):
            key = (*_csr_key(self._trans[a]), *_csr_key(self._obs[a]))
            fingerprints.setdefault(key, []).append(a)
        self.action_classes = tuple(ActionClass(tuple(m)) for m in fingerprints.values())
        self.initial = (InitialState(0, 1.0, (np.array(model.initial, dtype=np.float64),)),)

    def reward_bounds(self) -> tuple[float, float]:
        return float(self._reward.min()), float(self._reward.max())

    def step(self, action: int, x: int) -> Step:
        transition = self._trans[action]
        identity = _is_identity(transition)
        obs = self._obs[action]
        codes = np.unique(obs.indices).astype(np.int64)
        likelihood = obs[:, codes].toarray() if len(codes) * obs.shape[0] <= 1 << 24 else None
        if likelihood is None:
            raise ModelError("the flat model has too many distinct observations per action for the solver")
        factor = ObservationFactor(0, likelihood, codes, (0,))
        return Step(action, 0, (None if identity else transition,), (Successor(0, 1.0, (), (factor,)),),
                    np.ascontiguousarray(self._reward[action]))


def _csr(table: object, a: int, rows: int, cols: int) -> Matrix:
    from .sparse import SparseTensor3

    assert isinstance(table, SparseTensor3)
    r, c, v = table.slice_first(a)
    return sp.csr_matrix((v, (r, c)), shape=(rows, cols))


def _csr_key(m: Matrix) -> tuple[bytes, ...]:
    m = m.tocsr()
    m.sort_indices()
    return (m.indptr.tobytes(), m.indices.tobytes(), m.data.tobytes())


def _is_identity(m: Matrix) -> bool:
    if m.shape[0] != m.shape[1] or m.nnz != m.shape[0]:
        return False
    m = m.tocsr()
    return bool(np.all(np.diff(m.indptr) == 1) and np.all(m.indices == np.arange(m.shape[0]))
                and np.all(np.abs(m.data - 1.0) <= 1e-12))


# ---------------------------------------------------------------------------------------
# Sources: factored
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Factor:
    """A table restricted to one action with only the parents it depends on."""

    parents: tuple[Parent, ...]
    values: FloatArray
    child: str | None


def _restrict(table: Table, fixed: dict[Parent, int]) -> _Factor:
    index: list[int | slice] = []
    parents = []
    for parent in table.parents:
        if parent in fixed:
            index.append(fixed[parent])
        else:
            index.append(slice(None))
            parents.append(parent)
    return _Factor(tuple(parents), np.asarray(table.values[tuple(index)]), table.child)


def _effective(factor: _Factor) -> _Factor:
    """Drop the parents along which the table is constant."""
    values = factor.values
    parents = list(factor.parents)
    k = 0
    while k < len(parents):
        first = np.take(values, [0], axis=k)
        if np.array_equal(values, np.broadcast_to(first, values.shape)):
            values = np.take(values, 0, axis=k)
            parents.pop(k)
        else:
            k += 1
    return _Factor(tuple(parents), values, factor.child)


class _UnionFind:
    def __init__(self, n: int) -> None:
        self.parent = list(range(n))

    def find(self, i: int) -> int:
        while self.parent[i] != i:
            self.parent[i] = self.parent[self.parent[i]]
            i = self.parent[i]
        return i

    def union(self, items: Sequence[int]) -> None:
        items = list(items)
        for other in items[1:]:
            a, b = self.find(items[0]), self.find(other)
            if a != b:
                self.parent[max(a, b)] = min(a, b)


class _FactoredSource(_Source):
    def __init__(self, model: FactoredPomdp, *, use_blocks: bool, with_initial: bool = True) -> None:
        self.model = model
        self.discount = model.discount
        self.actions = model.actions
        variables = model.state_variables
        by_name = {v.name: i for i, v in enumerate(variables)}
        self._transition = {t.child: t for t in model.transitions}
        self._initial_table = {t.child: t for t in model.initial}
        # per action: effective transition, observation and reward factors
        self._factors = [self._action_factors(a) for a in range(len(model.actions))]

        def hidden_parents(factor: _Factor, slice_: Slice, hidden_names: set[str]) -> set[str]:
            return {p.variable for p in factor.parents if p.slice is slice_ and p.variable in hidden_names}

        # observed variables: fully observable, with an initial value that no hidden variable decides
        observed_names = {v.name for v in variables if v.fully_observable}
        for name in sorted(observed_names):
            initial = self._initial_table[name]
            if any(p.variable not in observed_names for p in initial.parents):
                raise ModelError(f"the initial value of the fully observable variable {name} depends on hidden variables",
                                 notes=["pbcp-dd's solver needs the fully observable start to be independent of hidden ones"])
        observed = tuple(v for v in variables if v.name in observed_names)
        hidden_all = [v for v in variables if v.name not in observed_names]
        hidden_names = {v.name for v in hidden_all}
        index = {v.name: i for i, v in enumerate(hidden_all)}
        uf = _UnionFind(len(hidden_all))
        if not use_blocks:
            uf.union(list(range(len(hidden_all))))
        for factors in self._factors:
            transitions, observations, _ = factors
            for child, factor in transitions.items():
                parents = hidden_parents(factor, Slice.STATE, hidden_names)
                if child in hidden_names:
                    parents.add(child)
                uf.union([index[p] for p in sorted(parents)])
            for factor in observations.values():
                uf.union([index[p] for p in sorted(hidden_parents(factor, Slice.NEXT, hidden_names))])
        for name in hidden_names:
            table = self._initial_table[name]
            uf.union([index[name]] + [index[p.variable] for p in table.parents if p.variable in hidden_names])
        groups: dict[int, list[int]] = {}
        for i in range(len(hidden_all)):
            groups.setdefault(uf.find(i), []).append(i)
        ordered = [groups[k] for k in sorted(groups)]
        self.hidden = tuple(hidden_all[i] for group in ordered for i in group)
        position = {v.name: i for i, v in enumerate(self.hidden)}
        self.blocks = tuple(Block(tuple(position[hidden_all[i].name] for i in g), tuple(hidden_all[i].size for i in g))
                            for g in ordered)
        self.block_of = {self.hidden[v].name: b for b, block in enumerate(self.blocks) for v in block.variables}
        self.declared_hidden = tuple(position[v.name] for v in hidden_all)
        self.observed = observed
        self.observation_variables = model.observation_variables
        self._observed_index = {v.name: i for i, v in enumerate(observed)}
        self._observed_sizes = tuple(v.size for v in observed)
        self._obs_strides = _strides([v.size for v in model.observation_variables])
        self._obs_position = {v.name: i for i, v in enumerate(model.observation_variables)}
        self.action_classes = self._classes()
        self.initial = self._initial_states() if with_initial else ()
        self.n_hidden = int(np.prod([b.size for b in self.blocks], dtype=np.int64)) if self.blocks else 1
        self.dense = self.n_hidden <= HIDDEN_LIMIT
        del by_name

    # --- per action ---------------------------------------------------------------------

    def _action_factors(self, a: int) -> tuple[dict[str, _Factor], dict[str, _Factor], list[_Factor]]:
        fixed = {ACTION_PARENT: a}
        transitions = {t.child: _effective(_restrict(t, fixed)) for t in self.model.transitions if t.child is not None}
        observations = {t.child: _effective(_restrict(t, fixed)) for t in self.model.observations if t.child is not None}
        rewards = [f for f in (_effective(_restrict(t, fixed)) for t in self.model.rewards) if f.values.any()]
        return transitions, observations, rewards

    def _classes(self) -> tuple[ActionClass, ...]:
        groups: dict[bytes, list[int]] = {}
        for a, (transitions, observations, _) in enumerate(self._factors):
            parts = []
            for name in sorted(transitions):
                f = transitions[name]
                parts.append(repr((name, [str(p) for p in f.parents], f.values.shape)).encode() + f.values.tobytes())
            for name in sorted(observations):
                f = observations[name]
                parts.append(repr((name, [str(p) for p in f.parents], f.values.shape)).encode() + f.values.tobytes())
            groups.setdefault(b"|".join(parts), []).append(a)
        return tuple(ActionClass(tuple(m)) for m in groups.values())

    # --- initial belief ---------------------------------------------------------------

    def _initial_states(self) -> tuple[InitialState, ...]:
        observed = self.observed
        support: list[tuple[tuple[int, ...], float]] = [((), 1.0)]
        for k, variable in enumerate(observed):
            table = self._initial_table[variable.name]
            extended = []
            for values, p in support:
                fixed = {Parent.state(observed[j].name): values[j] for j in range(k)}
                factor = _restrict(table, fixed)
                if factor.parents:
                    later = [str(q) for q in factor.parents]
                    raise ModelError(f"the initial table of {variable.name} depends on {', '.join(later)}, declared later",
                                     notes=["declare fully observable variables so that each initial table depends on earlier ones"])
                for value in np.nonzero(factor.values)[0]:
                    extended.append(((*values, int(value)), p * float(factor.values[value])))
            support = extended
        states = []
        for values, p in support:
            x = int(np.ravel_multi_index(values, self._observed_sizes)) if observed else 0
            fixed = {Parent.state(v.name): values[i] for i, v in enumerate(observed)}
            blocks = []
            for block in self.blocks:
                belief = np.ones(block.size)
                grids = np.unravel_index(np.arange(block.size), block.sizes)
                local = {self.hidden[v].name: grids[i] for i, v in enumerate(block.variables)}
                for v in block.variables:
                    name = self.hidden[v].name
                    factor = _restrict(self._initial_table[name], fixed)
                    index = (*tuple(local[q.variable] for q in factor.parents), local[name])
                    belief = belief * factor.values[index]
                total = float(belief.sum())
                if abs(total - 1.0) > 1e-6:
                    names = " * ".join(self.hidden[v].name for v in block.variables)
                    raise ModelError(f"the initial belief over {names} sums to {total!r}, not 1")
                blocks.append(belief)
            states.append(InitialState(x, p, tuple(blocks)))
        return tuple(states)

    # --- steps --------------------------------------------------------------------------

    def _block_grid(self, block: Block) -> dict[str, IntArray]:
        grids = np.unravel_index(np.arange(block.size), block.sizes)
        return {self.hidden[v].name: np.asarray(grids[i], dtype=np.int64) for i, v in enumerate(block.variables)}

    @functools.cache  # noqa: B019 - one source per model, kept as long as it
    def _grid(self, b: int) -> dict[str, IntArray]:
        return self._block_grid(self.blocks[b])

    def _rows(self, factor: _Factor, fixed: dict[Parent, int], grid: dict[str, IntArray], n: int, slice_: Slice) -> FloatArray:
        """``rows[y_B, v]``: the factor's distribution for each value of the block."""
        f = _restrict(_Factor_as_table(factor), fixed)
        index = []
        for p in f.parents:
            if p.slice is not slice_ or p.variable not in grid:
                raise ModelError(f"internal: parent {p} of {factor.child} outside its block")
            index.append(grid[p.variable])
        if not index:
            return np.broadcast_to(f.values, (n, f.values.shape[-1]))
        return f.values[tuple(index)]

    def step(self, action: int, x: int) -> Step:
        transitions, observations, rewards = self._factors[action]
        xvalues = tuple(int(v) for v in np.unravel_index(x, self._observed_sizes)) if self.observed else ()
        current = {Parent.state(v.name): xvalues[i] for i, v in enumerate(self.observed)}
        # hidden blocks
        block_transitions: list[Matrix | None] = []
        marginal_rows: dict[str, FloatArray] = {}
        for b, block in enumerate(self.blocks):
            grid = self._grid(b)
            rows_list = []
            identity = True
            for v in block.variables:
                name = self.hidden[v].name
                rows = self._rows(transitions[name], current, grid, block.size, Slice.STATE)
                marginal_rows[name] = rows
                own = grid[name]
                if not (rows.shape[1] == self.hidden[v].size and np.all(rows[np.arange(block.size), own] == 1.0)):
                    identity = False
                rows_list.append(rows)
            block_transitions.append(None if identity else _kron_rows(rows_list, block.size))
        # observed next values
        xchildren: list[tuple[int | None, FloatArray]] = []
        for observed_variable in self.observed:
            factor = _restrict(_Factor_as_table(transitions[observed_variable.name]), current)
            dependent = sorted({p.variable for p in factor.parents})
            if not dependent:
                xchildren.append((None, factor.values.reshape(-1)))
            else:
                owner = self.block_of[dependent[0]]
                if any(self.block_of.get(d) != owner for d in dependent):
                    raise ModelError(f"internal: {observed_variable.name} depends on several blocks")
                rows = self._rows(transitions[observed_variable.name], current, self._grid(owner),
                                  self.blocks[owner].size, Slice.STATE)
                xchildren.append((owner, rows))
        supports = [np.nonzero(values if b is None else values.sum(axis=0))[0] for b, values in xchildren]
        successors = []
        for combo in itertools.product(*supports):
            weight = 1.0
            per_block: dict[int, FloatArray] = {}
            for (owner_block, values), value in zip(xchildren, combo, strict=True):
                if owner_block is None:
                    weight *= float(values[value])
                else:
                    column = values[:, value]
                    per_block[owner_block] = per_block[owner_block] * column if owner_block in per_block else column
            x2 = int(np.ravel_multi_index(tuple(int(c) for c in combo), self._observed_sizes)) if self.observed else 0
            successors.append(Successor(x2, weight, tuple(sorted(per_block.items())),
                                        self._observation_factors(observations, [int(c) for c in combo])))
        reward = self._reward(rewards, current, marginal_rows, xchildren, successors) if self.dense else np.zeros(0)
        return Step(action, x, tuple(block_transitions), tuple(successors), reward)

    def _observation_factors(self, observations: dict[str, _Factor], x2values: Sequence[int]) -> tuple[ObservationFactor, ...]:
        nxt = {Parent.next(v.name): int(x2values[i]) for i, v in enumerate(self.observed)}
        per_block: dict[int | None, list[tuple[str, FloatArray]]] = {}
        for variable in self.observation_variables:
            factor = _restrict(_Factor_as_table(observations[variable.name]), nxt)
            blocks = {self.block_of[p.variable] for p in factor.parents}
            if not blocks:
                per_block.setdefault(None, []).append((variable.name, factor.values.reshape(1, -1)))
                continue
            (b,) = blocks
            rows = self._rows(observations[variable.name], nxt, self._grid(b), self.blocks[b].size, Slice.NEXT)
            per_block.setdefault(b, []).append((variable.name, rows))
        result = []
        for key in sorted(per_block, key=lambda k: -1 if k is None else k):
            parts = per_block[key]
            n = parts[0][1].shape[0]
            likelihood = np.ones((n, 1))
            codes = np.zeros(1, dtype=np.int64)
            for name, rows in parts:
                stride = self._obs_strides[self._obs_position[name]]
                likelihood = (likelihood[:, :, None] * rows[:, None, :]).reshape(n, -1)
                codes = (codes[:, None] + stride * np.arange(rows.shape[1])[None, :]).reshape(-1)
                keep = np.any(likelihood > 0, axis=0)
                likelihood, codes = likelihood[:, keep], codes[keep]
            variables = tuple(sorted(self._obs_position[name] for name, _ in parts))
            result.append(ObservationFactor(key, np.ascontiguousarray(likelihood), codes, variables))
        return tuple(result)

    def _reward(self, rewards: list[_Factor], current: dict[Parent, int], marginal_rows: dict[str, FloatArray],
                xchildren: list[tuple[int | None, FloatArray]], successors: list[Successor]) -> FloatArray:
        """R(x, y, a) over the hidden index (blocks in order)."""
        shape = tuple(b.size for b in self.blocks)
        total = np.zeros(shape)
        for factor in rewards:
            f = _restrict(_Factor_as_table(factor), current)
            next_observed = [p for p in f.parents if p.slice is Slice.NEXT and p.variable in self._observed_index]
            if next_observed:
                # expectation over the observed next values
                for successor in successors:
                    xv = np.unravel_index(successor.x, self._observed_sizes)
                    fixed = {p: int(xv[self._observed_index[p.variable]]) for p in next_observed}
                    g = _restrict(_Factor_as_table(f), fixed)
                    weight = np.full(shape, successor.weight)
                    for b, w in successor.state_weights:
                        weight = weight * w.reshape([-1 if k == b else 1 for k in range(len(shape))])
                    total += weight * self._hidden_expectation(g, marginal_rows, shape)
            else:
                total += self._hidden_expectation(f, marginal_rows, shape)
        del xchildren
        return total.reshape(-1)

    def _hidden_expectation(self, f: _Factor, marginal_rows: dict[str, FloatArray], shape: tuple[int, ...]) -> FloatArray:
        """E[f(y, y2) | y] broadcast to the block shape; f's parents are hidden, now or next."""
        if not f.parents:
            return np.full(shape, float(f.values))
        letters = iter(string.ascii_letters)
        block_letter = [next(letters) for _ in self.blocks]
        operands: list[FloatArray] = []
        subscripts: list[str] = []
        cur_letter: dict[str, str] = {}
        nxt_letter: dict[str, str] = {}
        f_sub = ""
        for p in f.parents:
            if p.slice is Slice.STATE:
                f_sub += cur_letter.setdefault(p.variable, next(letters))
            else:
                f_sub += nxt_letter.setdefault(p.variable, next(letters))
        operands.append(f.values)
        subscripts.append(f_sub)
        for name, letter in nxt_letter.items():
            b = self.block_of[name]
            operands.append(marginal_rows[name])  # (block size, values)
            subscripts.append(block_letter[b] + letter)
        # tie current hidden variables to their blocks
        for name, letter in cur_letter.items():
            b = self.block_of[name]
            operands.append(self._grid_onehot(b, name))
            subscripts.append(block_letter[b] + letter)
        used_blocks = sorted({self.block_of[n] for n in (*cur_letter, *nxt_letter)})
        out = "".join(block_letter[b] for b in used_blocks)
        result = np.einsum(",".join(subscripts) + "->" + out, *operands, optimize=True)
        return np.broadcast_to(result.reshape([shape[b] if b in used_blocks else 1 for b in range(len(shape))]), shape)

    @functools.cache  # noqa: B019
    def _grid_onehot(self, b: int, name: str) -> FloatArray:
        grid = self._grid(b)[name]
        size = self.hidden[next(v for v in self.blocks[b].variables if self.hidden[v].name == name)].size
        onehot = np.zeros((len(grid), size))
        onehot[np.arange(len(grid)), grid] = 1.0
        return onehot

    def reward_at(self, action: int, x: int, y: int) -> float:
        raise ModelError("rewards of single states of very large hidden spaces are not available yet")

    def reward_bounds(self) -> tuple[float, float]:
        """Per action the sum of each reward term's least (largest) value: bounds on R."""
        low, high = np.inf, -np.inf
        for _, _, rewards in self._factors:
            low = min(low, sum(float(f.values.min()) for f in rewards))
            high = max(high, sum(float(f.values.max()) for f in rewards))
        return float(low), float(high)

    # --- symmetries ----------------------------------------------------------------------

    def symmetries(self) -> tuple[tuple[tuple[int, ...], ...], ...]:
        result: list[tuple[tuple[int, ...], ...]] = []
        for block in self.blocks:
            if len(block.variables) != 1 or block.size < 2:
                result.append(())
                continue
            variable = self.hidden[block.variables[0]]
            uf = _UnionFind(variable.size)
            for i in range(variable.size):
                for j in range(i + 1, variable.size):
                    if uf.find(i) != uf.find(j) and self._swap_is_symmetry(variable, i, j):
                        uf.union([i, j])
            classes: dict[int, list[int]] = {}
            for v in range(variable.size):
                classes.setdefault(uf.find(v), []).append(v)
            result.append(tuple(tuple(c) for c in classes.values() if len(c) > 1))
        return tuple(result)

    def _swap_is_symmetry(self, variable: Variable, i: int, j: int) -> bool:
        a_name, b_name = variable.values[i], variable.values[j]
        if variable.is_compound or not a_name or not b_name:
            return False
        # the names as words: not inside longer names (ConfirmItem(coke), Deliver_coke_alice)
        word = re.compile(r"(?<![A-Za-z0-9'])(" + re.escape(a_name) + "|" + re.escape(b_name) + r")(?![A-Za-z0-9'])")

        def swap(text: str) -> str:
            return word.sub(lambda m: b_name if m.group(0) == a_name else a_name, text)

        actions = {name: k for k, name in enumerate(self.actions)}
        action_perm = []
        for name in self.actions:
            target = actions.get(swap(name))
            if target is None:
                return False
            action_perm.append(target)
        if sorted(action_perm) != list(range(len(self.actions))):
            return False
        value_perms: dict[str, list[int]] = {}
        value_perms[variable.name] = [j if v == i else i if v == j else v for v in range(variable.size)]
        for other in self.model.observation_variables:
            index = {name: k for k, name in enumerate(other.values)}
            perm = [index.get(swap(name), -1) for name in other.values]
            if -1 in perm or sorted(perm) != list(range(other.size)):
                return False
            value_perms[other.name] = perm
        model = self.model
        for table in (*model.initial, *model.transitions, *model.observations, *model.rewards):
            permuted = table.values
            for axis, parent in enumerate(table.parents):
                if parent.slice is Slice.ACTION:
                    permuted = np.take(permuted, action_perm, axis=axis)
                elif parent.variable == variable.name:
                    permuted = np.take(permuted, value_perms[variable.name], axis=axis)
            if table.child is not None and table.child in value_perms:
                permuted = np.take(permuted, value_perms[table.child], axis=permuted.ndim - 1)
            if not np.allclose(permuted, table.values, rtol=0.0, atol=1e-12):
                return False
        return True


def _Factor_as_table(factor: _Factor) -> Table:
    return Table(factor.parents, factor.values, factor.child)


def _strides(sizes: Sequence[int]) -> list[int]:
    strides = [1] * len(sizes)
    for k in range(len(sizes) - 2, -1, -1):
        strides[k] = strides[k + 1] * sizes[k + 1]
    return strides


def _kron_rows(rows_list: Sequence[FloatArray], n: int) -> Matrix:
    """The block transition matrix whose row y is the product of the variables' rows."""
    row_index = np.arange(n, dtype=np.int64)
    cols = np.zeros(n, dtype=np.int64)
    probs = np.ones(n)
    for rows in rows_list:
        size = rows.shape[1]
        r, v = np.nonzero(rows[row_index])
        # r indexes the current entries, v the variable's next value
        row_index = row_index[r]
        cols = cols[r] * size + v
        probs = probs[r] * rows[row_index, v]
    return sp.csr_matrix((probs, (row_index, cols)), shape=(n, n))


def iterate_outcomes(step: Step) -> Iterator[tuple[Successor, ObservationFactor]]:
    """Each successor's observation factors (convenience for tests)."""
    for successor in step.successors:
        for factor in successor.observation:
            yield successor, factor


# ---------------------------------------------------------------------------------------
# Sources: factored, restricted to the reachable hidden states
# ---------------------------------------------------------------------------------------

REACHABLE_FROM = 1 << 14
"""Hidden spaces (or belief blocks) larger than this are restricted to their reachable part
when that is at most half of them."""

REACHABLE_LIMIT = 1 << 22
"""Pairs (observed value, hidden state) the reachability search may visit."""


class _ReachableSource(_FactoredSource):
    """A factored model whose hidden variables span too many combinations for vectors over
    all of them: the hidden index ranges over the hidden states reachable from the support
    of b0 (found exactly, by a breadth-first search on the tables), in one block.

    The product space may have billions of states while the reachable ones are few: faults
    confined to the zone of an incident, targets on a lattice of spots.  Rows of hidden
    states that are not reachable together with an observed value may lose the mass that
    would leave the reachable set; no belief the solver meets puts weight on them."""

    def __init__(self, model: FactoredPomdp) -> None:
        super().__init__(model, use_blocks=False, with_initial=False)
        declared = [self.hidden[v] for v in self.declared_hidden]
        self._decl = declared
        self._hsizes = tuple(v.size for v in declared)
        self._hnames = tuple(v.name for v in declared)
        self._hpos = {name: i for i, name in enumerate(self._hnames)}
        starts = self._initial_support()
        reachable = self._reach(starts)
        self._states = np.array(sorted(reachable), dtype=np.int64)
        if len(self._states) > HIDDEN_LIMIT:
            raise ModelError(f"{len(self._states):,} hidden states are reachable from b0, more than the "
                             f"{HIDDEN_LIMIT:,} the solver keeps dense vectors for",
                             notes=["the hidden variables' product has "
                                    f"{int(np.prod(self._hsizes, dtype=np.float64)):.3g} states"])
        values = np.unravel_index(self._states, self._hsizes)
        self._values = {name: np.asarray(values[i], dtype=np.int64) for i, name in enumerate(self._hnames)}
        names = []
        assignments = []
        for k in range(len(self._states)):
            combo = tuple(declared[i].values[int(values[i][k])] for i in range(len(declared)))
            assignments.append(combo)
            names.append(", ".join(f"{n}={v}" for n, v in zip(self._hnames, combo, strict=True)))
        self.hidden = (Variable("hidden", tuple(names), self._hnames, tuple(assignments)),)
        self.blocks = (Block((0,), (len(self._states),)),)
        self.block_of = dict.fromkeys(self._hnames, 0)
        self.declared_hidden = (0,)
        self.restricted = True
        self.n_hidden = len(self._states)
        self.dense = True
        self.initial = tuple(InitialState(x, p, (self._vector(weights),)) for x, p, weights in starts)

    def _vector(self, weights: dict[int, float]) -> FloatArray:
        vector = np.zeros(len(self._states))
        keys = np.array(sorted(weights), dtype=np.int64)
        vector[np.searchsorted(self._states, keys)] = [weights[int(k)] for k in keys]
        return vector

    def symmetries(self) -> tuple[tuple[tuple[int, ...], ...], ...]:
        return ((),)

    # --- the initial support and the reachable states ---------------------------------------

    def _initial_support(self) -> list[tuple[int, float, dict[int, float]]]:
        observed_starts = []
        support: list[tuple[tuple[int, ...], float]] = [((), 1.0)]
        for k, variable in enumerate(self.observed):
            factor = None
            extended = []
            for values, p in support:
                fixed = {Parent.state(self.observed[j].name): values[j] for j in range(k)}
                factor = _restrict(self._initial_table[variable.name], fixed)
                if factor.parents:
                    raise ModelError(f"the initial table of {variable.name} depends on variables declared after it")
                for value in np.nonzero(factor.values)[0]:
                    extended.append(((*values, int(value)), p * float(factor.values[value])))
            support = extended
        order = self._initial_order()
        for values, p in support:
            x = int(np.ravel_multi_index(values, self._observed_sizes)) if self.observed else 0
            start: dict[Parent, int] = {Parent.state(v.name): values[i] for i, v in enumerate(self.observed)}
            partial: list[tuple[dict[str, int], float]] = [({}, 1.0)]
            for name in order:
                grown = []
                for assignment, q in partial:
                    where = dict(start)
                    where.update({Parent.state(n): v for n, v in assignment.items()})
                    factor = _restrict(self._initial_table[name], where)
                    for value in np.nonzero(factor.values)[0]:
                        grown.append(({**assignment, name: int(value)}, q * float(factor.values[value])))
                if len(grown) > REACHABLE_LIMIT:
                    raise ModelError(f"the initial belief has more than {REACHABLE_LIMIT:,} hidden states with "
                                     "positive probability: too many for the solver")
                partial = grown
            weights: dict[int, float] = {}
            for assignment, q in partial:
                y = int(np.ravel_multi_index(tuple(assignment[n] for n in self._hnames), self._hsizes))
                weights[y] = weights.get(y, 0.0) + q
            total = sum(weights.values())
            if abs(total - 1.0) > 1e-6:
                raise ModelError(f"the initial belief over the hidden variables sums to {total!r}, not 1")
            observed_starts.append((x, p, weights))
        return observed_starts

    def _initial_order(self) -> list[str]:
        """The hidden variables with the parents of each initial table first."""
        order: list[str] = []
        pending = list(self._hnames)
        while pending:
            for name in pending:
                parents = {q.variable for q in self._initial_table[name].parents} & set(self._hnames)
                if parents <= set(order):
                    order.append(name)
                    pending.remove(name)
                    break
            else:
                raise ModelError("the initial tables of the hidden variables depend on each other in a cycle")
        return order

    def _hidden_rows(self, factor: _Factor, fixed: dict[Parent, int], values: dict[str, IntArray], n: int,
                     slice_: Slice) -> FloatArray:
        f = _restrict(_Factor_as_table(factor), fixed)
        index = []
        for p in f.parents:
            if p.slice is not slice_ or p.variable not in values:
                raise ModelError(f"internal: parent {p} of {factor.child} is not a hidden variable of its slice")
            index.append(values[p.variable])
        if not index:
            return np.broadcast_to(f.values, (n, f.values.shape[-1]))
        return f.values[tuple(index)]

    def _successors(self, action: int, x: int, states: IntArray) -> tuple[list[tuple[int, float, FloatArray | None]], IntArray, IntArray, FloatArray]:
        """For hidden states (full indices) at `x`: the next observed values (value, weight,
        weights per state or None), and the hidden transition as (row, next full index, p)."""
        transitions, _, _ = self._factors[action]
        xvalues = tuple(int(v) for v in np.unravel_index(x, self._observed_sizes)) if self.observed else ()
        current = {Parent.state(v.name): xvalues[i] for i, v in enumerate(self.observed)}
        n = len(states)
        decoded = np.unravel_index(states, self._hsizes)
        values = {name: np.asarray(decoded[i], dtype=np.int64) for i, name in enumerate(self._hnames)}
        row_index = np.arange(n, dtype=np.int64)
        cols = np.zeros(n, dtype=np.int64)
        probs = np.ones(n)
        for name, size in zip(self._hnames, self._hsizes, strict=True):
            rows = self._hidden_rows(transitions[name], current, values, n, Slice.STATE)
            r, v = np.nonzero(rows[row_index])
            probs = probs[r] * rows[row_index[r], v]
            row_index = row_index[r]
            cols = cols[r] * size + v
            if len(cols) > REACHABLE_LIMIT:
                raise ModelError("a step of the model has too many hidden successors for the solver")
        observed = []
        parts: list[tuple[float | None, FloatArray]] = []
        for variable in self.observed:
            factor = _restrict(_Factor_as_table(transitions[variable.name]), current)
            if not factor.parents:
                parts.append((None, factor.values.reshape(-1)))
            else:
                parts.append((0.0, self._hidden_rows(transitions[variable.name], current, values, n, Slice.STATE)))
        supports = [np.nonzero(v if kind is None else v.sum(axis=0))[0] for kind, v in parts]
        for combo in itertools.product(*supports):
            weight = 1.0
            per_state: FloatArray | None = None
            for (kind, table), value in zip(parts, combo, strict=True):
                if kind is None:
                    weight *= float(table[value])
                else:
                    column = table[:, value]
                    per_state = column if per_state is None else per_state * column
            x2 = int(np.ravel_multi_index(tuple(int(c) for c in combo), self._observed_sizes)) if self.observed else 0
            observed.append((x2, weight, per_state))
        return observed, row_index, cols, probs

    def _reach(self, starts: list[tuple[int, float, dict[int, float]]]) -> set[int]:
        seen: dict[int, set[int]] = {}
        frontier: dict[int, set[int]] = {}
        for x, _, weights in starts:
            seen.setdefault(x, set()).update(weights)
            frontier.setdefault(x, set()).update(weights)
        total = sum(len(v) for v in seen.values())
        while frontier:
            x, ys = frontier.popitem()
            states = np.array(sorted(ys), dtype=np.int64)
            for klass in self.action_classes:
                observed, rows, cols, _ = self._successors(klass.representative, x, states)
                for x2, weight, per_state in observed:
                    if weight <= 0:
                        continue
                    keep = np.ones(len(rows), dtype=bool) if per_state is None else per_state[rows] > 0
                    new = set(np.unique(cols[keep]).tolist()) - seen.setdefault(x2, set())
                    if new:
                        seen[x2].update(new)
                        frontier.setdefault(x2, set()).update(new)
                        total += len(new)
                        if total > REACHABLE_LIMIT:
                            raise ModelError(f"more than {REACHABLE_LIMIT:,} (observed, hidden) states are reachable "
                                             "from b0: the model is too large for the solver")
        return set().union(*seen.values())

    # --- steps -------------------------------------------------------------------------------

    def step(self, action: int, x: int) -> Step:
        _, observations, rewards = self._factors[action]
        n = len(self._states)
        observed, rows, cols, probs = self._successors(action, x, self._states)
        position = np.searchsorted(self._states, cols)
        position = np.minimum(position, n - 1)
        inside = self._states[position] == cols
        transition = sp.csr_matrix((probs[inside], (rows[inside], position[inside])), shape=(n, n))
        identity = _is_identity(transition)
        successors = []
        for x2, weight, per_state in observed:
            x2values = np.unravel_index(x2, self._observed_sizes) if self.observed else ()
            nxt = {Parent.next(v.name): int(x2values[i]) for i, v in enumerate(self.observed)}
            factors = self._joint_observation(observations, nxt)
            successors.append(Successor(x2, weight, () if per_state is None else ((0, np.asarray(per_state)),), factors))
        reward = self._reachable_reward(rewards, x, transition, observed)
        return Step(action, x, (None if identity else transition,), tuple(successors), reward)

    def _joint_observation(self, observations: dict[str, _Factor], nxt: dict[Parent, int]) -> tuple[ObservationFactor, ...]:
        n = len(self._states)
        likelihood = np.ones((n, 1))
        codes = np.zeros(1, dtype=np.int64)
        hidden_parents = False
        for variable in self.observation_variables:
            factor = _restrict(_Factor_as_table(observations[variable.name]), nxt)
            hidden_parents = hidden_parents or bool(factor.parents)
            rows = self._hidden_rows(observations[variable.name], nxt, self._values, n, Slice.NEXT)
            stride = self._obs_strides[self._obs_position[variable.name]]
            likelihood = (likelihood[:, :, None] * rows[:, None, :]).reshape(n, -1)
            codes = (codes[:, None] + stride * np.arange(rows.shape[1])[None, :]).reshape(-1)
            keep = np.any(likelihood > 0, axis=0)
            likelihood, codes = likelihood[:, keep], codes[keep]
        variables = tuple(range(len(self.observation_variables)))
        if not hidden_parents:
            return (ObservationFactor(None, np.ascontiguousarray(likelihood[:1]), codes, variables),)
        return (ObservationFactor(0, np.ascontiguousarray(likelihood), codes, variables),)

    def _reachable_reward(self, rewards: list[_Factor], x: int, transition: Matrix,
                          observed: list[tuple[int, float, FloatArray | None]]) -> FloatArray:
        n = len(self._states)
        xvalues = tuple(int(v) for v in np.unravel_index(x, self._observed_sizes)) if self.observed else ()
        current = {Parent.state(v.name): xvalues[i] for i, v in enumerate(self.observed)}
        total = np.zeros(n)
        coo = transition.tocoo()
        for factor in rewards:
            f = _restrict(_Factor_as_table(factor), current)
            terms: list[tuple[float, FloatArray | None, _Factor]] = []
            next_observed = [p for p in f.parents if p.slice is Slice.NEXT and p.variable in self._observed_index]
            if next_observed:
                for x2, weight, per_state in observed:
                    xv = np.unravel_index(x2, self._observed_sizes)
                    fixed = {p: int(xv[self._observed_index[p.variable]]) for p in next_observed}
                    terms.append((weight, per_state, _restrict(_Factor_as_table(f), fixed)))
            else:
                terms.append((1.0, None, f))
            for weight, per_state, g in terms:
                if not g.parents:
                    part = np.full(n, float(g.values))
                elif all(p.slice is Slice.STATE for p in g.parents):
                    part = g.values[tuple(self._values[p.variable] for p in g.parents)]
                else:
                    # E over the next hidden values: along the transition's entries
                    index = tuple(self._values[p.variable][coo.row] if p.slice is Slice.STATE
                                  else self._values[p.variable][coo.col] for p in g.parents)
                    part = np.bincount(coo.row, weights=coo.data * g.values[index], minlength=n)
                total += weight * (part if per_state is None else per_state * part)
        return total
