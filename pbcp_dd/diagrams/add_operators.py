"""A diagram with its manager, for arithmetic with operators (``f + g``, ``2 * f``)."""

from __future__ import annotations

from .add import AddManager, Node


class Add:
    """A diagram with its manager, for arithmetic with operators."""

    __slots__ = ("manager", "node")

    def __init__(self, manager: AddManager, node: Node) -> None:
        self.manager = manager
        self.node = node

    def _other(self, other: Add | float) -> Node:
        if isinstance(other, Add):
            if other.manager is not self.manager:
                raise ValueError("diagrams of different managers")
            return other.node
        return self.manager.constant(float(other))

    def __add__(self, other: Add | float) -> Add:
        return Add(self.manager, self.manager.add(self.node, self._other(other)))

    __radd__ = __add__

    def __mul__(self, other: Add | float) -> Add:
        return Add(self.manager, self.manager.multiply(self.node, self._other(other)))

    __rmul__ = __mul__

    def __sub__(self, other: Add | float) -> Add:
        return Add(self.manager, self.manager.subtract(self.node, self._other(other)))

    def __rsub__(self, other: Add | float) -> Add:
        return Add(self.manager, self.manager.subtract(self._other(other), self.node))

    def __truediv__(self, other: Add | float) -> Add:
        return Add(self.manager, self.manager.divide(self.node, self._other(other)))

    def __neg__(self) -> Add:
        return Add(self.manager, self.manager.scale(self.node, -1.0))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Add) and other.manager is self.manager and other.node == self.node

    def __hash__(self) -> int:
        return hash((id(self.manager), self.node))

    def maximum(self, other: Add | float) -> Add:
        return Add(self.manager, self.manager.maximum(self.node, self._other(other)))

    def minimum(self, other: Add | float) -> Add:
        return Add(self.manager, self.manager.minimum(self.node, self._other(other)))

    def sum_out(self, *names: str) -> Add:
        return Add(self.manager, self.manager.sum_out(self.node, [self.manager.variable(n) for n in names]))

    def max_out(self, *names: str) -> Add:
        return Add(self.manager, self.manager.max_out(self.node, [self.manager.variable(n) for n in names]))

    def restrict(self, **values: int) -> Add:
        return Add(self.manager, self.manager.restrict(self.node, {self.manager.variable(n): v for n, v in values.items()}))

    def __call__(self, **values: int) -> float:
        return self.manager.evaluate(self.node, {self.manager.variable(n): v for n, v in values.items()})

    def __repr__(self) -> str:
        return f"Add(node={self.node}, size={self.manager.size(self.node)})"
