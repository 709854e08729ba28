"""Canonical beliefs: the model's symmetries applied to beliefs.

Values of a block that the model cannot tell apart (:meth:`PlanningModel.symmetries`) are
sorted by their probability, so that beliefs a symmetry maps onto each other get one form
and share one node, one point and one value; actions are mapped along
(:meth:`PlanningModel.action_permutation`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...model.access import FloatArray, IntArray, PlanningModel
from ..belief import Belief


class Canonical:
    """Sorts each class of interchangeable values of a block (:meth:`PlanningModel.symmetries`):
    beliefs that a symmetry of the model maps onto each other get one form, and V* is the
    same on both."""

    def __init__(self, model: PlanningModel, enabled: bool = True) -> None:
        self.classes = model.symmetries() if enabled else tuple(() for _ in model.blocks)
        self.active = any(self.classes)

    def signature(self) -> str:
        """The classes as text (blocks by ``;``, classes by ``/``, value indices by ``,``):
        a policy file over canonical beliefs records them, so that a reader knows its
        model has the same."""
        return ";".join("/".join(",".join(str(v) for v in members) for members in classes)
                        for classes in self.classes)

    def __call__(self, belief: Belief) -> tuple[FloatArray, ...]:
        return self.form(belief)[0]

    def form(self, belief: Belief) -> tuple[tuple[FloatArray, ...], tuple[IntArray | None, ...]]:
        """The canonical blocks and, per block, the permutation with
        ``canonical[i] = block[perm[i]]`` (None where nothing moves)."""
        if not self.active:
            return belief.blocks, tuple(None for _ in belief.blocks)
        cached = belief.cache.get("canonical")
        if cached is None:
            blocks: list[FloatArray] = []
            perms: list[IntArray | None] = []
            for block, classes in zip(belief.blocks, self.classes, strict=True):
                perm: IntArray | None = None
                if classes:
                    order = np.arange(len(block))
                    for members in classes:
                        index = np.array(members)
                        order[index] = index[np.argsort(-block[index], kind="stable")]
                    if not np.array_equal(order, np.arange(len(block))):
                        perm = order
                        block = block[order]
                        block.flags.writeable = False
                blocks.append(block)
                perms.append(perm)
            cached = (tuple(blocks), tuple(perms))
            belief.cache["canonical"] = cached
        return cached  # type: ignore[return-value]

    def tie_orbits(self, model: PlanningModel, belief: Belief) -> IntArray | None:
        """At a canonical belief with equal probabilities inside a class of interchangeable
        values, the swaps of such values fix the belief, and the actions they map onto each
        other (ConfirmItem(coffee) and ConfirmItem(coke) at a uniform belief) have the same
        value: per action, the smallest action of its orbit under those swaps, or None when
        the belief has no such ties."""
        if not self.active:
            return None
        generators: list[IntArray] = []
        for b, (block, classes) in enumerate(zip(belief.blocks, self.classes, strict=True)):
            for members in classes:
                values = block[list(members)]
                start = 0
                for i in range(1, len(members) + 1):
                    if i == len(members) or abs(values[i] - values[start]) > 1e-12:
                        for j in range(start + 1, i):
                            swap = np.arange(len(block))
                            swap[members[start]], swap[members[j]] = members[j], members[start]
                            perms: list[IntArray | None] = [None] * len(belief.blocks)
                            perms[b] = swap
                            generators.append(model.action_permutation(perms))
                        start = i
        if not generators:
            return None
        orbit = np.arange(len(model.actions), dtype=np.int64)
        while True:
            before = orbit
            for g in generators:
                orbit = np.minimum(orbit, orbit[g])
                orbit[g] = np.minimum(orbit[g], orbit)
            if np.array_equal(orbit, before):
                return orbit

    def canonical_belief(self, belief: Belief) -> tuple[Belief, tuple[IntArray | None, ...]]:
        """The belief in canonical form (itself when nothing moves) and the permutations."""
        blocks, perms = self.form(belief)
        if all(p is None for p in perms):
            return belief, perms
        result = Belief(belief.x, blocks)
        result.cache["canonical"] = (blocks, tuple(None for _ in blocks))
        return result, perms

    def unpermute(self, vector: FloatArray, perms: Sequence[IntArray | None], shape: Sequence[int]) -> FloatArray:
        """The vector α over the original frame whose value at a belief equals the value of
        `vector` at its canonical form: ``α[..., perm[i], ...] = vector[..., i, ...]``."""
        if all(p is None for p in perms):
            return vector
        tensor = vector.reshape(tuple(shape))
        for axis, perm in enumerate(perms):
            if perm is not None:
                tensor = np.take(tensor, np.argsort(perm), axis=axis)
        return np.ascontiguousarray(tensor).reshape(-1)
