"""Weighted counting on the answer-set BDD: from a BDD over atoms to an ADD over constants.

:func:`weighted_count` walks the BDD once, bottom up.  Levels of *kept* blocks become one
multi-valued ADD variable each (the value cubes say which atoms are true for each value);
every other level is *summed out* with its literal weights ``(w_false, w_true)``, so the
result is, for each assignment of the kept variables,

    W = Σ over the answer sets extending it of Π_atoms w(atom),
    V = Σ over those answer sets of (Π_atoms w(atom)) · U,   U = Σ of the utility values of the true atoms

(an expectation semiring: V / W is the expected utility).  An atom the BDD does not test
(a "don't care") counts with both values, (w_false + w_true) times.  No model is listed.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from dd import cudd
from dd.cudd import Function

from ..errors import ModelError, PbcpError
from .add import TERMINAL_LEVEL, AddManager, Node


@dataclass(frozen=True)
class KeptBlock:
    """BDD levels that become one ADD variable.

    Value v's cube (the truth of each of `levels`) is `base` with the positions `flips[v]`
    negated; a value whose flips are None is impossible (an atom fixed by the grounding
    contradicts it) and gets weight 0.  Sparse, because an action's cube differs from the
    no-action cube in one or two of thousands of atoms (dense cubes made the action block
    quadratic in the actions).
    """

    variable: int
    levels: tuple[int, ...]
    base: tuple[bool, ...]
    flips: tuple[tuple[int, ...] | None, ...]
    codes: tuple[int | None, ...] | None = None
    """For the bits of an encoded constant (:mod:`pbcp_dd.diagrams.encoding`): each value's
    code (its cube read as a binary number, first level most significant), so that the
    walk follows only the codes the BDD allows instead of every value's cube."""

    @staticmethod
    def from_cubes(variable: int, levels: Sequence[int], cubes: Sequence[Sequence[bool] | None],
                   base: Sequence[bool] | None = None, *, encoded: bool = False) -> KeptBlock:
        """The block of dense cubes; `base` defaults to each level's most common value."""
        possible = [c for c in cubes if c is not None]
        width = len(levels)
        if base is None:
            base = [sum(c[i] for c in possible) * 2 > len(possible) for i in range(width)] if possible else [False] * width
        flips = tuple(None if c is None else tuple(i for i in range(width) if c[i] != base[i]) for c in cubes)
        codes = None
        if encoded:
            codes = tuple(None if c is None else sum(1 << (width - 1 - i) for i in range(width) if c[i]) for c in cubes)
        return KeptBlock(variable, tuple(levels), tuple(base), flips, codes)


