"""The factored model, read off the diagrams of the symbolic compilation.

* State variables: the fluents, merged into the fewest compound variables such that the
  next-state variables are independent given (s, a).  Independence is decided exactly on
  the ADDs: the joint T(a, s, ·) must equal the product of the group marginals (within
  1e-12), first pairwise to find the candidate groups, then for the whole partition.
  Groups are merged further until S is the product of the variables' value sets, so the
  factored state space is S itself (no unreachable combinations for the solver to carry).
* Parents: a CPT keeps a parent only if it depends on it for some valid state (states
  outside S are don't-cares); the action is a parent only if the table depends on it.
* Observation variables: the observation constants, merged the same way given (a, s'),
  with the rows Definition 1 leaves undefined filled with NA (as in the flat model).
* Rewards: one term per set of variables the utility laws read; utility atoms that depend
  on pf constants or auxiliary atoms add a term computed as an expectation on the diagram.
* The initial belief: one table per state variable, conditioned on the earlier ones only
  where D_init correlates them.

Statically determined fluents are kept as state variables (a function of the others); they
never need a parent in their own slice, because merging puts correlated next values into one
compound variable.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import networkx as nx
import numpy as np
import numpy.typing as npt

from ..diagrams.add import AddManager, Node
from ..errors import ModelError
from ..model.factored import (
    ACTION_PARENT,
    ActionCase,
    FactoredPomdp,
    Parent,
    SparseEntries,
    Table,
    Variable,
)
from .symbolic import Diagrams, SymbolicCompilation
from .vocabulary import NA, action_name

TOLERANCE = 1e-12
CASE_MINIMUM = 1 << 22
"""Cells from which a CPT that has the action as a parent is given per action (4M cells, 32
MiB as one array): 10i10p10r's observation of a confirmation has 6 million."""
_BIG = 1e30


@dataclass(frozen=True)
class _Group:
    """State (or observation) variable: fluent positions and their ADD variables per slice."""

    members: tuple[int, ...]
    now: tuple[int, ...]
    nxt: tuple[int, ...]
    combos: tuple[tuple[int, ...], ...]  # valid value combinations of the members


def independent_groups(manager: AddManager, joint: Node, variables: Sequence[int]) -> list[list[int]]:
    """The finest partition of `variables` (positions) whose marginals multiply to `joint`.

    `joint` is a conditional distribution over the ADD variables `variables` (given the
    others); pairwise dependence gives the candidate groups, and the product of the group
    marginals is then compared with the joint; groups that fail are merged.
    """
    n = len(variables)
    if n <= 1:
        return [list(range(n))]

    def marginal(keep: Sequence[int]) -> Node:
        return manager.sum_out(joint, [variables[i] for i in range(n) if i not in keep])

    singles = [marginal([i]) for i in range(n)]
    # independent variables (sensors of their own, each fluent's own successor) are the
    # common case: one product of the n marginals settles it, where the pairwise tests
    # below take n (n - 1) / 2 marginals of the joint
    product = manager.one
    for single in singles:
        product = manager.multiply(product, single)
    if manager.max_abs_difference(product, joint) <= TOLERANCE:
        return [[i] for i in range(n)]
    dependent = []
    for i, j in itertools.combinations(range(n), 2):
        pair = marginal([i, j])
        if manager.max_abs_difference(pair, manager.multiply(singles[i], singles[j])) > TOLERANCE:
            dependent.append((i, j))
    graph = nx.Graph()
    graph.add_nodes_from(range(n))
    graph.add_edges_from(dependent)
    return _coarsen(manager, joint, marginal, [sorted(c) for c in nx.connected_components(graph)])


def product_groups(manager: AddManager, mask: Node, variables: Sequence[int], groups: list[list[int]]) -> list[list[int]]:
    """Coarsen `groups` (positions into `variables`) until the set `mask` (a 0/1 ADD) is the
    product of its projections on the groups, so that a factored state space holds exactly
    the states: groups whose values constrain each other (two tigers never behind one
    door) are merged, the first pair that fails at a time."""
    n = len(variables)

    def projection(keep: Sequence[int]) -> Node:
        return manager.threshold(manager.sum_out(mask, [variables[i] for i in range(n) if i not in keep]))

    return _coarsen(manager, mask, projection, groups)


