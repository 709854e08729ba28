"""The solver run: trial-based point-based value iteration with certified bounds.

The search follows HSVI2 (Smith and Simmons 2005) and SARSOP (Kurniawati, Hsu and Lee
2008): trials descend from the start belief, choosing the action that is best for the
upper bound and the outcome with the largest weighted excess gap, and stop where the gap
is small enough for their depth or where the upper bound cannot reach its target (the
target of a trial is a fraction of the current gap at the root, so early trials are
shallow).  On the way back every belief on the path is backed up: a new alpha vector for
the lower bound, a new belief point for the upper one.

What the model's structure buys (:mod:`pbcp_dd.model.access`):

* actions with equal dynamics share one successor set per belief; only the member with
  the largest expected reward can be optimal there, so it alone is backed up;
* beliefs are products over belief blocks, and successors share the blocks an action does
  not touch; equal beliefs reached in another order are one node of the belief graph;
* the fully observable part of the state indexes the bounds (one alpha set and one point
  set per observed value: the MOMDP form);
* bounds of a belief are refreshed incrementally, against the vectors and points added
  since it was last looked at.

The run's settings and records are in :mod:`.options`, the belief graph's records in
:mod:`.nodes` and the bound along the fibers of the belief blocks in :mod:`.fibers`; this
module is the search: bounds of nodes, expansion and backup (with the information bound of
:mod:`.information`), trials and the run loop with its memory housekeeping.
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from ..memory import memory_limit, resident_bytes
from ..model.access import FloatArray, PlanningModel
from .belief import Belief, initial_beliefs, successors
from .bounds import (
    FLOOR,
    Canonical,
    LowerBound,
    UpperBound,
    backproject,
    column_argmax,
    initial_bounds,
    observed_reachable,
)
from .fibers import FACE_LATTICE_LIMIT, FIBER_BLOCKS, Fibers, context_keys, face_lattice
from .information import InformationBound
from .nodes import Child, Node
from .options import (
    STOP_INTERRUPTED,
    STOP_MEMORY,
    STOP_PRECISION,
    STOP_TIMEOUT,
    STOP_TRIALS,
    JsonLog,
    Progress,
    SolverOptions,
)

__all__ = [
    "STOP_INTERRUPTED",
    "STOP_MEMORY",
    "STOP_PRECISION",
    "STOP_TIMEOUT",
    "STOP_TRIALS",
    "JsonLog",
    "Progress",
    "SolverOptions",
    "SolverRun",
    "initial_beliefs",
    "roots_of",
]


FRONTIER_NODES = 200_000
"""The most beliefs of the greedy graph that the frontier search of a stalled run weighs."""

SETTLE_EDGES = 2_000_000
"""The most outcomes (edges of the belief graph) over which a stalled run settles the upper
bound: the arrays are built in Python, about a second per million."""

CORNER_LIMIT = 4096
"""Models with at most this many corners (observed values times hidden states) get their
corner values backed up when the search stalls."""

STALL_PROGRESS = 1e-3
"""A trial that narrows the gap at the start by less than this share of it has stalled."""

STALL_SHARE = 0.5
"""At most this share of the solver's CPU time goes to runs out of a stall (see `run`)."""

BACKUP_GRACE = 0.5
"""Seconds past the deadline for which a trial still backs up its path (a trial at a
discount near 1 can be hundreds of beliefs deep; every backup it skips leaves the bounds
valid, only less tight)."""


