"""Assembling an LPMLN program from its statements in order: each is checked, a weighted
rule becomes its soft rule's hard rules, and the first rule that derives each predicate is
remembered.  Both front ends assemble their programs so."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from fractions import Fraction

from clingo import ast

from ...errors import InputError, SourceLocation
from ..program import BASE_PART, INIT_PART, LpmlnProgram, SoftRule
from .scan import Weight
from .soft_rules import rewrite_soft_rule
from .statements import ast_location, check_statement, index_heads, initpf_atom, initpf_outside_init
from .weights import evaluate_weight


class Assembly:
    """The statements of one program, added in order (file by file)."""

    def __init__(self, constants: Mapping[str, Fraction]) -> None:
        self.constants = constants  # the numeric constants weights may use
        self.statements: list[ast.AST] = []
        self.soft_rules: list[SoftRule] = []
        self.head_locations: dict[tuple[str, int], SourceLocation] = {}
        self.parts: set[str] = {BASE_PART}
        self.initpf_outside: list[tuple[SourceLocation, str]] = []
        self.part = BASE_PART

    def start_file(self) -> None:
        """Every file starts in the base part, as in clingo."""
        self.part = BASE_PART

    def add(self, statement: ast.AST, weight: Weight | None = None) -> None:
        """A statement, and the weight written before it."""
        location = ast_location(statement.location)
        check_statement(statement, location, self.parts)
        if statement.ast_type == ast.ASTType.Program:
            self.part = statement.name
        elif self.part != INIT_PART and (initpf := initpf_atom(statement)) is not None:
            self.initpf_outside.append((weight.location if weight is not None else location, initpf))
        if weight is None:
            index_heads(statement, self.head_locations)
            self.statements.append(statement)
            return
        if statement.ast_type != ast.ASTType.Rule:
            raise InputError(
                "a weight can only precede a rule", weight.location,
                notes=["directives such as #show, #const or #external take no weight"],
            )
        value, probability = evaluate_weight(weight, self.constants)
        for rewritten in rewrite_soft_rule(statement, value, probability, weight, self.soft_rules):
            index_heads(rewritten, self.head_locations)
            self.statements.append(rewritten)

    def program(self, sources: Sequence[str], constants: Mapping[str, str]) -> LpmlnProgram:
        """The program of the statements added, from the files `sources`."""
        if self.initpf_outside:
            raise initpf_outside_init(self.initpf_outside, INIT_PART in self.parts)
        if sources and not any(s.ast_type == ast.ASTType.Rule for s in self.statements):
            raise InputError(
                "the program has no rule, so there is nothing to compile", SourceLocation(sources[0], 1, 1),
                notes=["an LPMLN program in the prototype's style consists of rules about fl_, act_, obs_, pf_ and "
                       "initpf_ atoms with the time step last, e.g. `fl_Pos(D, I+1) :- fl_Pos(D, I), astep(I).`, "
                       "each ending with `.`; comments start with %"])
        return LpmlnProgram(
            statements=tuple(self.statements),
            soft_rules=tuple(self.soft_rules),
            sources=tuple(sources),
            constants=dict(constants),
            head_locations=self.head_locations,
            parts=frozenset(self.parts),
        )
