"""BDD operations the answer sets and the checks share: thresholds of weighted sums and a
balanced conjunction of many parts."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from dd import cudd
from dd.cudd import Function

from .add import TERMINAL_LEVEL


def bdd_level(function: Function) -> int:
    """The level of a BDD's top variable; constants come last."""
    return function.level if function.var is not None else TERMINAL_LEVEL


def threshold(
    bdd: cudd.BDD, terms: Sequence[tuple[Function, int]], bound: int, level: Callable[[Function], int]
) -> Function:
    """The BDD of Σ w_i [f_i] ≥ bound for non-negative weights w_i.

    Built bottom up over the terms sorted by the level of their top variable: row i holds,
    for every still-needed amount, the function of the terms i, i+1, ... (no recursion, so
    a bound over thousands of atoms is fine).
    """
    if bound <= 0:
        return bdd.true
    items = sorted(((f, w) for f, w in terms if w > 0 and f != bdd.false), key=lambda t: level(t[0]))
    constant = sum(w for f, w in items if f == bdd.true)
    items = [(f, w) for f, w in items if f != bdd.true]
    need_total = bound - constant
    if need_total <= 0:
        return bdd.true
    if sum(w for _, w in items) < need_total:
        return bdd.false
    # row[need] for need in 0..need_total, from the last term up
    row = [bdd.true] + [bdd.false] * need_total
    for function, weight in reversed(items):
        row = [row[0]] + [bdd.ite(function, row[max(0, need - weight)], row[need]) for need in range(1, need_total + 1)]
    return row[need_total]


def conjoin(bdd: cudd.BDD, parts: Sequence[Function], deadline: Callable[[], None] | None = None) -> Function:
    """Conjoin as a balanced tree over the parts sorted by their top variable (deepest first).

    Neighbouring parts share variables, so the pairs stay small, and no intermediate result
    carries all the others along (a sequential conjunction was 5 to 15 times slower on the
    dialog domains).
    """
    items = sorted(parts, key=lambda f: -bdd_level(f))
    if not items:
        return bdd.true
    while len(items) > 1:
        merged = []
        for i in range(0, len(items) - 1, 2):
            conjunction = items[i] & items[i + 1]
            if conjunction == bdd.false:
                return conjunction
            merged.append(conjunction)
        if len(items) % 2:
            merged.append(items[-1])
        items = merged
        if deadline is not None:
            deadline()
    return items[0]
