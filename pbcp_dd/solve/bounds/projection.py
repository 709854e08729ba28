"""Value vectors carried back through a step, over the block-shaped hidden space.

A step's transitions act on one belief block each; :func:`backproject` applies them along
their axes of the hidden space reshaped to the block shape, so that the expectation of a
vector over the next states never forms the joint transition.  The lower bound's backups,
the initial bounds and the information bound all go through it.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np

from ...model.access import FloatArray, PlanningModel, Step


def along(matrix: object, tensor: FloatArray, axis: int) -> FloatArray:
    """``matrix @ tensor`` along one axis (matrix rows replace that axis)."""
    if tensor.ndim == 2 and axis == 1:  # one block (flat models): no axis moves
        return np.asarray(matrix @ tensor.T).T
    moved = np.moveaxis(tensor, axis, 0)
    flat = moved.reshape(moved.shape[0], -1)
    product = np.asarray(matrix @ flat)  # type: ignore[operator]
    return np.moveaxis(product.reshape((product.shape[0], *moved.shape[1:])), 0, axis)


def _expand(vector: FloatArray, axis: int, ndim: int) -> FloatArray:
    shape = [1] * ndim
    shape[axis] = -1
    return vector.reshape(shape)


def backproject(model: PlanningModel, step: Step, successor_index: int, value: FloatArray,
                columns: Sequence[int] | None) -> FloatArray:
    """``g(y) = Σ_{y'} P(x', y' | x, y, a) P(o | x', y', a) value(y')`` for the successor x'
    of `step` and the observation made of the factor columns `columns` (None: summed over
    every observation, which is 1).  `value` is a vector over y or a matrix of such rows."""
    successor = step.successors[successor_index]
    shape = model.block_shape
    batch = value.ndim == 2
    f = value.reshape((-1, *shape))
    ndim = len(shape) + 1
    scale = successor.weight
    if columns is not None:
        for factor, k in zip(successor.observation, columns, strict=True):
            if factor.block is None:
                scale *= float(factor.likelihood[0, k])
            else:
                f = f * _expand(factor.likelihood[:, k], factor.block + 1, ndim)
    for b, transition in enumerate(step.transitions):
        if transition is not None:
            f = along(transition, f, b + 1)
    for b, weights in successor.state_weights:
        f = f * _expand(weights, b + 1, ndim)
    result: FloatArray = np.asarray(f, dtype=np.float64)
    result = result.reshape(len(result), -1) * scale
    return result if batch else result[0]


def plain_successor(step: Step) -> int | None:
    """The next observed value of a step that changes nothing hidden and has one outcome
    for the observed part (a move, a question), else None: its expectations are lookups."""
    if len(step.successors) != 1:
        return None
    successor = step.successors[0]
    if successor.weight != 1.0 or successor.state_weights or any(t is not None for t in step.transitions):
        return None
    return successor.x


def observed_reachable(model: PlanningModel, starts: Sequence[int], limit: int = 1 << 20) -> tuple[list[int], bool]:
    """The observed values reachable from `starts`, breadth first (the nearest first), at
    most `limit` of them; and whether that is all of them."""
    seen = dict.fromkeys(starts)
    queue = deque(starts)
    while queue:
        x = queue.popleft()
        for klass in model.action_classes:
            for successor in model.step(klass.representative, x).successors:
                if successor.x not in seen:
                    if len(seen) >= limit:
                        return list(seen), False
                    seen[successor.x] = None
                    queue.append(successor.x)
    return list(seen), True
