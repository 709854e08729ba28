"""The fiber bound: V* is convex along the fiber of each belief block.

A *fiber* of a belief b along block k is the set of beliefs that agree with b except in
block k; its *faces* are the beliefs of the fiber with block k's value known.  The upper
bound at b is then at most the face values weighted by b's marginal of the block, or,
through a backed-up member m of the fiber, φ V*(m) + Σ_v (b_k(v) − φ m_k(v)) V*(F_v)
(:meth:`Fibers.face_bound`).  The faces are small problems of their own: trials may descend
into them, and a run refines the face that weighs most on a trial's beliefs.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence

import numpy as np

from .belief import Belief
from .nodes import Context, Node

FIBER_BLOCKS = 4
"""The most belief blocks with which fibers are used by default."""

FACE_LATTICE_LIMIT = 512
"""A new face prepares the faces of its own fibers (recursively) only while the beliefs
that fixing its uncertain blocks can give, Π (support + 1), are at most this many: the
three blocks of the dialog are prepared down to the corners, the eight rocks of RockSample
(3^7 faces below each face) are not."""


def face_lattice(belief: Belief) -> int:
    """Π (support + 1) over the belief's uncertain blocks, counted up to just past
    :data:`FACE_LATTICE_LIMIT`."""
    size = 1
    for block in belief.blocks:
        support = int(np.count_nonzero(block))
        if support > 1:
            size *= support + 1
            if size > FACE_LATTICE_LIMIT:
                break
    return size


def context_keys(node: Node) -> list[bytes | None]:
    """Per block, the key of the node's fiber along it (the observed value, the block and
    the other blocks' beliefs, rounded), or None where the block is certain."""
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


class Fibers:
    """The fibers (contexts) of a run's belief graph, by key.

    `node_of` gives the graph's node of a belief (canonical where the run merges symmetric
    beliefs); `prepare` readies a new face belief (its bounds, its own faces)."""

    def __init__(self, node_of: Callable[[Belief], Node], prepare: Callable[[Node], None]) -> None:
        self.contexts: dict[bytes, Context] = {}
        self._node_of = node_of
        self._prepare = prepare

    def context(self, node: Node, block: int) -> Context | None:
        """The node's fiber along `block`, where it has one and it has been created."""
        key = context_keys(node)[block]
        return self.contexts.get(key) if key is not None else None

    def face_bound(self, node: Node) -> None:
        """V* is convex along the fiber of each block: with a member m of the fiber and the
        block's face beliefs F_v (value v known, the other blocks as in the node),
        V*(b) <= φ V*(m) + Σ_v (b_k(v) − φ m_k(v)) V*(F_v), φ = min_v b_k(v) / m_k(v)."""
        keys = context_keys(node)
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
            member: Node | None = None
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

    def register(self, node: Node) -> None:
        """Make the node a member of its fibers, creating their face beliefs."""
        for k, key in enumerate(context_keys(node)):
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

    def register_faces_only(self, node: Node) -> None:
        """Create the faces of a node's fibers without making it a member."""
        for k, key in enumerate(context_keys(node)):
            if key is None or key in self.contexts:
                continue
            self._new_context(node, k, key)

    def _new_context(self, node: Node, k: int, key: bytes) -> Context:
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
            faces.append(self._node_of(belief))
        context = Context(k, faces)
        self.contexts[key] = context
        for face_node in faces:
            face_node.in_contexts.append(context)
        for face_node in {id(f): f for f in faces}.values():
            self._prepare(face_node)
        return context

    def face_masses(self, node: Node) -> list[tuple[Node, float]]:
        """The faces of the node's fibers, each with the probability the node's belief gives
        its values (faces equal by symmetry count together)."""
        found: list[tuple[Node, float]] = []
        for k, key in enumerate(context_keys(node)):
            context = self.contexts.get(key) if key is not None else None
            if context is None:
                continue
            marginal = node.belief.blocks[k]
            mass: dict[int, float] = {}
            faces: dict[int, Node] = {}
            for v, face in enumerate(context.faces):
                mass[id(face)] = mass.get(id(face), 0.0) + float(marginal[v])
                faces[id(face)] = face
            found.extend((face, mass[key_]) for key_, face in faces.items())
        return found

    def heaviest_face(self, node: Node, expected: float) -> tuple[Node | None, float]:
        """The face of the node's fibers with the largest mass times excess gap."""
        best, chosen, chosen_mass = 0.0, None, 0.0
        for face, mass in self.face_masses(node):
            score = mass * (face.ub - face.lb - expected)
            if score > best and face is not node:
                best, chosen, chosen_mass = score, face, mass
        return chosen, chosen_mass

    def face_to_refine(self, path: Sequence[Node], gamma: float) -> Node | None:
        """Among the faces of the fibers of a trial's beliefs, the one whose gap weighs most:
        a face's value bounds every belief of its fiber (and, through the information bound,
        the belief itself), in proportion to the belief's probability of the face's value;
        deeper beliefs weigh less by the discount."""
        best, chosen = 0.0, None
        weight = 1.0
        for node in path:
            for face, mass in self.face_masses(node):
                score = weight * mass * (face.ub - face.lb)
                if score > best and face is not node:
                    best, chosen = score, face
            weight *= gamma
        return chosen

