"""Interchangeable values: swaps of a hidden variable's values that leave a model unchanged.

Where swapping two values of a hidden variable, together with the actions and observation
values named after them (``ConfirmItem(coffee)`` and ``ConfirmItem(coke)``), leaves every
table as it is, V*(b) = V*(σ b) and solvers may sort a belief within each class of such
values.  Names are matched as words (:func:`word_pattern`), which is also how
:meth:`~pbcp_dd.model.access.PlanningModel.action_permutation` renames actions.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

from ...union_find import UnionFind
from ..factored import FactoredPomdp, Slice, Variable
from .data import Block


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
        for i in range(variable.size):
            for j in range(i + 1, variable.size):
                if uf.find(i) != uf.find(j) and swap_is_symmetry(model, variable, i, j):
                    uf.union([i, j])
        classes: dict[int, list[int]] = {}
        for v in range(variable.size):
            classes.setdefault(uf.find(v), []).append(v)
        result.append(tuple(tuple(c) for c in classes.values() if len(c) > 1))
    return tuple(result)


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
