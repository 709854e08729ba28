"""Beliefs and the exact belief updater.

A :class:`Belief` is the observed value ``x`` and one probability vector per belief block
of the model (:mod:`pbcp_dd.model.access`); the belief over the hidden states is their
product.  Because the blocks are chosen so that no action and no observation correlates
them, :func:`successors` is the exact Bayes update, computed block by block: a question
about the item touches the item block only, and the other blocks are shared, not copied.
"""

from __future__ import annotations

import hashlib
import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import ModelError, UsageError
from ..model.access import FloatArray, PlanningModel

_DIGITS = 12
"""Beliefs equal to this many decimals are the same belief point (for the solver's cache)."""


def product(blocks: Sequence[FloatArray]) -> FloatArray:
    """The distribution over the hidden index y of independent blocks (the last varies fastest)."""
    joint = np.ones(1)
    for block in blocks:
        joint = np.multiply.outer(joint, block).reshape(-1)
    return joint


@dataclass(frozen=True, eq=False)
class Belief:
    """A belief: observed value `x`, and the distribution of each belief block."""

    x: int
    blocks: tuple[FloatArray, ...]
    _joint: list[FloatArray] = field(default_factory=list, repr=False, compare=False)
    _key: list[bytes] = field(default_factory=list, repr=False, compare=False)
    cache: dict[str, object] = field(default_factory=dict, repr=False, compare=False)
    """Derived data of consumers (a canonical form, say), computed once."""

    def joint(self) -> FloatArray:
        """The distribution over the hidden index y (the product of the blocks), cached."""
        if len(self.blocks) == 1:
            return self.blocks[0]
        if not self._joint:
            joint = product(self.blocks)
            joint.flags.writeable = False
            self._joint.append(joint)
        return self._joint[0]

    def forget_joint(self) -> None:
        """Drop the cached product (it is recomputed when asked for)."""
        self._joint.clear()

    @property
    def key(self) -> bytes:
        """Identifies the belief up to rounding (equal beliefs reached in another order)."""
        if not self._key:
            digest = hashlib.blake2b(np.int64(self.x).tobytes(), digest_size=20)
            for b in self.blocks:
                digest.update(b"/")
                digest.update(np.round(b, _DIGITS).tobytes())
            self._key.append(digest.digest())
        return self._key[0]

    def marginal(self, model: PlanningModel, variable: str) -> FloatArray:
        """The distribution of one hidden variable."""
        names = [v.name for v in model.hidden]
        if variable not in names:
            raise UsageError(f"{variable!r} is not a hidden state variable",
                             notes=["hidden variables: " + ", ".join(names)])
        index = names.index(variable)
        for b, block in enumerate(model.blocks):
            if index in block.variables:
                axis = block.variables.index(index)
                tensor = self.blocks[b].reshape(block.sizes)
                other = tuple(k for k in range(len(block.sizes)) if k != axis)
                return np.asarray(tensor.sum(axis=other))
        raise AssertionError("unreachable")


@dataclass(frozen=True, eq=False)
class Outcome:
    """One (x', o) after an action, with its probability and the next belief."""

    x: int
    observation: int
    probability: float
    belief: Belief
    successor: int = 0
    """Which of the step's successors (next observed values) this is."""
    columns: tuple[int, ...] = ()
    """The column of each observation factor of that successor."""


def initial_beliefs(model: PlanningModel) -> list[tuple[float, Belief]]:
    """b0, as one belief per observed start value with its probability."""
    return [(s.probability, Belief(s.x, tuple(_frozen(b) for b in s.blocks))) for s in model.initial]


def initial_belief(model: PlanningModel) -> Belief:
    """b0 when the start is observed with certainty (else a UsageError naming the values)."""
    starts = initial_beliefs(model)
    if len(starts) != 1:
        names = ", ".join(f"{model.observed_name(b.x)} ({p:.3g})" for p, b in starts)
        raise UsageError(f"the observed part of the start is not certain: {names}",
                         notes=["pick one with --start, or use initial_beliefs()"])
    return starts[0][1]


def _frozen(vector: FloatArray) -> FloatArray:
    array = np.array(vector, dtype=np.float64)
    array.flags.writeable = False
    return array


