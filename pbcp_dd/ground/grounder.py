"""Ground D0, D1 and D_init ∪ D0 with clingo's Python API and read back the ground program.

The ground program is read through `Control.register_observer`, exactly as clingo passes
it to its solver; symbols come from `Control.symbolic_atoms`, so `#show` directives do not
matter.  :class:`Grounding` keeps the clingo control, so that the enumeration methods can
solve the very program the symbolic method compiles.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Sequence

import clingo
from clingo.symbol import Symbol

from ..errors import GroundingError, MemoryLimitError, PbcpWarning, SourceLocation, UnsupportedError
from ..lang.constants import clingo_constant_arguments
from ..lang.hints import undefined_atom_note
from ..lang.program import BASE_PART, INIT_PART, LpmlnProgram
from ..memory import MEMORY_LIMIT_VARIABLE, Guard, guard, memory_limit, resident_bytes
from .program import GroundProgram, GroundRule, GroundWeightRule
from .size import GroundSize
from .termination import suspect_rules

_MESSAGE = re.compile(
    r"^(?P<path>.+?):(?P<line>\d+):(?P<column>\d+)(?:-\d+(?::\d+)?)?: "
    r"(?P<kind>error|warning|info): (?P<text>.*)$",
    re.S,
)


_CHECK_EVERY = 1 << 16
_SUSPECT_GROWTH = 2**29
"""How much a grounding may grow when a rule looks unbounded (see :mod:`.termination`): the
error then comes in seconds, not minutes."""


def _one_line(message: str) -> str:
    """clingo's message as ``file:line:col: text`` on one line."""
    match = _MESSAGE.match(message.strip())
    if match is None:
        return "clingo: " + " ".join(message.split())
    return f"{match.group('path')}:{match.group('line')}:{match.group('column')}: {' '.join(match.group('text').split())}"


_EMBEDDED_NOTE = re.compile(r"\s(?P<where>\S+:\d+:\d+)(?:-\d+(?::\d+)?)?: note: (?P<text>.*)$", re.S)


class _Observer:
    """Collects the ground program clingo produces."""

    def __init__(self) -> None:
        self.rules: list[GroundRule] = []
        self.weight_rules: list[GroundWeightRule] = []
        self.free_externals: set[int] = set()
        self.facts: set[int] = set()
        self.unsupported: list[str] = []
        self.guard: Guard | None = None
        self._count = 0

    def _grew(self) -> None:
        """Every few thousand rules, stop clingo if the process outgrew the memory limit
        (the watchdog of :mod:`pbcp_dd.memory` does it too, between these calls)."""
        self._count += 1
        if self._count % _CHECK_EVERY == 0 and self.guard is not None:
            self.guard.check()

    def rule(self, choice: bool, head: Sequence[int], body: Sequence[int]) -> None:
        self._grew()
        if not choice and len(head) == 1 and not body:
            self.facts.add(head[0])
        self.rules.append(GroundRule(bool(choice), tuple(head), tuple(body)))

    def weight_rule(
        self, choice: bool, head: Sequence[int], lower_bound: int, body: Sequence[tuple[int, int]]
    ) -> None:
        self._grew()
        self.weight_rules.append(
            GroundWeightRule(bool(choice), tuple(head), int(lower_bound), tuple((int(lit), int(w)) for lit, w in body))
        )

    def external(self, atom: int, value: clingo.TruthValue) -> None:
        if value == clingo.TruthValue.Free:
            self.free_externals.add(atom)
        elif value == clingo.TruthValue.True_:
            self.facts.add(atom)
            self.rules.append(GroundRule(False, (atom,), ()))

    def minimize(self, priority: int, literals: Sequence[tuple[int, int]]) -> None:
        if literals:
            self.unsupported.append("a weak constraint or #minimize statement")

    def acyc_edge(self, *args: object) -> None:
        self.unsupported.append("an #edge directive (acyclicity constraints)")

    def theory_atom(self, *args: object) -> None:
        self.unsupported.append("a theory atom")

    def theory_atom_with_guard(self, *args: object) -> None:
        self.unsupported.append("a theory atom")


