"""How large a grounding will be, estimated from the program before clingo grounds it.

Every argument position of every predicate gets the set of values it can take (the values
themselves while there are at most :data:`EXPLICIT` of them, else only their number),
computed bottom up over the predicate dependency graph: a variable takes its values from
the intersection of the positions it occupies in positive body atoms (or from `X = term`,
or a comparison with a ground term that filters them); a head argument takes the values of
its term over the variables.  Every ground atom's arguments lie in these sets, so a rule
has at most as many ground instances as the product of its variables' set sizes, and at
most the product of the sizes of its positive body predicates: an upper bound, exact where
the variables are independent (the sorts of a pBC+ translation), larger where a comparison
between two variables (`V1 != V2`, `X < Y`) or a sparse join filters instances out (the
dialog encodings: 1.1 to 3.5 times the real number of ground rules).

:class:`~pbcp_dd.ground.grounder.Grounding` runs it before every grounding (a few
milliseconds for the bundled encodings): a program whose estimate is far beyond the memory
limit is refused before clingo starts (clingo would fill the memory for minutes, then
fail), and when the memory guard stops a grounding, the estimate names the rules that gr

The package reads the rules (:mod:`.rules`, terms in :mod:`.terms`), computes the value
sets (:mod:`.values`) to a fixpoint (:mod:`.fixpoint`) and turns the estimate into what
the memory guard reports (:mod:`.guard`).
"""

from .fixpoint import RuleEstimate, SizeEstimate, estimate
from .guard import ATOM_BYTES, LITERAL_BYTES, REFUSE_FACTOR, RULE_BYTES, GroundSize
from .values import EXPLICIT, NOTHING, UNBOUNDED, Predicate, Value, Values, number

__all__ = [
    "ATOM_BYTES",
    "EXPLICIT",
    "LITERAL_BYTES",
    "NOTHING",
    "REFUSE_FACTOR",
    "RULE_BYTES",
    "UNBOUNDED",
    "GroundSize",
    "Predicate",
    "RuleEstimate",
    "SizeEstimate",
    "Value",
    "Values",
    "estimate",
    "number",
]
