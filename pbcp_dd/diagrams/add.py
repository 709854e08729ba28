"""Algebraic decision diagrams over finite-domain variables.

The released `dd` package has BDDs but no numeric diagrams, so pbcp-dd provides them:
reduced (no node with identical children), ordered (variables in declaration order) and
hash-consed (one node per function), with terminals holding floats.  A variable has a
finite domain ``0..size-1`` and a node one child per value, so a fluent with ten values is
one level, not ten Boolean ones, and a diagram is 0 nowhere it should not be (no invalid
one-hot codes).

Nodes are plain integers owned by an :class:`AddManager`; operations are manager methods
with memo tables (:class:`pbcp_dd.diagrams.add_operators.Add` wraps a node with operators
for code that prefers ``f + g``).  The manager lives as long as one compilation or solver
run; nothing is garbage collected before, unless its owner calls
:meth:`AddManager.collect` with the roots it still needs.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np
import numpy.typing as npt

Node = int
Var = int

TERMINAL_LEVEL = 1 << 30
"""The level of a constant (a terminal): below every variable, in ADDs and BDDs alike."""
_TERMINAL = TERMINAL_LEVEL
"""The level of terminal nodes: below every variable."""

ADD, MUL, MAX, MIN, SUB, DIV = range(6)
_COMMUTATIVE = {ADD, MUL, MAX, MIN}


def _safe_div(a: float, b: float) -> float:
    return a / b if b != 0.0 else 0.0


def _grid(value: float, width: float, *, up: bool) -> float:
    """The nearest multiple of `width` on one side of `value` (`value` itself for width 0),
    corrected where the float product lands on the wrong side."""
    if width == 0.0 or math.isinf(value):
        return value
    k = math.ceil(value / width) if up else math.floor(value / width)
    result = k * width
    while (result < value) if up else (result > value):
        k += 1 if up else -1
        result = k * width
    return result


_OPERATIONS: dict[int, Callable[[float, float], float]] = {
    ADD: operator.add, MUL: operator.mul, MAX: max, MIN: min, SUB: operator.sub, DIV: _safe_div,
}


class AddManager:
    """Owner of the nodes and variables of a family of ADDs."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.sizes: list[int] = []
        self._index: dict[str, Var] = {}
        self._var: list[int] = []
        self._children: list[tuple[Node, ...]] = []
        self._value: list[float] = []
        self._unique: dict[tuple[Var, tuple[Node, ...]], Node] = {}
        self._terminals: dict[float, Node] = {}
        self._cache: dict[tuple[int, Node, Node], Node] = {}
        self._unary: dict[tuple[str, Node, object], Node] = {}
        self._magnitude: dict[Node, tuple[float, float]] = {}
        self.zero = self.constant(0.0)
        self.one = self.constant(1.0)

    # --- variables and construction ---------------------------------------------------

    def declare(self, name: str, size: int) -> Var:
        """Add a variable below all existing ones; return its index (= its level)."""
        if name in self._index:
            raise ValueError(f"variable {name!r} is already declared")
        if size < 1:
            raise ValueError(f"variable {name!r} needs a positive domain size")
        self._index[name] = len(self.names)
        self.names.append(name)
        self.sizes.append(size)
        return len(self.names) - 1

    def variable(self, name: str) -> Var:
        """The index of a declared variable."""
        return self._index[name]

    def constant(self, value: float) -> Node:
        """The terminal node of `value` (−0.0 is 0.0; NaN is refused)."""
        value = float(value)
        if value != value:
            raise ValueError("NaN cannot be an ADD terminal")
        if value == 0.0:
            value = 0.0
        node = self._terminals.get(value)
        if node is None:
            node = len(self._var)
            self._var.append(_TERMINAL)
            self._children.append(())
            self._value.append(value)
            self._terminals[value] = node
        return node

    def node(self, var: Var, children: Sequence[Node]) -> Node:
        """The reduced node testing `var` with one child per value."""
        kids = tuple(children)
        if len(kids) != self.sizes[var]:
            raise ValueError(f"variable {self.names[var]} has {self.sizes[var]} values, got {len(kids)} children")
        first = kids[0]
        if kids.count(first) == len(kids):
            return first
        key = (var, kids)
        node = self._unique.get(key)
        if node is None:
            for k in set(kids):
                if self._var[k] <= var:
                    raise ValueError("children must lie below their parent's variable")
            node = len(self._var)
            self._var.append(var)
            self._children.append(kids)
            self._value.append(math.nan)
            self._unique[key] = node
        return node

    def indicator(self, var: Var, value: int) -> Node:
        """1 where `var` = `value`, else 0."""
        return self.node(var, [self.one if v == value else self.zero for v in range(self.sizes[var])])

    def projection(self, var: Var, values: Sequence[float]) -> Node:
        """The function `values[var]`."""
        return self.node(var, [self.constant(v) for v in values])

    # --- inspection ---------------------------------------------------------------------

    def value(self, f: Node) -> float:
        """The value of a terminal."""
        if self._var[f] != _TERMINAL:
            raise ValueError("not a terminal")
        return self._value[f]

    def top(self, f: Node) -> Var | None:
        """The variable `f` tests at its root (None for a terminal)."""
        v = self._var[f]
        return None if v == _TERMINAL else v

    def children(self, f: Node) -> tuple[Node, ...]:
        return self._children[f]

    def node_count(self) -> int:
        """Nodes ever created by this manager."""
        return len(self._var)

    def reachable(self, *roots: Node) -> set[Node]:
        """The nodes reachable from `roots`, terminals included (each wide node's children
        once: a cell of 1000 values has a few distinct ones)."""
        seen: set[Node] = set()
        stack = list(roots)
        while stack:
            f = stack.pop()
            if f in seen:
                continue
            seen.add(f)
            stack.extend(set(self._children[f]) - seen)
        return seen

    def size(self, *roots: Node) -> int:
        """Nodes reachable from `roots` (terminals included)."""
        return len(self.reachable(*roots))

    def support(self, f: Node) -> set[Var]:
        """The variables tested in `f`."""
        return {self._var[g] for g in self.reachable(f)} - {_TERMINAL}

    def evaluate(self, f: Node, assignment: Mapping[Var, int]) -> float:
        """The value of `f` under a full assignment of the variables it tests."""
        while self._var[f] != _TERMINAL:
            f = self._children[f][assignment[self._var[f]]]
        return self._value[f]

    def terminal_values(self, f: Node) -> set[float]:
        """The distinct values `f` takes."""
        return {self._value[g] for g in self.reachable(f) if self._var[g] == _TERMINAL}

    # --- apply ------------------------------------------------------------------------

    def apply(self, op: int, f: Node, g: Node) -> Node:
        """Pointwise `op` (ADD, MUL, MAX, MIN, SUB, DIV with x/0 = 0) of two diagrams."""
        if op in _COMMUTATIVE and g < f:
            f, g = g, f
        key = (op, f, g)
        cached = self._cache.get(key)
        if cached is not None:
            return cached
        var = self._var
        vf, vg = var[f], var[g]
        if vf == _TERMINAL and vg == _TERMINAL:
            result = self.constant(_OPERATIONS[op](self._value[f], self._value[g]))
        elif op == MUL and (f == self.zero or g == self.zero):
            result = self.zero
        elif op == MUL and f == self.one:
            result = g
        elif op == MUL and g == self.one:
            result = f
        elif op == ADD and f == self.zero:
            result = g
        elif op == ADD and g == self.zero:
            result = f
        else:
            v = vf if vf < vg else vg
            size = self.sizes[v]
            kf = self._children[f] if vf == v else (f,) * size
            kg = self._children[g] if vg == v else (g,) * size
            # each distinct pair of children once: a wide variable (a cell of 1000) has a
            # few distinct children and many zeros
            pairs = list(zip(kf, kg, strict=True))
            done = {pair: self.apply(op, pair[0], pair[1]) for pair in dict.fromkeys(pairs)}
            result = self.node(v, list(map(done.__getitem__, pairs)))
        self._cache[key] = result
        return result

    def add(self, f: Node, g: Node) -> Node:
        var = self._var
        if var[f] == _TERMINAL and var[g] == _TERMINAL:
            return self.constant(self._value[f] + self._value[g])
        return self.apply(ADD, f, g)

    def multiply(self, f: Node, g: Node) -> Node:
        return self.apply(MUL, f, g)

    def subtract(self, f: Node, g: Node) -> Node:
        return self.apply(SUB, f, g)

    def divide(self, f: Node, g: Node) -> Node:
        """f / g, with 0 where g is 0."""
        return self.apply(DIV, f, g)

    def maximum(self, f: Node, g: Node) -> Node:
        return self.apply(MAX, f, g)

    def minimum(self, f: Node, g: Node) -> Node:
        return self.apply(MIN, f, g)

    def scale(self, f: Node, factor: float) -> Node:
        if factor == 1.0:
            return f
        if self._var[f] == _TERMINAL:
            return self.constant(self._value[f] * factor)
        return self.apply(MUL, f, self.constant(factor))

    def sum_all(self, nodes: Sequence[Node]) -> Node:
        """The sum of many diagrams, added as a balanced tree."""
        items = list(nodes) or [self.zero]
        while len(items) > 1:
            items = [self.add(items[i], items[i + 1]) if i + 1 < len(items) else items[i]
                     for i in range(0, len(items), 2)]
        return items[0]

    def map_terminals(self, f: Node, function: Callable[[float], float], tag: str) -> Node:
        """Apply `function` to every terminal; `tag` names the function for the memo table."""
        key = ("map", f, tag)
        cached = self._unary.get(key)
        if cached is not None:
            return cached
        if self._var[f] == _TERMINAL:
            result = self.constant(function(self._value[f]))
        else:
            kids = self._children[f]
            done = {c: self.map_terminals(c, function, tag) for c in set(kids)}
            result = self.node(self._var[f], list(map(done.__getitem__, kids)))
        self._unary[key] = result
        return result

    def threshold(self, f: Node, bound: float = 0.0) -> Node:
        """1 where f > bound, else 0."""
        return self.map_terminals(f, lambda x: 1.0 if x > bound else 0.0, f"gt{bound!r}")

    def absolute(self, f: Node) -> Node:
        return self.map_terminals(f, abs, "abs")

    def magnitude(self, f: Node) -> tuple[float, float]:
        """(max |v|, min |v| over the v != 0) of the terminals of `f` ((0, inf) for 0), memoized
        per node: weighted counting asks after every node it builds whether to rescale."""
        cached = self._magnitude.get(f)
        if cached is not None:
            return cached
        if self._var[f] == _TERMINAL:
            a = abs(self._value[f])
            result = (a, a) if a != 0.0 else (0.0, math.inf)
        else:
            parts = [self.magnitude(c) for c in set(self._children[f])]
            result = (max(p[0] for p in parts), min(p[1] for p in parts))
        self._magnitude[f] = result
        return result

    def max_value(self, f: Node) -> float:
        return max(self.terminal_values(f))

    def max_abs_difference(self, f: Node, g: Node) -> float:
        """max |f - g| over all assignments."""
        return self.max_value(self.absolute(self.subtract(f, g)))

    # --- abstraction and restriction ------------------------------------------------------

    def sum_out(self, f: Node, variables: Sequence[Var]) -> Node:
        """Σ over the values of `variables` (a variable `f` does not test counts |domain| times)."""
        return self._abstract(f, tuple(sorted(set(variables))), ADD)

    def max_out(self, f: Node, variables: Sequence[Var]) -> Node:
        """max over the values of `variables`."""
        return self._abstract(f, tuple(sorted(set(variables))), MAX)

    def _abstract(self, f: Node, variables: tuple[Var, ...], op: int) -> Node:
        memo: dict[tuple[Node, int], Node] = {}

        def walk(g: Node, i: int) -> Node:
            if i == len(variables):
                return g
            key = (g, i)
            cached = memo.get(key)
            if cached is not None:
                return cached
            v = self._var[g]
            target = variables[i]
            if v > target:
                inner = walk(g, i + 1)
                result = self.scale(inner, float(self.sizes[target])) if op == ADD else inner
            elif v == target:
                kids = self._children[g]
                done = {c: walk(c, i + 1) for c in set(kids)}
                if op == ADD:
                    # in the children's order, as always (the same bits), but without the
                    # zeros, which add nothing: a wide variable has a few nonzero children
                    zero = self.zero
                    parts = [p for p in map(done.__getitem__, kids) if p != zero] or [zero]
                else:  # the maximum of the distinct children (exact in any order)
                    parts = list(done.values())
                result = parts[0]
                for part in parts[1:]:
                    result = self.apply(op, result, part)
            else:
                kids = self._children[g]
                done = {c: walk(c, i) for c in set(kids)}
                result = self.node(v, list(map(done.__getitem__, kids)))
            memo[key] = result
            return result

        return walk(f, 0)

    def restrict(self, f: Node, assignment: Mapping[Var, int]) -> Node:
        """`f` with some variables fixed to values."""
        if not assignment:
            return f
        fixed = dict(assignment)
        memo: dict[Node, Node] = {}
        deepest = max(fixed)

        def walk(g: Node) -> Node:
            v = self._var[g]
            if v > deepest:
                return g
            cached = memo.get(g)
            if cached is not None:
                return cached
            value = fixed.get(v)
            if value is not None:
                result = walk(self._children[g][value])
            else:
                kids = self._children[g]
                done = {c: walk(c) for c in set(kids)}
                result = self.node(v, list(map(done.__getitem__, kids)))
            memo[g] = result
            return result

        return walk(f)

    # --- tables -------------------------------------------------------------------------

    def to_array(self, f: Node, variables: Sequence[Var]) -> npt.NDArray[np.float64]:
        """Dense table of `f` over `variables` (in increasing order; `f` tests no others)."""
        order = list(variables)
        if order != sorted(order) or len(set(order)) != len(order):
            raise ValueError("variables must be distinct and in increasing order")
        extra = self.support(f) - set(order)
        if extra:
            raise ValueError(f"the diagram also depends on {sorted(self.names[v] for v in extra)}")
        memo: dict[tuple[Node, int], npt.NDArray[np.float64]] = {}

        def build(g: Node, i: int) -> npt.NDArray[np.float64]:
            key = (g, i)
            cached = memo.get(key)
            if cached is not None:
                return cached
            if i == len(order):
                result = np.array(self._value[g], dtype=np.float64)
            else:
                v = order[i]
                if self._var[g] == v:
                    result = np.stack([build(c, i + 1) for c in self._children[g]])
                else:
                    inner = build(g, i + 1)
                    result = np.broadcast_to(inner, (self.sizes[v], *inner.shape))
            memo[key] = result
            return result

        return np.array(build(f, 0), dtype=np.float64)

    def from_array(self, variables: Sequence[Var], table: npt.ArrayLike) -> Node:
        """The diagram of a dense table over `variables` (in increasing order)."""
        order = list(variables)
        array = np.asarray(table, dtype=np.float64)
        if order != sorted(order) or array.shape != tuple(self.sizes[v] for v in order):
            raise ValueError("table shape must match the (increasing) variables' domain sizes")

        def build(sub: npt.NDArray[np.float64], i: int) -> Node:
            if i == len(order):
                return self.constant(float(sub))
            return self.node(order[i], [build(sub[k], i + 1) for k in range(sub.shape[0])])

        return build(array, 0)

    def items(self, f: Node, variables: Sequence[Var], *, skip_zero: bool = True) -> Iterator[tuple[tuple[int, ...], float]]:
        """Yield (values of `variables`, value) for every assignment, don't-cares expanded."""
        order = list(variables)
        if order != sorted(order):
            raise ValueError("variables must be in increasing order")
        extra = self.support(f) - set(order)
        if extra:
            raise ValueError(f"the diagram also depends on {sorted(self.names[v] for v in extra)}")
        prefix: list[int] = []

        def walk(g: Node, i: int) -> Iterator[tuple[tuple[int, ...], float]]:
            if skip_zero and g == self.zero:
                return
            if i == len(order):
                yield tuple(prefix), self._value[g]
                return
            v = order[i]
            tested = self._var[g] == v
            for value in range(self.sizes[v]):
                prefix.append(value)
                yield from walk(self._children[g][value] if tested else g, i + 1)
                prefix.pop()

        yield from walk(f, 0)

    # --- directed tolerance merging, renaming, batch evaluation ------------------------------

    def round_up(self, f: Node, tolerance: float, *, margin: float = 0.0) -> Node:
        """Every terminal v moved up to the least multiple of `tolerance` >= v + `margin`.

        Symbolic Perseus merges leaves within a tolerance; rounding towards one side keeps a
        bound a bound (an upper bound stays >= what it bounds) while leaves that differ by
        less than `tolerance` become one, so value diagrams stay small.  0 keeps `f`."""
        if tolerance < 0.0 or margin < 0.0:
            raise ValueError("the tolerance and the margin must not be negative")
        if tolerance == 0.0 and margin == 0.0:
            return f
        return self.map_terminals(f, lambda v: _grid(v + margin, tolerance, up=True), f"up{tolerance!r},{margin!r}")

    def round_down(self, f: Node, tolerance: float, *, margin: float = 0.0) -> Node:
        """Every terminal v moved down to the largest multiple of `tolerance` <= v − `margin`
        (the side of a lower bound; see :meth:`round_up`)."""
        if tolerance < 0.0 or margin < 0.0:
            raise ValueError("the tolerance and the margin must not be negative")
        if tolerance == 0.0 and margin == 0.0:
            return f
        return self.map_terminals(f, lambda v: _grid(v - margin, tolerance, up=False), f"down{tolerance!r},{margin!r}")

    def rename(self, f: Node, mapping: Mapping[Var, Var]) -> Node:
        """`f` with each variable v it tests replaced by ``mapping[v]`` (others kept): the
        current copy of a state variable by its next copy.  The renaming must keep the order
        of the variables `f` tests, and a variable's domain size."""
        if not mapping:
            return f
        memo: dict[Node, Node] = {}
        for v, w in mapping.items():
            if self.sizes[v] != self.sizes[w]:
                raise ValueError(f"cannot rename {self.names[v]} ({self.sizes[v]} values) to {self.names[w]} ({self.sizes[w]})")

        def walk(g: Node) -> Node:
            v = self._var[g]
            if v == _TERMINAL:
                return g
            cached = memo.get(g)
            if cached is not None:
                return cached
            result = self.node(mapping.get(v, v), [walk(c) for c in self._children[g]])
            memo[g] = result
            return result

        return walk(f)

    def evaluate_many(self, f: Node, assignment: Mapping[Var, npt.ArrayLike]) -> npt.NDArray[np.float64]:
        """The values of `f` at many points: ``assignment[v][j]`` is the value of v at point j
        (equal-length index arrays, one per variable `f` tests); one walk down the diagram
        with the points partitioned at each node, instead of one walk per point."""
        arrays = {v: np.asarray(a, dtype=np.int64).reshape(-1) for v, a in assignment.items()}
        lengths = {len(a) for a in arrays.values()}
        if len(lengths) > 1:
            raise ValueError("the index arrays of an assignment must have one length")
        n = lengths.pop() if lengths else 1
        for v, a in arrays.items():
            if len(a) and (int(a.min()) < 0 or int(a.max()) >= self.sizes[v]):
                raise ValueError(f"a value of {self.names[v]} lies outside 0..{self.sizes[v] - 1}")
        out = np.empty(n, dtype=np.float64)
        stack: list[tuple[Node, npt.NDArray[np.int64]]] = [(f, np.arange(n, dtype=np.int64))]
        while stack:
            g, points = stack.pop()
            v = self._var[g]
            if v == _TERMINAL:
                out[points] = self._value[g]
                continue
            if v not in arrays:
                raise ValueError(f"the diagram tests {self.names[v]}, which the assignment does not give")
            kids = self._children[g]
            distinct = list(dict.fromkeys(kids))
            group = np.array([distinct.index(k) for k in kids], dtype=np.int64)[arrays[v][points]]
            order = np.argsort(group, kind="stable")
            bounds = np.searchsorted(group[order], np.arange(len(distinct) + 1))
            for i, child in enumerate(distinct):
                if bounds[i + 1] > bounds[i]:
                    stack.append((child, points[order[bounds[i]:bounds[i + 1]]]))
        return out

    # --- node lifetime -----------------------------------------------------------------------

    def collect(self, roots: Iterable[Node]) -> dict[Node, Node]:
        """Free every node that no root reaches; return old node -> new node for those kept.

        The unique table and the terminals are rebuilt from the reachable nodes (0 and 1
        always kept, ``zero`` and ``one`` updated) and the memo tables are cleared, so that a
        long iteration that keeps only its current diagrams runs in bounded memory.  Node
        numbers held elsewhere become invalid: translate them through the returned mapping.
        Variables stay declared."""
        keep = self.reachable(self.zero, self.one, *roots)
        mapping: dict[Node, Node] = {}
        var: list[int] = []
        children: list[tuple[Node, ...]] = []
        value: list[float] = []
        unique: dict[tuple[Var, tuple[Node, ...]], Node] = {}
        terminals: dict[float, Node] = {}
        for old in sorted(keep):  # a node's children were made before it: smaller numbers
            new = len(var)
            v = self._var[old]
            kids = tuple(mapping[k] for k in self._children[old])
            var.append(v)
            children.append(kids)
            value.append(self._value[old])
            if v == _TERMINAL:
                terminals[self._value[old]] = new
            else:
                unique[(v, kids)] = new
            mapping[old] = new
        self._var, self._children, self._value = var, children, value
        self._unique, self._terminals = unique, terminals
        self.zero, self.one = mapping[self.zero], mapping[self.one]
        self.clear_caches()
        return mapping

    def clear_caches(self) -> None:
        """Forget memoized operations (nodes stay)."""
        self._cache.clear()
        self._unary.clear()
        self._magnitude.clear()