class Grounding:
    """A program grounded by clingo at one horizon; owns the clingo control."""

    def __init__(
        self,
        program: LpmlnProgram,
        horizon: int,
        *,
        with_init: bool = False,
        extra_arguments: Sequence[str] = (),
    ) -> None:
        self.source = program
        self.horizon = horizon
        self.messages: list[str] = []
        self.undefined: list[str] = []
        arguments = ["-c", f"m={horizon}", *clingo_constant_arguments(program.constants), *extra_arguments]
        self.control = clingo.Control(arguments, logger=self._log, message_limit=100)
        limit = memory_limit()
        suspects = suspect_rules(program.statements)
        for suspect in suspects:
            warnings.warn(PbcpWarning(
                f"{suspect.location}: this rule may have no finite grounding: {suspect.variable} grows in the "
                f"head, and only {suspect.predicate} itself binds it (bound it, e.g. `{suspect.variable} < m`)"),
                stacklevel=2)
        if suspects:
            limit = min(limit, resident_bytes() + _SUSPECT_GROWTH)
        name = "D_init ∪ D0" if with_init and program.has_init else f"D{horizon}"
        stage = f"grounding {name} (m = {horizon})"
        size = GroundSize(program, horizon, with_init=with_init)
        advice = []
        if suspects:
            advice = [*(f"{s.location}: {s.variable} grows without a bound" for s in suspects),
                      "the program may have no finite grounding: every rule that derives an atom at a later "
                      "step must bound the step, e.g. `fl_c(V, I+1) :- ..., I < m` or `step(I)` in the body"]
        observer = _Observer()
        self.control.register_observer(observer)  # type: ignore[arg-type]
        try:
            with guard(stage, limit=limit, growth=size.growth, advice=advice,
                       precheck=lambda allowance: size.refusal(stage, allowance, limit)) as current:
                observer.guard = current
                self._ground(program, with_init)
                if program.at_most_one_action:
                    _add_at_most_one_action(self.control, program, horizon)
                self.program = self._read(program, observer)
        except MemoryLimitError:
            observer.rules, observer.weight_rules = [], []
            del self.control  # clingo's memory goes now, not when the error is dropped
            raise

    def _read(self, program: LpmlnProgram, observer: _Observer) -> GroundProgram:
        if self.undefined:
            raise self._undefined_operation()
        for message in self.messages:
            hint = undefined_atom_note(message, program.head_locations)
            warnings.warn(PbcpWarning(_one_line(message) + hint), stacklevel=3)
        if observer.unsupported:
            raise UnsupportedError(
                f"the ground program contains {observer.unsupported[0]}",
                notes=["LPMLN programs have plain rules, choice rules, aggregates and weights"],
            )
        symbols: dict[int, Symbol] = {}
        for symbolic_atom in self.control.symbolic_atoms:
            literal = symbolic_atom.literal
            if literal > 0:
                symbols[literal] = symbolic_atom.symbol
        atom_count = max(
            [0, *symbols,
             *(abs(lit) for r in observer.rules for lit in (*r.head, *r.body)),
             *(abs(lit) for r in observer.weight_rules for lit in (*r.head, *(b for b, _ in r.body))),
             *observer.free_externals],
        )
        return GroundProgram(
            horizon=self.horizon,
            rules=tuple(observer.rules),
            weight_rules=tuple(observer.weight_rules),
            symbols=symbols,
            atom_count=atom_count,
            free_externals=frozenset(observer.free_externals),
            facts=frozenset(observer.facts),
            messages=tuple(self.messages),
        )

    def _ground(self, program: LpmlnProgram, with_init: bool) -> None:
        parts: list[tuple[str, list[clingo.Symbol]]] = [(BASE_PART, [])]
        if with_init and program.has_init:
            parts.append((INIT_PART, []))
        try:
            with clingo.ast.ProgramBuilder(self.control) as builder:
                for statement in program.statements:
                    builder.add(statement)
            self.control.ground(parts)
        except RuntimeError as error:
            if "bad_alloc" in str(error):
                raise
            raise self._error(str(error)) from None

    def _log(self, code: clingo.MessageCode, message: str) -> None:
        self.messages.append(message.strip())
        if code == clingo.MessageCode.OperationUndefined:
            self.undefined.append(message.strip())

    def _undefined_operation(self) -> GroundingError:
        """clingo drops a rule instance whose arithmetic is undefined; we refuse it, so that
        no reward, probability or law disappears without a word."""
        message = self.undefined[0]
        match = _MESSAGE.match(message)
        location = None
        text = message
        if match:
            location = SourceLocation(match.group("path"), int(match.group("line")), int(match.group("column")))
            text = match.group("text")
        detail = " ".join(text.split())
        return GroundingError(
            f"{detail} (with m = {self.horizon})", location,
            notes=["clingo drops the rule instances whose arithmetic is undefined, such as a division by "
                   "zero; pbcp-dd stops instead, so that nothing disappears silently",
                   "guard the rule so that the operation is defined for every instance"])

    def _error(self, fallback: str) -> GroundingError:
        for message in self.messages:
            match = _MESSAGE.match(message)
            if match and match.group("kind") == "error":
                location = SourceLocation(match.group("path"), int(match.group("line")), int(match.group("column")))
                text = _without_internal_atoms(
                    match.group("text").strip().replace("[#inc_base];", "").replace("[#inc_base]", ""))
                notes = []
                embedded = _EMBEDDED_NOTE.search(text)
                if embedded:  # clingo's "note: 'V' is unsafe" comes inside the message
                    text = text[:embedded.start()].strip()
                    notes.append(f"{embedded.group('where')}: {' '.join(embedded.group('text').split())}")
                notes.append(f"clingo could not ground the program (with m = {self.horizon})")
                if "unsafe variables" in text:
                    notes.append("every variable of a rule must occur in a positive body literal")
                return GroundingError(" ".join(text.split()), location, notes)
        detail = "; ".join(self.messages) or fallback
        return GroundingError(f"clingo could not ground the program: {detail}")