def _coarsen(manager: AddManager, target: Node, part: Callable[[Sequence[int]], Node],
             groups: Sequence[Sequence[int]]) -> list[list[int]]:
    """Merge `groups` until `target` is the product of its parts on them: each round merges
    the first pair whose joint part is not the product of their parts (all, if none is)."""
    merged_groups = sorted(sorted(g) for g in groups)
    while len(merged_groups) > 1:
        product = manager.one
        for group in merged_groups:
            product = manager.multiply(product, part(group))
        if manager.max_abs_difference(product, target) <= TOLERANCE:
            break
        for a, b in itertools.combinations(range(len(merged_groups)), 2):
            both = merged_groups[a] + merged_groups[b]
            joint = manager.multiply(part(merged_groups[a]), part(merged_groups[b]))
            if manager.max_abs_difference(part(both), joint) > TOLERANCE:
                merged_groups = sorted([g for k, g in enumerate(merged_groups) if k not in (a, b)] + [sorted(both)])
                break
        else:
            merged_groups = [sorted(itertools.chain.from_iterable(merged_groups))]
    return merged_groups


def reduce_parents(
    manager: AddManager, f: Node, mask: Node, candidates: Sequence[tuple[int, ...]]
) -> tuple[list[int], Node]:
    """Drop the candidate parents (each a tuple of ADD variables) `f` does not depend on
    where `mask` is 1; return the indices of the kept candidates and the reduced function
    (the common value where several values of a dropped parent are valid)."""
    kept = []
    for index, variables in enumerate(candidates):
        support = manager.support(f)
        if not support.intersection(variables):
            mask = manager.threshold(manager.sum_out(mask, list(variables)))
            continue
        valid = manager.multiply(f, mask)
        invalid = manager.subtract(manager.one, mask)
        upper = manager.add(valid, manager.scale(invalid, -_BIG))
        lower = manager.add(valid, manager.scale(invalid, _BIG))
        spread = manager.subtract(manager.max_out(upper, list(variables)),
                                  manager.scale(manager.max_out(manager.scale(lower, -1.0), list(variables)), -1.0))
        if manager.max_value(spread) <= TOLERANCE:
            count = manager.sum_out(mask, list(variables))
            f = manager.divide(manager.sum_out(valid, list(variables)), count)
            mask = manager.threshold(count)
        else:
            kept.append(index)
    return kept, f


