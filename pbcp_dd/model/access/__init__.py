"""The access layer: what solvers, belief updaters and simulators ask of a POMDP.

:func:`planning_model` turns a :class:`~pbcp_dd.model.flat.FlatPomdp` or a
:class:`~pbcp_dd.model.factored.FactoredPomdp` (compiled, or read from a file another tool
wrote) into a :class:`PlanningModel`; consumers never look at tables or parents themselves.

Indices (the axis order is in the names):

``x``
    the *observed* part of the state: a mixed-radix index over the fully observable state
    variables in declaration order, the last varying fastest (SARSOP's ``obsValue``).
    A model without such variables has one observed value, 0.
``y``
    the *hidden* part: a mixed-radix index over the hidden variables in **block order**, so
    that a dense vector over ``y`` reshaped to ``block_shape`` has one axis per belief block.
``o``
    the joint observation: a mixed-radix index over the observation variables.

Belief blocks partition the hidden variables so that the belief stays a product over the
blocks whatever the agent does: the initial belief is a product over them, under every
action each block's next value depends only on the block itself and on observed variables,
and every observation variable and every observed next value depends (under that action)
on at most one block.  :func:`belief_blocks` computes the finest such partition from the
tables, action by action; a model that allows none has one block of all hidden variables.

For an action ``a`` at an observed value ``x``, :meth:`PlanningModel.step` gives a
:class:`Step`: per block a transition matrix (``None`` where nothing changes), the possible
next observed values with their weights, the observation factors per block and the
expected reward R(x, y, a) as a vector over ``y``.  Actions with the same transition and
observation functions (they differ in reward only) form an :class:`ActionClass`: only the
member with the largest expected reward at a belief can be optimal there, so solvers
compute one successor set per class.

The layer is split by concern: the records a step is made of (:mod:`.data`), the planning
model and the choice of source (:mod:`.planning`), one module per source (flat, factored
with belief blocks, factored restricted to the reachable hidden states, behind the
interface of :mod:`.source`), the table arithmetic they share (:mod:`.tables`) and the
detection of interchangeable values (:mod:`.symmetries`).
"""

from .data import (
    HIDDEN_LIMIT,
    ActionClass,
    Block,
    FloatArray,
    InitialState,
    IntArray,
    Matrix,
    ObservationFactor,
    Step,
    Successor,
    iterate_outcomes,
)
from .planning import PlanningModel, planning_model
from .reachable_source import REACHABLE_FROM, REACHABLE_LIMIT
from .symmetries import word_pattern

__all__ = [
    "HIDDEN_LIMIT",
    "REACHABLE_FROM",
    "REACHABLE_LIMIT",
    "ActionClass",
    "Block",
    "FloatArray",
    "InitialState",
    "IntArray",
    "Matrix",
    "ObservationFactor",
    "PlanningModel",
    "Step",
    "Successor",
    "iterate_outcomes",
    "planning_model",
    "word_pattern",
]
