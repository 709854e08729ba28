"""The belief graph of a solver run: its nodes (beliefs with cached bounds), the outcomes
that link them, and the fibers (contexts) that group beliefs differing in one block.

These are plain mutable records: the search (:mod:`.search`) and the fiber bound
(:mod:`.fibers`) read and update them in place.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.access import FloatArray, IntArray
from .belief import Belief


class Child:
    """One outcome of an action at a node: the (canonical) node of the next belief, and
    the permutations that map the next belief onto it."""

    __slots__ = ("columns", "node", "perms", "probability", "successor")

    def __init__(self, probability: float, node: Node, successor: int, columns: tuple[int, ...],
                 perms: tuple[IntArray | None, ...]) -> None:
        self.probability = probability
        self.node = node
        self.successor = successor
        self.columns = columns
        self.perms = perms


class Node:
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
        "returns",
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
        self.children: list[list[Child]] | None = None
        self.rewards: FloatArray | None = None
        self.returns: FloatArray | None = None
        """Per class of `children`, the probability of an outcome that leads back to this node
        (set with `children`; None when no outcome does)."""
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
        self.in_contexts: list[Context] = []
        self.face: tuple[int, Node | None, float, FloatArray] | None = None
        """Where the upper bound comes from when a block's fiber gives it: (block, the member
        used, its weight, the weights of the block's face beliefs)."""


class Context:
    """The beliefs that agree with each other except in one block (a fiber of the belief
    space): its face beliefs (the block's value known) and its backed-up members."""

    __slots__ = ("block", "faces", "member_blocks", "member_nodes", "version")

    def __init__(self, block: int, faces: list[Node]) -> None:
        self.block = block
        self.faces = faces
        self.version = 0
        """Counts the backups of its faces and members (their bounds may have changed)."""
        self.member_nodes: list[Node] = []
        self.member_blocks = np.zeros((0, faces[0].belief.blocks[block].size if faces else 0))
