"""Which laws of a program explain a missing or an extra stable model.

When D0 (or D1, or D_init ∪ D0) has no stable model, or a state, action and pf assignment
have no successor, "check the static laws" is little help in a long description.  Every
rule written in an input file (a law of a .pbcp file with the rules its translation gives,
a rule of an .lpmln file, both halves of a rewritten soft rule) gets a guard atom in its
body; the guards are free choices.  The laws of a location (:class:`Explainer.laws`) are
assumed true together, and clingo's unsatisfiable core names a set of locations whose rules
cannot all hold, *whatever the other rules do* (each of them may be switched off).  The
core is then shrunk one location at a time until no location can be dropped, so every
location listed is needed for the contradiction, and within each location to the rules
that are needed (a constant's declaration gives several: which of them fails tells what is
missing).

When there are models, the guards say which laws give an atom its value: the rules whose
head holds the atom and whose body is true in the model (:meth:`Explainer.supports`).
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from collections.abc import Iterable, Sequence
from pathlib import Path

import clingo
from clingo import ast
from clingo.symbol import Symbol

from ..errors import PbcpWarning, SourceLocation
from ..lang.constants import CONSTANT_PREFIXES
from ..lang.program import LpmlnProgram
from .grounder import Grounding
from .program import Atom, GroundRule, GroundWeightRule
from .signature import Signature, classify

GUARD_PREDICATE = "__pbcp_law_on"
RULE_PREDICATE = "__pbcp_rule_on"
OFF_PREDICATE = "__pbcp_rule_off"
_TIME_BUDGET = 20.0
_SOLVE_BUDGET = 200


class Explainer:
    """A program grounded with a guard on each of its rules written in an input file.

    `statements` are the guarded statements of the input (without their guard), `law_of`
    the index of each one's location in `laws`.  Contexts are solver literals (see
    :meth:`literal`) that hold in every question asked.
    """

    def __init__(self, program: LpmlnProgram, horizon: int, *, with_init: bool = False) -> None:
        guarded, self.statements, self.law_of, self.laws = _guarded(program)
        self.source = program
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PbcpWarning)  # already shown by the real grounding
            self.grounding = Grounding(guarded, horizon, with_init=with_init)
            self.signature: Signature = classify(self.grounding.program, program)
        self.control = self.grounding.control
        self.program = self.grounding.program
        self.guard: dict[int, int] = {}
        """Statement index -> the solver literal of the guard in its body."""
        self._off: dict[int, int] = {}
        for index in range(len(self.statements)):
            guard = self.literal(clingo.Function(RULE_PREDICATE, [clingo.Number(index)]))
            off = self.literal(clingo.Function(OFF_PREDICATE, [clingo.Number(index)]))
            if guard is not None and off is not None:
                self.guard[index], self._off[index] = guard, off
        self._law: dict[int, int] = {}
        for index in range(len(self.laws)):
            literal = self.literal(clingo.Function(GUARD_PREDICATE, [clingo.Number(index)]))
            if literal is not None:
                self._law[index] = literal
        self.law_of_literal = {literal: index for index, literal in self._law.items()}
        self.statement_of_guard = {literal: index for index, literal in self.guard.items()}
        self.statements_of: dict[int, list[int]] = {}
        for index in sorted(self.guard):
            self.statements_of.setdefault(self.law_of[index], []).append(index)
        self._heads: dict[Atom, list[GroundRule | GroundWeightRule]] | None = None
        self._deadline = time.monotonic() + _TIME_BUDGET
        self._solves = 0
        self.control.configuration.solve.models = 1  # type: ignore[union-attr]

    # --- questions ----------------------------------------------------------------------

    def literal(self, symbol: Symbol) -> int | None:
        """The solver literal of an atom, None if the grounding has no such atom."""
        atom = self.control.symbolic_atoms[symbol]
        return atom.literal if atom is not None else None

    def out_of_budget(self) -> bool:
        return time.monotonic() > self._deadline or self._solves >= _SOLVE_BUDGET

    def _assumptions(self, context: Sequence[int], laws: Iterable[int], free: Iterable[int]) -> list[int]:
        """The context, the laws on, and every statement of a law that is on also on except
        the `free` ones (which may be on or off)."""
        loose = set(free)
        return [*context, *(self._law[k] for k in laws if k in self._law),
                *(-literal for j, literal in self._off.items() if j not in loose)]

    def _core(self, context: Sequence[int], laws: Iterable[int], free: Iterable[int] = ()) -> set[int] | None:
        """The laws of an unsatisfiable core (None: satisfiable with those laws on)."""
        self._solves += 1
        found: list[int] = []
        result = self.control.solve(assumptions=self._assumptions(context, laws, free), on_core=found.extend)
        if result.satisfiable:
            return None
        return {self.law_of_literal[lit] for lit in found if lit in self.law_of_literal}

    def minimal_core(self, context: Sequence[int] = ()) -> tuple[list[int], list[int]] | None:
        """Laws (indices into `laws`) that have no stable model together under the context,
        whatever the other laws say, each of them needed; and the statements of those laws
        that are needed.  None if the program has a model under the context after all."""
        found = self._core(context, sorted(self._law))
        if found is None:
            return None
        core = sorted(found)
        position = 0
        while position < len(core) and not self.out_of_budget():
            trial = core[:position] + core[position + 1:]
            smaller = self._core(context, trial)
            if smaller is None:
                position += 1
            else:
                core = [law for law in trial if law in smaller] or trial
                position = min(position, len(core))
        free: list[int] = []
        for law in core:
            statements = self.statements_of.get(law, [])
            if len(statements) < 2:
                continue
            for statement in statements:
                if self.out_of_budget():
                    break
                if self._core(context, core, [*free, statement]) is not None:
                    free.append(statement)
        needed = [s for law in core for s in self.statements_of.get(law, []) if s not in free]
        return core, needed

    def model(self, context: Sequence[int], laws: Iterable[int] | None = None,
              free: Iterable[int] = ()) -> set[Atom] | None:
        """The true atoms of a stable model under the context with the given laws on (all by
        default; the others may be on or off, each as a whole) and their statements on except
        the `free` ones; None if there is none."""
        on = sorted(self._law) if laws is None else list(laws)
        true: set[Atom] = set()

        def keep(model: clingo.Model) -> None:
            true.update(a for a in range(1, self.program.atom_count + 1) if model.is_true(a))

        self._solves += 1
        result = self.control.solve(assumptions=self._assumptions(context, on, free), on_model=keep)
        return true if result.satisfiable else None

    # --- rules and models ---------------------------------------------------------------

    def _guard_in(self, body: Iterable[int]) -> int | None:
        for literal in body:
            statement = self.statement_of_guard.get(literal)
            if statement is not None:
                return statement
        return None

    def derivable(self, atom: Atom, true: set[Atom]) -> bool:
        """Whether some rule (switched on or not) could give `atom` in a model: its head holds
        the atom and its body, its guard aside, is true."""
        for rule in self._rules_by_head().get(atom, ()):
            if isinstance(rule, GroundRule):
                if all((lit in true) if lit > 0 else (-lit not in true)
                       for lit in rule.body if lit not in self.statement_of_guard):
                    return True
            elif _holds(rule, true | set(self.statement_of_guard)):
                return True
        return False

    def violated(self, statement: int, true: set[Atom]) -> list[GroundRule]:
        """The ground constraints of a statement whose body (its guard aside) holds in a model."""
        guard = self.guard.get(statement)
        result = []
        for rule in self.program.rules:
            if rule.head or guard not in rule.body:
                continue
            if all((lit in true) if lit > 0 else (-lit not in true) for lit in rule.body if lit != guard):
                result.append(rule)
        return result

    def head_atoms(self) -> set[Atom]:
        """The atoms some ground rule can derive."""
        return set(self._rules_by_head())

    def _rules_by_head(self) -> dict[Atom, list[GroundRule | GroundWeightRule]]:
        if self._heads is None:
            heads: dict[Atom, list[GroundRule | GroundWeightRule]] = {}
            for rule in self.program.all_rules():
                for head in rule.head:
                    heads.setdefault(head, []).append(rule)
            self._heads = heads
        return self._heads

    def expanded(self, body: Sequence[int], true: set[Atom]) -> list[int]:
        """A rule body with each of clingo's auxiliary atoms true in the model replaced by the
        body of a rule that makes it true (guards left out)."""
        heads = self._rules_by_head()
        result: list[int] = []
        pending = list(reversed(body))
        seen: set[Atom] = set()
        while pending:
            literal = pending.pop()
            if literal in self.statement_of_guard:
                continue
            if literal > 0 and literal not in self.program.symbols and literal in true and literal not in seen:
                seen.add(literal)
                rule = next((r for r in heads.get(literal, ()) if isinstance(r, GroundRule) and _holds(r, true)), None)
                if rule is not None:
                    pending.extend(reversed(rule.body))
                    continue
            result.append(literal)
        return result

    def supporting_rules(self, atom: Atom, true: set[Atom]) -> list[tuple[int, tuple[Atom, ...], bool]]:
        """The statements whose rules give `atom` its truth in a model (their head holds the
        atom and their body is true, through clingo's auxiliary atoms, which have no
        symbol), each with the atoms of the body of its rule and whether it is a choice."""
        heads = self._rules_by_head()
        found: list[tuple[int, tuple[Atom, ...], bool]] = []
        seen: set[Atom] = set()
        pending = [atom]
        while pending:
            current = pending.pop()
            if current in seen:
                continue
            seen.add(current)
            for rule in heads.get(current, ()):
                literals = list(rule.body) if isinstance(rule, GroundRule) else [lit for lit, _ in rule.body]
                if not _holds(rule, true):
                    continue
                statement = self._guard_in(literals)
                if statement is not None:
                    found.append((statement, tuple(abs(lit) for lit in literals if lit != self.guard[statement]),
                                  rule.choice))
                    continue
                pending.extend(lit for lit in literals if lit > 0 and lit in true and lit not in self.program.symbols)
        return found

    def supports(self, atom: Atom, true: set[Atom], *, choices: bool = True) -> set[int]:
        """The statements whose rules give `atom` its truth in a model (without choice rules,
        which only allow it, if not `choices`)."""
        return {statement for statement, _, choice in self.supporting_rules(atom, true) if choices or not choice}

    def locations(self, statements: Iterable[int]) -> list[SourceLocation]:
        """The locations of statements, sorted, each once."""
        return sorted({self.laws[self.law_of[s]] for s in statements})


def _holds(rule: GroundRule | GroundWeightRule, true: set[Atom]) -> bool:
    if isinstance(rule, GroundRule):
        return all((lit in true) if lit > 0 else (-lit not in true) for lit in rule.body)
    total = sum(weight for lit, weight in rule.body if ((lit in true) if lit > 0 else (-lit not in true)))
    return total >= rule.lower_bound


def conflicting_laws(
    program: LpmlnProgram, horizon: int, *, with_init: bool = False
) -> tuple[SourceLocation, ...] | None:
    """A minimal set of source locations whose rules have no stable model together, or None
    when the program has a stable model after all."""
    explainer = Explainer(program, horizon, with_init=with_init)
    found = explainer.minimal_core()
    if found is None:
        return None
    return tuple(sorted(explainer.laws[law] for law in found[0]))


def source_text(location: SourceLocation, cache: dict[str, list[str]] | None = None) -> str:
    """The text of a law from its location to the end of its first line."""
    cache = {} if cache is None else cache
    lines = cache.get(location.path)
    if lines is None:
        try:
            lines = Path(location.path).read_text(encoding="utf-8", errors="replace").splitlines()
        except OSError:
            lines = []
        cache[location.path] = lines
    return lines[location.line - 1][location.column - 1:].strip() if 0 < location.line <= len(lines) else ""


def source_span(location: SourceLocation) -> str:
    """The text between the beginning and the end of a location (its first line if the end
    is unknown), on one line."""
    try:
        lines = Path(location.path).read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return ""
    if not 0 < location.line <= len(lines):
        return ""
    end_line = location.end_line or location.line
    end_column = location.end_column
    if end_column is None or end_line > len(lines):
        return lines[location.line - 1][location.column - 1:].strip()
    if end_line == location.line:
        text = lines[location.line - 1][location.column - 1:end_column - 1]
    else:
        parts = [lines[location.line - 1][location.column - 1:], *lines[location.line:end_line - 1],
                 lines[end_line - 1][:end_column - 1]]
        text = " ".join(part.strip() for part in parts)
    return " ".join(text.split())


def describe_laws(locations: Sequence[SourceLocation], limit: int = 12) -> list[str]:
    """One note per law: its location and its first source line."""
    notes = []
    cache: dict[str, list[str]] = {}
    for location in locations[:limit]:
        text = source_text(location, cache)
        if len(text) > 100:
            text = text[:97] + "..."
        notes.append(f"{location}: {text}" if text else str(location))
    if len(locations) > limit:
        notes.append(f"... and {len(locations) - limit} more")
    return notes


_CONSTANT_PREFIXES = (*CONSTANT_PREFIXES, "utility")


def _domain_fact(statement: ast.AST) -> bool:
    """A fact that names no constant (``door(left; right).``, ``step(0..m).``): never to blame."""
    head = statement.head
    if statement.body or head.ast_type != ast.ASTType.Literal or head.atom.ast_type != ast.ASTType.SymbolicAtom:
        return False
    symbol = head.atom.symbol
    if symbol.ast_type == ast.ASTType.Pool:
        symbols = list(symbol.arguments)
    else:
        symbols = [symbol]
    return all(s.ast_type == ast.ASTType.Function and not s.name.startswith(_CONSTANT_PREFIXES) for s in symbols)


def _guarded(program: LpmlnProgram) -> tuple[LpmlnProgram, list[ast.AST], list[int], list[SourceLocation]]:
    """The program with a guard atom in the body of every rule written in an input file (one
    per statement, on when its location's law is on and the statement is not switched off),
    the guarded statements, the location index of each, and the locations."""
    locations: list[SourceLocation] = []
    index_of: dict[tuple[str, int, int], int] = {}
    statements: list[ast.AST] = []
    guarded: list[ast.AST] = []
    law_of: list[int] = []
    sources = set(program.sources)
    for statement in program.statements:
        begin = statement.location.begin
        if statement.ast_type != ast.ASTType.Rule or begin.filename not in sources or _domain_fact(statement):
            statements.append(statement)  # directives, rules a front end added and domain facts always hold
            continue
        key = (begin.filename, begin.line, begin.column)
        if key not in index_of:
            end = statement.location.end
            index_of[key] = len(locations)
            same_file = end.filename == begin.filename
            locations.append(SourceLocation(begin.filename, begin.line, begin.column,
                                            end.line if same_file else None, end.column if same_file else None))
        loc = statement.location
        number = len(guarded)
        guard = ast.Literal(loc, ast.Sign.NoSign, ast.SymbolicAtom(ast.Function(
            loc, RULE_PREDICATE, [ast.SymbolicTerm(loc, clingo.Number(number))], False)))
        guarded.append(statement)
        law_of.append(index_of[key])
        statements.append(statement.update(body=[*statement.body, guard]))
    if guarded:
        # a law is on or off as a whole, unless one of its statements is left free
        laws = " ".join(f"__pbcp_law_of({j},{k})." for j, k in enumerate(law_of))
        text = (f"#program base. {laws} {{ {GUARD_PREDICATE}(0..{len(locations) - 1}) }}. "
                f"{{ {OFF_PREDICATE}(0..{len(guarded) - 1}) }}. "
                f"{RULE_PREDICATE}(J) :- __pbcp_law_of(J,K), {GUARD_PREDICATE}(K), not {OFF_PREDICATE}(J).")
        ast.parse_string(text, statements.append)
    return dataclasses.replace(program, statements=tuple(statements)), guarded, law_of, locations
