"""The source of a factored POMDP with belief blocks.

The fully observable state variables form the observed index x; the hidden ones are
partitioned into the finest belief blocks the tables allow (see :mod:`pbcp_dd.model.access`):
a union-find over the hidden variables joins each variable with the hidden parents of its
transition, of the observations that depend on it and of its initial table, action by
action.  A step restricts the tables to the action and the observed value and builds, per
block, the transition as a product of the variables' rows, the observation factors per
block and the expected reward as one einsum per reward term.
"""

from __future__ import annotations

import functools
import itertools
import string
from collections.abc import Sequence

import numpy as np

from ...errors import ModelError
from ...union_find import UnionFind
from ..factored import ACTION_PARENT, FactoredPomdp, Parent, Slice
from ..sparse import FloatArray, IntArray
from .data import (
    HIDDEN_LIMIT,
    ActionClass,
    Block,
    InitialState,
    Matrix,
    ObservationFactor,
    Step,
    Successor,
)
from .source import Source
from .symmetries import FlatSymmetries, block_symmetries
from .tables import (
    Factor,
    effective,
    factor_rows,
    joint_likelihood,
    kron_rows,
    restrict,
    strides,
)

TABLE_SYMMETRY_STATES = 2000
"""Factored models of one hidden variable up to this many values are flattened to find
symmetries from the tables when their names give none (flattening goes state by state)."""