class FlatBdd:
    """A BDD copied into arrays: node i has `level[i]`, edges `low[i]`, `high[i]`.

    Edges are ``2 * node + complemented``; node 0 is the terminal `true`, so edge 1 is
    `false`.  Copying once makes the passes pure Python list lookups.
    """

    def __init__(self, root: Function) -> None:
        self.level: list[int] = [TERMINAL_LEVEL]
        self.low: list[int] = [0]
        self.high: list[int] = [0]
        index: dict[int, int] = {}
        regular = ~root if root.negated else root
        self.root = self._edge(regular, index, root.negated)

    def _edge(self, regular_root: Function, index: dict[int, int], negated: bool) -> int:
        if regular_root.var is None:
            return 0 | (1 if negated else 0)
        stack: list[tuple[Function, bool]] = [(regular_root, False)]
        while stack:
            node, expanded = stack.pop()
            key = int(node)
            if key in index and not expanded:
                continue
            children = []
            for child in (node.low, node.high):
                child_regular = ~child if child.negated else child
                children.append((child_regular, child.negated))
            if not expanded:
                stack.append((node, True))
                for child_regular, _ in children:
                    if child_regular.var is not None and int(child_regular) not in index:
                        stack.append((child_regular, False))
                continue
            if key in index:
                continue
            codes = []
            for child_regular, child_negated in children:
                if child_regular.var is None:
                    codes.append(1 if child_negated else 0)
                else:
                    codes.append(2 * index[int(child_regular)] + (1 if child_negated else 0))
            index[key] = len(self.level)
            self.level.append(node.level)
            self.low.append(codes[0])
            self.high.append(codes[1])
        return 2 * index[int(regular_root)] + (1 if negated else 0)

    def __len__(self) -> int:
        return len(self.level)

    def model_count(self, variables: int) -> int:
        """The exact number of satisfying assignments over the first `variables` levels.

        Python integers, so that counts beyond 2^1024 (CUDD's double counts overflow, and
        `dd` reports that as running out of memory) come out exactly.
        """
        counts: dict[int, int] = {0: 1, 1: 0}

        def level(edge: int) -> int:
            return min(self.level[edge >> 1], variables)

        order = sorted(range(1, len(self.level)), key=lambda i: -self.level[i])
        for node in order:
            for negated in (0, 1):
                edge = 2 * node + negated
                low, high = self.child(edge, False), self.child(edge, True)
                here = self.level[node]
                counts[edge] = (counts[low] << (level(low) - here - 1)) + (counts[high] << (level(high) - here - 1))
        return counts[self.root] << level(self.root)

    def edge_level(self, edge: int) -> int:
        return self.level[edge >> 1]

    def child(self, edge: int, value: bool) -> int:
        """The cofactor edge for the top variable of `edge` set to `value`."""
        node = edge >> 1
        code = self.high[node] if value else self.low[node]
        return code ^ (edge & 1)

    def is_false(self, edge: int) -> bool:
        return edge == 1


@dataclass(frozen=True)
class WeightedCount:
    """The result of :func:`weighted_count`: the true weights are ``weight · 2**exponent``
    and ``value · 2**exponent``.

    The common power of two cancels in every ratio read off (T, O, R, normalized b0), so
    the diagrams stay within a float's range however many answer sets there are."""

    weight: Node
    value: Node
    exponent: int


_HIGH = 2.0 ** 600
"""Rescale a partial result whose largest terminal exceeds this (or lies below its inverse):
far from both ends of a float's range, so that no product of two in-range factors leaves it,
and never reached where today's counts stay within it (the results are then the same bits)."""
_LOW = 1.0 / _HIGH
_NORMAL = 2.0 ** -1022
_LARGEST = 2.0 ** 1023


def weights_out_of_range() -> PbcpError:
    """Two parts of one weighted sum lie further apart than a float can hold."""
    return ModelError(
        "the weights of the answer sets span more than double precision can hold (two parts of one "
        "weighted count lie more than 2^1022 apart, or a product of weights falls below 2^-1022), so "
        "some would be lost",
        notes=["probabilities far below 1e-150 (or products of them), soft rules with very large weights, "
               "or very many auxiliary atoms whose weights differ cause this; make the weights less extreme, "
               "or compile with --method enumerate, which counts exactly"])


