"""The information bound: an upper bound on V(b) through actions that change nothing.

An action whose every outcome leaves the state as it is (a question: it only observes)
moves the belief towards its faces; its value is then bounded through V(b) itself (see
:meth:`InformationBound.bound`), which lets a belief that has not been expanded start from
a bound far below the corners.  The other action classes of such a leaf are bounded by one
step of the MDP bound.  Used by the search (:mod:`.search`) at leaves and in backups.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.access import FloatArray, ObservationFactor, PlanningModel
from .bounds import UpperBound, backproject, plain_successor
from .fibers import Fibers
from .nodes import Node


class InformationBound:
    """The information bound of a run; `fibers` (None where the run uses none) bound the
    residual beliefs of an action that observes one block."""

    def __init__(self, model: PlanningModel, upper: UpperBound, fibers: Fibers | None) -> None:
        self.model = model
        self.upper = upper
        self.fibers = fibers
        self.gamma = model.discount
        self._questions: dict[tuple[int, int], tuple[ObservationFactor, ...] | None] = {}
        self._continuation: dict[tuple[int, int], FloatArray] = {}

    def question(self, klass: int, x: int) -> tuple[ObservationFactor, ...] | None:
        """The observation factors of a class that changes nothing (hidden or observed), else None."""
        key = (klass, x)
        if key not in self._questions:
            step = self.model.step(self.model.action_classes[klass].representative, x)
            self._questions[key] = step.successors[0].observation if plain_successor(step) == x else None
        return self._questions[key]

    def bound(self, node: Node, factors: tuple[ObservationFactor, ...], reward: float) -> float:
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
        if self.fibers is not None and len(observed_blocks) == 1:
            block = observed_blocks[0]
            context = self.fibers.context(node, block)
            if context is not None:
                residual = min(residual, float(node.belief.blocks[block] @ np.array([f.ub for f in context.faces])))
        return (reward + gamma * (1.0 - mass) * residual) / (1.0 - gamma * mass)

    def leaf_bound(self, node: Node) -> None:
        """The information bound of a belief that has not been expanded: questions by
        :meth:`bound`, the other classes by one step of the MDP bound."""
        node.leaf_bounded = True
        model = self.model
        x = node.belief.x
        joint = node.belief.joint()
        best = -math.inf
        for k in range(len(model.action_classes)):
            reward = float(np.max(model.class_rewards(k, x) @ joint))
            factors = self.question(k, x)
            if factors is not None:
                value = self.bound(node, factors, reward)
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