class FactoredSource(Source):
    """A factored POMDP: observed variables, belief blocks of hidden ones (see the module
    docstring); with `use_blocks` False the hidden variables form one block."""

    def __init__(self, model: FactoredPomdp, *, use_blocks: bool, with_initial: bool = True) -> None:
        self.model = model
        self.discount = model.discount
        self.actions = model.actions
        variables = model.state_variables
        self._initial_table = {t.child: t for t in model.initial}
        # per action: effective transition, observation and reward factors
        self._factors = [self._action_factors(a) for a in range(len(model.actions))]

        def hidden_parents(factor: Factor, slice_: Slice, hidden_names: set[str]) -> set[str]:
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
        uf = UnionFind(len(hidden_all))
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
        self._obs_strides = strides([v.size for v in model.observation_variables])
        self._obs_position = {v.name: i for i, v in enumerate(model.observation_variables)}
        self.action_classes = self._classes()
        self.initial = self._initial_states() if with_initial else ()
        self.n_hidden = int(np.prod([b.size for b in self.blocks], dtype=np.int64)) if self.blocks else 1
        self.dense = self.n_hidden <= HIDDEN_LIMIT

    @property
    def factored(self) -> FactoredPomdp:
        return self.model

    def hidden_state_values(self) -> dict[str, IntArray]:
        result: dict[str, IntArray] = {}
        ys = np.arange(self.n_hidden, dtype=np.int64)
        block_shape = tuple(b.size for b in self.blocks)
        digits = np.unravel_index(ys, block_shape) if self.blocks else ()
        for block, yb in zip(self.blocks, digits, strict=True):
            for v, values in zip(block.variables, np.unravel_index(yb, block.sizes), strict=True):
                result[self.hidden[v].name] = np.asarray(values, dtype=np.int64)
        return result

    # --- per action ---------------------------------------------------------------------

    def _action_factors(self, a: int) -> tuple[dict[str, Factor], dict[str, Factor], list[Factor]]:
        fixed = {ACTION_PARENT: a}
        transitions = {t.child: effective(restrict(t, fixed)) for t in self.model.transitions if t.child is not None}
        observations = {t.child: effective(restrict(t, fixed)) for t in self.model.observations if t.child is not None}
        rewards = [f for f in (effective(restrict(t, fixed)) for t in self.model.rewards) if f.values.any()]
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
                factor = restrict(table, fixed)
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
                    factor = restrict(self._initial_table[name], fixed)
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

    def _rows(self, factor: Factor, fixed: dict[Parent, int], b: int, slice_: Slice) -> FloatArray:
        """``rows[y_B, v]``: the factor's distribution for each value of block `b`."""
        return factor_rows(factor, fixed, self._grid(b), self.blocks[b].size, slice_, "outside its block")

    def _current(self, x: int) -> dict[Parent, int]:
        """The current values of the observed variables at observed index `x`."""
        xvalues = tuple(int(v) for v in np.unravel_index(x, self._observed_sizes)) if self.observed else ()
        return {Parent.state(v.name): xvalues[i] for i, v in enumerate(self.observed)}

    def step(self, action: int, x: int) -> Step:
        transitions, observations, rewards = self._factors[action]
        current = self._current(x)
        # hidden blocks
        block_transitions: list[Matrix | None] = []
        marginal_rows: dict[str, FloatArray] = {}
        for b, block in enumerate(self.blocks):
            grid = self._grid(b)
            rows_list = []
            identity = True
            for v in block.variables:
                name = self.hidden[v].name
                rows = self._rows(transitions[name], current, b, Slice.STATE)
                marginal_rows[name] = rows
                own = grid[name]
                if not (rows.shape[1] == self.hidden[v].size and np.all(rows[np.arange(block.size), own] == 1.0)):
                    identity = False
                rows_list.append(rows)
            block_transitions.append(None if identity else kron_rows(rows_list, block.size))
        # observed next values
        xchildren: list[tuple[int | None, FloatArray]] = []
        for observed_variable in self.observed:
            factor = restrict(transitions[observed_variable.name], current)
            dependent = sorted({p.variable for p in factor.parents})
            if not dependent:
                xchildren.append((None, factor.values.reshape(-1)))
            else:
                owner = self.block_of[dependent[0]]
                if any(self.block_of.get(d) != owner for d in dependent):
                    raise ModelError(f"internal: {observed_variable.name} depends on several blocks")
                rows = self._rows(transitions[observed_variable.name], current, owner, Slice.STATE)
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
        reward = self._reward(rewards, current, marginal_rows, successors) if self.dense else np.zeros(0)
        return Step(action, x, tuple(block_transitions), tuple(successors), reward)

    def _observation_factors(self, observations: dict[str, Factor], x2values: Sequence[int]) -> tuple[ObservationFactor, ...]:
        nxt = {Parent.next(v.name): int(x2values[i]) for i, v in enumerate(self.observed)}
        per_block: dict[int | None, list[tuple[str, FloatArray]]] = {}
        for variable in self.observation_variables:
            factor = restrict(observations[variable.name], nxt)
            blocks = {self.block_of[p.variable] for p in factor.parents}
            if not blocks:
                per_block.setdefault(None, []).append((variable.name, factor.values.reshape(1, -1)))
                continue
            (b,) = blocks
            rows = self._rows(observations[variable.name], nxt, b, Slice.NEXT)
            per_block.setdefault(b, []).append((variable.name, rows))
        result = []
        for key in sorted(per_block, key=lambda k: -1 if k is None else k):
            parts = per_block[key]
            n = parts[0][1].shape[0]
            likelihood, codes = joint_likelihood(n, [(self._obs_strides[self._obs_position[name]], rows)
                                                     for name, rows in parts])
            variables = tuple(sorted(self._obs_position[name] for name, _ in parts))
            result.append(ObservationFactor(key, np.ascontiguousarray(likelihood), codes, variables))
        return tuple(result)

    def _reward(self, rewards: list[Factor], current: dict[Parent, int], marginal_rows: dict[str, FloatArray],
                successors: list[Successor]) -> FloatArray:
        """R(x, y, a) over the hidden index (blocks in order)."""
        shape = tuple(b.size for b in self.blocks)
        total = np.zeros(shape)
        for factor in rewards:
            f = restrict(factor, current)
            next_observed = [p for p in f.parents if p.slice is Slice.NEXT and p.variable in self._observed_index]
            if next_observed:
                # expectation over the observed next values
                for successor in successors:
                    xv = np.unravel_index(successor.x, self._observed_sizes)
                    fixed = {p: int(xv[self._observed_index[p.variable]]) for p in next_observed}
                    g = restrict(f, fixed)
                    weight = np.full(shape, successor.weight)
                    for b, w in successor.state_weights:
                        weight = weight * w.reshape([-1 if k == b else 1 for k in range(len(shape))])
                    total += weight * self._hidden_expectation(g, marginal_rows, shape)
            else:
                total += self._hidden_expectation(f, marginal_rows, shape)
        return total.reshape(-1)

    def _hidden_expectation(self, f: Factor, marginal_rows: dict[str, FloatArray], shape: tuple[int, ...]) -> FloatArray:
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

    _table_symmetries: FlatSymmetries | None = None
    _found: tuple[tuple[tuple[int, ...], ...], ...] | None = None

    def symmetries(self) -> tuple[tuple[tuple[int, ...], ...], ...]:
        """By the names of the values (:func:`block_symmetries`); where that finds none and
        the model is flat in all but form (one state variable, hidden, of at most
        `TABLE_SYMMETRY_STATES` values), from the tables as for a `.pomdp` file.  SARSOP's
        Tiger.pomdpx names its doors `tiger-left` and its actions `open-left`, which no
        renaming of whole words relates."""
        if self._found is None:
            found = block_symmetries(self.model, self.hidden, self.blocks)
            if (not any(found) and len(self.model.state_variables) == 1 and len(self.hidden) == 1
                    and not self.observed and 2 <= self.blocks[0].size <= TABLE_SYMMETRY_STATES):
                # one state variable: the flat states are its values, in the hidden index's order
                from ..factored import flatten
                from .flat_source import FlatSource

                table = FlatSource(flatten(self.model)).table_symmetries()
                if table.classes:
                    self._table_symmetries = table
                    found = (table.classes,)
            self._found = found
        return self._found

    def action_permutation(self, perms: Sequence[IntArray | None]) -> IntArray:
        self.symmetries()
        if self._table_symmetries is not None:
            return self._table_symmetries.action_permutation(perms[0])
        return super().action_permutation(perms)
