"""The statements of an LPMLN program as clingo parses them: parsing (with located
errors), the checks of what LPMLN input may hold, and where each predicate is derived."""

from __future__ import annotations

import re
from collections.abc import Sequence

from clingo import ast
from clingo.ast import Location, Position

from ...errors import InputError, SourceLocation, UnsupportedError
from ..hints import comment_hint, decimal_comma_hint, decimal_point_hint
from ..program import BASE_PART, INIT_PART, relocated
from .scan import check_ascii

_CLINGO_MESSAGE = re.compile(r"^<string>:(\d+):(\d+)(?:-(?:\d+:)?\d+)?: (\w+): (.*)$", re.S)


def clingo_parse(text: str, path: str) -> list[ast.AST]:
    """clingo's AST of a file (weights blanked out), located in the file."""
    statements: list[ast.AST] = []
    messages: list[str] = []
    check_ascii(text, path)

    def logger(_code: object, message: str) -> None:
        messages.append(message)

    try:
        ast.parse_string(text, statements.append, logger=logger, message_limit=1)
    except RuntimeError:
        raise _clingo_error(messages, path, text) from None
    return [relocated(statement, lambda location: _in_file(location, path)) for statement in statements]


def _in_file(location: ast.Location, path: str) -> ast.Location:
    """The location in the file `path` instead of clingo's `<string>`."""
    return Location(Position(path, location.begin.line, location.begin.column),
                    Position(path, location.end.line, location.end.column))


_TWO_WEIGHTS = re.compile(r"\s*@log\(")
"""A line that still starts with a weight after the first weight was blanked out:
`@log(0.5) @log(0.5) h :- b.`."""


def _clingo_error(messages: Sequence[str], path: str, source: str = "") -> InputError:
    for message in messages:
        match = _CLINGO_MESSAGE.match(message.strip())
        if match and match.group(3) == "error":
            text = match.group(4).strip()
            number = int(match.group(1))
            lines = source.splitlines()
            line = lines[number - 1] if 0 < number <= len(lines) else ""
            # clingo counts bytes; the message counts characters
            column = len(line.encode("utf-8")[:int(match.group(2)) - 1].decode("utf-8", "replace")) + 1
            location = SourceLocation(path, number, column)
            notes = []
            two_weights = _TWO_WEIGHTS.match(line) is not None
            if two_weights:
                notes.append("a rule takes one weight: multiply them into one (@log(0.5) @log(0.5) is @log(0.25))")
            elif text.startswith("syntax error"):
                notes.append("the input is clingo syntax; a rule may be preceded by a weight, "
                             "@log(p) or a number")
            hints = (comment_hint(line, column), decimal_comma_hint(line, column),
                     None if two_weights else decimal_point_hint(line, column))
            notes += [hint for hint in hints if hint]
            return InputError(text, location, notes)
    detail = " ".join(m.strip() for m in messages) or "syntax error"
    return InputError(detail.replace("<string>", path))



def ast_location(location: ast.Location) -> SourceLocation:
    """A clingo location as a SourceLocation."""
    return SourceLocation(
        location.begin.filename, location.begin.line, location.begin.column,
        location.end.line, location.end.column,
    )


def check_statement(statement: ast.AST, location: SourceLocation, parts: set[str]) -> None:
    """Refuse what LPMLN input cannot hold; record the `#program` parts."""
    kind = statement.ast_type
    if kind == ast.ASTType.Minimize:
        raise UnsupportedError(
            "weak constraints and #minimize are not LPMLN rules", location,
            notes=["write a soft constraint instead: `W :- body.` penalizes the models that satisfy body"],
        )
    if kind in (ast.ASTType.TheoryDefinition,) or (
        kind == ast.ASTType.Rule and _mentions_theory(statement)
    ):
        raise UnsupportedError("theory atoms (&...) are not supported", location,
                               notes=["pbcp-dd grounds plain clingo programs with weights"])
    if kind == ast.ASTType.Program:
        if statement.name not in (BASE_PART, INIT_PART) or len(statement.parameters) > 0:
            raise UnsupportedError(
                f"unknown program part `#program {statement.name}"
                + ("(...)" if len(statement.parameters) else "") + ".`",
                location,
                notes=["pbcp-dd grounds `#program base.` (D_m, the default) and "
                       "`#program init.` (D_init: initial static laws and initpf declarations)"],
            )
        parts.add(statement.name)


