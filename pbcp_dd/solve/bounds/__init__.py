"""Bounds on the optimal value function V*.

* :class:`LowerBound`: alpha vectors over the hidden index, one set per observed value x
  (the MOMDP form).  Each vector is the value of a policy (a fixed action, or an action
  followed by the vectors chosen for its successors), so ``max α·b <= V*(b)``.
* :class:`UpperBound`: per observed value, corner values ``c(y) >= V*(x, y)`` (from the
  fully observable MDP improved by the fast informed bound), the fast informed bound's
  vector per action class, and belief points with upper values.  Between points the bound
  is the sawtooth interpolation (Hauskrecht 2000; HSVI2): by convexity of V*,
  ``V*(b) <= c·b + min_i φ_i (v_i − c·b_i)`` with ``φ_i = min_y b(y)/b_i(y)``.  For product
  beliefs ``φ_i`` is the product over the blocks of the blockwise minima, so a point costs
  the sum of the block sizes, not their product.

Initial bounds come from :func:`initial_bounds`: the blind policies (each action forever)
for the lower bound, value iteration on the fully observable MDP and then the fast
informed bound (Hauskrecht 2000) for the upper one.  Both iterations start on the safe
side (the least and the largest possible discounted reward) and are monotone, so they
may stop at any time and remain boun

One module per concern: :mod:`.projection` (vectors carried back through a step),
:mod:`.lower` (alpha vectors), :mod:`.canonical` (beliefs in the canonical form of the
model's symmetries), :mod:`.upper` (corners, fast informed bound, sawtooth points) and
:mod:`.initial` (the initial bounds).
"""

from .canonical import Canonical
from .initial import (
    SYMBOLIC_FROM,
    SYMBOLIC_SHARE,
    InitialBounds,
    initial_bounds,
    mdp_upper,
    symbolic_start,
)
from .lower import CHUNK_ENTRIES, FLOOR, AlphaSet, LowerBound, Rows, Vector, column_argmax
from .projection import along, backproject, observed_reachable, plain_successor
from .upper import PointSet, UpperBound

__all__ = [
    "CHUNK_ENTRIES",
    "FLOOR",
    "SYMBOLIC_FROM",
    "SYMBOLIC_SHARE",
    "AlphaSet",
    "Canonical",
    "InitialBounds",
    "LowerBound",
    "PointSet",
    "Rows",
    "UpperBound",
    "Vector",
    "along",
    "backproject",
    "column_argmax",
    "initial_bounds",
    "mdp_upper",
    "observed_reachable",
    "plain_successor",
    "symbolic_start",
]
