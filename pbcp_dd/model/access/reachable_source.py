"""The source of a factored POMDP indexed by the hidden states reachable from b0.

Where the hidden variables' product is too large for dense vectors (or one belief block
would be large and mostly unreachable), :func:`~pbcp_dd.model.access.planning_model`
restricts the hidden index to the states a breadth-first search on the tables reaches
from the support of b0.  The steps are then built over that list of states, in one block.
"""

from __future__ import annotations

import itertools

import numpy as np
import scipy.sparse as sp

from ...errors import ModelError
from ..factored import FactoredPomdp, Parent, Slice, Variable
from ..sparse import FloatArray, IntArray
from .data import HIDDEN_LIMIT, Block, InitialState, Matrix, ObservationFactor, Step, Successor
from .factored_source import FactoredSource
from .tables import Factor, factor_rows, is_identity, joint_likelihood, restrict

REACHABLE_FROM = 1 << 14
"""Hidden spaces (or belief blocks) larger than this are restricted to their reachable part
when that is at most half of them."""

REACHABLE_LIMIT = 1 << 22
"""Pairs (observed value, hidden state) the reachability search may visit."""


class ReachableSource(FactoredSource):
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

    def declared_variables(self) -> tuple[Variable, ...]:
        return tuple(self._decl)

    def hidden_state_values(self) -> dict[str, IntArray]:
        return {name: values.copy() for name, values in self._values.items()}

    # --- the initial support and the reachable states ---------------------------------------

    def _initial_support(self) -> list[tuple[int, float, dict[int, float]]]:
        observed_starts = []
        support: list[tuple[tuple[int, ...], float]] = [((), 1.0)]
        for k, variable in enumerate(self.observed):
            factor = None
            extended = []
            for values, p in support:
                fixed = {Parent.state(self.observed[j].name): values[j] for j in range(k)}
                factor = restrict(self._initial_table[variable.name], fixed)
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
                    factor = restrict(self._initial_table[name], where)
                    for value in np.nonzero(factor.values)[0]:
                        grown.append(({**assignment, name: int(value)}, q * float(factor.values[value])))
                    if len(grown) > HIDDEN_LIMIT:  # checked as it grows: it doubles with each variable
                        raise ModelError(
                            f"the initial belief gives more than {HIDDEN_LIMIT:,} hidden states a positive "
                            f"probability, more than the solver keeps dense vectors for",
                            notes=[f"the hidden variables' product has {int(np.prod(self._hsizes, dtype=np.float64)):.3g} "
                                   "states; belief blocks (independent groups of hidden variables) would keep the "
                                   "vectors small, but here the variables are coupled"])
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

    @staticmethod
    def _hidden_rows(factor: Factor, fixed: dict[Parent, int], values: dict[str, IntArray], n: int,
                     slice_: Slice) -> FloatArray:
        return factor_rows(factor, fixed, values, n, slice_, "is not a hidden variable of its slice")

    def _successors(self, action: int, x: int, states: IntArray) -> tuple[list[tuple[int, float, FloatArray | None]], IntArray, IntArray, FloatArray]:
        """For hidden states (full indices) at `x`: the next observed values (value, weight,
        weights per state or None), and the hidden transition as (row, next full index, p)."""
        transitions, _, _ = self._factors[action]
        current = self._current(x)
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
            factor = restrict(transitions[variable.name], current)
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
        hidden: set[int] = set().union(*seen.values())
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
                        hidden.update(new)
                        if len(hidden) > HIDDEN_LIMIT:
                            raise ModelError(
                                f"more than {HIDDEN_LIMIT:,} hidden states are reachable from b0, more than the "
                                "solver keeps dense vectors for",
                                notes=["the hidden variables' product has "
                                       f"{int(np.prod(self._hsizes, dtype=np.float64)):.3g} states"])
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
        identity = is_identity(transition)
        successors = []
        for x2, weight, per_state in observed:
            x2values = np.unravel_index(x2, self._observed_sizes) if self.observed else ()
            nxt = {Parent.next(v.name): int(x2values[i]) for i, v in enumerate(self.observed)}
            factors = self._joint_observation(observations, nxt)
            successors.append(Successor(x2, weight, () if per_state is None else ((0, np.asarray(per_state)),), factors))
        reward = self._reachable_reward(rewards, x, transition, observed)
        return Step(action, x, (None if identity else transition,), tuple(successors), reward)

    def _joint_observation(self, observations: dict[str, Factor], nxt: dict[Parent, int]) -> tuple[ObservationFactor, ...]:
        n = len(self._states)
        hidden_parents = False
        parts = []
        for variable in self.observation_variables:
            factor = restrict(observations[variable.name], nxt)
            hidden_parents = hidden_parents or bool(factor.parents)
            rows = self._hidden_rows(observations[variable.name], nxt, self._values, n, Slice.NEXT)
            parts.append((self._obs_strides[self._obs_position[variable.name]], rows))
        likelihood, codes = joint_likelihood(n, parts)
        variables = tuple(range(len(self.observation_variables)))
        if not hidden_parents:
            return (ObservationFactor(None, np.ascontiguousarray(likelihood[:1]), codes, variables),)
        return (ObservationFactor(0, np.ascontiguousarray(likelihood), codes, variables),)

    def _reachable_reward(self, rewards: list[Factor], x: int, transition: Matrix,
                          observed: list[tuple[int, float, FloatArray | None]]) -> FloatArray:
        n = len(self._states)
        current = self._current(x)
        total = np.zeros(n)
        coo = transition.tocoo()
        for factor in rewards:
            f = restrict(factor, current)
            terms: list[tuple[float, FloatArray | None, Factor]] = []
            next_observed = [p for p in f.parents if p.slice is Slice.NEXT and p.variable in self._observed_index]
            if next_observed:
                for x2, weight, per_state in observed:
                    xv = np.unravel_index(x2, self._observed_sizes)
                    fixed = {p: int(xv[self._observed_index[p.variable]]) for p in next_observed}
                    terms.append((weight, per_state, restrict(f, fixed)))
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