class _Factoring:
    def __init__(self, compilation: SymbolicCompilation, discount: float) -> None:
        self.c = compilation
        self.d: Diagrams = compilation.diagrams()
        self.m = self.d.manager
        self.discount = discount

    # --- variables ----------------------------------------------------------------------

    def _combos(self, mask_now: Node, members: Sequence[int]) -> tuple[tuple[int, ...], ...]:
        d, m = self.d, self.m
        others = [d.fluent_now[i] for i in range(len(d.fluent_now)) if i not in members]
        projected = m.threshold(m.sum_out(mask_now, others))
        variables = sorted(d.fluent_now[i] for i in members)
        order = [variables.index(d.fluent_now[i]) for i in members]
        return tuple(tuple(key[k] for k in order) for key, _ in m.items(projected, variables))

    def state_groups(self) -> list[_Group]:
        d = self.d
        positions = independent_groups(self.m, d.transition, list(d.fluent_next))
        positions = product_groups(self.m, d.states, list(d.fluent_now), positions)
        groups = []
        for members in positions:
            combos = self._combos(d.states, members)
            groups.append(_Group(tuple(members), tuple(d.fluent_now[i] for i in members),
                                 tuple(d.fluent_next[i] for i in members), combos))
        return groups

    def _variable(self, members: Sequence[int], combos: Sequence[tuple[int, ...]], constants: Sequence[object],
                  domains: Sequence[Sequence[object]]) -> Variable:
        names = tuple(str(constants[i]) for i in members)
        assignments = tuple(tuple(str(domains[i][v]) for i, v in zip(members, combo, strict=True)) for combo in combos)
        values = tuple("|".join(a) for a in assignments)
        return Variable("*".join(names), values, names, assignments)

    # --- tables -------------------------------------------------------------------------

    def _table(self, f: Node | tuple[tuple[int, ...], npt.NDArray[np.float64]],
               parents: Sequence[tuple[Parent, tuple[int, ...], Sequence[tuple[int, ...]]]],
               child: tuple[tuple[int, ...], Sequence[tuple[int, ...]]] | None) -> npt.NDArray[np.float64]:
        """Dense array over the parents (and child), compound axes indexed by combos, of an ADD
        `f` or of a table (its ADD variables, its array: a direct reward term, read without
        the round trip through a diagram)."""
        m = self.m
        axes = [(variables, combos) for _, variables, combos in parents]
        if child is not None:
            axes.append(child)
        flat_vars = sorted(v for variables, _ in axes for v in variables)
        if isinstance(f, tuple):
            support, array = f
            # the term's axes in flat_vars' order, broadcast along the variables it does not read
            shape = [m.sizes[v] if v in support else 1 for v in flat_vars]
            dense = np.broadcast_to(array.reshape(shape), tuple(m.sizes[v] for v in flat_vars))
        else:
            dense = m.to_array(f, flat_vars)
        position = {v: i for i, v in enumerate(flat_vars)}
        index_arrays = []
        for k, (variables, combos) in enumerate(axes):
            shape = [1] * len(axes)
            shape[k] = len(combos)
            for member, variable in enumerate(variables):
                column = np.array([combo[member] for combo in combos], dtype=np.int64).reshape(shape)
                index_arrays.append((position[variable], column))
        index = [None] * len(flat_vars)
        for pos, column in index_arrays:
            index[pos] = column  # type: ignore[call-overload]
        result = dense[tuple(index)] if flat_vars else dense.reshape(())
        return np.array(result, dtype=np.float64).reshape([len(c) for _, c in axes])

    def _cpt(self, joint: Node, child_vars: tuple[int, ...], child_combos: Sequence[tuple[int, ...]], mask: Node,
             candidates: Sequence[tuple[Parent, tuple[int, ...], Sequence[tuple[int, ...]]]], fill: str,
             na_value: int | None = None, *, child_name: str) -> Table:
        """A CPT: marginal of the child, parents reduced under `mask`, empty rows filled; per
        action (one case per distinct rows) where the action is a parent and the whole array
        would have CASE_MINIMUM cells or more."""
        m = self.m
        kept, reduced = reduce_parents(m, joint, mask, [variables for _, variables, _ in candidates])
        parents = [candidates[i] for i in kept]
        child = (child_vars, child_combos)
        shape = (*(len(combos) for _, _, combos in parents), len(child_combos))
        names = tuple(p for p, _, _ in parents)
        if names and names[0] == ACTION_PARENT and math.prod(shape) >= CASE_MINIMUM:
            return Table(names, None, child_name, cases=self._cases(reduced, parents, child, fill, na_value),
                         shape=shape)
        return Table(names, self._filled(self._table(reduced, parents, child), fill, na_value), child_name)

    def _cases(self, f: Node, parents: Sequence[tuple[Parent, tuple[int, ...], Sequence[tuple[int, ...]]]],
               child: tuple[tuple[int, ...], Sequence[tuple[int, ...]]], fill: str,
               na_value: int | None) -> list[ActionCase]:
        """The rows of `f` per action, actions with the same diagram (the same function: ADDs
        are canonical) in one case over the parents that diagram reads.  Each case holds
        exactly the rows of the whole array for its actions."""
        m = self.m
        (action_var,) = parents[0][1]
        count = len(parents[0][2])
        if m.top(f) == action_var:
            rows = list(m.children(f))
        else:
            rows = [m.restrict(f, {action_var: a}) for a in range(count)]
        actions_of: dict[Node, list[int]] = {}
        for action, node in enumerate(rows):
            actions_of.setdefault(node, []).append(action)
        cases = []
        for node, actions in actions_of.items():
            support = m.support(node)
            own = [p for p in parents[1:] if support.intersection(p[1])]
            values = self._filled(self._table(node, own, child), fill, na_value)
            cases.append(ActionCase(tuple(actions), tuple(p for p, _, _ in own), values))
        return cases

    def _no_na_observation(self, undefined: Node) -> None:
        """The flat model's error (compile/definition.py) for a row Definition 1 leaves
        undefined when the all-NA observation that would fill it is not in Ω."""
        c, d, m = self.c, self.d, self.m
        for values, _ in m.items(undefined, [d.action, *d.fluent_next]):
            state = ", ".join(f"{constant}={domain[v]}" for constant, domain, v in
                              zip(c.fluents.constants, c.fluents.domains, values[1:], strict=True)) or "(no fluents)"
            raise ModelError(
                f"the observation of next state {{{state}}} under action {action_name(d.actions[values[0]])} is "
                "undefined (the state is not reachable by the action), and the all-NA observation that fills such "
                "rows is not in Ω", notes=["allow every observation constant to be NA at once in D0"])

    @staticmethod
    def _filled(values: npt.NDArray[np.float64], fill: str, na_value: int | None) -> npt.NDArray[np.float64]:
        """`values` with the rows that hold no probability filled: uniform, or all on NA."""
        sums = values.sum(axis=-1)
        empty = np.abs(sums) <= TOLERANCE
        if np.any(empty):
            if fill == "uniform":
                values[empty] = 1.0 / values.shape[-1]
            else:
                assert na_value is not None
                values[empty] = 0.0
                rows = np.nonzero(empty)
                cells = (*rows, np.full(len(rows[0]), na_value))
                values[cells] = 1.0
        return values

    # --- the model ----------------------------------------------------------------------

    def model(self) -> FactoredPomdp:
        c, d, m = self.c, self.d, self.m
        fluents, observation_slots = c.fluents, c.observations_slots
        groups = self.state_groups()
        variables = [self._variable(g.members, g.combos, fluents.constants, fluents.domains) for g in groups]
        action_candidate = (ACTION_PARENT, (d.action,), [(a,) for a in range(len(d.actions))])
        state_candidates = [(Parent.state(v.name), g.now, g.combos) for g, v in zip(groups, variables, strict=True)]
        next_candidates = [(Parent.next(v.name), g.nxt, g.combos) for g, v in zip(groups, variables, strict=True)]

        # transitions
        transitions = []
        for group, variable in zip(groups, variables, strict=True):
            others = [v for v in d.fluent_next if v not in group.nxt]
            marginal = m.sum_out(d.transition, others)
            transitions.append(self._cpt(marginal, group.nxt, group.combos, d.states,
                                         [action_candidate, *state_candidates], "uniform", child_name=variable.name))

        # observations (rows left undefined by Definition 1 are NA)
        defined = m.threshold(d.observation_weight)
        na = m.one
        for var, constant, domain in zip(d.observation_next, observation_slots.constants, observation_slots.domains, strict=True):
            target = 0 if constant.by_presence else (domain.index(NA) if NA in domain else None)
            if target is None:
                na = None  # type: ignore[assignment]
                break
            na = m.multiply(na, m.indicator(var, target))
        full = d.observation
        next_mask = _rename(m, d.states, dict(zip(d.fluent_now, d.fluent_next, strict=True)))
        undefined = m.multiply(next_mask, m.subtract(m.one, defined))
        filled_rows = round(m.value(m.sum_out(undefined, [d.action, *d.fluent_next])))
        if filled_rows and na is None:
            self._no_na_observation(undefined)
        if na is not None:
            full = m.add(m.multiply(full, defined), m.multiply(na, m.subtract(m.one, defined)))
        obs_positions = independent_groups(m, full, list(d.observation_next)) if d.observation_next else []
        observation_variables, observations = [], []
        for members in obs_positions:
            obs_vars = tuple(d.observation_next[i] for i in members)
            combos = self._observation_combos(members)
            variable = self._variable(members, combos, observation_slots.constants, observation_slots.domains)
            others = [v for v in d.observation_next if v not in obs_vars]
            marginal = m.sum_out(full, others)
            na_combo = self._na_combo(members, combos)
            observation_variables.append(variable)
            observations.append(self._cpt(marginal, obs_vars, combos, next_mask, [action_candidate, *next_candidates],
                                          "na" if na_combo is not None else "uniform", na_combo,
                                          child_name=variable.name))

        rewards = self._rewards(groups, variables, action_candidate)
        initial = self._initial(groups, variables)
        variables = _mark_fully_observable(variables, transitions, initial)
        notes = []
        compound = [v.name for v in variables if v.is_compound]
        if compound:
            notes.append("merged fluents whose next values are correlated or whose values constrain each "
                         "other: " + ", ".join(compound))
        return FactoredPomdp(
            discount=self.discount,
            actions=tuple(action_name(a) for a in d.actions),
            state_variables=tuple(variables),
            observation_variables=tuple(observation_variables),
            initial=tuple(initial),
            transitions=tuple(transitions),
            observations=tuple(observations),
            rewards=tuple(rewards),
            notes=tuple(notes),
            filled_observation_rows=filled_rows,
        )

    def _observation_combos(self, members: Sequence[int]) -> tuple[tuple[int, ...], ...]:
        d, m = self.d, self.m
        others = [d.observation_now[i] for i in range(len(d.observation_now)) if i not in members]
        projected = m.threshold(m.sum_out(d.observations, others))
        variables = sorted(d.observation_now[i] for i in members)
        order = [variables.index(d.observation_now[i]) for i in members]
        combos = [tuple(key[k] for k in order) for key, _ in m.items(projected, variables)]
        na = self._na_values(members)
        if na is not None and na not in combos:
            combos.append(na)
        return tuple(sorted(combos))

    def _na_values(self, members: Sequence[int]) -> tuple[int, ...] | None:
        slots = self.c.observations_slots
        values = []
        for i in members:
            constant, domain = slots.constants[i], slots.domains[i]
            if constant.by_presence:
                values.append(0)
            elif NA in domain:
                values.append(domain.index(NA))
            else:
                return None
        return tuple(values)

    def _na_combo(self, members: Sequence[int], combos: Sequence[tuple[int, ...]]) -> int | None:
        na = self._na_values(members)
        return None if na is None or na not in combos else list(combos).index(na)

    def _rewards(self, groups: Sequence[_Group], variables: Sequence[Variable],
                 action_candidate: tuple[Parent, tuple[int, ...], Sequence[tuple[int, ...]]]) -> list[Table]:
        d, m = self.d, self.m
        terms: dict[tuple[Parent, ...], npt.NDArray[np.float64] | SparseEntries] = {}

        def add_term(parents: list[tuple[Parent, tuple[int, ...], Sequence[tuple[int, ...]]]],
                     f: Node | tuple[tuple[int, ...], npt.NDArray[np.float64]]) -> None:
            values = self._table(f, parents, None)
            key = tuple(p for p, _, _ in parents)
            held = terms.get(key)
            if held is None:
                terms[key] = values
            else:
                terms[key] = (held.dense() if isinstance(held, SparseEntries) else held) + values

        for support, table in d.reward_terms:
            if isinstance(table, SparseEntries):
                if not len(table.amounts):
                    continue
                parents = self._term_parents(support, groups, variables, action_candidate)
                key = tuple(p for p, _, _ in parents)
                moved = None if key in terms else _sparse_on_parents(table, support, parents, m.sizes)
                if moved is not None:
                    terms[key] = moved
                    continue
                table = table.dense()
            if not np.any(table):
                continue
            f = (tuple(support), table) if support else m.constant(float(table))
            add_term(self._term_parents(support, groups, variables, action_candidate), f)
        if m.max_abs_difference(d.indirect_reward, m.zero) > 0.0:
            mask = m.threshold(d.transition)
            candidates = [action_candidate,
                          *[(Parent.state(v.name), g.now, g.combos) for g, v in zip(groups, variables, strict=True)],
                          *[(Parent.next(v.name), g.nxt, g.combos) for g, v in zip(groups, variables, strict=True)]]
            kept, reduced = reduce_parents(m, d.indirect_reward, mask, [c[1] for c in candidates])
            add_term([candidates[i] for i in kept], reduced)
        return [Table(parents, sparse=values) if isinstance(values, SparseEntries) else Table(parents, values)
                for parents, values in sorted(terms.items(), key=lambda t: [str(p) for p in t[0]])]

    @staticmethod
    def _term_parents(support: Sequence[int], groups: Sequence[_Group], variables: Sequence[Variable],
                      action_candidate: tuple[Parent, tuple[int, ...], Sequence[tuple[int, ...]]],
                      ) -> list[tuple[Parent, tuple[int, ...], Sequence[tuple[int, ...]]]]:
        """The parents of a reward term over the ADD variables `support`."""
        group_of_now = {v: k for k, g in enumerate(groups) for v in g.now}
        group_of_next = {v: k for k, g in enumerate(groups) for v in g.nxt}
        parents: list[tuple[Parent, tuple[int, ...], Sequence[tuple[int, ...]]]] = []
        if action_candidate[1][0] in support:
            parents.append(action_candidate)
        for k in sorted({group_of_now[v] for v in support if v in group_of_now}):
            parents.append((Parent.state(variables[k].name), groups[k].now, groups[k].combos))
        for k in sorted({group_of_next[v] for v in support if v in group_of_next}):
            parents.append((Parent.next(variables[k].name), groups[k].nxt, groups[k].combos))
        return parents

    def _initial(self, groups: Sequence[_Group], variables: Sequence[Variable]) -> list[Table]:
        d, m = self.d, self.m
        total = m.sum_out(d.initial, list(d.fluent_now))
        belief = m.divide(d.initial, total)
        # independent if the product of the group marginals is the joint
        marginals = []
        for group in groups:
            others = [v for v in d.fluent_now if v not in group.now]
            marginals.append(m.sum_out(belief, others))
        product = m.one
        for marginal in marginals:
            product = m.multiply(product, marginal)
        tables = []
        if m.max_abs_difference(product, belief) <= TOLERANCE:
            for group, variable, marginal in zip(groups, variables, marginals, strict=True):
                values = self._table(marginal, [], (group.now, group.combos))
                tables.append(Table((), values, variable.name))
            return tables
        # chain rule: P(X_k | X_1..X_{k-1}), parents reduced where P(X_1..X_{k-1}) > 0
        for k, (group, variable) in enumerate(zip(groups, variables, strict=True)):
            later = [v for g in groups[k + 1:] for v in g.now]
            joint = m.sum_out(belief, later)
            earlier = [v for g in groups[:k] for v in g.now]
            condition = m.sum_out(joint, list(group.now))
            conditional = m.divide(joint, condition)
            candidates = [(Parent.state(variables[j].name), groups[j].now, groups[j].combos) for j in range(k)]
            kept, reduced = reduce_parents(m, conditional, m.threshold(condition), [c[1] for c in candidates])
            parents = [candidates[i] for i in kept]
            values = self._table(reduced, parents, (group.now, group.combos))
            sums = values.sum(axis=-1)
            empty = np.abs(sums) <= TOLERANCE
            if np.any(empty):
                values[empty] = 1.0 / values.shape[-1]
            tables.append(Table(tuple(p for p, _, _ in parents), values, variable.name))
            del earlier
        return tables


