"""What the memory guard says about a grounding: the memory its estimate needs, the refusal
of one that certainly does not fit, and the rules (with their constants and sorts) that
make a grounding large."""

from __future__ import annotations

import math
import threading

from ...errors import MemoryLimitError
from ...lang.constants import Kind
from ...lang.program import LpmlnProgram
from ...memory import Growth, gib, limit_note
from .fixpoint import SizeEstimate, estimate
from .values import Predicate, number

RULE_BYTES = 250
"""Memory per ground rule (clingo's and the Python ground program), with"""
LITERAL_BYTES = 40
"""memory per ground literal and"""
ATOM_BYTES = 120
"""memory per ground atom: measured on the grounding of `Pos(cell, cell) :: inertialFluent(cell)`
(1 to 30 cells: 340 bytes per rule of two literals)."""

REFUSE_FACTOR = 4.0
"""A grounding is refused in advance when its estimate needs this many times the memory the
limit leaves (the estimate is an upper bound, up to 3.5 times the real size for the dialog
encodings); below that, the limit decides."""

_KINDS = {kind.prefix: kind.description for kind in Kind}
_SORT = "pbcp_sort_"


class GroundSize:
    """The estimate of one grounding, computed when first asked (by the guard's precheck in
    the watchdog's thread, or for the error), and what the guard says with it."""

    def __init__(self, program: LpmlnProgram, horizon: int, *, with_init: bool = False) -> None:
        self.program = program
        self.horizon = horizon
        self.with_init = with_init
        self._estimate: SizeEstimate | None = None
        self._lock = threading.Lock()

    def get(self) -> SizeEstimate:
        with self._lock:
            if self._estimate is None:
                self._estimate = estimate(self.program.statements, self.program.constants, self.horizon,
                                          with_init=self.with_init)
            return self._estimate

    def bytes(self) -> float:
        """The memory the grounding needs, by the estimate (of the parts it can bound)."""
        found = self.get()
        rules = [r for r in found.rules if math.isfinite(r.size)]
        atoms = [a for a in found.atoms.values() if math.isfinite(a)]
        return (RULE_BYTES * sum(r.instances for r in rules) + LITERAL_BYTES * sum(r.size for r in rules)
                + ATOM_BYTES * sum(atoms))

    def refusal(self, stage: str, allowance: int, limit: int) -> MemoryLimitError | None:
        """The error for a grounding that certainly does not fit (None: let the limit decide)."""
        need = self.bytes()
        if need <= REFUSE_FACTOR * allowance:
            return None
        growth = self.growth()
        what = f": {growth.what}" if growth is not None else ""
        notes = list(growth.notes) if growth is not None else []
        rules = sum(r.instances for r in self.get().rules if math.isfinite(r.instances))
        atoms = sum(a for a in self.get().atoms.values() if math.isfinite(a))
        notes.append(f"the estimate: about {number(rules)} ground rules and {number(atoms)} atoms, at about "
                     f"{RULE_BYTES} bytes a rule")
        notes.append(limit_note(limit, need))
        return MemoryLimitError(f"{stage} would need about {gib(need)} of memory, far more than the limit "
                                f"leaves ({gib(allowance)} of {gib(limit)}){what}",
                                growth.location if growth is not None else None, notes)

    def growth(self) -> Growth | None:
        """The rules that grow most, with the constants and sorts that make them large."""
        found = self.get()
        largest = found.largest(3)
        if not largest or largest[0].instances < 1:
            return None
        first = largest[0]
        pbcp = first.location is not None and first.location.path.endswith(".pbcp")
        subject = "an LPMLN rule generated here" if pbcp else "this rule"
        if math.isinf(first.instances):
            what = f"{subject} has unboundedly many ground instances by the estimate"
        else:
            what = f"{subject} has about {number(first.instances)} ground instances"
        if first.size > 2 * first.instances:
            what += f" ({number(first.size)} literals)"
        notes = [f"the rule: `{_shorten(first.text)}`"]
        sorts = []
        for predicate in first.predicates:
            if predicate[0].startswith(_SORT) and predicate[1] == 1:
                sorts.append(f"{predicate[0][len(_SORT):]} ({number(found.atoms.get(predicate, 0))} objects)")
            elif found.atoms.get(predicate, 0) >= 1000:
                notes.append(self._describe(predicate, found))
        for other in largest[1:]:
            if other.instances >= max(1000.0, first.instances / 1000):
                where = f"{other.location}: " if other.location is not None else ""
                notes.append(f"also large: {where}about {number(other.instances)} instances of "
                             f"`{_shorten(other.text, 80)}`")
        if sorts:
            notes.append(f"it ranges over the sorts {', '.join(sorts)}" if len(sorts) > 1 else
                         f"it ranges over the sort {sorts[0]}")
        if math.isinf(first.instances):
            notes.append("the program may have no finite grounding: every rule that derives an atom at a later "
                         "step must bound the step, e.g. `fl_c(V, I+1) :- ..., I < m` or `step(I)` in the body")
        else:
            notes.append("to make it smaller: fewer objects in the sorts it ranges over, fewer arguments or values "
                         "for its constants (the implicit rules of a constant pair its values: values × values "
                         "rules for each instance), or fewer variables in the law")
        return Growth(what, first.location, notes)

    @staticmethod
    def _describe(predicate: Predicate, found: SizeEstimate) -> str:
        name, arity = predicate
        columns = found.columns.get(predicate, [])
        atoms = number(found.atoms.get(predicate, 0.0))
        grown = [i + 1 for i, c in enumerate(columns) if math.isinf(c.size)]
        if grown:
            which = ", ".join(map(str, grown))
            return (f"{name}/{arity} has unboundedly many atoms: its argument{'s' if len(grown) > 1 else ''} "
                    f"{which} grow{'' if len(grown) > 1 else 's'} without a bound")
        for prefix, kind in _KINDS.items():
            if name.startswith(prefix) and arity >= 2 and len(columns) == arity:
                constant = name[len(prefix):]
                arguments = columns[:-2]
                instances = math.prod(c.size for c in arguments)
                shape = " × ".join(number(c.size) for c in arguments)
                steps = columns[-1].size
                per_step = number(found.atoms.get(predicate, 0.0) / max(steps, 1.0))
                return (f"the {kind} {constant} has {number(instances)} instances" +
                        (f" ({shape} argument values)" if len(arguments) > 1 else "") +
                        f" with {number(columns[-2].size)} values each: {per_step} atoms ({name}/{arity}) "
                        f"at each of {number(steps)} time step{'s' if steps != 1 else ''}")
        return f"{name}/{arity} has {atoms} atoms ({found.shape(predicate)} argument values)"


def _shorten(text: str, width: int = 160) -> str:
    return text if len(text) <= width else text[:width - 3] + "..."