class _Scaled:
    """Exact rescaling of (W, V) pairs by powers of two (see :class:`WeightedCount`)."""

    def __init__(self, manager: AddManager) -> None:
        self.manager = manager

    def shift(self, f: Node, by: int) -> Node:
        """f · 2**by, refused if a nonzero terminal would leave the normal floats (inexact)."""
        if by == 0 or f == self.manager.zero:
            return f
        high, low = self.manager.magnitude(f)
        if by < 0 and math.frexp(low)[1] + by < -1021:  # low · 2**by below 2**-1022
            raise weights_out_of_range()
        if by > 0 and math.frexp(high)[1] + by > 1023:
            raise weights_out_of_range()
        # in steps of at most 2^1000 (2^by itself may not be a float); each step moves the
        # terminals towards their checked final range, so none leaves it on the way
        while by:
            step = max(-1000, min(1000, by))
            f = self.manager.scale(f, math.ldexp(1.0, step))
            by -= step
        return f

    def scale(self, f: Node, c: float) -> Node:
        """f · c, refused where a nonzero terminal would leave the normal floats (a tiny
        probability times another: 1e-165 squared is 0 in double precision, and the answer
        sets behind it would silently count for nothing)."""
        if c == 0.0 or c == 1.0 or f == self.manager.zero:
            return self.manager.scale(f, c)
        high, low = self.manager.magnitude(f)
        size = abs(c)
        if low * size < _NORMAL or high * size > _LARGEST:
            raise weights_out_of_range()
        return self.manager.scale(f, c)

    def align(self, parts: Sequence[tuple[Node, Node, int]]) -> tuple[list[tuple[Node, Node]], int]:
        """The pairs brought to one exponent (the largest among the nonzero ones)."""
        zero = self.manager.zero
        exponents = [e for w, v, e in parts if w != zero or v != zero]
        if not exponents:
            return [(w, v) for w, v, _ in parts], 0
        top = max(exponents)
        aligned = []
        for w, v, e in parts:
            if w == zero and v == zero:
                aligned.append((w, v))
            else:
                aligned.append((self.shift(w, e - top), self.shift(v, e - top)))
        return aligned, top

    def normalize(self, w: Node, v: Node, e: int) -> tuple[Node, Node, int]:
        """(w, v, e) with the largest terminal brought back near 1 if it left [2^-600, 2^600]."""
        high = max(self.manager.magnitude(w)[0], self.manager.magnitude(v)[0])
        if high == 0.0 or _LOW <= high <= _HIGH:
            return w, v, e
        k = math.frexp(high)[1]
        return self.shift(w, -k), self.shift(v, -k), e + k


