"""The flat POMDP of a symbolic compilation: every state, observation and nonzero entry of
T, O and R read off the diagrams (the factored model is :mod:`pbcp_dd.compile.factor`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..lang.program import LpmlnProgram
from ..memory import guarded
from ..model.factored import SparseEntries
from ..model.flat import FlatPomdp
from ..model.sparse import SparseTensor3
from ..progress import QUIET, Progress
from .definition import flat_from_vocabulary, undefined_observation_rows
from .room import check_flat_room
from .symbolic import SymbolicCompilation
from .vocabulary import Vocabulary


@guarded("the flat POMDP (every state, observation and entry of T, O and R)")
def flat_model(compilation: SymbolicCompilation, discount: float) -> FlatPomdp:
    """The flat POMDP of Definition 1 (states, observations and entries enumerated)."""
    d = compilation.diagrams()
    manager = d.manager
    check_flat_room(manager, d.states, d.fluent_now, compilation.fluents.constants)
    states = [s for s, _ in manager.items(d.states, list(d.fluent_now))]
    observations = [o for o, _ in manager.items(d.observations, list(d.observation_now))]
    vocabulary = Vocabulary.build(compilation.fluents.constants, compilation.fluents.domains,
                                  compilation.observations_slots.constants, compilation.observations_slots.domains,
                                  states, observations, d.actions)
    n_s, n_a, n_o = len(vocabulary.states), len(vocabulary.actions), len(vocabulary.observations)
    state_index = vocabulary.state_index
    k = len(d.fluent_now)
    trans_vars = sorted([d.action, *d.fluent_now, *d.fluent_next])
    at = {v: i for i, v in enumerate(trans_vars)}
    a_pos, s_pos, s2_pos = at[d.action], [at[v] for v in d.fluent_now], [at[v] for v in d.fluent_next]
    entries_t: list[tuple[int, int, int]] = []
    values_t: list[float] = []
    for key, p in manager.items(d.transition, trans_vars):
        s = tuple(key[i] for i in s_pos)
        s2 = tuple(key[i] for i in s2_pos)
        entries_t.append((key[a_pos], state_index[s], state_index[s2]))
        values_t.append(p)
    index_t = np.array(entries_t, dtype=np.int64).reshape(-1, 3)
    trans = SparseTensor3.from_arrays((n_a, n_s, n_s), index_t, np.array(values_t))
    # rewards: indirect (diagram) + direct terms, at the transitions
    reward_values = np.zeros(len(trans), dtype=np.float64)
    if manager.max_abs_difference(d.indirect_reward, manager.zero) > 0.0:
        reward_lookup = {}
        for key, r in manager.items(d.indirect_reward, trans_vars):
            s = tuple(key[i] for i in s_pos)
            s2 = tuple(key[i] for i in s2_pos)
            if s in state_index and s2 in state_index:
                reward_lookup[key[a_pos], state_index[s], state_index[s2]] = r
        reward_values += np.array([reward_lookup.get(tuple(e), 0.0) for e in trans.index.tolist()])
    if d.reward_terms:
        state_array = np.array(vocabulary.states, dtype=np.int64).reshape(n_s, k)
        columns = {d.action: trans.index[:, 0]}
        for i in range(k):
            columns[d.fluent_now[i]] = state_array[trans.index[:, 1], i]
            columns[d.fluent_next[i]] = state_array[trans.index[:, 2], i]
        for support, table in d.reward_terms:
            if isinstance(table, SparseEntries):
                reward_values += _sparse_lookup(table, [columns[v] for v in support])
            elif not support:
                reward_values += float(table)
            else:
                reward_values += table[tuple(columns[v] for v in support)]
    reward = SparseTensor3.from_arrays((n_a, n_s, n_s), trans.index, reward_values)
    # observations; undefined rows get the all-NA observation
    obs_vars = sorted([d.action, *d.fluent_next, *d.observation_next])
    at = {v: i for i, v in enumerate(obs_vars)}
    a_pos, s2_pos, o_pos = at[d.action], [at[v] for v in d.fluent_next], [at[v] for v in d.observation_next]
    entries_o: list[tuple[int, int, int]] = []
    values_o: list[float] = []
    observation_index = vocabulary.observation_index
    for key, p in manager.items(d.observation, obs_vars):
        s2 = tuple(key[i] for i in s2_pos)
        o = tuple(key[i] for i in o_pos)
        if s2 not in state_index:
            continue
        entries_o.append((key[a_pos], state_index[s2], observation_index[o]))
        values_o.append(p)
    defined = set()
    reach_vars = sorted([d.action, *d.fluent_next])
    at = {v: i for i, v in enumerate(reach_vars)}
    for key, _ in manager.items(manager.threshold(d.observation_weight), reach_vars):
        s2 = tuple(key[at[v]] for v in d.fluent_next)
        if s2 in state_index:
            defined.add((key[at[d.action]], state_index[s2]))
    filled, na = undefined_observation_rows(vocabulary, lambda a, s2: (a, s2) in defined)
    for a, target in filled:
        entries_o.append((a, target, na))
        values_o.append(1.0)
    observation = SparseTensor3.from_arrays((n_a, n_s, n_o), np.array(entries_o, dtype=np.int64).reshape(-1, 3), np.array(values_o))
    initial = np.zeros(n_s, dtype=np.float64)
    total = 0.0
    for key, w in manager.items(d.initial, list(d.fluent_now)):
        if key in state_index:
            initial[state_index[key]] += w
            total += w
    initial /= total
    return flat_from_vocabulary(vocabulary, discount, initial, trans, observation, reward, filled,
                                tuple(compilation.d1.signature.warnings))


def compile_symbolic(
    program: LpmlnProgram,
    discount: float,
    *,
    progress: Progress = QUIET,
    statistics: Callable[[str, int], None] | Callable[[str, float], None] | None = None,
) -> FlatPomdp:
    """Definition 1 by weighted counting on diagrams (the flat model)."""
    compilation = SymbolicCompilation(program, progress=progress, statistics=statistics)
    return compilation.flat(discount)


def _sparse_lookup(entries: SparseEntries, index: Sequence[np.ndarray]) -> np.ndarray:
    """The cells of a sparse term at the given index arrays (zero where it has none)."""
    flat = np.ravel_multi_index(tuple(index), entries.shape)
    cells = np.ravel_multi_index(tuple(entries.coordinates.T), entries.shape)  # sorted: C order
    found = np.clip(np.searchsorted(cells, flat), 0, max(len(cells) - 1, 0))
    result = np.zeros(len(flat), dtype=np.float64)
    if len(cells):
        hit = cells[found] == flat
        result[hit] = entries.amounts[found[hit]]
    return result
