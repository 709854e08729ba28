"""The numeric decision diagrams against dense numpy arrays (property-based)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pbcp_dd.diagrams.add import ADD, DIV, MAX, MIN, MUL, SUB, AddManager
from pbcp_dd.diagrams.add_operators import Add
from tests.conftest import examples

SIZES = (2, 3, 2)


def manager_with_variables() -> tuple[AddManager, list[int]]:
    manager = AddManager()
    return manager, [manager.declare(f"x{i}", size) for i, size in enumerate(SIZES)]


tables = arrays(np.float64, SIZES, elements=st.sampled_from([0.0, 0.5, 1.0, 2.0, -1.0, 0.25, 3.0]))


def reachable_nodes_are_reduced(manager: AddManager, root: int) -> None:
    seen = set()
    stack = [root]
    while stack:
        node = stack.pop()
        if node in seen:
            continue
        seen.add(node)
        children = manager.children(node)
        if children:
            assert len(set(children)) > 1, "a node with identical children survived"
            for child in children:
                top = manager.top(child)
                assert top is None or top > manager.top(node), "children must lie below"
            stack.extend(children)


@settings(max_examples=examples(80), deadline=None)
@given(tables, tables)
def test_apply_matches_numpy(a: np.ndarray, b: np.ndarray) -> None:
    manager, variables = manager_with_variables()
    f, g = manager.from_array(variables, a), manager.from_array(variables, b)
    expected = {
        ADD: a + b, MUL: a * b, MAX: np.maximum(a, b), MIN: np.minimum(a, b), SUB: a - b,
        DIV: np.divide(a, b, out=np.zeros_like(a), where=b != 0),
    }
    for op, table in expected.items():
        result = manager.apply(op, f, g)
        np.testing.assert_array_equal(manager.to_array(result, variables), table)
        reachable_nodes_are_reduced(manager, result)


@settings(max_examples=examples(80), deadline=None)
@given(tables, st.lists(st.sampled_from([0, 1, 2]), unique=True))
def test_abstraction_and_restriction(a: np.ndarray, summed: list[int]) -> None:
    manager, variables = manager_with_variables()
    f = manager.from_array(variables, a)
    kept = [v for i, v in enumerate(variables) if i not in summed]
    total = manager.sum_out(f, [variables[i] for i in summed])
    np.testing.assert_allclose(manager.to_array(total, kept), a.sum(axis=tuple(summed)), rtol=0, atol=1e-12)
    top = manager.max_out(f, [variables[i] for i in summed])
    np.testing.assert_array_equal(manager.to_array(top, kept), a.max(axis=tuple(summed)))
    restricted = manager.restrict(f, {variables[1]: 2})
    np.testing.assert_array_equal(manager.to_array(restricted, [variables[0], variables[2]]), a[:, 2, :])


@settings(max_examples=examples(50), deadline=None)
@given(tables)
def test_hash_consing_gives_one_node_per_function(a: np.ndarray) -> None:
    manager, variables = manager_with_variables()
    f = manager.from_array(variables, a)
    assert manager.from_array(variables, a.copy()) == f
    assert manager.add(f, manager.zero) == f
    assert manager.multiply(f, manager.one) == f
    assert manager.subtract(manager.add(f, f), f) == f
    items = dict(manager.items(f, variables, skip_zero=False))
    assert len(items) == a.size
    assert all(items[index] == a[index] for index in items)


def test_sum_over_a_variable_the_diagram_ignores_counts_its_values() -> None:
    manager, variables = manager_with_variables()
    f = manager.indicator(variables[0], 1)
    summed = manager.sum_out(f, [variables[1]])
    assert manager.evaluate(summed, {variables[0]: 1}) == 3.0


def test_wrapper_operators() -> None:
    manager, variables = manager_with_variables()
    x = Add(manager, manager.projection(variables[1], [1.0, 2.0, 3.0]))
    y = (x * 2 + 1 - x) / x
    assert y(x1=2) == pytest.approx((3 * 2 + 1 - 3) / 3)
    assert (x.sum_out("x1"))() == 6.0
    assert (x.max_out("x1"))() == 3.0
    assert x.restrict(x1=0)() == 1.0


def test_errors() -> None:
    manager, variables = manager_with_variables()
    with pytest.raises(ValueError, match="already declared"):
        manager.declare("x0", 2)
    with pytest.raises(ValueError, match="NaN"):
        manager.constant(float("nan"))
    with pytest.raises(ValueError, match="has 2 values"):
        manager.node(variables[0], [manager.one])
    with pytest.raises(ValueError, match="also depends on"):
        manager.to_array(manager.indicator(variables[0], 1), [variables[1]])