def weighted_count(
    flat: FlatBdd,
    manager: AddManager,
    kept: Sequence[KeptBlock],
    weights: Mapping[int, tuple[float, float]],
    utilities: Mapping[int, float] | None = None,
    *,
    level_count: int,
) -> WeightedCount:
    """(W, V) as ADDs over the kept variables (see the module docstring), up to a common
    power of two (:class:`WeightedCount`).

    `weights` maps a level to its (false, true) weights (default (1, 1)); `utilities`
    maps a level to the utility of its atom being true.  `level_count` is the number of
    BDD levels (levels from 0 to level_count - 1 are summed unless kept).  Every partial
    result carries its own exponent and is rescaled by a power of two when its terminals
    leave [2^-600, 2^600], so no count overflows (10i10p10r's D1 has 2.7e38 answer sets,
    larger dialogs more than 1e308) and the arithmetic is otherwise the plain one.
    """
    utilities = utilities or {}
    block_at: dict[int, KeptBlock] = {}
    for block in kept:
        if list(block.levels) != list(range(block.levels[0], block.levels[0] + len(block.levels))):
            raise ValueError("the levels of a kept block must be contiguous")
        for level in block.levels:
            block_at[level] = block
    block_end = {id(b): max(b.levels) + 1 for b in kept}
    kept_levels = set(block_at)

    step_w = [1.0] * (level_count + 1)
    step_q = [0.0] * (level_count + 1)
    for level in range(level_count):
        if level in kept_levels:
            continue
        w0, w1 = weights.get(level, (1.0, 1.0))
        step_w[level] = w0 + w1
        step_q[level] = utilities.get(level, 0.0) * w1
    segments: dict[tuple[int, int], tuple[float, float, int]] = {}

    def segment(start: int, stop: int) -> tuple[float, float, int]:
        """(P, Q, e) of the summed levels in [start, stop): (W, V) -> 2^e (P W, P V + Q W)."""
        key = (start, stop)
        cached = segments.get(key)
        if cached is not None:
            return cached
        p, q, e = 1.0, 0.0, 0
        for level in range(min(stop, level_count) - 1, start - 1, -1):
            s = step_w[level]
            q = s * q + step_q[level] * p
            p = s * p
            if p > _HIGH:  # exact: a power of two
                k = math.frexp(p)[1]
                p, q, e = math.ldexp(p, -k), math.ldexp(q, -k), e + k
        segments[key] = (p, q, e)
        return p, q, e

    zero, one = manager.zero, manager.one
    scaled = _Scaled(manager)
    results: dict[int, tuple[Node, Node, int]] = {0: (one, zero, 0), 1: (zero, zero, 0)}

    node_level = flat.level

    def lifted(edge: int, start: int) -> tuple[Node, Node, int]:
        """F(edge, start): the result for `edge` with the levels from `start` down."""
        here = node_level[edge >> 1]
        if here == start:  # no level skipped: segment(start, start) is the identity
            return results[edge]
        w, v, e = results[edge]
        p, q, k = segment(start, here)
        if p == 1.0 and q == 0.0:
            return w, v, e + k
        scaled_w = scaled.scale(w, p)
        scaled_v = scaled.scale(v, p)
        if q != 0.0:
            scaled_v = manager.add(scaled_v, scaled.scale(w, q))
        return scaled.normalize(scaled_w, scaled_v, e + k)

    walkers = {id(b): (CodeWalker(flat, b) if b.codes is not None else BlockWalker(flat, b)) for b in kept}
    dependencies: dict[int, list[int]] = {}
    sparse: dict[int, list[tuple[int, int]]] = {}  # entry edge of an encoded block -> (value, edge)

    def needs(edge: int) -> list[int]:
        deps = dependencies.get(edge)
        if deps is None:
            level = flat.edge_level(edge)
            block = block_at.get(level)
            if block is None:
                deps = [flat.child(edge, False), flat.child(edge, True)]
            else:
                walker = walkers[id(block)]
                if isinstance(walker, CodeWalker):
                    pairs = walker.sparse_endpoints(edge)
                    sparse[edge] = pairs
                    deps = list(dict.fromkeys(d for _, d in pairs))
                else:
                    deps = walker.endpoints(edge)
            dependencies[edge] = deps
        return deps

    stack = [flat.root]
    while stack:
        edge = stack[-1]
        if edge in results:
            stack.pop()
            continue
        deps = needs(edge)
        missing = [d for d in deps if d not in results]
        if missing:
            stack.extend(missing)
            continue
        stack.pop()
        level = flat.edge_level(edge)
        entered = block_at.get(level)
        if entered is not None:
            end = block_end[id(entered)]
            parts, e = scaled.align([lifted(d, end) for d in deps])
            if edge in sparse:
                by_edge = dict(zip(deps, parts, strict=True))
                w_children = [zero] * len(entered.flips)
                v_children = [zero] * len(entered.flips)
                for value, d in sparse[edge]:
                    w_children[value], v_children[value] = by_edge[d]
                w = manager.node(entered.variable, w_children)
                v = manager.node(entered.variable, v_children)
            else:
                w = manager.node(entered.variable, [p[0] for p in parts])
                v = manager.node(entered.variable, [p[1] for p in parts])
        else:
            w0, w1 = weights.get(level, (1.0, 1.0))
            u = utilities.get(level, 0.0)
            low, high = lifted(deps[0], level + 1), lifted(deps[1], level + 1)
            if low[2] == high[2]:  # what align gives: nothing to shift
                (lw, lv, e), (hw, hv, _) = low, high
            else:
                ((lw, lv), (hw, hv)), e = scaled.align([low, high])
            w = manager.add(scaled.scale(lw, w0), scaled.scale(hw, w1))
            v = manager.add(scaled.scale(lv, w0), scaled.scale(hv, w1))
            if u != 0.0:
                v = manager.add(v, scaled.scale(hw, u * w1))
        results[edge] = scaled.normalize(w, v, e)

    w, v, e = lifted(flat.root, 0)
    return WeightedCount(w, v, e)


