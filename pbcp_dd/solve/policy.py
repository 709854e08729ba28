"""Alpha-vector policies: pbcp-dd's own and SARSOP's.

A policy holds, for each observed value x, alpha vectors over the hidden index with one
action each; at a belief it takes the action of the vector with the largest value.  A
policy that a solver run produced guarantees, from every belief, at least the value of
its best vector there (each vector is the value of a policy tree).

Policies are written and read in SARSOP's ``.policy`` format (:mod:`pbcp_dd.io.policy`):
alpha vectors over the hidden states in declaration order, tagged with the index of the
fully observable values (the MOMDP form), so that SARSOP's ``pomdpsim`` and
``pomdpeval`` run pbcp-dd's policies and pbcp-dd runs SARSOP's.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import FormatError
from ..model.access import FloatArray, IntArray, PlanningModel
from .belief import Belief
from .bounds import Canonical, Rows

EXPANSION_LIMIT = 200_000
"""The most vectors :meth:`AlphaVectorPolicy.expansion` makes by default."""


@dataclass(frozen=True, eq=False)
class AlphaVectorPolicy:
    """Alpha vectors per observed value (hidden index in the model's block order)."""

    model: PlanningModel
    vectors: Mapping[int, FloatArray | Rows]
    """x -> the vectors, an array of shape (vectors, n_hidden) or :class:`Rows` (chunks, for
    large hidden spaces)."""
    actions: Mapping[int, IntArray]
    """x -> the action of each vector."""
    canonical: Canonical | None = None
    """When set, the vectors are for beliefs in the canonical form of the model's symmetries:
    a belief is mapped to that form first, and the action mapped back."""
    notes: tuple[str, ...] = ()
    """What a reader noticed about the policy (shown by the CLI)."""

    def rows(self, x: int) -> Iterator[FloatArray]:
        """The vectors of observed value `x`, one by one."""
        vectors = self.vectors.get(x)
        if vectors is None:
            return
        if isinstance(vectors, Rows):
            for _, chunk in vectors.ranges():
                yield from chunk
        else:
            yield from vectors

    def _best(self, belief: Belief, *, canonical: bool = False) -> tuple[float, int]:
        """The value and index of the best vector at `belief` (already in canonical form
        where `canonical`)."""
        if self.canonical is not None and not canonical:
            belief = self.canonical.canonical_belief(belief)[0]
        vectors = self.vectors.get(belief.x)
        if vectors is None or len(self.actions.get(belief.x, ())) == 0:
            raise FormatError(f"the policy has no alpha vector for {self.model.observed_name(belief.x) or 'this model'}",
                              notes=["was it computed for this model?"])
        joint = belief.joint()
        values = vectors.product(joint[:, None])[:, 0] if isinstance(vectors, Rows) else vectors @ joint
        k = int(np.argmax(values))
        return float(values[k]), k

    def action(self, belief: Belief) -> int:
        """The action of the best vector at `belief` (an index into ``model.actions``)."""
        if self.canonical is None:
            _, k = self._best(belief)
            return int(self.actions[belief.x][k])
        form, perms = self.canonical.canonical_belief(belief)
        _, k = self._best(form, canonical=True)
        return int(self.model.action_permutation(perms)[int(self.actions[form.x][k])])

    def action_name(self, belief: Belief) -> str:
        return self.model.actions[self.action(belief)]

    def value(self, belief: Belief) -> float:
        """The value the policy guarantees at `belief` (its best vector's)."""
        return self._best(belief)[0]

    @property
    def size(self) -> int:
        """The number of alpha vectors."""
        return sum(len(a) for a in self.actions.values())

    def write(self, path: str | Path, *, model_name: str = "", seconds: float = 60.0) -> Expansion:
        """Write the policy as a SARSOP ``.policy`` file, or as pomdp-solve's ``.alpha``
        vectors when the name ends so.  A policy over canonical beliefs is expanded first
        (see :meth:`expansion`, at most `seconds`); a ``.policy`` file then also keeps the
        canonical vectors, marked, which :func:`read_policy` uses (SARSOP's tools read the
        expansion).  Returns what was written."""
        expansion = self.expansion(seconds=seconds)
        if str(path).lower().endswith(".alpha"):
            from ..io.alpha import save_alpha

            save_alpha(expansion.policy, path)
            return expansion
        from ..io.policy import save_policy

        save_policy(expansion.policy, path, model_name=model_name,
                    canonical=self if self.canonical is not None else None)
        return expansion

    def expanded(self, *, weight: float = 1e-6, limit: int | None = None, seconds: float = 60.0) -> AlphaVectorPolicy:
        """The policy of :meth:`expansion`."""
        return self.expansion(weight=weight, limit=limit, seconds=seconds).policy

    def expansion(self, *, weight: float = 1e-6, limit: int | None = None, seconds: float = 60.0) -> Expansion:
        """The same policy without canonical forms, for tools that evaluate vectors directly.

        Where the symmetries are few (every vector times every permutation of the
        interchangeable values at most `limit` vectors, :data:`EXPANSION_LIMIT` by default),
        each vector in every frame, with
        its action renamed: the expanded policy then guarantees at least the canonical
        one's value everywhere (a vector is a lower bound in any frame, since V* is
        symmetric).  Otherwise every vector, and for each belief the policy reaches from b0
        with probability times discount at least `weight` (within `seconds` and up to `limit`
        vectors), the vector it uses there mapped back to that belief's frame; beyond those
        beliefs the expanded policy may act worse."""
        if self.canonical is None:
            return Expansion(self, complete=True)
        limit = EXPANSION_LIMIT if limit is None else limit
        frames = self._frames(max(1, limit // max(1, self.size)))
        if frames is not None:
            return Expansion(self._in_frames(frames), complete=True)
        import time
        from collections import deque

        from .belief import initial_beliefs, successors

        model = self.model
        chosen: dict[tuple[int, int, bytes], tuple[FloatArray, int]] = {}
        for x in self.vectors:
            for k, (vector, action) in enumerate(zip(self.rows(x), self.actions[x], strict=True)):
                chosen[x, k, b""] = (np.array(vector), int(action))
        queue: deque[tuple[Belief, float]] = deque((b, p) for p, b in initial_beliefs(model))
        seen: set[bytes] = set()
        started = time.perf_counter()
        deadline = started + seconds
        while queue and len(chosen) < limit and time.perf_counter() < deadline:
            belief, mass = queue.popleft()
            if belief.key in seen:
                continue
            seen.add(belief.key)
            canonical, perms = self.canonical.canonical_belief(belief)
            _, k = self._best(canonical)
            action = int(model.action_permutation(perms)[int(self.actions[belief.x][k])])
            key = (belief.x, k, b"".join(b"-" if p is None else p.tobytes() for p in perms))
            if key not in chosen:
                vector = self._vector(belief.x, k)
                chosen[key] = (self.canonical.unpermute(np.asarray(vector), perms, model.block_shape), action)
            for outcome in successors(model, belief, action):
                following = mass * outcome.probability * model.discount
                if following >= weight:
                    queue.append((outcome.belief, following))
        exhausted = not queue
        vectors: dict[int, list[FloatArray]] = {}
        actions: dict[int, list[int]] = {}
        for (x, _, _), (vector, action) in chosen.items():
            vectors.setdefault(x, []).append(vector)
            actions.setdefault(x, []).append(action)
        flat = AlphaVectorPolicy(model, {x: np.stack(v) for x, v in vectors.items()},
                                 {x: np.array(a, dtype=np.int64) for x, a in actions.items()})
        return Expansion(flat, complete=False, beliefs=len(seen), exhausted=exhausted,
                         seconds=time.perf_counter() - started)

    def _vector(self, x: int, k: int) -> FloatArray:
        """The k-th vector of observed value x."""
        vectors = self.vectors[x]
        return vectors.row(k) if isinstance(vectors, Rows) else vectors[k]

    def _frames(self, most: int) -> list[tuple[IntArray | None, ...]] | None:
        """Every permutation of the interchangeable values (per block, as in
        :meth:`Canonical.form`), or None when there are more than `most`."""
        import itertools
        import math

        assert self.canonical is not None
        count = math.prod(math.factorial(len(members)) for classes in self.canonical.classes for members in classes)
        if count > most:
            return None
        per_block: list[list[IntArray | None]] = []
        for block, classes in zip(self.model.blocks, self.canonical.classes, strict=True):
            size = block.size
            options: list[IntArray | None] = []
            for orders in itertools.product(*(itertools.permutations(members) for members in classes)):
                order = np.arange(size)
                for members, permuted in zip(classes, orders, strict=True):
                    order[list(members)] = list(permuted)
                options.append(None if np.array_equal(order, np.arange(size)) else order)
            per_block.append(options or [None])
        return [tuple(frame) for frame in itertools.product(*per_block)]

    def _in_frames(self, frames: list[tuple[IntArray | None, ...]]) -> AlphaVectorPolicy:
        model = self.model
        assert self.canonical is not None
        vectors: dict[int, list[FloatArray]] = {}
        actions: dict[int, list[int]] = {}
        for x in self.vectors:
            seen: set[tuple[int, bytes]] = set()
            for vector, action in zip(self.rows(x), self.actions[x], strict=True):
                for perms in frames:
                    moved = self.canonical.unpermute(np.asarray(vector), perms, model.block_shape)
                    renamed = int(model.action_permutation(perms)[int(action)])
                    key = (renamed, moved.tobytes())
                    if key not in seen:
                        seen.add(key)
                        vectors.setdefault(x, []).append(np.array(moved))
                        actions.setdefault(x, []).append(renamed)
        return AlphaVectorPolicy(model, {x: np.stack(v) for x, v in vectors.items()},
                                 {x: np.array(a, dtype=np.int64) for x, a in actions.items()})


@dataclass(frozen=True, eq=False)
class Expansion:
    """A policy without canonical forms (:meth:`AlphaVectorPolicy.expansion`)."""

    policy: AlphaVectorPolicy
    complete: bool
    """Whether it guarantees the canonical policy's value everywhere (every vector in every
    frame); otherwise it acts as the canonical policy only at the beliefs it was made for,
    those the policy reaches from b0 with probability times discount at least the weight."""
    beliefs: int = 0
    """The beliefs the policy was followed to (0 where every frame was taken)."""
    exhausted: bool = False
    """Whether those were all such beliefs (else the time or the vector limit ran out)."""
    seconds: float = 0.0


def read_policy(path: str | Path, model: PlanningModel) -> AlphaVectorPolicy:
    """Read a policy for `model` (checked against its sizes): SARSOP's ``.policy``, or
    pomdp-solve's ``.alpha`` vectors when the name ends so."""
    if str(path).lower().endswith(".alpha"):
        from ..io.alpha import load_alpha

        return load_alpha(path, model)
    from ..io.policy import load_policy

    return load_policy(path, model)
