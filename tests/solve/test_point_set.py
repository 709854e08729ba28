"""The sawtooth ratios φ of the upper bound's point sets, in both layouts (columns for
small blocks, rows for large ones) and across chunk boundaries, against the definition
φ = Π_blocks min_{y: point(y) > 0} b(y) / point(y); likewise the distances of the distance
bound, Σ_blocks ||b − point||_1, and the corner values c·point recomputed for new corners."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pbcp_dd.solve.belief import product
from pbcp_dd.solve.bounds import lower, upper
from pbcp_dd.solve.bounds.upper import PointSet


def reference_phi(belief: list[np.ndarray], point: list[np.ndarray]) -> float:
    phi = 1.0
    for b, p in zip(belief, point, strict=True):
        support = p > 0
        phi *= float(np.min(b[support] / p[support]))
    return min(phi, 1.0)


def random_block(rng: np.random.Generator, n: int, zeros: float) -> np.ndarray:
    block = rng.random(n) * (rng.random(n) >= zeros)
    if not block.any():
        block[rng.integers(n)] = 1.0
    return block / block.sum()


@contextlib.contextmanager
def layout(column_width: int, chunk: int) -> Iterator[None]:
    """Point sets made inside keep blocks up to `column_width` values as columns, in chunks of
    `chunk` numbers."""
    saved = upper.COLUMN_WIDTH, upper.CHUNK_ENTRIES, lower.CHUNK_ENTRIES
    upper.COLUMN_WIDTH, upper.CHUNK_ENTRIES, lower.CHUNK_ENTRIES = column_width, chunk, chunk
    try:
        yield
    finally:
        upper.COLUMN_WIDTH, upper.CHUNK_ENTRIES, lower.CHUNK_ENTRIES = saved


def stored_points(rng: np.random.Generator, sizes: list[int], n_points: int) -> tuple[PointSet, list[list[np.ndarray]]]:
    points = PointSet(sizes)
    stored = [[random_block(rng, n, 0.3) for n in sizes] for _ in range(n_points)]
    for blocks in stored:
        points.add(blocks, 0.0, 0.0, 0.0)
    return points, stored


@pytest.mark.parametrize("column_width", [0, 1000])
@given(seed=st.integers(0, 2**32 - 1), sizes=st.lists(st.integers(1, 12), min_size=1, max_size=3),
       n_points=st.integers(1, 40), n_beliefs=st.integers(1, 5), chunk=st.sampled_from([16, 64, 1 << 19]))
@settings(max_examples=40, deadline=None)
def test_ratios_match_the_definition(column_width: int, seed: int, sizes: list[int], n_points: int,
                                     n_beliefs: int, chunk: int) -> None:
    rng = np.random.default_rng(seed)
    with layout(column_width, chunk):
        points, stored = stored_points(rng, sizes, n_points)
        assert all((s.order == "F") == (n <= column_width) for s, n in zip(points.inverse, sizes, strict=True))
        beliefs = [[random_block(rng, n, 0.2) for n in sizes] for _ in range(n_beliefs)]
        since = int(rng.integers(0, n_points))
        phi = points.ratios(beliefs, since)
    expected = np.array([[reference_phi(b, p) for p in stored[since:]] for b in beliefs])
    assert phi.shape == expected.shape
    # rounded down: never above the exact ratio, and within single precision of it
    assert np.all(phi <= expected + 1e-15)
    assert np.allclose(phi, expected, rtol=1e-5, atol=1e-12)


def test_compact_keeps_the_living_points_in_both_layouts() -> None:
    rng = np.random.default_rng(3)
    points = PointSet([4, 300])
    stored = [[random_block(rng, 4, 0.2), random_block(rng, 300, 0.2)] for _ in range(10)]
    for i, blocks in enumerate(stored):
        points.add(blocks, float(i), 0.0, 0.0)
    points.alive[[1, 4, 7]] = False
    mapping = points.compact()
    kept = [i for i in range(10) if i not in (1, 4, 7)]
    assert mapping == {old: new for new, old in enumerate(kept)}
    belief = [random_block(rng, 4, 0.0), random_block(rng, 300, 0.0)]
    phi = points.ratios([belief], 0)[0]
    assert np.allclose(phi, [reference_phi(belief, stored[i]) for i in kept], rtol=1e-5)
    assert points.values[:points.count].tolist() == [float(i) for i in kept]


@pytest.mark.parametrize("column_width", [0, 1000])
@given(seed=st.integers(0, 2**32 - 1), sizes=st.lists(st.integers(1, 12), min_size=1, max_size=3),
       n_points=st.integers(1, 40), n_beliefs=st.integers(1, 5), chunk=st.sampled_from([16, 64, 1 << 19]))
@settings(max_examples=40, deadline=None)
def test_distances_match_the_definition(column_width: int, seed: int, sizes: list[int], n_points: int,
                                        n_beliefs: int, chunk: int) -> None:
    rng = np.random.default_rng(seed)
    with layout(column_width, chunk):
        points, stored = stored_points(rng, sizes, n_points)
        beliefs = [[random_block(rng, n, 0.2) for n in sizes] for _ in range(n_beliefs)]
        since = int(rng.integers(0, n_points))
        distance = points.distances(beliefs, since)
    expected = np.array([[sum(float(np.abs(bb - pb).sum()) for bb, pb in zip(b, p, strict=True))
                          for p in stored[since:]] for b in beliefs])
    # rounded up: never below the exact distance, and close to it
    assert np.all(distance >= expected)
    assert np.allclose(distance, expected, rtol=1e-4, atol=5e-5)


@given(seed=st.integers(0, 2**32 - 1), sizes=st.lists(st.integers(1, 6), min_size=1, max_size=3),
       n_points=st.integers(1, 20))
@settings(max_examples=30, deadline=None)
def test_corner_values_recomputed_for_lower_corners(seed: int, sizes: list[int], n_points: int) -> None:
    rng = np.random.default_rng(seed)
    points, stored = stored_points(rng, sizes, n_points)
    corner = rng.normal(size=int(np.prod(sizes))) * 100
    points.recompute_corner_values(corner)
    exact = np.array([product(blocks) @ corner for blocks in stored])
    computed = points.corner_values[:points.count]
    # never above c·b_i (a smaller c·b_i only loosens the sawtooth bound), and close to it
    assert np.all(computed <= exact)
    assert np.allclose(computed, exact, rtol=1e-5, atol=1e-3)
