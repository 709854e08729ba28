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
from .bounds import Rows


@dataclass(frozen=True, eq=False)
class AlphaVectorPolicy:
    """Alpha vectors per observed value (hidden index in the model's block order)."""

    model: PlanningModel
    vectors: Mapping[int, FloatArray | Rows]
    """x -> the vectors, an array of shape (vectors, n_hidden) or :class:`Rows` (chunks, for
    large hidden spaces)."""
    actions: Mapping[int, IntArray]
    """x -> the action of each vector."""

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

    def _best(self, belief: Belief) -> tuple[float, int]:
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
        _, k = self._best(belief)
        return int(self.actions[belief.x][k])

    def action_name(self, belief: Belief) -> str:
        return self.model.actions[self.action(belief)]

    def value(self, belief: Belief) -> float:
        """The value the policy guarantees at `belief` (its best vector's)."""
        return self._best(belief)[0]

    @property
    def size(self) -> int:
        """The number of alpha vectors."""
        return sum(len(a) for a in self.actions.values())

    def write(self, path: str | Path, *, model_name: str = "") -> None:
        """Write the policy as a SARSOP ``.policy`` file."""
        from ..io.policy import save_policy

        save_policy(self, path, model_name=model_name)


def read_policy(path: str | Path, model: PlanningModel) -> AlphaVectorPolicy:
    """Read a SARSOP ``.policy`` file for `model` (checked against its sizes)."""
    from ..io.policy import load_policy

    return load_policy(path, model)