class CodeWalker:
    """The edges reached from an entry edge for each value of an encoded block.

    A depth-first walk over the block's bits that never enters the false terminal: from
    an entry below which the BDD allows only a few codes (the successors of one state) it
    costs those codes times the width, not the number of values (the cubes of every value
    followed one by one made a move over k cells quadratic).  A bit the BDD skips takes
    both values."""

    def __init__(self, flat: FlatBdd, block: KeptBlock) -> None:
        assert block.codes is not None
        self.flat = flat
        self.first = block.levels[0]
        self.end = self.first + len(block.levels)
        self.value_of: dict[int, list[int]] = {}
        for value, code in enumerate(block.codes):
            if code is not None:
                self.value_of.setdefault(code, []).append(value)

    def reached(self, entry: int) -> dict[int, int]:
        """Code -> the edge below the block, for the codes that do not lead to false."""
        flat, first, end = self.flat, self.first, self.end
        found: dict[int, int] = {}
        stack = [(entry, first, 0)]
        while stack:
            edge, level, code = stack.pop()
            if edge == 1:
                continue
            if level == end:
                found[code] = edge
                continue
            if flat.edge_level(edge) == level:
                stack.append((flat.child(edge, True), level + 1, 2 * code + 1))
                stack.append((flat.child(edge, False), level + 1, 2 * code))
            else:
                stack.append((edge, level + 1, 2 * code + 1))
                stack.append((edge, level + 1, 2 * code))
        return found

    def sparse_endpoints(self, entry: int) -> list[tuple[int, int]]:
        """(value, edge) for the values whose code does not lead to false."""
        result = []
        value_of = self.value_of
        for code, edge in self.reached(entry).items():
            for value in value_of.get(code, ()):
                result.append((value, edge))
        return result


class BlockWalker:
    """The edges reached from an entry edge by following each value's cube through a block.

    Value cubes usually differ from one *base* cube (each level's most common value) in a
    few levels (an action assignment sets one action true); the walker follows the base
    path once, finds where each value leaves it by bisection and rejoins it after its last
    differing level, so a block of n levels and k values costs O(n + k log n), not O(n k).
    """

    def __init__(self, flat: FlatBdd, block: KeptBlock) -> None:
        self.flat = flat
        self.first = block.levels[0]
        self.end = self.first + len(block.levels)
        self.base = block.base
        self.flips = block.flips
        self.base_end: dict[int, int] = {}

    def _follow(self, edge: int, flips: tuple[int, ...], stop: int) -> int:
        flat, first, base = self.flat, self.first, self.base
        flipped = frozenset(flips)
        level = flat.edge_level(edge)
        while first <= level < stop:
            i = level - first
            edge = flat.child(edge, base[i] != (i in flipped))
            level = flat.edge_level(edge)
        return edge

    def _base_end(self, edge: int) -> int:
        """Where the base cube leads from `edge` (memoized along the path)."""
        flat, first, end = self.flat, self.first, self.end
        path = []
        while first <= flat.edge_level(edge) < end:
            known = self.base_end.get(edge)
            if known is not None:
                edge = known
                break
            path.append(edge)
            edge = flat.child(edge, self.base[flat.edge_level(edge) - first])
        for visited in path:
            self.base_end[visited] = edge
        return edge

    def endpoints(self, entry: int) -> list[int]:
        flat, first = self.flat, self.first
        path: list[int] = []
        levels: list[int] = []
        edge = entry
        while first <= flat.edge_level(edge) < self.end:
            path.append(edge)
            levels.append(flat.edge_level(edge))
            edge = flat.child(edge, self.base[flat.edge_level(edge) - first])
        for visited in path:
            self.base_end[visited] = edge
        base_end = edge
        result = []
        for flips in self.flips:
            if flips is None:
                result.append(1)
                continue
            if not flips:
                result.append(base_end)
                continue
            k = bisect.bisect_left(levels, first + flips[0])
            if k == len(path):
                result.append(base_end)
                continue
            reached = self._follow(path[k], flips, first + flips[-1] + 1)
            result.append(self._base_end(reached))
        return result


