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
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import hashlib
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import IO

import numpy as np

from ..errors import UsageError
from ..memory import memory_limit, resident_bytes
from ..model.access import FloatArray, IntArray, ObservationFactor, PlanningModel
from .belief import Belief, initial_beliefs, successors
from .bounds import (
    LowerBound,
    UpperBound,
    backproject,
    initial_bounds,
    observed_reachable,
    plain_successor,
)

STOP_PRECISION = "precision reached"
STOP_TIMEOUT = "timeout"
STOP_MEMORY = "memory limit"
STOP_INTERRUPTED = "interrupted"
STOP_TRIALS = "trial limit"


@dataclass(frozen=True)
class SolverOptions:
    """Settings of a solver run (see :func:`pbcp_dd.solve.solve`)."""

    precision: float = 1e-3
    """Stop when the gap between the bounds at the start belief is at most this."""
    timeout: float | None = None
    """Wall-clock seconds for the whole run (initial bounds included); None: no limit."""
    seed: int = 0
    """Seed of the random generator (ties between equally good outcomes)."""
    improvement: float = 0.5
    """A trial aims to shrink the gap at the root to this fraction (SARSOP's κ)."""
    max_depth: int = 500
    max_trials: int | None = None
    memory_limit: int | None = None
    """Bytes of resident memory; None: the limit of :func:`pbcp_dd.memory.memory_limit`."""
    progress_interval: float = 1.0
    """Seconds between two progress records."""
    information: bool = True
    """Bound actions that change nothing by how much they can reveal (see SolverRun._information)."""
    symmetries: bool = True
    """Compare beliefs in the canonical form of the model's symmetries (upper bound)."""
    observed_limit: int = 4096
    """Observed values the initial bounds cover at most (the nearest to the start)."""
    entries_limit: int = 1 << 26
    """Numbers the initial bounds may hold (observed values x actions x hidden states)."""
    fibers: bool | None = None
    """Use the bound along each belief block's fiber (see :class:`SolverRun`): True always
    (with two blocks or more), False never, None where the model has 2 to
    :data:`FIBER_BLOCKS` belief blocks (few blocks with much uncertainty each, as the
    dialog's; with many small blocks, RockSample's eight rocks, the faces cost more time
    than their bound saves)."""
    face_descent: bool = True
    """Trials may descend into a face of a belief's fibers when its weighted gap is the largest."""
    face_trials: bool = True
    """After each trial, one trial from the face whose gap weighs most on its beliefs."""

    def check(self) -> None:
        if not (self.precision > 0) or math.isinf(self.precision):
            raise UsageError(f"the precision must be a positive number, not {self.precision}",
                             notes=["for example --precision 0.01"])
        if (self.timeout is not None and not (self.timeout >= 0)) or self.timeout == math.inf:
            raise UsageError(f"the timeout must be a non-negative number of seconds, not {self.timeout}")
        if not 0.0 < self.improvement < 1.0:
            raise UsageError(f"the improvement factor must lie in (0, 1), not {self.improvement}")


@dataclass(frozen=True)
class Progress:
    """One line of the progress table (also a line of the JSON log)."""

    seconds: float
    cpu_seconds: float
    trials: int
    backups: int
    alpha_vectors: int
    points: int
    lower: float
    upper: float

    @property
    def gap(self) -> float:
        return self.upper - self.lower

    def as_dict(self) -> dict[str, float | int]:
        return {"seconds": round(self.seconds, 4), "cpu_seconds": round(self.cpu_seconds, 4), "trials": self.trials,
                "backups": self.backups, "alpha_vectors": self.alpha_vectors, "belief_points": self.points,
                "lower": self.lower, "upper": self.upper, "gap": self.gap}


class _Child:
    """One outcome of an action at a node: the (canonical) node of the next belief, and
    the permutations that map the next belief onto it."""

    __slots__ = ("columns", "node", "perms", "probability", "successor")

    def __init__(self, probability: float, node: _Node, successor: int, columns: tuple[int, ...],
                 perms: tuple[IntArray | None, ...]) -> None:
        self.probability = probability
        self.node = node
        self.successor = successor
        self.columns = columns
        self.perms = perms


