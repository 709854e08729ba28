"""Directed tolerance merging, renaming, batch evaluation and node lifetime of the ADDs,
against dense numpy arrays (property-based)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pbcp_dd.diagrams.add import AddManager
from tests.conftest import examples

SIZES = (2, 3, 2)

values = st.floats(-50.0, 50.0, allow_nan=False, allow_infinity=False)
tables = arrays(np.float64, SIZES, elements=values)
widths = st.sampled_from([0.0, 1e-6, 0.1, 0.25, 1.0, 3.0])


def manager_with_variables() -> tuple[AddManager, list[int]]:
    manager = AddManager()
    return manager, [manager.declare(f"x{i}", size) for i, size in enumerate(SIZES)]


@settings(max_examples=examples(120), deadline=None)
@given(tables, widths, st.sampled_from([0.0, 1e-9, 0.5]))
def test_rounding_moves_every_value_to_its_side_by_less_than_the_width(table: np.ndarray, width: float,
                                                                       margin: float) -> None:
    manager, variables = manager_with_variables()
    f = manager.from_array(variables, table)
    up = manager.to_array(manager.round_up(f, width, margin=margin), variables)
    down = manager.to_array(manager.round_down(f, width, margin=margin), variables)
    assert np.all(up >= table + margin) and np.all(down <= table - margin)
    assert np.all(up - table - margin <= width * (1 + 1e-9) + 1e-12)
    assert np.all(table - margin - down <= width * (1 + 1e-9) + 1e-12)
    if width > 0:
        for rounded in (up, down):
            k = rounded / width
            np.testing.assert_allclose(k, np.round(k), atol=1e-6)
    # merging never adds leaves or nodes
    assert len(manager.terminal_values(manager.round_up(f, width))) <= len(manager.terminal_values(f))
    assert manager.size(manager.round_up(f, width)) <= manager.size(f)


def test_rounding_merges_leaves_within_the_width() -> None:
    manager, variables = manager_with_variables()
    table = np.array([[[1.01, 1.02], [1.03, 1.04], [1.05, 1.06]], [[2.01, 2.02], [2.03, 2.04], [2.05, 2.06]]])
    f = manager.from_array(variables, table)
    g = manager.round_up(f, 0.1)
    assert manager.terminal_values(g) == {1.1, 2.1}
    assert manager.top(g) == variables[0] and manager.size(g) == 3  # one test of x0, two leaves
    assert manager.round_up(f, 0.0) == f
    with pytest.raises(ValueError, match="must not be negative"):
        manager.round_up(f, -1.0)


def test_a_product_that_lands_below_the_value_is_corrected() -> None:
    manager = AddManager()
    for value, width in ((0.3, 0.1), (0.7, 0.1), (1e-7, 3e-8), (-0.3, 0.1), (12.345678, 1e-6)):
        up = manager.value(manager.round_up(manager.constant(value), width))
        down = manager.value(manager.round_down(manager.constant(value), width))
        assert down <= value <= up, (value, width, down, up)


@settings(max_examples=examples(60), deadline=None)
@given(tables)
def test_rename_moves_a_function_to_other_variables(table: np.ndarray) -> None:
    # interleaved next copies, as the symbolic value iterator declares them
    manager = AddManager()
    current, nxt = [], []
    for i, k in enumerate(SIZES):
        current.append(manager.declare(f"s{i}", k))
        nxt.append(manager.declare(f"s{i}'", k))
    f = manager.from_array(current, table)
    g = manager.rename(f, dict(zip(current, nxt, strict=True)))
    np.testing.assert_array_equal(manager.to_array(g, nxt), table)
    assert manager.rename(g, dict(zip(nxt, current, strict=True))) == f


def test_rename_refuses_other_sizes_and_orders() -> None:
    manager, (a, b, c) = manager_with_variables()
    f = manager.from_array([a, b, c], np.arange(12.0).reshape(SIZES))
    with pytest.raises(ValueError, match="values"):
        manager.rename(f, {a: b})
    with pytest.raises(ValueError, match="below"):
        manager.rename(f, {a: c, c: a})


@settings(max_examples=examples(60), deadline=None)
@given(tables, st.integers(0, 2**32 - 1))
def test_evaluate_many_equals_pointwise_evaluation(table: np.ndarray, seed: int) -> None:
    manager, variables = manager_with_variables()
    f = manager.from_array(variables, table)
    rng = np.random.default_rng(seed)
    points = {v: rng.integers(0, k, size=40) for v, k in zip(variables, SIZES, strict=True)}
    expected = [manager.evaluate(f, {v: int(points[v][j]) for v in variables}) for j in range(40)]
    np.testing.assert_array_equal(manager.evaluate_many(f, points), expected)


def test_evaluate_many_checks_its_points() -> None:
    manager, (a, b, c) = manager_with_variables()
    f = manager.from_array([a, b, c], np.arange(12.0).reshape(SIZES))
    with pytest.raises(ValueError, match="one length"):
        manager.evaluate_many(f, {a: [0, 1], b: [0], c: [0]})
    with pytest.raises(ValueError, match="outside"):
        manager.evaluate_many(f, {a: [2], b: [0], c: [0]})
    with pytest.raises(ValueError, match="does not give"):
        manager.evaluate_many(f, {a: [1], b: [0]})
    assert manager.evaluate_many(manager.constant(4.0), {}).tolist() == [4.0]


@settings(max_examples=examples(60), deadline=None)
@given(st.lists(tables, min_size=2, max_size=5), st.integers(1, 4))
def test_collect_keeps_the_functions_of_the_roots(tables_: list[np.ndarray], kept: int) -> None:
    manager, variables = manager_with_variables()
    roots = [manager.from_array(variables, t) for t in tables_]
    # garbage: sums and products no root needs
    for f, g in itertools.combinations(roots, 2):
        manager.multiply(manager.add(f, g), manager.subtract(g, f))
    survivors = roots[:kept]
    before = [manager.to_array(r, variables) for r in survivors]
    count = manager.node_count()
    mapping = manager.collect(survivors)
    assert manager.node_count() == manager.size(*(mapping[r] for r in survivors), manager.zero, manager.one)
    assert manager.node_count() <= count
    for r, table in zip(survivors, before, strict=True):
        np.testing.assert_array_equal(manager.to_array(mapping[r], variables), table)
    # hash-consing still gives one node per function, and 0 and 1 are still the constants
    for r, table in zip(survivors, tables_[:kept], strict=True):
        assert manager.from_array(variables, table) == mapping[r]
    assert manager.constant(0.0) == manager.zero and manager.constant(1.0) == manager.one
    assert manager.value(manager.zero) == 0.0 and manager.value(manager.one) == 1.0
    # and operations go on
    total = manager.sum_all([mapping[r] for r in survivors])
    np.testing.assert_allclose(manager.to_array(total, variables), sum(before))


def test_collect_frees_what_no_root_reaches() -> None:
    manager, variables = manager_with_variables()
    table = np.arange(12.0).reshape(SIZES) + 5.0
    keep = manager.from_array(variables, table)
    for k in range(50):
        manager.from_array(variables, table * (k + 2))
    assert manager.node_count() > 300
    mapping = manager.collect([keep])
    assert manager.node_count() == manager.size(mapping[keep]) + 2  # 0 and 1 are always kept
    manager.collect([])
    assert manager.node_count() == 2