def two_assignments(bdd: cudd.BDD, relation: Function, quantified: Iterable[int]) -> Function:
    """The assignments of the other variables under which `relation` has two or more
    assignments of the variables at the levels `quantified` (two successors of one (s, a, pf)).

    One bottom-up pass computes, per node, the pair (some assignment, two assignments),
    ``∃Q f`` and ``∃≥2 Q f``: at a quantified level ``(l1 ∨ h1, l2 ∨ h2 ∨ (l1 ∧ h1))``, at
    another an if-then-else; a quantified level that an edge skips lets both of its values
    through, so it doubles ``∃Q``.  Linear in the BDD, where testing each quantified atom for
    both values quantified twice per atom (quadratic in the values of a large fluent).
    """
    flat = FlatBdd(relation)
    levels = sorted(set(quantified))
    count = len(bdd.vars)
    is_quantified = [False] * (count + 1)
    for level in levels:
        is_quantified[level] = True
    below = [0] * (count + 2)  # below[l]: quantified levels < l
    for level in range(count + 1):
        below[level + 1] = below[level] + (1 if level < count and is_quantified[level] else 0)
    true, false = bdd.true, bdd.false
    memo: dict[int, tuple[Function, Function]] = {0: (true, false), 1: (false, false)}

    def at(edge: int) -> int:
        return min(flat.edge_level(edge), count)

    def lift(edge: int, start: int) -> tuple[Function, Function]:
        one, two = memo[edge]
        if below[at(edge)] - below[start] > 0:
            two = two | one
        return one, two

    stack = [flat.root]
    while stack:
        edge = stack[-1]
        if edge in memo:
            stack.pop()
            continue
        low, high = flat.child(edge, False), flat.child(edge, True)
        missing = [e for e in (low, high) if e not in memo]
        if missing:
            stack.extend(missing)
            continue
        stack.pop()
        level = flat.edge_level(edge)
        (l1, l2), (h1, h2) = lift(low, level + 1), lift(high, level + 1)
        if is_quantified[level]:
            memo[edge] = (l1 | h1, l2 | h2 | (l1 & h1))
        else:
            x = bdd.var(bdd.var_at_level(level))
            memo[edge] = (bdd.ite(x, h1, l1), bdd.ite(x, h2, l2))
    return lift(flat.root, 0)[1]


def add_to_bdd(
    manager: AddManager,
    f: Node,
    bdd: cudd.BDD,
    cubes: Mapping[int, Sequence[Function]],
) -> Function:
    """The BDD of {x : f(x) != 0} over the variables of `cubes`.

    Each ADD variable's value v becomes the BDD `cubes[var][v]`; a variable `f` does not
    test may take any of its values (the disjunction of its cubes), never an invalid code.
    `f` must not depend on variables outside `cubes`.
    """
    variables = sorted(cubes)
    any_value = {v: _disjunction(bdd, cubes[v]) for v in variables}
    memo: dict[tuple[Node, int], Function] = {}

    def build(g: Node, i: int) -> Function:
        key = (g, i)
        cached = memo.get(key)
        if cached is not None:
            return cached
        top = manager.top(g)
        if i == len(variables):
            if top is not None:
                raise ValueError(f"the diagram depends on {manager.names[top]}, which has no cubes")
            result = bdd.false if manager.value(g) == 0.0 else bdd.true
        elif g == manager.zero:
            result = bdd.false
        else:
            variable = variables[i]
            if top == variable:
                result = bdd.false
                for value, child in enumerate(manager.children(g)):
                    sub = build(child, i + 1)
                    if sub != bdd.false:
                        result |= cubes[variable][value] & sub
            else:
                result = any_value[variable] & build(g, i + 1)
        memo[key] = result
        return result

    return build(f, 0)


def _disjunction(bdd: cudd.BDD, functions: Sequence[Function]) -> Function:
    result = bdd.false
    for function in functions:
        result |= function
    return result
