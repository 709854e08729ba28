"""The symbolic value iterator: the fully observable MDP of a factored POMDP on ADDs.

SPUDD-style value iteration (Hoey et al. 1999) on the project's ADDs
(:mod:`pbcp_dd.diagrams.add`), the "symbolic value iterator" of the design card.  Every
state variable, observed and hidden, is one ADD variable with a current and a next copy
(interleaved: ``s_1, s_1', s_2, s_2', ...``); a backup

    V_{n+1}(s) = max_a [R(s, a) + γ Σ_{s'} Π_k P(s'_k | parents, a) V_n(s')]

renames V_n to the next copies and eliminates one next variable at a time (multiply its CPT,
sum it out), deepest first, so no table over two state spaces is ever built.  Rewards with
next-slice parents are replaced by their expectation given (s, a).  Actions with equal
transition CPTs share one expectation; only the largest reward of the group counts.

Certified from above: the iteration starts at the ceiling Rmax / (1 − γ), which the Bellman
operator T does not increase, and T is monotone, so every iterate is >= V*_MDP; each iterate
is rounded *up* onto a grid of width `tolerance` (directed tolerance merging, which keeps the
diagrams small) and never rises above its predecessor.  Since V*_MDP >= V*_POMDP at every
belief's corners, any iterate — also one cut short by the deadline — bounds the POMDP.
Nodes no iterate needs are freed by :meth:`AddManager.collect`.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..diagrams.add import AddManager, Node, Var
from ..model.factored import FactoredPomdp, Slice, Table

FloatArray = npt.NDArray[np.float64]

MARGIN = 1e-12
"""Relative slack added before rounding up, to cover the floating-point error of a backup
(sums of at most a few thousand products, each exact to 2^-53)."""

MAX_NODES = 1 << 21
"""Nodes the iterator may keep between iterations (a few hundred bytes each): the value
functions of some models have no small diagram (a technician's tour over 24 components)."""


@dataclass(frozen=True)
class SymbolicValue:
    """An upper bound on the optimal value of the fully observable MDP, as an ADD.

    ``value`` tests the current copies ``current[k]`` of the state variables
    ``variables[k]`` (declaration order); evaluate it with :func:`evaluate`."""

    manager: AddManager
    value: Node
    variables: tuple[str, ...]
    current: tuple[Var, ...]
    iterations: int
    residual: float
    """max_s (V_{n-1}(s) − V_n(s)) of the last iteration (V_n <= V_{n-1} everywhere)."""
    converged: bool
    """Whether the residual reached the requested one (else the cap or the deadline stopped it)."""
    seconds: float
    tolerance: float
    """The grid width the terminals were rounded up to."""
    nodes: int
    """Nodes of the value diagram (terminals included)."""
    peak_nodes: int
    """The most nodes the manager held at once."""
    backups: int
    """Expectations computed per iteration (one per group of actions with equal CPTs)."""
    discount: float

    @property
    def error_bound(self) -> float:
        """How far above V*_MDP the value may lie at most: γ·residual / (1 − γ)."""
        return self.discount * self.residual / (1.0 - self.discount)


def _table_add(manager: AddManager, table: Table, action: int, current: Mapping[str, Var],
               nxt: Mapping[str, Var]) -> Node:
    """The ADD of a CPT (child's next copy as the last axis) or reward term at `action`."""
    values = np.asarray(table.values, dtype=np.float64)
    axes: list[Var] = []
    keep: list[int] = []
    index: list[int | slice] = []
    for i, parent in enumerate(table.parents):
        if parent.slice is Slice.ACTION:
            index.append(action)
            continue
        index.append(slice(None))
        keep.append(i)
        axes.append(current[parent.variable] if parent.slice is Slice.STATE else nxt[parent.variable])
    if table.child is not None:
        index.append(slice(None))
        axes.append(nxt[table.child])
    sliced = values[tuple(index)]
    if len(set(axes)) != len(axes):
        raise ValueError(f"a table of {table.child} names one variable twice among its parents")
    order = sorted(range(len(axes)), key=lambda k: axes[k])
    return manager.from_array([axes[k] for k in order], np.transpose(sliced, order))


def _action_key(tables: Sequence[Table], action: int) -> bytes:
    """What the transition CPTs are at `action` (equal keys: equal dynamics)."""
    parts = []
    for table in tables:
        values = table.values
        for i, parent in enumerate(table.parents):
            if parent.slice is Slice.ACTION:
                values = np.take(values, action, axis=i)
                break
        parts.append(repr((table.child, [str(p) for p in table.parents], values.shape)).encode() + values.tobytes())
    return b"|".join(parts)


def symbolic_mdp_value(model: FactoredPomdp, *, tolerance: float = 1e-6, epsilon: float | None = None,
                       max_iterations: int = 100_000, deadline: float | None = None,
                       max_nodes: int = MAX_NODES) -> SymbolicValue:
    """Value iteration on ADDs for the fully observable MDP of `model`, from above.

    `tolerance` is relative: terminals are rounded up to multiples of
    ``tolerance · max(1, |Rmax| / (1 − γ))`` (0: exact, no merging), the scale of the flat
    bounds' stopping rule.  The
    iteration stops when an iterate lowers no value by more than `epsilon` (by default the
    grid width), after `max_iterations`, at `deadline` (``time.perf_counter()``), or when the
    diagrams it keeps exceed `max_nodes` after a collection (checked between iterations);
    every iterate it returns is an upper bound of V*_MDP."""
    started = time.perf_counter()
    gamma = model.discount
    if not 0.0 <= gamma < 1.0:
        raise ValueError(f"the symbolic value iterator needs a discount below 1, not {gamma}")
    manager = AddManager()
    current: dict[str, Var] = {}
    nxt: dict[str, Var] = {}
    for variable in model.state_variables:
        current[variable.name] = manager.declare(variable.name, variable.size)
        nxt[variable.name] = manager.declare(variable.name + "'", variable.size)
    to_next = {current[n]: nxt[n] for n in current}
    next_vars = set(nxt.values())
    by_child = {t.child: t for t in model.transitions}
    transitions = [by_child[v.name] for v in model.state_variables]

    # one group per distinct set of transition CPTs; its reward is the members' largest
    groups: dict[bytes, list[int]] = {}
    for a in range(len(model.actions)):
        groups.setdefault(_action_key(transitions, a), []).append(a)
    cpts: list[dict[Var, Node]] = []
    rewards: list[Node] = []
    for members in groups.values():
        a = members[0]
        cpt = {nxt[t.child]: _table_add(manager, t, a, current, nxt) for t in transitions if t.child is not None}
        cpts.append(cpt)
        rewards.append(_group_reward(manager, model.rewards, members, cpt, current, nxt))
    high = max(manager.max_value(r) for r in rewards)
    ceiling = high / (1.0 - gamma)
    scale = max(1.0, abs(ceiling))
    width = tolerance * scale
    margin = MARGIN * scale
    stop = width if epsilon is None else epsilon
    value = manager.round_up(manager.constant(ceiling), width)
    roots = _roots(cpts, rewards)
    live = manager.size(value, *roots)
    peak = manager.node_count()
    iterations, residual, converged = 0, float("inf"), False
    while iterations < max_iterations:
        if deadline is not None and time.perf_counter() > deadline:
            break
        nxt_value = manager.rename(value, to_next)
        best_q: Node | None = None
        for cpt, reward in zip(cpts, rewards, strict=True):
            q = manager.add(reward, manager.scale(_expectation(manager, nxt_value, cpt, next_vars), gamma))
            best_q = q if best_q is None else manager.maximum(best_q, q)
        assert best_q is not None
        new = manager.minimum(value, manager.round_up(best_q, width, margin=margin))
        residual = manager.max_value(manager.subtract(value, new))
        value = new
        iterations += 1
        peak = max(peak, manager.node_count())
        if residual <= stop:
            converged = True
            break
        if manager.node_count() > min(4 * live + 100_000, max_nodes):
            mapping = manager.collect([value, *roots])
            value = mapping[value]
            cpts = [{v: mapping[n] for v, n in cpt.items()} for cpt in cpts]
            rewards = [mapping[r] for r in rewards]
            roots = _roots(cpts, rewards)
            live = manager.node_count()
            if live > max_nodes:
                break
    return SymbolicValue(
        manager=manager, value=value, variables=tuple(v.name for v in model.state_variables),
        current=tuple(current[v.name] for v in model.state_variables), iterations=iterations,
        residual=residual, converged=converged, seconds=time.perf_counter() - started, tolerance=width,
        nodes=manager.size(value), peak_nodes=peak, backups=len(cpts), discount=gamma)


def _group_reward(manager: AddManager, tables: Sequence[Table], members: Sequence[int], cpt: Mapping[Var, Node],
                  current: Mapping[str, Var], nxt: Mapping[str, Var]) -> Node:
    """max over the `members` (equal CPTs) of their expected immediate reward R(s, a).

    Terms without the action are added once; a single term with the action and no next
    parents is maximised over the members in the table itself (the 1000 deliveries of the
    10x10x10 dialog: one diagram, not 1000)."""
    next_vars = set(nxt.values())
    fixed = [t for t in tables if all(p.slice is not Slice.ACTION for p in t.parents)]
    varying = [t for t in tables if any(p.slice is Slice.ACTION for p in t.parents)]
    base = manager.sum_all([_expectation(manager, _table_add(manager, t, members[0], current, nxt), cpt, next_vars)
                            for t in fixed])
    if not varying:
        return base
    if len(varying) == 1 and all(p.slice is not Slice.NEXT for p in varying[0].parents):
        table = varying[0]
        axis = next(i for i, p in enumerate(table.parents) if p.slice is Slice.ACTION)
        best = np.max(np.take(table.values, list(members), axis=axis), axis=axis, keepdims=True)
        term = _table_add(manager, Table(table.parents, best, table.child), 0, current, nxt)
        return manager.add(base, term)
    result: Node | None = None
    for member in members:
        terms = [_expectation(manager, _table_add(manager, t, member, current, nxt), cpt, next_vars) for t in varying]
        reward = manager.sum_all(terms)
        result = reward if result is None else manager.maximum(result, reward)
    assert result is not None
    return manager.add(base, result)


def _roots(cpts: Sequence[Mapping[Var, Node]], rewards: Sequence[Node]) -> list[Node]:
    return [n for cpt in cpts for n in cpt.values()] + list(rewards)


def _expectation(manager: AddManager, f: Node, cpt: Mapping[Var, Node], next_vars: set[Var]) -> Node:
    """Σ over the next copies `f` tests of f · Π P(s'_k | parents), one variable at a time,
    deepest first (a next variable `f` ignores sums its CPT to 1 and is skipped)."""
    for v in sorted(manager.support(f) & next_vars, reverse=True):
        f = manager.sum_out(manager.multiply(f, cpt[v]), [v])
    return f


def evaluate(result: SymbolicValue, values: Mapping[str, npt.ArrayLike]) -> FloatArray:
    """The value at many states: ``values[name][j]`` is the value index of state variable
    `name` at state j (variables the value does not test may be left out)."""
    manager = result.manager
    position = dict(zip(result.variables, result.current, strict=True))
    support = manager.support(result.value)
    missing = sorted(manager.names[v] for v in support if v not in {position[n] for n in values})
    if missing:
        raise ValueError(f"the value depends on {', '.join(missing)}, which the states do not give")
    if not support:
        n = max((len(np.asarray(a).reshape(-1)) for a in values.values()), default=1)
        return np.full(n, manager.value(result.value))
    assignment = {position[n]: a for n, a in values.items() if position[n] in support}
    return manager.evaluate_many(result.value, assignment)
