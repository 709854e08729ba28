"""Interchangeable values: swaps of a hidden variable's values that leave a model unchanged.

Where swapping two values of a hidden variable, together with the actions and observation
values named after them (``ConfirmItem(coffee)`` and ``ConfirmItem(coke)``), leaves every
table as it is, V*(b) = V*(σ b) and solvers may sort a belief within each class of such
values.  Names are matched as words (:func:`word_pattern`), which is also how
:func:`renamed_actions` renames actions.

A flat model (a Cassandra file) has no names to go by: :func:`flat_symmetries` finds swaps
of two states from the tables alone, with the permutations of the actions and observations
that go with them, and :class:`FlatSymmetries` composes those swaps into the action
permutation of any reordering within a class.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ...union_find import UnionFind
from ..factored import FactoredPomdp, Slice, Variable
from ..sparse import FloatArray, IntArray
from .data import Block, Matrix
from .tables import csr_key


def word_pattern(names: Sequence[str]) -> re.Pattern[str]:
    """The names as words, not inside longer names (``ConfirmItem(coke)``,
    ``Deliver_coke_alice``); alternatives are tried in the order given."""
    return re.compile(r"(?<![A-Za-z0-9'])(" + "|".join(re.escape(n) for n in names) + r")(?![A-Za-z0-9'])")


def block_symmetries(model: FactoredPomdp, hidden: Sequence[Variable], blocks: Sequence[Block]
                     ) -> tuple[tuple[tuple[int, ...], ...], ...]:
    """Per block, the classes of interchangeable values of its variable (see
    :meth:`~pbcp_dd.model.access.PlanningModel.symmetries`): only blocks of one variable."""
    result: list[tuple[tuple[int, ...], ...]] = []
    for block in blocks:
        if len(block.variables) != 1 or block.size < 2:
            result.append(())
            continue
        variable = hidden[block.variables[0]]
        uf = UnionFind(variable.size)
        if not variable.is_compound:
            alike: dict[bytes, list[int]] = {}
            signatures = (_value_signatures(model, variable) if variable.size > DIGEST_FROM
                          else [b""] * variable.size)
            for v, signature in enumerate(signatures):
                alike.setdefault(signature, []).append(v)
            for group in alike.values():
                for a, i in enumerate(group):
                    for j in group[a + 1:]:
                        if uf.find(i) != uf.find(j) and swap_is_symmetry(model, variable, i, j):
                            uf.union([i, j])
        classes: dict[int, list[int]] = {}
        for v in range(variable.size):
            classes.setdefault(uf.find(v), []).append(v)
        result.append(tuple(tuple(c) for c in classes.values() if len(c) > 1))
    return tuple(result)


DIGEST_FROM = 8
"""Variables of more values than this have their pairs prefiltered by :func:`_value_signatures`
(a few pairs are cheaper to check directly: most fail on the first small table, while a
digest reads every table the variable is in, 8e6 entries for RockSample_11_11's sensor)."""


def _value_signatures(model: FactoredPomdp, variable: Variable) -> list[bytes]:
    """Per value of `variable`, a digest of the multisets of entries (to 9 decimals) of every
    table's slice at that value, along each axis of the variable.  A swap of i and j that
    leaves the tables unchanged maps each slice at i onto the one at j, permuted along the
    other axes, so values of different digests are never swapped: only values of one digest
    need :func:`swap_is_symmetry` (Hallway2's 92 cells: 4186 pairs, 10 s, before).  Rounded
    coarser than that check compares (1e-12), so entries it takes as equal land in different
    digests only within 1e-16 of a rounding boundary."""
    digests = [hashlib.blake2b(digest_size=16) for _ in range(variable.size)]
    for number, table in enumerate((*model.initial, *model.transitions, *model.observations, *model.rewards)):
        axes = [axis for axis, parent in enumerate(table.parents)
                if parent.slice is not Slice.ACTION and parent.variable == variable.name]
        if table.child == variable.name:
            axes.append(table.values.ndim - 1)
        if not axes:
            continue
        rounded = np.round(np.asarray(table.values, dtype=np.float64), 9)
        for axis in axes:
            slices = np.moveaxis(rounded, axis, 0)
            rows = np.sort(slices.reshape(slices.shape[0], -1), axis=1) + 0.0  # -0.0 as 0.0
            for v in range(variable.size):
                digests[v].update(f"{number}:{axis}:".encode())
                digests[v].update(rows[v].tobytes())
    return [d.digest() for d in digests]


def swap_is_symmetry(model: FactoredPomdp, variable: Variable, i: int, j: int) -> bool:
    """Whether swapping values i and j of `variable`, with the actions and observation values
    named after them, leaves every table of `model` unchanged."""
    a_name, b_name = variable.values[i], variable.values[j]
    if variable.is_compound or not a_name or not b_name:
        return False
    word = word_pattern([a_name, b_name])

    def swap(text: str) -> str:
        return word.sub(lambda m: b_name if m.group(0) == a_name else a_name, text)

    actions = {name: k for k, name in enumerate(model.actions)}
    action_perm = []
    for name in model.actions:
        target = actions.get(swap(name))
        if target is None:
            return False
        action_perm.append(target)
    if sorted(action_perm) != list(range(len(model.actions))):
        return False
    value_perms: dict[str, list[int]] = {}
    value_perms[variable.name] = [j if v == i else i if v == j else v for v in range(variable.size)]
    for other in model.observation_variables:
        index = {name: k for k, name in enumerate(other.values)}
        perm = [index.get(swap(name), -1) for name in other.values]
        if -1 in perm or sorted(perm) != list(range(other.size)):
            return False
        value_perms[other.name] = perm
    for table in (*model.initial, *model.transitions, *model.observations, *model.rewards):
        perms: dict[int, list[int]] = {}
        for axis, parent in enumerate(table.parents):
            if parent.slice is Slice.ACTION:
                perms[axis] = action_perm
            elif parent.variable == variable.name:
                perms[axis] = value_perms[variable.name]
        if table.child is not None and table.child in value_perms:
            perms[table.values.ndim - 1] = value_perms[table.child]
        if not _invariant(np.asarray(table.values), perms):
            return False
    return True


def _invariant(values: np.ndarray, perms: dict[int, list[int]]) -> bool:
    """Whether ``values`` equals itself permuted along each axis k by ``perms[k]`` (to 1e-12).

    Only entries with a moved index along some axis can differ, so each axis is checked on
    the slices at its moved indices, the other axes permuted in full: a swap of two of ten
    items moves a fifth of the dialog's actions and of its item values, and the check reads
    that share of the tables instead of all of them (and compares exactly first: a symmetry
    usually maps the tables onto themselves bit for bit)."""
    for axis, perm in perms.items():
        index = np.asarray(perm, dtype=np.intp)
        moved = np.nonzero(index != np.arange(len(index)))[0]
        if len(moved) == 0:
            continue
        permuted = np.take(values, index[moved], axis=axis)
        for other, other_perm in perms.items():
            if other != axis:
                permuted = np.take(permuted, other_perm, axis=other)
        original = np.take(values, moved, axis=axis)
        if not np.array_equal(permuted, original) and not np.allclose(permuted, original, rtol=0.0, atol=1e-12):
            return False
    return True


def renamed_actions(actions: Sequence[str], hidden: Sequence[Variable], blocks: Sequence[Block],
                    perms: Sequence[IntArray | None]) -> IntArray:
    """For value permutations of the blocks (``canonical[i] = actual[perm[i]]``), the action
    of the actual frame for each action of the canonical frame, by names: value by value
    (``ConfirmItem(coffee)`` becomes ``ConfirmItem(coke)`` where coke stands at coffee's
    place)."""
    rename: dict[str, str] = {}
    for block, perm in zip(blocks, perms, strict=True):
        if perm is None:
            continue
        variable = hidden[block.variables[0]]
        for i, j in enumerate(perm):
            if i != int(j):
                rename[variable.values[i]] = variable.values[int(j)]
    if not rename:
        return np.arange(len(actions), dtype=np.int64)
    word = word_pattern(sorted(rename, key=len, reverse=True))
    index = {name: k for k, name in enumerate(actions)}
    return np.array([index[word.sub(lambda m: rename[m.group(0)], name)] for name in actions], dtype=np.int64)


# --- flat models: swaps found from the tables ---------------------------------------------

FLAT_CHECK_BUDGET = 10_000_000
"""Table entries the swap checks of a flat model may read in all (a check reads every
transition and observation entry once); beyond it the classes found so far are kept."""

_DECIMALS = 12
"""Entries equal to 12 decimals count as equal (files print their probabilities rounded)."""


@dataclass(frozen=True)
class FlatSymmetries:
    """Classes of interchangeable states of a flat model, each verified as swaps of its
    first state with every other (``swaps[(r, x)]``: the action that each action becomes
    under the swap of r and x)."""

    classes: tuple[tuple[int, ...], ...]
    swaps: dict[tuple[int, int], IntArray] = field(default_factory=dict)
    n_actions: int = 0

    def action_permutation(self, perm: IntArray | None) -> IntArray:
        """For a reordering within the classes (``canonical[i] = actual[perm[i]]``), the
        action of the actual frame for each action of the canonical frame: the state map
        i -> perm[i] written as swaps, each swap's action map composed along."""
        result = np.arange(self.n_actions, dtype=np.int64)
        if perm is None:
            return result
        mapping = np.asarray(perm, dtype=np.int64).copy()
        # mapping = t_1 ∘ t_2 ∘ ... with transpositions t inside a class, and the actions
        # follow as π_1 ∘ π_2 ∘ ...: peel t = (i, mapping[i]) off the left until nothing moves
        for i in np.nonzero(mapping != np.arange(len(mapping)))[0].tolist():
            while mapping[i] != i:
                j = int(mapping[i])
                result = result[self._swap(i, j)]
                # t ∘ h = mapping with t = (i j): h = t ∘ mapping
                a, b = mapping == i, mapping == j
                mapping[a], mapping[b] = j, i
        return result

    def _swap(self, i: int, j: int) -> IntArray:
        """The action map of the swap of i and j (one class): (i j) = (r i)(r j)(r i)."""
        for r_x in ((i, j), (j, i)):
            if r_x in self.swaps:
                return self.swaps[r_x]
        r = next(c[0] for c in self.classes if i in c)
        ri, rj = self.swaps[(r, i)], self.swaps[(r, j)]
        return ri[rj[ri]]


def _digest(*parts: bytes) -> bytes:
    h = hashlib.blake2b(digest_size=16)
    for part in parts:
        h.update(len(part).to_bytes(8, "little"))
        h.update(part)
    return h.digest()


def _rounded(values: FloatArray) -> FloatArray:
    rounded = np.round(np.asarray(values, dtype=np.float64), _DECIMALS) + 0.0  # -0.0 as 0.0
    return np.asarray(rounded, dtype=np.float64)


def _matrix_key(m: Matrix) -> bytes:
    """:func:`csr_key` of the matrix with its entries rounded (to 12 decimals)."""
    m = sp.csr_matrix(m, copy=True)
    m.data = _rounded(m.data)
    m.eliminate_zeros()
    return _digest(*csr_key(m))


def _column_keys(m: Matrix) -> list[bytes]:
    """A key per column (its rows and values)."""
    c = sp.csc_matrix(m)
    c.data = _rounded(c.data)
    c.sort_indices()
    return [_digest(c.indices[c.indptr[k]:c.indptr[k + 1]].tobytes(), c.data[c.indptr[k]:c.indptr[k + 1]].tobytes())
            for k in range(c.shape[1])]


REFINEMENT_ROUNDS = 8
"""Rounds of colour refinement of the states' signatures (each round adds what the
successors and predecessors look like; it stops early once no class splits)."""


def _state_signatures(trans: Sequence[Matrix], obs: Sequence[Matrix], reward: FloatArray,
                      initial: FloatArray) -> IntArray:
    """A group number per state, equal for states that a symmetry may swap (a filter only:
    every swap is verified on the tables).  It starts from the start probability and, as a
    multiset over the actions, the reward, the self-loop and the multisets of values of the
    state's transition row and column and of its observation row; then colour refinement:
    each round adds the multisets of (probability, group) over the state's successors and
    predecessors, action by action, as order-free sums of random 64-bit keys."""
    n_a, n_s = reward.shape
    features = np.empty((n_s, n_a, 8), dtype=np.uint64)
    edges = []
    for a in range(n_a):
        t = sp.csr_matrix(trans[a])
        columns: list[np.ndarray] = [_rounded(reward[a]).view(np.uint64), _rounded(t.diagonal()).view(np.uint64)]
        for m in (t, sp.csr_matrix(t.T), sp.csr_matrix(obs[a])):
            columns.extend(_row_multisets(m))
        features[:, a, :] = np.stack(columns, axis=1)
        coo = t.tocoo()
        edges.append((coo.row.astype(np.int64), coo.col.astype(np.int64),
                      np.unique(_rounded(coo.data), return_inverse=True)[1].ravel().astype(np.int64)))
    per_action = np.sort(_numbered(features.reshape(n_s * n_a, -1)).reshape(n_s, n_a), axis=1)
    _, start = np.unique(_rounded(initial), return_inverse=True)
    groups = _numbered(np.column_stack([start.ravel(), per_action]))
    keys = np.random.default_rng(0x5eed).integers(0, 2**63, size=(4, 1 << 16), dtype=np.int64).astype(np.uint64)
    for _ in range(REFINEMENT_ROUNDS):
        count = int(groups.max()) + 1
        sums = np.zeros((n_s, n_a, 2), dtype=np.uint64)
        for a, (row, col, value) in enumerate(edges):
            out_key = keys[0][(groups[col] * 7919 + value * 104729) % keys.shape[1]] ^ keys[1][value % keys.shape[1]]
            in_key = keys[2][(groups[row] * 7919 + value * 104729) % keys.shape[1]] ^ keys[3][value % keys.shape[1]]
            np.add.at(sums[:, a, 0], row, out_key)
            np.add.at(sums[:, a, 1], col, in_key)
        pair = np.sort(_numbered(sums.reshape(n_s * n_a, 2)).reshape(n_s, n_a), axis=1)
        refined = _numbered(np.column_stack([groups, pair]))
        if int(refined.max()) + 1 == count:
            break
        groups = refined
    return groups


_MIX = np.random.default_rng(0xC0FFEE).integers(1, 2**63, size=64, dtype=np.int64).astype(np.uint64) | np.uint64(1)


def _row_multisets(m: Matrix) -> tuple[np.ndarray, np.ndarray]:
    """Per row, its number of entries and a hash of the multiset of its (rounded) values:
    a sum of 64-bit mixes of the values' bits, which no reordering changes (no arithmetic
    on the values themselves, whose sums could round differently)."""
    m = sp.csr_matrix(m)
    bits = _rounded(m.data).view(np.uint64)
    with np.errstate(over="ignore"):
        mixed = (bits ^ (bits >> np.uint64(31))) * _MIX[0]
        mixed ^= mixed >> np.uint64(29)
        mixed *= _MIX[1]
    sums = np.zeros(m.shape[0], dtype=np.uint64)
    np.add.at(sums, np.repeat(np.arange(m.shape[0]), np.diff(m.indptr)), mixed)
    return np.diff(m.indptr).astype(np.uint64), sums


def _numbered(rows: np.ndarray) -> IntArray:
    """Numbers (0, 1, ...) equal for equal rows, through a 64-bit hash of each row's bits
    (np.unique over rows sorts them as bytes, far slower; a collision only merges groups)."""
    bits = np.ascontiguousarray(rows).view(np.uint64).reshape(len(rows), -1)
    hashed = np.zeros(len(rows), dtype=np.uint64)
    with np.errstate(over="ignore"):
        for j in range(bits.shape[1]):
            hashed = (hashed ^ bits[:, j]) * _MIX[j % len(_MIX)]
            hashed ^= hashed >> np.uint64(29)
    _, numbers = np.unique(hashed, return_inverse=True)
    return np.asarray(numbers, dtype=np.int64).ravel()


def _swap_actions(trans: Sequence[Matrix], obs: Sequence[Matrix], reward: FloatArray,
                  action_keys: dict[bytes, list[int]], obs_by_signature: dict[bytes, list[int]],
                  i: int, j: int) -> IntArray | None:
    """If swapping states i and j (with some permutation of the observations) maps the
    model onto itself, the action each action becomes; else None."""
    n_s = reward.shape[1]
    n_a = len(trans)
    sigma = np.arange(n_s)
    sigma[i], sigma[j] = j, i
    swapped_t = [sp.csr_matrix(trans[a])[sigma][:, sigma] for a in range(n_a)]
    swapped_o = [sp.csr_matrix(obs[a])[sigma] for a in range(n_a)]
    # the observation map τ: column o of a swapped table is column τ(o) of its image, an
    # action with the same transitions and rewards
    dynamics = [_digest(_matrix_key(swapped_t[a]), _rounded(reward[a][sigma]).tobytes()) for a in range(n_a)]
    columns = [_column_keys(m) for m in swapped_o]
    n_o = swapped_o[0].shape[1]
    tau = np.full(n_o, -1, dtype=np.int64)
    taken = np.zeros(n_o, dtype=bool)
    for o in range(n_o):
        signature = _digest(*sorted(dynamics[a] + columns[a][o] for a in range(n_a)))
        candidates = obs_by_signature.get(signature, [])
        choice = o if o in candidates and not taken[o] else next((c for c in candidates if not taken[c]), -1)
        if choice < 0:
            return None
        tau[o] = choice
        taken[choice] = True
    inverse = np.argsort(tau)
    used: dict[bytes, int] = {}
    result = np.empty(n_a, dtype=np.int64)
    for a in range(n_a):
        image_o = swapped_o[a][:, inverse]  # column τ(o) holds the swapped column o
        key = _digest(dynamics[a], _matrix_key(image_o))
        members = action_keys.get(key)
        k = used.get(key, 0)
        if members is None or k >= len(members):
            return None
        result[a] = members[k]
        used[key] = k + 1
    return result


def flat_symmetries(trans: Sequence[Matrix], obs: Sequence[Matrix], reward: FloatArray, initial: FloatArray,
                    budget: int = FLAT_CHECK_BUDGET) -> FlatSymmetries:
    """Classes of interchangeable states of a flat model, found from its tables: states with
    the same signature (:func:`_state_signatures`) are tried as swaps with the first state of
    each class; a swap joins only when some permutation of the actions and observations
    maps every transition, observation and expected reward table onto itself."""
    reward = np.asarray(reward, dtype=np.float64)
    n_a, n_s = reward.shape
    if n_s < 2 or n_a == 0:
        return FlatSymmetries((), {}, n_a)
    groups: dict[int, list[int]] = {}
    for s, signature in enumerate(_state_signatures(trans, obs, reward, initial).tolist()):
        groups.setdefault(signature, []).append(s)
    candidates = [g for g in groups.values() if len(g) > 1]
    if not candidates:
        return FlatSymmetries((), {}, n_a)
    dynamics = [_digest(_matrix_key(trans[a]), _rounded(reward[a]).tobytes()) for a in range(n_a)]
    action_keys: dict[bytes, list[int]] = {}
    for a in range(n_a):
        action_keys.setdefault(_digest(dynamics[a], _matrix_key(obs[a])), []).append(a)
    columns = [_column_keys(m) for m in obs]
    n_o = obs[0].shape[1] if n_a else 0
    obs_signatures = [_digest(*sorted(dynamics[a] + columns[a][o] for a in range(n_a))) for o in range(n_o)]
    obs_by_signature: dict[bytes, list[int]] = {}
    for o, signature in enumerate(obs_signatures):
        obs_by_signature.setdefault(signature, []).append(o)
    cost = sum(sp.csr_matrix(m).nnz for m in (*trans, *obs)) + n_a * n_s
    classes: list[list[int]] = []
    swaps: dict[tuple[int, int], IntArray] = {}
    spent = 0
    for group in candidates:
        mine: list[list[int]] = []
        for s in group:
            for members in mine:
                if spent + cost > budget:
                    break
                spent += cost
                found = _swap_actions(trans, obs, reward, action_keys, obs_by_signature, members[0], s)
                if found is not None:
                    swaps[(members[0], s)] = found
                    members.append(s)
                    break
            else:
                mine.append([s])
        classes.extend(m for m in mine if len(m) > 1)
    return FlatSymmetries(tuple(tuple(c) for c in classes), swaps, n_a)