def initpf_atom(statement: ast.AST) -> str | None:
    """The first `initpf_` atom a rule or `#external` mentions (in its head, body or conditions)."""
    if statement.ast_type not in (ast.ASTType.Rule, ast.ASTType.External):
        return None
    found: list[str] = []

    class Finder(ast.Transformer):
        def visit_SymbolicAtom(self, node: ast.AST) -> ast.AST:
            term = node.symbol
            if term.ast_type == ast.ASTType.UnaryOperation:
                term = term.argument
            name = term.name if term.ast_type == ast.ASTType.Function else (
                term.symbol.name if term.ast_type == ast.ASTType.SymbolicTerm
                and term.symbol.type == term.symbol.type.Function else "")
            if name.startswith(INITPF_PREFIX) and len(name) > len(INITPF_PREFIX) and not found:
                found.append(str(node))
            return node

    Finder()(statement)
    return found[0] if found else None


INITPF_PREFIX = "initpf_"


def initpf_outside_init(rules: Sequence[tuple[SourceLocation, str]], has_init: bool) -> InputError:
    """The error for rules that mention initpf atoms in D0 and D1 (the base part)."""
    location, atom = rules[0]
    notes = [
        "initpf constants exist only in D_init, the program of the initial belief (the paper's translation "
        "puts the initpf declarations and the initial static laws that mention them there); in D0 and D1 "
        "the rule would restrict the states and the transitions instead",
        "move it under `#program init.`" + (
            "" if has_init else " (the rules after a line `#program init.` form D_init, up to a `#program base.`)"),
    ]
    if len(rules) > 1:
        others = ", ".join(str(other) for other, _ in rules[1:6]) + (", ..." if len(rules) > 6 else "")
        notes.append(f"{len(rules) - 1} more rule(s) mention initpf atoms outside D_init: {others}")
    return InputError(f"this rule mentions the initpf atom {atom} outside D_init",
                      location, notes)


def _mentions_theory(rule: ast.AST) -> bool:
    found = False

    class Finder(ast.Transformer):
        def visit_TheoryAtom(self, node: ast.AST) -> ast.AST:
            nonlocal found
            found = True
            return node

    Finder()(rule)
    return found


def index_heads(statement: ast.AST, index: dict[tuple[str, int], SourceLocation]) -> None:
    """Record where a rule first derives each predicate of its head."""
    if statement.ast_type != ast.ASTType.Rule:
        return
    location = ast_location(statement.location)
    for name, arity in _head_signatures(statement.head):
        index.setdefault((name, arity), location)


def _head_signatures(head: ast.AST) -> list[tuple[str, int]]:
    literals: list[ast.AST] = []
    if head.ast_type == ast.ASTType.Literal:
        literals.append(head)
    elif head.ast_type in (ast.ASTType.Disjunction, ast.ASTType.Aggregate):
        literals.extend(element.literal for element in head.elements)
    elif head.ast_type == ast.ASTType.HeadAggregate:
        literals.extend(element.condition.literal for element in head.elements)
    result = []
    for literal in literals:
        atom = literal.atom
        if atom.ast_type != ast.ASTType.SymbolicAtom:
            continue
        term = atom.symbol
        if term.ast_type == ast.ASTType.UnaryOperation:
            term = term.argument
        if term.ast_type == ast.ASTType.Function:
            result.append((term.name, len(term.arguments)))
        elif term.ast_type == ast.ASTType.SymbolicTerm and term.symbol.type == term.symbol.type.Function:
            result.append((term.symbol.name, len(term.symbol.arguments)))
    return result