class Backoff:
    """Waits twice as long after each attempt that gave nothing, and not at all after one
    that helped (counted in whatever the caller counts: trials, escapes)."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.wait = 1
        self.next = 0

    def ready(self, count: int) -> bool:
        return count >= self.next

    def record(self, helped: bool, count: int) -> None:
        self.wait = 1 if helped else min(2 * self.wait, self.limit)
        self.next = count + self.wait


class SolverRun:
    """One run of the solver on a model (the bounds, the belief graph, the statistics)."""

    def __init__(self, model: PlanningModel, options: SolverOptions, *,
                 report: Callable[[Progress], None] | None = None,
                 note: Callable[[str], None] | None = None) -> None:
        options.check()
        self.model = model
        self.options = options
        self.report = report
        self.note = note or (lambda _text: None)
        self.rng = np.random.default_rng(options.seed)
        self.gamma = model.discount
        self.started = time.perf_counter()
        self.cpu_started = time.process_time()
        self.deadline = math.inf if options.timeout is None else self.started + options.timeout
        self.memory_limit = options.memory_limit or memory_limit()
        self.trials = 0
        self.backups = 0
        self.shrinks = 0
        self.stall_seconds = 0.0
        self.edges = 0
        """Outcomes of the expanded beliefs (counted as they are expanded, reset by shrink)."""
        self.stall_backoff = Backoff(1024)
        """Trials to wait before the next escape from a stall (see `_escape`)."""
        self.escapes = 0
        self.corner_backoff = Backoff(256)
        """Escapes to wait before the next corner backups."""
        self.history: list[Progress] = []
        self.stop_reason = ""
        self.nodes: dict[bytes, Node] = {}
        self.fibers = Fibers(self._canonical_node, self._prepare_face)
        self.contexts_enabled = len(model.blocks) > 1 and (
            options.fibers if options.fibers is not None else len(model.blocks) <= FIBER_BLOCKS)
        self.information_enabled = options.information
        self.canonical = Canonical(model, options.symmetries)
        self.merge = self.canonical.active
        """Nodes are canonical beliefs: beliefs a symmetry maps onto each other are one node."""
        starts = initial_beliefs(model)
        limit = max(1, min(options.observed_limit, options.entries_limit // max(1, model.n_hidden * len(model.actions))))
        xs, complete = observed_reachable(model, [b.x for _, b in starts], limit)
        if not complete:
            self.note(f"initial bounds on the {len(xs)} observed values nearest the start; beyond them the "
                      "bounds start from the least and the largest discounted reward")
        init_deadline = self.started + (0.5 * options.timeout if options.timeout is not None else 600.0)
        bounds = initial_bounds(model, xs, deadline=init_deadline)
        self.init_seconds = bounds.seconds
        self.lower = LowerBound(model)
        self.lower.floor = bounds.floor
        for x, vectors in bounds.lower.items():
            alphas = self.lower.set(x)
            for position, ((vector, action), deps) in enumerate(zip(vectors, bounds.lower_deps[x], strict=True)):
                # positions in bounds.lower[x] are indices after the floor (FLOOR = 0)
                assert alphas.size == position + 1
                alphas.add(vector, action, tuple((nx, FLOOR if j is None else j + 1) for nx, j in deps))
        self.upper = UpperBound(model, bounds.corners, bounds.fib, bounds.ceiling, symmetries=options.symmetries,
                                worst=bounds.worst, floor=bounds.floor)
        self.upper.distance_on = options.distance
        self.information = InformationBound(model, self.upper, self.fibers if self.contexts_enabled else None)
        self.roots = [(p, self._canonical_node(b)) for p, b in starts]
        self.note(f"initial bounds: {self.init_seconds:.2f} s, {len(xs)} observed value(s), "
                  f"{self.lower.count()} alpha vectors")

    # --- bounds of nodes -------------------------------------------------------------

    def _node(self, belief: Belief) -> Node:
        node = self.nodes.get(belief.key)
        if node is None:
            node = Node(belief)
            node.ub = self.upper.base(belief)
            self.nodes[belief.key] = node
        return node

    def _canonical_node(self, belief: Belief) -> Node:
        """The node of a belief, in its canonical form where symmetric beliefs are merged."""
        return self._node(self.canonical.canonical_belief(belief)[0] if self.merge else belief)

    def _refresh(self, node: Node) -> None:
        self._refresh_many([node])

    def _refresh_many(self, nodes: Sequence[Node], *, lower: bool = True, upper: bool = True) -> None:
        """Bring the nodes' bounds up to date with the vectors and points added since."""
        groups: dict[int, list[Node]] = {}
        for node in nodes:
            groups.setdefault(node.belief.x, []).append(node)
        for x, group in groups.items():
            alphas = self.lower.set(x)
            fresh = [n for n in group if n.lb_seen == 0] if lower else []
            if fresh:
                values, index = alphas.active_values(np.stack([n.belief.joint() for n in fresh]).T)
                best = column_argmax(values)
                for j, n in enumerate(fresh):
                    value = float(values[best[j], j])
                    if value > n.lb:
                        n.lb = value
                        n.alpha = int(index[best[j]])
                    n.lb_seen = alphas.size
            stale = [n for n in group if n.lb_seen < alphas.size] if lower else []
            if stale:
                start = min(n.lb_seen for n in stale)
                joints = np.stack([n.belief.joint() for n in stale])
                values = alphas.since(start, joints.T)  # (vectors, nodes)
                seen = np.array([n.lb_seen for n in stale]) - start
                values[np.arange(values.shape[0])[:, None] < seen[None, :]] = -np.inf
                best = column_argmax(values)
                for j, n in enumerate(stale):
                    value = float(values[best[j], j])
                    if value > n.lb:
                        n.lb = value
                        n.alpha = start + int(best[j])
                    n.lb_seen = alphas.size
            points = self.upper.point_set(x)
            stale = [n for n in group if n.ub_seen < points.count] if upper else []
            for batch in ([n for n in stale if n.ub_seen == 0], [n for n in stale if n.ub_seen > 0]):
                if not batch:
                    continue
                values = self.upper.interpolate_many([n.belief for n in batch], [n.ub_seen for n in batch])
                for n, value in zip(batch, values.tolist(), strict=True):
                    if value < n.ub:
                        n.ub = value
                    n.ub_seen = points.count
            for n in group:
                if self.contexts_enabled and upper:
                    self.fibers.face_bound(n)
                if n.ub < n.lb:  # rounding: the bounds touch
                    n.ub = n.lb

    def _prepare_face(self, face: Node) -> None:
        """A new face gets the faces of its own fibers (one block more known, down to the
        corners) and, through them, its information bound: new faces would otherwise start
        from the corner values, and every fiber leaning on them with it."""
        if face.leaf_bounded or face.children is not None:
            return
        face.leaf_bounded = True
        self._refresh(face)
        if face_lattice(face.belief) <= FACE_LATTICE_LIMIT:
            self.fibers.register_faces_only(face)
        self.fibers.face_bound(face)
        if self.information_enabled:
            face.leaf_bounded = False
            self.information.leaf_bound(face)

    def refresh_roots(self) -> None:
        """Bring the start beliefs' bounds (and best vectors) up to date."""
        self._refresh_many([node for _, node in self.roots])

    def bounds(self) -> tuple[float, float]:
        lower = sum(p * n.lb for p, n in self.roots)
        upper = sum(p * n.ub for p, n in self.roots)
        return lower, upper

    # --- expansion and backup ------------------------------------------------------------

    def _expand(self, node: Node) -> None:
        model = self.model
        joint = node.belief.joint()
        children: list[list[Child]] = []
        rewards_list: list[float] = []
        best = []
        orbit_of = self.canonical.tie_orbits(model, node.belief) if self.merge else None
        orbits: set[int] = set()
        node.klasses = []  # a node expanded again (after shrink) starts afresh
        for k, klass in enumerate(model.action_classes):
            if orbit_of is not None and len(klass.members) == 1:
                orbit = int(orbit_of[klass.representative])
                if orbit in orbits:
                    continue  # a symmetry that fixes the belief maps it onto a class already here
                orbits.add(orbit)
            values = model.class_rewards(k, node.belief.x) @ joint
            m = int(np.argmax(values))
            node.klasses.append(k)
            best.append(klass.members[m])
            rewards_list.append(float(values[m]))
            outcomes = successors(model, node.belief, klass.representative)
            row = []
            for o in outcomes:
                belief, perms = self.canonical.canonical_belief(o.belief) if self.merge else (o.belief, ())
                row.append(Child(o.probability, self._node(belief), o.successor, o.columns, perms))
            children.append(row)
        node.children = children
        self.edges += sum(len(row) for row in children)
        node.rewards = np.array(rewards_list)
        returns = np.array([sum(c.probability for c in row if c.node is node) for row in children])
        node.returns = returns if returns.any() else None
        node.best_member = best

    def backup(self, node: Node) -> None:
        if node.children is None:
            self._expand(node)
        assert node.children is not None and node.rewards is not None
        self._refresh_many([node])
        self._refresh_many([c.node for children in node.children for c in children], upper=False)
        if self.contexts_enabled:
            # the fiber bound is cheap: it may make the sawtooth of whole classes unnecessary
            for children in node.children:
                for child in children:
                    if not child.node.face_seen:
                        self.fibers.face_bound(child.node)
        gamma = self.gamma
        q_lb = np.empty(len(node.children))
        q_ub = np.empty(len(node.children))
        for k, children in enumerate(node.children):
            lb = ub = 0.0
            for child in children:
                lb += child.probability * child.node.lb
                ub += child.probability * child.node.ub
            q_lb[k] = node.rewards[k] + gamma * lb
            q_ub[k] = node.rewards[k] + gamma * ub
        # the children's upper bounds only decrease when refreshed: refresh the classes in
        # the order of their (stale, still valid) bound until none left can be the best
        best = -math.inf
        for k in np.argsort(-q_ub):
            if q_ub[k] <= best:
                break
            children = node.children[k]
            if self.information_enabled:
                for c in children:
                    if c.node.children is None and not c.node.leaf_bounded:
                        self.information.leaf_bound(c.node)
            self._refresh_many([c.node for c in children], lower=False)
            q_ub[k] = node.rewards[k] + gamma * sum(c.probability * c.node.ub for c in children)
            best = max(best, float(q_ub[k]))
        self._solve_self_loops(node, q_ub)
        if self.information_enabled:
            # questions that change nothing: V(b) <= max(others, min(Q_q, u_q)) (see .information)
            for i, k in enumerate(node.klasses):
                factors = self.information.question(k, node.belief.x)
                if factors is not None:
                    q_ub[i] = min(q_ub[i], self.information.bound(node, factors, float(node.rewards[i])))
        node.q_lb, node.q_ub = q_lb, q_ub
        self.backups += 1
        node.backups += 1
        if self.contexts_enabled:
            if node.backups == 1:
                self.fibers.register(node)
            for context in node.in_contexts:
                context.version += 1
            self.fibers.face_bound(node)
        upper = float(q_ub.max())
        scale = 1e-12 * max(1.0, abs(upper))
        if upper < node.ub - scale:
            node.ub = max(upper, node.lb)
            node.face = None
        if node.point < 0 or node.ub < self.upper.point_set(node.belief.x).values[node.point] - scale:
            points = self.upper.point_set(node.belief.x)
            if node.point >= 0:
                points.alive[node.point] = False
            node.point = self.upper.add(node.belief, node.ub)
        k = int(np.argmax(q_lb))
        if q_lb[k] > node.lb + scale:
            vector, deps = self._alpha(node, k)
            alphas = self.lower.set(node.belief.x)
            alphas.add(vector, node.best_member[k], deps)
            node.lb = float(q_lb[k])
            node.alpha = alphas.size - 1
            node.lb_seen = alphas.size
        if node.ub < node.lb:
            node.ub = node.lb

    def _solve_self_loops(self, node: Node, q_ub: FloatArray) -> None:
        """Where an outcome leads back to the node itself (a belief that an action keeps, as
        in the slotted-Aloha or an absorbing state), its upper bound is the fixed point of
        the node's own backup: V(b) = max_a (c_a + γ w_a V(b)), with w_a the probability of
        returning and c_a the rest, is max_a c_a / (1 − γ w_a), and the children's bounds
        bound c_a.  One backup then does what thousands would at a discount near 1."""
        returns = node.returns
        if returns is None or not math.isfinite(node.ub):
            return
        gamma = self.gamma
        rest = q_ub - gamma * returns * node.ub
        fixed = float(np.max(rest / (1.0 - gamma * returns)))
        if fixed < node.ub:
            q_ub[:] = np.minimum(q_ub, rest + gamma * returns * fixed)

    def _alpha(self, node: Node, klass: int) -> tuple[FloatArray, tuple[tuple[int, int], ...]]:
        """The alpha vector of the best member of `klass` followed by the children's vectors,
        and those vectors (observed value, index): the vector's dependencies."""
        assert node.children is not None
        model = self.model
        action = node.best_member[klass]
        step = model.step(action, node.belief.x)
        vector = np.array(step.reward, dtype=np.float64)
        by_successor: dict[int, list[Child]] = {}
        for child in node.children[klass]:
            by_successor.setdefault(child.successor, []).append(child)
        continuation = np.zeros(model.n_hidden)
        deps: set[tuple[int, int]] = set()
        for i, successor in enumerate(step.successors):
            reached = by_successor.get(i, [])
            alphas = self.lower.set(successor.x)
            if reached:
                heaviest = max(reached, key=lambda c: c.probability)
                default = self._child_vector(heaviest)
            else:
                heaviest = None
                totals, index = alphas.active_values(np.ones((model.n_hidden, 1)))
                chosen = int(index[int(np.argmax(totals[:, 0]))])
                default = alphas.vector(chosen)
                deps.add((successor.x, chosen))
            continuation += backproject(model, step, i, default, None)
            for child in reached:
                deps.add((child.node.belief.x, child.node.alpha))
                if child is not heaviest:
                    continuation += backproject(model, step, i, self._child_vector(child) - default, child.columns)
        vector += self.gamma * continuation
        return vector, tuple(sorted(deps))

    def _child_vector(self, child: Child) -> FloatArray:
        """The best alpha vector of a child, in the frame of the outcome (not its canonical one)."""
        vector = self.lower.set(child.node.belief.x).vector(child.node.alpha)
        return self.canonical.unpermute(vector, child.perms, self.model.block_shape) if child.perms else vector

    # --- trials --------------------------------------------------------------------------

    def trial(self, start: Node | None = None) -> list[Node]:
        """One trial from the start belief (or from `start`, a face); returns its path."""
        gamma = self.gamma
        if start is None:
            # while the weighted gap exceeds the precision, some start's own gap does: choose
            # by the weighted excess (the heaviest weighted gap may already be below it)
            precision = self.options.precision
            root_weights = [p * (n.ub - n.lb - precision) if p > 0 else -math.inf for p, n in self.roots]
            root = self.roots[int(np.argmax(root_weights))][1]
        else:
            root = start
        if root.children is None:
            self.backup(root)
        target = max(self.options.precision, self.options.improvement * (root.ub - root.lb))
        path: list[Node] = []
        node = root
        depth = 0
        next_target = root.lb
        used: set[tuple[int, int]] = set()  # (belief, next belief) steps this trial has taken
        while depth < self.options.max_depth:
            if depth % 8 == 7 and time.perf_counter() >= self.deadline:
                break  # a deep trial (a discount near 1) must not outlast the timeout
            expected = target * gamma ** (-depth)
            if node.ub - node.lb - 0.5 * expected <= 0:
                break
            if node.children is None:
                self.backup(node)
                if node.ub - node.lb - 0.5 * expected <= 0:
                    break
            assert node.q_ub is not None and node.children is not None and node.rewards is not None
            current_target = max(next_target, node.lb + expected)
            if node.face is not None and node.face_steps < len(self.model.blocks):
                # the bound along a block's fiber is the tighter one: refine a face belief
                block, member, weight, weights = node.face
                key = context_keys(node)[block]
                assert key is not None
                context = self.fibers.contexts[key]
                faces = context.faces
                self._refresh_many(faces)
                face_excess = [w * (f.ub - f.lb - expected) if w > 0 else -math.inf
                               for w, f in zip(weights, faces, strict=True)]
                j = int(np.argmax(face_excess))
                if face_excess[j] <= 0 or node.ub <= current_target:
                    break
                rest = (weight * member.ub if member is not None else 0.0) + sum(
                    w * f.ub for i, (w, f) in enumerate(zip(weights, faces, strict=True)) if i != j)
                next_target = (current_target - rest) / weights[j]
                path.append(node)
                faces[j].face_steps = node.face_steps + 1
                node = faces[j]
                continue
            assert node.q_ub is not None and node.children is not None and node.rewards is not None
            klass = int(np.argmax(node.q_ub))
            if node.ub - node.lb - expected <= 0 or node.q_ub[klass] <= current_target:
                break
            if not node.children[klass]:
                break
            # outcomes that lead to one node (by symmetry) count together
            weight_of: dict[int, float] = {}
            by_id: dict[int, Node] = {}
            for c in node.children[klass]:
                weight_of[id(c.node)] = weight_of.get(id(c.node), 0.0) + c.probability
                by_id[id(c.node)] = c.node
            grouped = [(w, by_id[key]) for key, w in weight_of.items()]
            next_expected = target * gamma ** (-(depth + 1))
            # a step the trial has taken is not taken again: a trial may come back to a belief
            # (b0 -> flip -> b_h -> bet -> b0 in a coin game, whose other outcome b_t it must
            # then visit: the cycle's bounds rest on it), but does not go round a cycle to its
            # depth limit (a belief that an action keeps, as in the slotted Aloha)
            excess = np.array([w * (n.ub - n.lb - next_expected) if (id(node), id(n)) not in used else -math.inf
                               for w, n in grouped])
            j = int(np.argmax(excess))
            if self.contexts_enabled and self.options.face_descent and node.face_steps < len(self.model.blocks):
                # the faces of the node's fibers bound its next beliefs: refine one when its
                # weighted gap is the largest (one step later, at the same depth)
                face, mass = self.fibers.heaviest_face(node, expected)
                if face is not None and gamma * mass * (face.ub - face.lb - expected) > max(0.0, float(excess[j])):
                    path.append(node)
                    face.face_steps = node.face_steps + 1
                    next_target = face.lb + expected
                    node = face
                    continue
            if excess[j] <= 0:
                break
            chosen_weight, chosen_node = grouped[j]
            used.add((id(node), id(chosen_node)))
            others = sum(w * n.ub for i, (w, n) in enumerate(grouped) if i != j)
            assert node.rewards is not None
            next_target = ((current_target - node.rewards[klass]) / gamma - others) / chosen_weight
            path.append(node)
            node = chosen_node
            node.face_steps = 0
            depth += 1
        self.backup(node)
        for visited in reversed(path):
            if time.perf_counter() >= self.deadline + BACKUP_GRACE:
                break  # the bounds stay valid without the rest of the backups
            self.backup(visited)
        self.trials += 1
        path.append(node)
        return path

    def _stalled(self, lower: float, upper: float) -> bool:
        """Whether the last trial left the gap at the start almost where it was (by less
        than `STALL_PROGRESS` of it), and the runs out of a stall may have time again."""
        if not self.options.escapes:
            return False
        if self._narrowed(lower, upper) or not self.stall_backoff.ready(self.trials):
            return False
        return self.stall_seconds <= STALL_SHARE * (time.process_time() - self.cpu_started)

    def _narrowed(self, lower: float, upper: float) -> bool:
        """Whether the gap at the start is narrower than [lower, upper] by more than
        `STALL_PROGRESS` of it."""
        now_lower, now_upper = self.bounds()
        return (upper - lower) - (now_upper - now_lower) > STALL_PROGRESS * (upper - lower)

    def _sweep_limit(self) -> int:
        """Sweeps over the belief graph that reduce an error by e^-20 at the run's discount."""
        return int(min(20_000, 20 / max(1e-9, 1.0 - self.gamma)))

    def _escape(self) -> None:
        """Out of a stall: back up the corners (:meth:`back_up_corners`), settle the upper
        bounds of the expanded beliefs on each other (:meth:`settle_upper`), then a trial
        from the unexpanded belief whose gap weighs most on the start's
        (:meth:`heaviest_frontier`).  When that does not narrow the gap either, the next
        attempt waits twice as many trials as the last."""
        began = time.process_time()
        lower, upper = self.bounds()
        self.escapes += 1
        if self.corner_backoff.ready(self.escapes):
            self.corner_backoff.record(self.back_up_corners() > 0, self.escapes)
        self.settle_upper()
        frontier = self.heaviest_frontier()
        if frontier is not None:
            self.trial(frontier)
        self.stall_backoff.record(self._narrowed(lower, upper), self.trials)
        self.stall_seconds += time.process_time() - began

    def back_up_corners(self) -> int:
        """Back up the beliefs that know the hidden state (the corners of the upper bound)
        and lower the corner values to what the backups give; returns how many went down.

        The initial corner values come from the fully observable MDP and the fast informed
        bound, which assume the state stays known; where it does not (a coin bet on is
        tossed again), the corners stay far above V* and so does every interpolation.
        SARSOP lowers a corner when a trial happens to end on it; here all are backed up,
        in models with at most `CORNER_LIMIT` of them, until the deadline."""
        model = self.model
        if not self.upper.corners or len(self.upper.corners) * model.n_hidden > CORNER_LIMIT:
            return 0
        shape = model.block_shape
        lowered = 0
        out_of_time = False
        for x in list(self.upper.corners):
            if out_of_time:
                break
            corner = self.upper.corner(x).copy()
            changed = False
            for y in range(model.n_hidden):
                if y % 16 == 15 and time.perf_counter() >= self.deadline:
                    out_of_time = True  # the corners lowered so far still count
                    break
                values = np.unravel_index(y, shape) if shape else ()
                blocks = []
                for size, value in zip(shape, values, strict=True):
                    block = np.zeros(size)
                    block[int(value)] = 1.0
                    block.flags.writeable = False
                    blocks.append(block)
                node = self._canonical_node(Belief(x, tuple(blocks)))
                self.backup(node)
                if node.ub < corner[y] - 1e-9 * max(1.0, abs(corner[y])):
                    corner[y] = node.ub
                    changed = True
                    lowered += 1
            if changed:
                self.upper.lower_corners(x, corner)
                # every interpolation changes: compare all beliefs again, against the live
                # points only (a belief's older points are dead once it has a lower one)
                mapping = self.upper.point_set(x).compact()
                for node in self.nodes.values():
                    if node.belief.x == x:
                        node.point = mapping.get(node.point, -1)
                        node.ub_seen = 0
        return lowered

    def settle_upper(self, sweeps: int | None = None) -> int:
        """Iterate the upper bound's backup over the expanded beliefs, each outcome valued by
        its belief's current bound, until it settles; returns the number of beliefs lowered.

        Every iterate is an upper bound (the backup of upper bounds of V* is one), so this is
        what repeated trials would reach, without the trials: on a cycle of beliefs at a
        discount near 1 that is thousands of backups each.  Points of lowered beliefs go down
        with them."""
        if len(self.nodes) > FRONTIER_NODES or self.edges > SETTLE_EDGES:
            return 0
        expanded = [n for n in self.nodes.values() if n.children is not None and n.q_ub is not None]
        if not expanded:
            return 0
        index = {id(n): i for i, n in enumerate(self.nodes.values())}
        every = list(self.nodes.values())
        bound = np.array([n.ub for n in every])
        own = np.array([index[id(n)] for n in expanded], dtype=np.intp)
        rewards: list[float] = []
        firsts: list[int] = []
        pairs: list[int] = []
        children: list[int] = []
        probabilities: list[float] = []
        for node in expanded:
            assert node.children is not None and node.rewards is not None
            firsts.append(len(rewards))
            for k, outcomes in enumerate(node.children):
                for child in outcomes:
                    pairs.append(len(rewards))
                    children.append(index[id(child.node)])
                    probabilities.append(child.probability)
                rewards.append(float(node.rewards[k]))
        reward = np.array(rewards)
        first = np.array(firsts, dtype=np.intp)
        pair, child_index, probability = (np.array(pairs, dtype=np.intp), np.array(children, dtype=np.intp),
                                          np.array(probabilities))
        floor = np.array([n.lb for n in expanded])
        start = bound[own].copy()
        limit = sweeps if sweeps is not None else self._sweep_limit()
        q = reward
        for _ in range(limit):
            q = reward + self.gamma * np.bincount(pair, weights=probability * bound[child_index], minlength=len(reward))
            lowered = np.maximum(np.minimum(bound[own], np.maximum.reduceat(q, first)), floor)
            change = float(np.max(bound[own] - lowered))
            bound[own] = lowered
            if change <= 1e-12 * max(1.0, float(np.max(np.abs(lowered)))) or time.perf_counter() >= self.deadline:
                break  # every iterate is an upper bound
        scale = 1e-9 * max(1.0, float(np.max(np.abs(start))))
        count = 0
        for i, node in enumerate(expanded):
            assert node.q_ub is not None
            node.q_ub = np.minimum(node.q_ub, q[first[i]:first[i] + len(node.q_ub)])
            if bound[own[i]] < start[i] - scale:
                node.ub = float(bound[own[i]])
                node.face = None
                points = self.upper.point_set(node.belief.x)
                if node.point >= 0:
                    # lowered in place: beliefs that compared with it before keep the bound
                    # they had (still valid), new ones see the lower value
                    points.values[node.point] = min(points.values[node.point], node.ub)
                else:
                    node.point = self.upper.add(node.belief, node.ub)
                count += 1
        return count

    def heaviest_frontier(self) -> Node | None:
        """The unexpanded belief whose gap weighs most on the start's, or None.

        Over the beliefs reached from the start by the actions best for the upper bound, a
        belief's weight is its discounted occupancy d = Σ_t γ^t P(b_t = b).  Where those
        beliefs form cycles (a coin flipped and bet on at γ = 0.999) their upper bounds are
        a fixed point of the backups that only the gaps at the graph's unexpanded beliefs
        can lower, yet a trial follows the heaviest outcome round the cycle and stops when it
        comes back; this finds the belief that the gap at the start rests on most,
        d(b) (ub(b) - lb(b)), however far down the cycle it hangs."""
        index: dict[int, int] = {}
        nodes: list[Node] = []
        sources: list[int] = []
        targets: list[int] = []
        weights: list[float] = []
        stack: list[Node] = []
        for p, root in self.roots:
            if p > 0 and id(root) not in index:
                index[id(root)] = len(nodes)
                nodes.append(root)
                stack.append(root)
        while stack and len(nodes) < FRONTIER_NODES and len(sources) < SETTLE_EDGES:
            node = stack.pop()
            if node.children is None or node.q_ub is None:
                continue
            i = index[id(node)]
            for child in node.children[int(np.argmax(node.q_ub))]:
                j = index.get(id(child.node))
                if j is None:
                    j = index[id(child.node)] = len(nodes)
                    nodes.append(child.node)
                    stack.append(child.node)
                sources.append(i)
                targets.append(j)
                weights.append(child.probability)
        if stack:
            return None  # too large a graph to weigh
        source, target, weight = np.array(sources, dtype=np.intp), np.array(targets, dtype=np.intp), np.array(weights)
        first = np.zeros(len(nodes))
        for p, root in self.roots:
            if p > 0:
                first[index[id(root)]] += p
        occupancy = first.copy()
        for _ in range(self._sweep_limit()):
            following = first + self.gamma * np.bincount(target, weights=weight * occupancy[source], minlength=len(nodes))
            if np.max(np.abs(following - occupancy)) <= 1e-9 * max(1.0, float(following.max())):
                occupancy = following
                break
            occupancy = following
            if time.perf_counter() >= self.deadline:
                break
        best, chosen = self.options.precision, None
        for node, d in zip(nodes, occupancy.tolist(), strict=True):
            if node.children is None:
                value = d * (node.ub - node.lb)
                if value > best:
                    best, chosen = value, node
        return chosen

    def progress(self) -> Progress:
        lower, upper = self.bounds()
        return Progress(time.perf_counter() - self.started, time.process_time() - self.cpu_started, self.trials,
                        self.backups, self.lower.count(), self.upper.count(), lower, upper)

    def run(self) -> str:
        """Search until the precision is reached, the time is up or memory runs out; the stop
        reason is returned (and kept in `stop_reason`)."""
        options = self.options
        last_report = -math.inf
        check_memory = 0
        next_prune = 200
        try:
            for p, root in self.roots:
                if p > 0:
                    self.backup(root)
            while True:
                lower, upper = self.bounds()
                now = time.perf_counter()
                if upper - lower <= options.precision:
                    self.stop_reason = STOP_PRECISION
                    break
                if now >= self.deadline:
                    self.stop_reason = STOP_TIMEOUT
                    break
                if options.max_trials is not None and self.trials >= options.max_trials:
                    self.stop_reason = STOP_TRIALS
                    break
                check_memory += 1
                if check_memory % 16 == 0:
                    used = resident_bytes()
                    if used > 0.7 * self.memory_limit and len(self.nodes) > 4 * len(self.roots):
                        self.shrink()
                        used = resident_bytes()
                    if used > self.memory_limit:
                        self.stop_reason = STOP_MEMORY
                        break
                if now - last_report >= options.progress_interval:
                    self._record()
                    last_report = now
                if self.backups >= next_prune:
                    self.prune()
                    next_prune = self.backups + max(500, self.backups // 2)
                path = self.trial()
                if self._stalled(lower, upper):
                    self._escape()
                if self.contexts_enabled and options.face_trials:
                    # the faces a trial's beliefs rest on are small problems of their own
                    face = self.fibers.face_to_refine(path, self.gamma)
                    if face is not None and face.ub - face.lb > options.precision:
                        self.trial(face)
        except KeyboardInterrupt:
            self.stop_reason = STOP_INTERRUPTED
        self._record()
        return self.stop_reason

    def shrink(self) -> None:
        """Drop the belief graph but for the roots, keeping the bounds (alpha vectors and
        belief points): beliefs met again get their values back from them.  Bounds memory."""
        dropped = len(self.nodes)
        self.prune()
        keep = {node.belief.key: node for _, node in self.roots}
        for node in keep.values():
            node.children = None
            node.q_lb = node.q_ub = None
            node.contexts = None
            node.face = None
            node.face_seen = []
            node.in_contexts = []
        self.nodes = keep
        self.edges = 0
        self.fibers.contexts = {}
        mappings: dict[int, dict[int, int]] = {}
        for x, alphas in self.lower.sets.items():
            mapping = mappings[x] = alphas.compact_log()  # the active set is closed (prune above)
            for node in keep.values():
                if node.belief.x == x:
                    node.alpha = mapping.get(node.alpha, FLOOR)
                    node.lb_seen = 0
        for alphas in self.lower.sets.values():
            alphas.remap_deps(mappings)
        for x, points in self.upper.points.items():
            mapping = points.compact()
            for node in keep.values():
                if node.belief.x == x:
                    node.point = mapping.get(node.point, -1)
                    node.ub_seen = 0
        self.shrinks += 1
        gc.collect()
        with contextlib.suppress(OSError, AttributeError):  # give the freed memory back (glibc)
            ctypes.CDLL("libc.so.6").malloc_trim(0)
        self.note(f"memory: dropped the belief graph of {dropped:,} beliefs (the bounds stay)")

    def prune(self) -> None:
        """Deactivate the alpha vectors that are the best at no node (their beliefs keep the
        values they had), and drop the fast-informed-bound vectors no belief used."""
        best: dict[int, set[int]] = {}
        for node in self.nodes.values():
            best.setdefault(node.belief.x, set()).add(node.alpha)
        for x, alphas in self.lower.sets.items():
            best.setdefault(x, set()).update(range(max(0, alphas.size - 32), alphas.size))
        # the vectors kept continue with vectors that must stay too (see .bounds.lower)
        for x, indices in self.lower.closure(best).items():
            self.lower.set(x).keep(sorted(indices))
        self.upper.prune_fib()

    def _record(self) -> None:
        record = self.progress()
        self.history.append(record)
        if self.report is not None:
            self.report(record)


def roots_of(run: SolverRun) -> Sequence[tuple[float, Belief]]:
    return [(p, n.belief) for p, n in run.roots]
