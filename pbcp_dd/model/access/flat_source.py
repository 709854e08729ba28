"""The source of a flat POMDP: the state is one hidden variable, the observation another.

A flat model (enumerated states, or a Cassandra file) has no structure to exploit but its
actions' equal dynamics: one belief block of all states, one observed value, and actions
with the same transition and observation matrices in one class.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...errors import ModelError
from ..factored import Variable
from ..flat import Assignment, FlatPomdp
from ..sparse import IntArray
from .data import ActionClass, Block, InitialState, ObservationFactor, Step, Successor
from .source import Source
from .symmetries import FlatSymmetries, flat_symmetries
from .tables import csr, csr_key, is_identity


def flat_variable(name: str, items: Sequence[Assignment], constants: tuple[str, ...],
                  names: tuple[str, ...]) -> Variable:
    """The flat states (or observations) as one variable; where every item assigns the
    model's constants, the variable carries them, so that a start can be fixed, or a query
    asked, by constant.  A model without constants whose items all name the same ones (a
    `.pomdp` file's `state=tiger-left`) carries those."""
    if not constants and items:
        keys = {tuple(key for key, _ in item) for item in items}
        if len(keys) == 1:
            constants = next(iter(keys))
    if constants:
        rows = []
        for item in items:
            values = dict(item)
            if len(values) != len(constants) or any(c not in values for c in constants):
                break
            rows.append(tuple(values[c] for c in constants))
        else:
            if tuple(constants) == (name,):  # the variable is that constant: its values are the bare ones
                names = tuple(str(row[0]) for row in rows)
            return Variable(name, names, tuple(constants), tuple(rows))
    return Variable(name, names, (name,), tuple((n,) for n in names))


class FlatSource(Source):
    """A flat POMDP: one hidden variable (the state), one observation variable."""

    def __init__(self, model: FlatPomdp) -> None:
        n_s, n_a, n_o = model.sizes
        self.discount = model.discount
        self.actions = model.actions
        self.observed = ()
        names = tuple(model.state_name(s) for s in range(n_s))
        self.hidden = (flat_variable("state", model.states, model.state_constants, names),)
        self.blocks = (Block((0,), (n_s,)),)
        onames = tuple(model.observation_name(o) for o in range(n_o))
        self.observation_variables = (flat_variable("observation", model.observations, model.observation_constants,
                                                    onames),)
        self._trans = [csr(model.trans_a_s_s2, a, n_s, n_s) for a in range(n_a)]
        self._obs = [csr(model.obs_a_s2_o, a, n_s, n_o) for a in range(n_a)]
        self._reward = model.expected_reward_a_s()
        fingerprints: dict[tuple[bytes, ...], list[int]] = {}
        for a in range(n_a):
            key = (*csr_key(self._trans[a]), *csr_key(self._obs[a]))
            fingerprints.setdefault(key, []).append(a)
        self.action_classes = tuple(ActionClass(tuple(m)) for m in fingerprints.values())
        self.initial = (InitialState(0, 1.0, (np.array(model.initial, dtype=np.float64),)),)

        self._symmetries: FlatSymmetries | None = None

    def table_symmetries(self) -> FlatSymmetries:
        """The swaps of states found from the tables, with their action maps (computed once)."""
        if self._symmetries is None:
            self._symmetries = flat_symmetries(self._trans, self._obs, self._reward, self.initial[0].blocks[0])
        return self._symmetries

    def symmetries(self) -> tuple[tuple[tuple[int, ...], ...], ...]:
        return (self.table_symmetries().classes,)

    def action_permutation(self, perms: Sequence[IntArray | None]) -> IntArray:
        return self.table_symmetries().action_permutation(perms[0])

    def reward_bounds(self) -> tuple[float, float]:
        return float(self._reward.min()), float(self._reward.max())

    def step(self, action: int, x: int) -> Step:
        transition = self._trans[action]
        identity = is_identity(transition)
        obs = self._obs[action]
        codes = np.unique(obs.indices).astype(np.int64)
        likelihood = obs[:, codes].toarray() if len(codes) * obs.shape[0] <= 1 << 24 else None
        if likelihood is None:
            raise ModelError("the flat model has too many distinct observations per action for the solver")
        factor = ObservationFactor(0, likelihood, codes, (0,))
        return Step(action, 0, (None if identity else transition,), (Successor(0, 1.0, (), (factor,)),),
                    np.ascontiguousarray(self._reward[action]))
