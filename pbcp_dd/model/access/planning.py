"""The planning model: a POMDP as solvers, belief updaters and simulators see it.

:class:`PlanningModel` names states and observations by index, builds and caches the
steps its source provides, answers the structure queries solvers use (absorbing states,
dominated actions, value symmetries) and samples; :func:`planning_model` picks the source
for a flat or factored model (the index conventions are in :mod:`pbcp_dd.model.access`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...errors import ModelError
from ..factored import FactoredPomdp, Variable
from ..flat import FlatPomdp
from ..sparse import FloatArray, IntArray
from .data import HIDDEN_LIMIT, Step
from .factored_source import FactoredSource
from .flat_source import FlatSource
from .reachable_source import REACHABLE_FROM, ReachableSource
from .source import Source

_ATOL = 1e-12


class PlanningModel:
    """A POMDP as solvers see it (see the module docstring).  Steps are built on demand and
    cached, so models with many observed values cost only what is visited."""

    def __init__(self, source: Source) -> None:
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
        canonical frame (``ConfirmItem(coffee)`` becomes ``ConfirmItem(coke)`` where coke
        stands at coffee's place; in a flat model, the action the tables map it onto)."""
        key = tuple(None if p is None else p.tobytes() for p in perms)
        cached = self._action_perms.get(key)
        if cached is None:
            cached = self._source.action_permutation(perms)
            self._action_perms[key] = cached
        return cached

    def source_hidden_variables(self) -> tuple[Variable, ...]:
        """The hidden variables as the model declares them (before any restriction)."""
        return self._source.declared_variables()

    @property
    def factored(self) -> FactoredPomdp | None:
        """The factored model behind this one (None for a flat model)."""
        return self._source.factored

    def hidden_state_values(self) -> dict[str, IntArray]:
        """For each hidden state variable of the factored model (by name), its value index at
        every hidden index y (arrays of `n_hidden` entries): how y maps back to the model's
        variables, also where y covers only the hidden states reachable from b0."""
        return self._source.hidden_state_values()

    def symmetries(self) -> tuple[tuple[tuple[int, ...], ...], ...]:
        """Per belief block, classes of interchangeable values (each of at least two).

        Values i and j of a hidden variable are interchangeable when swapping them, together
        with the actions and observation values named after them (``ConfirmItem(coffee)``
        and ``ConfirmItem(coke)``), leaves every table of the model unchanged: then
        V*(b) = V*(σ b) for the swap σ, and a belief may be sorted within each class.
        Only blocks of one variable are considered.  A flat model's states have no names to
        go by: swaps of two states are found from the tables, with whatever permutation of
        the actions and observations maps every table onto itself."""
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
        symmetric = []
        for block, classes in zip(self.blocks, self.symmetries(), strict=True):
            if classes:
                sizes = "+".join(str(len(c)) for c in classes)
                name = " * ".join(self.hidden[v].name for v in block.variables)
                symmetric.append(f"{name}: {sizes} interchangeable values")
        if symmetric:
            lines.append("symmetries: " + "; ".join(symmetric))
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
        k = _draw(rng, np.array(weights))
        if k < 0:
            raise ModelError(f"no successor of {self.state_name(x, y)} under {self.actions[action]}")
        successor = step.successors[k]
        next_values = []
        for b, transition in enumerate(step.transitions):
            if transition is None:
                next_values.append(values[b])
            else:
                start, end = transition.indptr[values[b]], transition.indptr[values[b] + 1]
                j = _draw(rng, transition.data[start:end])
                if j < 0:
                    raise ModelError(f"no successor of {self.state_name(x, y)} under {self.actions[action]}")
                next_values.append(int(transition.indices[start + j]))
        o = 0
        for factor in successor.observation:
            j = _draw(rng, factor.likelihood[0 if factor.block is None else next_values[factor.block]])
            if j < 0:
                raise ModelError(f"no observation after {self.actions[action]} in {self.state_name(x, y)}")
            o += int(factor.codes[j])
        y2 = int(np.ravel_multi_index(tuple(next_values), self.block_shape)) if self.blocks else 0
        return successor.x, y2, o, float(step.reward[y]) if self.dense else self._source.reward_at(action, x, y)


def _draw(rng: np.random.Generator, weights: FloatArray) -> int:
    """An index drawn with probability proportional to `weights` (non-negative), or -1 when
    they sum to 0: one uniform number and a search (``rng.choice`` checks its argument
    first, which made it most of a simulation step)."""
    cumulative = np.cumsum(weights)
    total = float(cumulative[-1]) if len(cumulative) else 0.0
    if not total > 0:
        return -1
    return min(int(np.searchsorted(cumulative, rng.random() * total, side="right")), len(cumulative) - 1)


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
        return PlanningModel(FlatSource(model))
    if reachable:
        return PlanningModel(ReachableSource(model))
    hidden_product = 1
    for variable in model.state_variables:
        if not variable.fully_observable:
            hidden_product *= variable.size
    if reachable is None and hidden_product > REACHABLE_FROM:
        # one belief block of many states, or too many for dense vectors at all: if far fewer
        # hidden states are reachable from b0, index only those
        source = FactoredSource(model, use_blocks=blocks, with_initial=False)
        if hidden_product > HIDDEN_LIMIT or max(b.size for b in source.blocks) > REACHABLE_FROM:
            try:
                restricted = ReachableSource(model)
            except ModelError:
                if hidden_product > HIDDEN_LIMIT:
                    raise
            else:
                if hidden_product > HIDDEN_LIMIT or 2 * restricted.n_hidden <= hidden_product:
                    return PlanningModel(restricted)
    return PlanningModel(FactoredSource(model, use_blocks=blocks))