class _Node:
    """A belief of the search graph with its cached bounds."""

    __slots__ = (
        "alpha",
        "backups",
        "belief",
        "best_member",
        "children",
        "contexts",
        "face",
        "face_seen",
        "face_steps",
        "in_contexts",
        "klasses",
        "lb",
        "lb_seen",
        "leaf_bounded",
        "point",
        "q_lb",
        "q_ub",
        "rewards",
        "ub",
        "ub_seen",
    )

    def __init__(self, belief: Belief) -> None:
        self.belief = belief
        self.lb = -math.inf
        self.ub = math.inf
        self.lb_seen = 0
        self.ub_seen = 0
        self.alpha = 0
        """Log index of the best alpha vector (in the set of the belief's observed value)."""
        self.children: list[list[_Child]] | None = None
        self.rewards: FloatArray | None = None
        self.best_member: list[int] = []
        self.q_lb: FloatArray | None = None
        self.q_ub: FloatArray | None = None
        self.point = -1
        self.backups = 0
        self.contexts: list[bytes | None] | None = None
        self.face_steps = 0
        self.klasses: list[int] = []
        """The action classes of `children`, `rewards`, `q_lb`, `q_ub` (one per orbit)."""
        self.leaf_bounded = False
        self.face_seen: list[int] = []
        self.in_contexts: list[_Context] = []
        self.face: tuple[int, _Node | None, float, FloatArray] | None = None
        """Where the upper bound comes from when a block's fiber gives it: (block, the member
        used, its weight, the weights of the block's face beliefs)."""


class _Context:
    """The beliefs that agree with each other except in one block (a fiber of the belief
    space): its face beliefs (the block's value known) and its backed-up members."""

    __slots__ = ("block", "faces", "member_blocks", "member_nodes", "version")

    def __init__(self, block: int, faces: list[_Node]) -> None:
        self.block = block
        self.faces = faces
        self.version = 0
        """Counts the backups of its faces and members (their bounds may have changed)."""
        self.member_nodes: list[_Node] = []
        self.member_blocks = np.zeros((0, faces[0].belief.blocks[block].size if faces else 0))


FIBER_BLOCKS = 4
"""The most belief blocks with which fibers are used by default."""

FACE_LATTICE_LIMIT = 512
"""A new face prepares the faces of its own fibers (recursively) only while the beliefs
that fixing its uncertain blocks can give, Π (support + 1), are at most this many: the
three blocks of the dialog are prepared down to the corners, the eight rocks of RockSample
(3^7 faces below each face) are not."""


