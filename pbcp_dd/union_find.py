"""Disjoint sets over 0..n-1, for the compiler's independent parts of a program and the
model's belief blocks; each set is represented by its least member."""

from __future__ import annotations

from collections.abc import Iterable


class UnionFind:
    """Disjoint sets with path halving; `union` joins the sets of several items at once."""

    def __init__(self, n: int) -> None:
        self.parent = list(range(n))

    def copy(self) -> UnionFind:
        clone = UnionFind(0)
        clone.parent = list(self.parent)
        return clone

    def find(self, i: int) -> int:
        parent = self.parent
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def union(self, items: Iterable[int]) -> None:
        iterator = iter(items)
        first = next(iterator, None)
        if first is None:
            return
        root = self.find(first)
        for item in iterator:
            other = self.find(item)
            if other != root:
                root, other = min(root, other), max(root, other)
                self.parent[other] = root