_UNSAT_LITERAL = re.compile(r"(;|:-)\s*not __pbcp_unsat\((?:[^()]|\([^()]*\))*\)")


def _without_internal_atoms(text: str) -> str:
    """clingo's rendering of a rule without the `not __pbcp_unsat(...)` literal that the
    translation of a soft rule adds (the user wrote the rule without it)."""
    def drop(match: re.Match[str]) -> str:
        return ":-" if match.group(1) == ":-" else ""
    return _UNSAT_LITERAL.sub(drop, text).replace(":-.", ".").replace(":-;", ":-")


def _add_at_most_one_action(control: clingo.Control, program: LpmlnProgram, horizon: int) -> None:
    """C(m) of the paper's Section 5: ``:- 2 {a_1; ...; a_n}.`` over the true values of the
    actions at each step 0..m-1 (`act_Name(..., t, I)` and `act_Name(I)`).

    An action without a value argument that is derived and read by no rule stands for doing
    nothing (see :mod:`pbcp_dd.ground.signature`) and is left out, so that it stays unread.
    """
    idle = program.idle_predicates
    by_step: dict[int, list[int]] = {}
    for symbolic_atom in control.symbolic_atoms:
        symbol, literal = symbolic_atom.symbol, symbolic_atom.literal
        if (literal <= 0 or symbol.type != clingo.SymbolType.Function or not symbol.name.startswith("act_")
                or len(symbol.name) <= 4 or not symbol.arguments):
            continue
        arguments = symbol.arguments
        step = arguments[-1]
        if step.type != clingo.SymbolType.Number or not 0 <= step.number < horizon:
            continue
        if len(arguments) == 1:
            if (symbol.name, 1) in idle:
                continue
        elif arguments[-2] != clingo.Function("t"):
            continue
        by_step.setdefault(step.number, []).append(literal)
    with control.backend() as backend:
        for at in sorted(by_step):
            literals = sorted(by_step[at])
            if len(literals) < 2:
                continue
            two = backend.add_atom()
            backend.add_weight_rule([two], 2, [(literal, 1) for literal in literals])
            backend.add_rule([], [two])


def ground(program: LpmlnProgram, horizon: int, *, with_init: bool = False) -> GroundProgram:
    """Ground `program` with `m = horizon` (and its `init` part if `with_init`)."""
    return Grounding(program, horizon, with_init=with_init).program


grounding_memory_limit = memory_limit
_resident_bytes = resident_bytes
__all__ = ["MEMORY_LIMIT_VARIABLE", "grounding_memory_limit"]