def _sparse_on_parents(entries: SparseEntries, support: Sequence[int],
                       parents: Sequence[tuple[Parent, tuple[int, ...], Sequence[tuple[int, ...]]]],
                       sizes: Sequence[int]) -> SparseEntries | None:
    """The cells of a sparse term over ADD variables as cells over the table's parents, when
    each parent is one ADD variable with all its values (None otherwise: then it goes dense)."""
    columns = []
    for _, variables, combos in parents:
        if len(variables) != 1 or list(combos) != [(i,) for i in range(sizes[variables[0]])]:
            return None
        columns.append(list(support).index(variables[0]))
    if len(columns) != len(support):
        return None
    coordinates = entries.coordinates[:, columns]
    order = np.lexsort(coordinates.T[::-1]) if len(coordinates) else np.arange(0)
    return SparseEntries(tuple(len(combos) for _, _, combos in parents), coordinates[order], entries.amounts[order])


def _mark_fully_observable(variables: Sequence[Variable], transitions: Sequence[Table],
                           initial: Sequence[Table]) -> list[Variable]:
    """Mark the state variables the agent always knows: a certain initial value, and a next
    value that the action and the variable's own value determine (Terminated in the dialog
    domain).  SARSOP then plans over the remaining hidden variables only (a MOMDP)."""
    by_child = {t.child: t for t in initial}
    marked = []
    for variable, transition in zip(variables, transitions, strict=True):
        start = by_child.get(variable.name)
        own = {ACTION_PARENT, Parent.state(variable.name)}
        known = (start is not None and not start.parents and int(np.count_nonzero(start.values)) == 1
                 and set(transition.parents) <= own
                 and bool(np.all((transition.values == 0.0) | (transition.values == 1.0))))
        marked.append(dataclasses.replace(variable, fully_observable=True) if known else variable)
    return marked


def _rename(manager: AddManager, f: Node, mapping: dict[int, int]) -> Node:
    """`f` with variables renamed (the renaming must keep the order of `f`'s variables)."""
    memo: dict[Node, Node] = {}

    def walk(g: Node) -> Node:
        cached = memo.get(g)
        if cached is not None:
            return cached
        top = manager.top(g)
        if top is None:
            return g
        result = manager.node(mapping.get(top, top), [walk(child) for child in manager.children(g)])
        memo[g] = result
        return result

    return walk(f)


def factored_model(compilation: SymbolicCompilation, discount: float) -> FactoredPomdp:
    """The factored POMDP of a symbolic compilation (see the module docstring)."""
    factoring = _Factoring(compilation, discount)
    with compilation.progress.stage("factored tables"):
        return factoring.model()