def successors(model: PlanningModel, belief: Belief, action: int, *, threshold: float = 0.0) -> list[Outcome]:
    """All outcomes (x', o) of `action` at `belief` with probability above `threshold`,
    in a canonical order (x', then o)."""
    step = model.step(action, belief.x)
    predicted: dict[int, FloatArray] = {}

    def predict(b: int, weights: FloatArray | None) -> tuple[FloatArray, float]:
        current = belief.blocks[b]
        mass = 1.0
        if weights is not None:
            current = current * weights
            mass = float(current.sum())
            if mass <= 0.0:
                return current, 0.0
            current = current / mass
        transition = step.transitions[b]
        if transition is not None:
            current = current @ transition
        return current, mass

    outcomes: list[Outcome] = []
    for index, successor in enumerate(step.successors):
        weighted = dict(successor.state_weights)
        blocks: list[FloatArray] = []
        p_x = successor.weight
        for b in range(len(model.blocks)):
            if b in weighted:
                vector, mass = predict(b, weighted[b])
                p_x *= mass
            else:
                if b not in predicted:
                    predicted[b] = predict(b, None)[0] if step.transitions[b] is not None else belief.blocks[b]
                vector = predicted[b]
            blocks.append(vector)
        if p_x <= threshold:
            continue
        parts = []
        for factor in successor.observation:
            if factor.block is None:
                probs = factor.likelihood[0]
                posteriors = None
            else:
                weighted_rows = blocks[factor.block][:, None] * factor.likelihood
                probs = weighted_rows.sum(axis=0)
                posteriors = weighted_rows
            keep = np.nonzero(probs > 0)[0]
            parts.append((factor, keep, probs, posteriors))
        for combination in itertools.product(*(keep for _, keep, _, _ in parts)):
            p = p_x
            o = 0
            next_blocks = list(blocks)
            for (factor, _, probs, posteriors), k in zip(parts, combination, strict=True):
                p *= float(probs[k])
                o += int(factor.codes[k])
                if posteriors is not None:
                    assert factor.block is not None
                    column = posteriors[:, k] / probs[k]
                    next_blocks[factor.block] = column
            if p <= threshold:
                continue
            frozen = tuple(_frozen(v) if v.flags.writeable else v for v in next_blocks)
            outcomes.append(Outcome(successor.x, o, p, Belief(successor.x, frozen), index, tuple(int(k) for k in combination)))
    outcomes.sort(key=lambda out: (out.x, out.observation))
    return outcomes


def update(model: PlanningModel, belief: Belief, action: int, x: int, observation: int) -> Belief:
    """The belief after `action`, the observed value `x` and the observation (exact Bayes)."""
    step = model.step(action, belief.x)
    digits = model.observation_values(observation)
    strides = _strides(model.observation_sizes)
    for successor in step.successors:
        if successor.x != x:
            continue
        blocks = list(belief.blocks)
        weighted = dict(successor.state_weights)
        for b, transition in enumerate(step.transitions):
            vector = blocks[b]
            if b in weighted:
                vector = vector * weighted[b]
                mass = float(vector.sum())
                if mass <= 0:
                    break
                vector = vector / mass
            if transition is not None:
                vector = vector @ transition
            blocks[b] = vector
        else:
            possible = True
            for factor in successor.observation:
                part = sum(strides[v] * digits[v] for v in factor.variables)
                columns = np.nonzero(factor.codes == part)[0]
                if len(columns) == 0:
                    possible = False
                    break
                k = int(columns[0])
                if factor.block is None:
                    if factor.likelihood[0, k] <= 0:
                        possible = False
                        break
                    continue
                posterior = blocks[factor.block] * factor.likelihood[:, k]
                total = float(posterior.sum())
                if total <= 0:
                    possible = False
                    break
                blocks[factor.block] = posterior / total
            if possible:
                return Belief(x, tuple(_frozen(v) if v.flags.writeable else v for v in blocks))
    raise ModelError(f"the observation {model.observation_name(observation)} with "
                     f"{model.observed_name(x) or 'no observed state'} is impossible after {model.actions[action]} "
                     "at this belief")


def state_value_mask(model: PlanningModel, constant: str, value: str) -> tuple[int, np.ndarray]:
    """Where the state constant `constant` lives and which of its values are `value`: a
    block index and a mask over that block's values, or -1 and a mask over the observed
    index x (names exact; a KeyError when the model has no such constant)."""
    for j, variable in enumerate(model.observed):
        if constant in variable.constants:
            position = variable.constants.index(constant)
            allowed = [i for i, combo in enumerate(variable.assignments) if combo[position] == value]
            digits = np.unravel_index(np.arange(model.n_observed), model.observed_sizes)[j]
            return -1, np.isin(digits, allowed)
    for b, block in enumerate(model.blocks):
        for axis, v in enumerate(block.variables):
            variable = model.hidden[v]
            if constant in variable.constants:
                position = variable.constants.index(constant)
                allowed = [i for i, combo in enumerate(variable.assignments) if combo[position] == value]
                return b, np.isin(np.unravel_index(np.arange(block.size), block.sizes)[axis], allowed)
    raise KeyError(constant)


def _strides(sizes: tuple[int, ...]) -> list[int]:
    strides = [1] * len(sizes)
    for k in range(len(sizes) - 2, -1, -1):
        strides[k] = strides[k + 1] * sizes[k + 1]
    return strides
