"""Array operations the sources share: tables restricted to an action or a state, rows over
a block's values, joint likelihoods, sparse transition matrices, and a union-find.

The factored sources (:mod:`.factored_source`, :mod:`.reachable_source`) work on a model's
tables with the action and the observed values fixed; these helpers do that arithmetic
once, so that both index their hidden states the same way.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ...errors import ModelError
from ..factored import Parent, Slice, Table
from ..sparse import FloatArray, IntArray, SparseTensor3
from .data import Matrix


@dataclass(frozen=True, eq=False)
class Factor:
    """A table restricted to one action with only the parents it depends on."""

    parents: tuple[Parent, ...]
    values: FloatArray
    child: str | None


def restrict(table: Table | Factor, fixed: dict[Parent, int]) -> Factor:
    """The table with the parents in `fixed` set to their values (those axes dropped)."""
    index: list[int | slice] = []
    parents = []
    for parent in table.parents:
        if parent in fixed:
            index.append(fixed[parent])
        else:
            index.append(slice(None))
            parents.append(parent)
    return Factor(tuple(parents), np.asarray(table.values[tuple(index)]), table.child)


def effective(factor: Factor) -> Factor:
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
    return Factor(tuple(parents), values, factor.child)


def factor_rows(factor: Factor, fixed: dict[Parent, int], values: dict[str, IntArray], n: int,
                slice_: Slice, outside: str) -> FloatArray:
    """``rows[k, v]``: the factor's distribution over its child for each of `n` hidden
    states, whose variables have the value indices `values` (arrays of `n` entries); the
    parents in `fixed` are set first, every other parent must be a hidden variable of
    `slice_` (else an internal error: the parent ``outside``)."""
    f = restrict(factor, fixed)
    index = []
    for p in f.parents:
        if p.slice is not slice_ or p.variable not in values:
            raise ModelError(f"internal: parent {p} of {factor.child} {outside}")
        index.append(values[p.variable])
    if not index:
        return np.broadcast_to(f.values, (n, f.values.shape[-1]))
    return f.values[tuple(index)]


def joint_likelihood(n: int, parts: Sequence[tuple[int, FloatArray]]) -> tuple[FloatArray, IntArray]:
    """The joint likelihood of several observation variables, from ``(stride, rows)`` per
    variable (``rows[k, v]``, the probability of value v in the k-th of `n` states): the
    columns that are possible somewhere and the observation index code of each column."""
    likelihood = np.ones((n, 1))
    codes = np.zeros(1, dtype=np.int64)
    for stride, rows in parts:
        likelihood = (likelihood[:, :, None] * rows[:, None, :]).reshape(n, -1)
        codes = (codes[:, None] + stride * np.arange(rows.shape[1])[None, :]).reshape(-1)
        keep = np.any(likelihood > 0, axis=0)
        likelihood, codes = likelihood[:, keep], codes[keep]
    return likelihood, codes


def strides(sizes: Sequence[int]) -> list[int]:
    """Mixed-radix strides, the last position varying fastest."""
    result = [1] * len(sizes)
    for k in range(len(sizes) - 2, -1, -1):
        result[k] = result[k + 1] * sizes[k + 1]
    return result


def kron_rows(rows_list: Sequence[FloatArray], n: int) -> Matrix:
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


def csr(table: object, a: int, rows: int, cols: int) -> Matrix:
    """The `a`-th slice of a sparse three-way table as a CSR matrix."""
    assert isinstance(table, SparseTensor3)
    r, c, v = table.slice_first(a)
    return sp.csr_matrix((v, (r, c)), shape=(rows, cols))


def csr_key(m: Matrix) -> tuple[bytes, ...]:
    """Bytes that are equal exactly for equal sparse matrices."""
    m = m.tocsr()
    m.sort_indices()
    return (m.indptr.tobytes(), m.indices.tobytes(), m.data.tobytes())


def is_identity(m: Matrix) -> bool:
    if m.shape[0] != m.shape[1] or m.nnz != m.shape[0]:
        return False
    m = m.tocsr()
    return bool(np.all(np.diff(m.indptr) == 1) and np.all(m.indices == np.arange(m.shape[0]))
                and np.all(np.abs(m.data - 1.0) <= 1e-12))