def _face_lattice(belief: Belief) -> int:
    size = 1
    for block in belief.blocks:
        support = int(np.count_nonzero(block))
        if support > 1:
            size *= support + 1
            if size > FACE_LATTICE_LIMIT:
                break
    return size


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
        self.history: list[Progress] = []
        self.stop_reason = ""
        self.nodes: dict[bytes, _Node] = {}
        self.contexts: dict[bytes, _Context] = {}
        self.contexts_enabled = len(model.blocks) > 1 and (
            options.fibers if options.fibers is not None else len(model.blocks) <= FIBER_BLOCKS)
        self.information_enabled = options.information
        self._questions: dict[tuple[int, int], tuple[ObservationFactor, ...] | None] = {}
        self._continuation: dict[tuple[int, int], FloatArray] = {}
        from .bounds import Canonical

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
            for vector, action in vectors:
                alphas.add(vector, action)
        self.upper = UpperBound(model, bounds.corners, bounds.fib, bounds.ceiling, symmetries=options.symmetries)
        self.roots = [(p, self._node(self.canonical.canonical_belief(b)[0] if self.merge else b)) for p, b in starts]
        self.note(f"initial bounds: {self.init_seconds:.2f} s, {len(xs)} observed value(s), "
                  f"{self.lower.count()} alpha vectors")

    # --- bounds of nodes -------------------------------------------------------------

    def _node(self, belief: Belief) -> _Node:
        node = self.nodes.get(belief.key)
        if node is None:
            node = _Node(belief)
            node.ub = self.upper.base(belief)
            self.nodes[belief.key] = node
        return node

    def _refresh(self, node: _Node) -> None:
        self._refresh_many([node])

    def _refresh_many(self, nodes: Sequence[_Node], *, lower: bool = True, upper: bool = True) -> None:
        """Bring the nodes' bounds up to date with the vectors and points added since."""
        groups: dict[int, list[_Node]] = {}
        for node in nodes:
            groups.setdefault(node.belief.x, []).append(node)
        for x, group in groups.items():
            alphas = self.lower.set(x)
            fresh = [n for n in group if n.lb_seen == 0] if lower else []
            if fresh:
                values, index = alphas.active_values(np.stack([n.belief.joint() for n in fresh]).T)
                best = np.argmax(values, axis=0)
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
                best = np.argmax(values, axis=0)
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
                    self._face_bound(n)
                if n.ub < n.lb:  # rounding: the bounds touch
                    n.ub = n.lb

    # --- the information bound ---------------------------------------------------------------

    def _question(self, klass: int, x: int) -> tuple[ObservationFactor, ...] | None:
        """The observation factors of a class that changes nothing (hidden or observed), else None."""
        key = (klass, x)
        if key not in self._questions:
            step = self.model.step(self.model.action_classes[klass].representative, x)
            self._questions[key] = step.successors[0].observation if plain_successor(step) == x else None
        return self._questions[key]

    def _information(self, node: _Node, factors: tuple[ObservationFactor, ...], reward: float) -> float:
        """A bound on V(b) through an action q that changes nothing: its next beliefs b_o lie
        between b and its faces, b_o = φ_o b + (1 − φ_o) r_o with Σ_o p_o φ_o = A =
        Σ_o min_{y in supp b} P(o | y), so Q(b, q) <= r + γ A V(b) + γ (1 − A) B where B bounds
        the residuals (the faces of the one block observed, else the corners).  Since V(b) >=
        Q(b, q) whenever q is the best action, V(b) <= u_q = (r + γ (1 − A) B) / (1 − γ A)."""
        gamma = self.gamma
        mass = 1.0
        observed_blocks = []
        for factor in factors:
            if factor.block is None:
                continue
            support = node.belief.blocks[factor.block] > 0
            share = float(factor.likelihood[support].min(axis=0).sum())
            if share < 1.0 - 1e-12:
                observed_blocks.append(factor.block)
            mass *= share
        residual = float(self.upper.corner(node.belief.x) @ node.belief.joint())
        if self.contexts_enabled and len(observed_blocks) == 1:
            block = observed_blocks[0]
            key = self._context_keys(node)[block]
            context = self.contexts.get(key) if key is not None else None
            if context is not None:
                residual = min(residual, float(node.belief.blocks[block] @ np.array([f.ub for f in context.faces])))
        return (reward + gamma * (1.0 - mass) * residual) / (1.0 - gamma * mass)

    def _leaf_bound(self, node: _Node) -> None:
        """The information bound of a belief that has not been expanded: questions by
        :meth:`_information`, the other classes by one step of the MDP bound."""
        node.leaf_bounded = True
        model = self.model
        x = node.belief.x
        joint = node.belief.joint()
        best = -math.inf
        for k in range(len(model.action_classes)):
            reward = float(np.max(model.class_rewards(k, x) @ joint))
            factors = self._question(k, x)
            if factors is not None:
                value = self._information(node, factors, reward)
            else:
                cont = self._continuation.get((k, x))
                if cont is None:
                    step = model.step(model.action_classes[k].representative, x)
                    cont = np.zeros(model.n_hidden)
                    for i, successor in enumerate(step.successors):
                        cont += backproject(model, step, i, self.upper.corner(successor.x), None)
                    self._continuation[k, x] = cont
                value = reward + self.gamma * float(cont @ joint)
            best = max(best, value)
            if best >= node.ub:
                return
        if best < node.ub:
            node.ub = max(best, node.lb)

    # --- the fiber (block-face) bound ---------------------------------------------------------

    def _context_keys(self, node: _Node) -> list[bytes | None]:
        if node.contexts is None:
            blocks = node.belief.blocks
            rounded = [np.round(b, 12).tobytes() for b in blocks]
            keys: list[bytes | None] = []
            for k, block in enumerate(blocks):
                if block.size < 2 or np.count_nonzero(block) <= 1:
                    keys.append(None)
                else:
                    digest = hashlib.blake2b(np.int64(node.belief.x).tobytes() + np.int64(k).tobytes(), digest_size=20)
                    for j, r in enumerate(rounded):
                        if j != k:
                            digest.update(b"/" + r)
                    keys.append(digest.digest())
            node.contexts = keys
        return node.contexts

    def _face_bound(self, node: _Node) -> None:
        """V* is convex along the fiber of each block: with a member m of the fiber and the
        block's face beliefs F_v (value v known, the other blocks as in the node),
        V*(b) <= φ V*(m) + Σ_v (b_k(v) − φ m_k(v)) V*(F_v), φ = min_v b_k(v) / m_k(v)."""
        keys = self._context_keys(node)
        if not node.face_seen:
            node.face_seen = [-1] * len(keys)
        for k, key in enumerate(keys):
            if key is None:
                continue
            context = self.contexts.get(key)
            if context is None or node.face_seen[k] == context.version:
                continue
            node.face_seen[k] = context.version
            if node.face is not None and node.face[0] == k:
                node.face = None
            face_ub = np.array([f.ub for f in context.faces])
            block = node.belief.blocks[k]
            best = float(block @ face_ub)
            member: _Node | None = None
            weight, weights = 0.0, block
            if context.member_nodes:
                members = context.member_blocks
                with np.errstate(divide="ignore", invalid="ignore"):
                    ratio = np.where(members > 0, block[None, :] / np.where(members > 0, members, 1.0), np.inf)
                phi = ratio.min(axis=1)
                member_ub = np.array([m.ub for m in context.member_nodes])
                values = phi * member_ub + (block[None, :] - phi[:, None] * members) @ face_ub
                j = int(np.argmin(values))
                if values[j] < best and context.member_nodes[j] is not node:
                    best = float(values[j])
                    member = context.member_nodes[j]
                    weight, weights = float(phi[j]), block - phi[j] * members[j]
            if best < node.ub - 1e-12 * max(1.0, abs(best)):
                node.ub = best
                node.face = (k, member, weight, np.maximum(weights, 0.0))

    def _register_contexts(self, node: _Node) -> None:
        """Make the node a member of its fibers, creating their face beliefs."""
        for k, key in enumerate(self._context_keys(node)):
            if key is None:
                continue
            context = self.contexts.get(key)
            if context is None:
                context = self._new_context(node, k, key)
            if node not in context.member_nodes:
                context.member_nodes.append(node)
                node.in_contexts.append(context)
                context.version += 1
                context.member_blocks = np.vstack([context.member_blocks, node.belief.blocks[k][None, :]])

    def _prepare_face(self, face: _Node) -> None:
        """A new face gets the faces of its own fibers (one block more known, down to the
        corners) and, through them, its information bound: new faces would otherwise start
        from the corner values, and every fiber leaning on them with it."""
        if face.leaf_bounded or face.children is not None:
            return
        face.leaf_bounded = True
        self._refresh(face)
        if _face_lattice(face.belief) <= FACE_LATTICE_LIMIT:
            self._register_faces_only(face)
        self._face_bound(face)
        if self.information_enabled:
            face.leaf_bounded = False
            self._leaf_bound(face)

    def _register_faces_only(self, node: _Node) -> None:
        """Create the faces of a node's fibers without making it a member."""
        for k, key in enumerate(self._context_keys(node)):
            if key is None or key in self.contexts:
                continue
            self._new_context(node, k, key)

    def _new_context(self, node: _Node, k: int, key: bytes) -> _Context:
        """The fiber of block `k` through `node`: its face beliefs (the block's value known),
        registered and prepared."""
        faces = []
        size = node.belief.blocks[k].size
        for v in range(size):
            vertex = np.zeros(size)
            vertex[v] = 1.0
            vertex.flags.writeable = False
            blocks = list(node.belief.blocks)
            blocks[k] = vertex
            belief = Belief(node.belief.x, tuple(blocks))
            faces.append(self._node(self.canonical.canonical_belief(belief)[0] if self.merge else belief))
        context = _Context(k, faces)
        self.contexts[key] = context
        for face_node in faces:
            face_node.in_contexts.append(context)
        for face_node in {id(f): f for f in faces}.values():
            self._prepare_face(face_node)
        return context

    def bounds(self) -> tuple[float, float]:
        lower = sum(p * n.lb for p, n in self.roots)
        upper = sum(p * n.ub for p, n in self.roots)
        return lower, upper

    # --- expansion and backup ------------------------------------------------------------

    def _expand(self, node: _Node) -> None:
        model = self.model
        joint = node.belief.joint()
        children: list[list[_Child]] = []
        rewards_list: list[float] = []
        best = []
        signature = self.canonical.tie_signature(model, node.belief) if self.merge else None
        orbits: set[str] = set()
        node.klasses = []  # a node expanded again (after shrink) starts afresh
        for k, klass in enumerate(model.action_classes):
            if signature is not None and len(klass.members) == 1:
                orbit = signature(model.actions[klass.representative])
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
                row.append(_Child(o.probability, self._node(belief), o.successor, o.columns, perms))
            children.append(row)
        node.children = children
        node.rewards = np.array(rewards_list)
        node.best_member = best

    def backup(self, node: _Node) -> None:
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
                        self._face_bound(child.node)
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
                        self._leaf_bound(c.node)
            self._refresh_many([c.node for c in children], lower=False)
            q_ub[k] = node.rewards[k] + gamma * sum(c.probability * c.node.ub for c in children)
            best = max(best, float(q_ub[k]))
        if self.information_enabled:
            # questions that change nothing: V(b) <= max(others, min(Q_q, u_q)) (see _information)
            for i, k in enumerate(node.klasses):
                factors = self._question(k, node.belief.x)
                if factors is not None:
                    q_ub[i] = min(q_ub[i], self._information(node, factors, float(node.rewards[i])))
        node.q_lb, node.q_ub = q_lb, q_ub
        self.backups += 1
        node.backups += 1
        if self.contexts_enabled:
            if node.backups == 1:
                self._register_contexts(node)
            for context in node.in_contexts:
                context.version += 1
            self._face_bound(node)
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
            vector = self._alpha(node, k)
            alphas = self.lower.set(node.belief.x)
            alphas.add(vector, node.best_member[k])
            node.lb = float(q_lb[k])
            node.alpha = alphas.size - 1
            node.lb_seen = alphas.size
        if node.ub < node.lb:
            node.ub = node.lb

    def _alpha(self, node: _Node, klass: int) -> FloatArray:
        """The alpha vector of the best member of `klass` followed by the children's vectors."""
        assert node.children is not None
        model = self.model
        action = node.best_member[klass]
        step = model.step(action, node.belief.x)
        vector = np.array(step.reward, dtype=np.float64)
        by_successor: dict[int, list[_Child]] = {}
        for child in node.children[klass]:
            by_successor.setdefault(child.successor, []).append(child)
        continuation = np.zeros(model.n_hidden)
        for i, successor in enumerate(step.successors):
            reached = by_successor.get(i, [])
            alphas = self.lower.set(successor.x)
            if reached:
                heaviest = max(reached, key=lambda c: c.probability)
                default = self._child_vector(heaviest)
            else:
                heaviest = None
                totals, index = alphas.active_values(np.ones((model.n_hidden, 1)))
                default = alphas.vector(int(index[int(np.argmax(totals[:, 0]))]))
            continuation += backproject(model, step, i, default, None)
            for child in reached:
                if child is not heaviest:
                    continuation += backproject(model, step, i, self._child_vector(child) - default, child.columns)
        vector += self.gamma * continuation
        return vector

    def _child_vector(self, child: _Child) -> FloatArray:
        """The best alpha vector of a child, in the frame of the outcome (not its canonical one)."""
        vector = self.lower.set(child.node.belief.x).vector(child.node.alpha)
        return self.canonical.unpermute(vector, child.perms, self.model.block_shape) if child.perms else vector

    # --- trials --------------------------------------------------------------------------

    def trial(self, start: _Node | None = None) -> list[_Node]:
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
        path: list[_Node] = []
        node = root
        depth = 0
        next_target = root.lb
        while depth < self.options.max_depth:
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
                key = self._context_keys(node)[block]
                assert key is not None
                context = self.contexts[key]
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
            by_id: dict[int, _Node] = {}
            for c in node.children[klass]:
                weight_of[id(c.node)] = weight_of.get(id(c.node), 0.0) + c.probability
                by_id[id(c.node)] = c.node
            grouped = [(w, by_id[key]) for key, w in weight_of.items()]
            next_expected = target * gamma ** (-(depth + 1))
            excess = np.array([w * (n.ub - n.lb - next_expected) for w, n in grouped])
            j = int(np.argmax(excess))
            if self.contexts_enabled and self.options.face_descent and node.face_steps < len(self.model.blocks):
                # the faces of the node's fibers bound its next beliefs: refine one when its
                # weighted gap is the largest (one step later, at the same depth)
                face, mass = self._heaviest_face(node, expected)
                if face is not None and gamma * mass * (face.ub - face.lb - expected) > max(0.0, float(excess[j])):
                    path.append(node)
                    face.face_steps = node.face_steps + 1
                    next_target = face.lb + expected
                    node = face
                    continue
            if excess[j] <= 0:
                break
            chosen_weight, chosen_node = grouped[j]
            others = sum(w * n.ub for i, (w, n) in enumerate(grouped) if i != j)
            assert node.rewards is not None
            next_target = ((current_target - node.rewards[klass]) / gamma - others) / chosen_weight
            path.append(node)
            node = chosen_node
            node.face_steps = 0
            depth += 1
        self.backup(node)
        for visited in reversed(path):
            self.backup(visited)
        self.trials += 1
        path.append(node)
        return path

    def _heaviest_face(self, node: _Node, expected: float) -> tuple[_Node | None, float]:
        """The face of the node's fibers with the largest mass times excess gap."""
        best, chosen, chosen_mass = 0.0, None, 0.0
        for face, mass in self._face_masses(node):
            score = mass * (face.ub - face.lb - expected)
            if score > best and face is not node:
                best, chosen, chosen_mass = score, face, mass
        return chosen, chosen_mass

    def _face_masses(self, node: _Node) -> list[tuple[_Node, float]]:
        """The faces of the node's fibers, each with the probability the node's belief gives
        its values (faces equal by symmetry count together)."""
        found: list[tuple[_Node, float]] = []
        for k, key in enumerate(self._context_keys(node)):
            context = self.contexts.get(key) if key is not None else None
            if context is None:
                continue
            marginal = node.belief.blocks[k]
            mass: dict[int, float] = {}
            faces: dict[int, _Node] = {}
            for v, face in enumerate(context.faces):
                mass[id(face)] = mass.get(id(face), 0.0) + float(marginal[v])
                faces[id(face)] = face
            found.extend((face, mass[key_]) for key_, face in faces.items())
        return found

    def _face_to_refine(self, path: Sequence[_Node]) -> _Node | None:
        """Among the faces of the fibers of a trial's beliefs, the one whose gap weighs most:
        a face's value bounds every belief of its fiber (and, through the information bound,
        the belief itself), in proportion to the belief's probability of the face's value;
        deeper beliefs weigh less by the discount."""
        best, chosen = 0.0, None
        weight = 1.0
        for node in path:
            for face, mass in self._face_masses(node):
                score = weight * mass * (face.ub - face.lb)
                if score > best and face is not node:
                    best, chosen = score, face
            weight *= self.gamma
        return chosen

    # --- the run -------------------------------------------------------------------------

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
                if self.contexts_enabled and options.face_trials:
                    # the faces a trial's beliefs rest on are small problems of their own
                    face = self._face_to_refine(path)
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
        self.contexts = {}
        for x, alphas in self.lower.sets.items():
            alphas.keep([n.alpha for n in keep.values() if n.belief.x == x] + list(alphas.active))
            mapping = alphas.compact_log()
            for node in keep.values():
                if node.belief.x == x:
                    node.alpha = mapping.get(node.alpha, 0)
                    node.lb_seen = 0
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
            recent = range(max(0, alphas.size - 32), alphas.size)
            alphas.keep(sorted(best.get(x, set()) | set(recent)))
        self.upper.prune_fib()

    def _record(self) -> None:
        record = self.progress()
        self.history.append(record)
        if self.report is not None:
            self.report(record)


@dataclass
class JsonLog:
    """Writes progress records as JSON lines, the last with the stop reason."""

    out: IO[str]
    extra: dict[str, object] = field(default_factory=dict)

    def record(self, progress: Progress) -> None:
        self.out.write(json.dumps(progress.as_dict()) + "\n")
        self.out.flush()

    def finish(self, progress: Progress, stop: str) -> None:
        line: dict[str, object] = dict(progress.as_dict())
        line["stop"] = stop
        line.update(self.extra)
        self.out.write(json.dumps(line) + "\n")
        self.out.flush()


def roots_of(run: SolverRun) -> Sequence[tuple[float, Belief]]:
    return [(p, n.belief) for p, n in run.roots]
