"""Reading the laws behind a violation of the paper's assumptions.

:mod:`.violations` knows which statements of the program (clingo's AST, their locations
in the input files) are involved; this module tells what they are: a constraint, the
uniqueness or existence constraint of a constant, a precondition on a fluent (and how to
write it instead, in the words of the input's language), a head whose value no condition
restricts; and reads the `.pbcp` files again for the laws and declarations at a location.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

from clingo import ast

from ..errors import PbcpError, SourceLocation
from ..ground.explain import Explainer, source_span
from ..ground.signature import Constant, Kind
from ..lang.constants import CONSTANT_PREFIXES, SIGNATURE_KINDS
from ..lang.program import LpmlnProgram

_CONSTANT_PREFIXES = CONSTANT_PREFIXES
_USER_VARIABLE = "X_u_"  # how the pBC+ translation names the variables of a law


# ---------------------------------------------------------------------------------------
# Preconditions on fluents
# ---------------------------------------------------------------------------------------


def precondition_note(explainer: Explainer, statement: int) -> str | None:
    """The note for a constraint that forbids an action where a fluent has a value (a
    precondition), or None if the statement is no such constraint."""
    rule = explainer.statements[statement]
    actions: list[str] = []
    time: str | None = None
    fluents = 0
    for sign, name, arguments in _body_atoms(rule):
        kind = kind_of(name)
        if kind is None or name.startswith("rigid_"):
            continue
        step = str(arguments[-1]) if arguments else ""
        if kind == Kind.ACTION:
            if sign != ast.Sign.NoSign:
                return None
            if time is not None and step != time:
                return None
            time = step
            actions.append(name)
        elif kind == Kind.FLUENT:
            fluents += 1
        else:
            return None
    if not actions or not fluents:
        return None
    for _sign, name, arguments in _body_atoms(rule):
        if kind_of(name) == Kind.FLUENT and (not arguments or str(arguments[-1]) != time):
            return None
    location = explainer.laws[explainer.law_of[statement]]
    effects = _effect_laws(explainer, set(actions), statement)
    start = (f"{location} is a precondition on a fluent, but the paper's POMDPs need every action to be "
             "executable in every state (Assumption 2): ")
    if is_pbcp_path(location.path):
        law = _pbcp_law(location)
        if law is not None:
            advice = _pbcp_precondition(law, effects)
            if advice is not None:
                return start + advice
        return (start + "let the action have no effect where the condition holds, and a cost there "
                "(`reward -c after ACTION & CONDITION.`), instead of forbidding it")
    body = _lpmln_body(location, rule)
    assert time is not None
    names = join_and(sorted({a[len(Kind.ACTION.prefix):] for a in actions}))
    condition = ", ".join(_element_text(e) for e in rule.body if kind_of(_element_predicate(e)) == Kind.FLUENT)
    text = (start + f"let {names} have no effect where {condition} holds, and a cost there: replace the "
            f"constraint by `utility(-c, {time}+1, precondition) :- {body}.` (c the cost of trying")
    if effects:
        text += f"), and let the rules that give {names} an effect ({join_and([str(x) for x in effects])}) not apply there"
    else:
        text += f"; no rule gives {names} an effect, so nothing else changes)"
    return text


def _pbcp_precondition(law: object, effects: list[SourceLocation]) -> str | None:
    from ..lang.pbcp.printer import format_condition, format_formula
    from ..lang.pbcp.syntax import And, Law, Literal, Not, Truth

    assert isinstance(law, Law)
    if law.unless:
        return None
    if law.kind == "nonexecutable" and law.formula is not None:
        action, condition = law.formula, law.if_
    elif (law.kind == "caused" and len(law.head) == 1 and isinstance(law.head[0], Truth)
          and not law.head[0].value and law.if_ is None and law.after is not None):
        action, condition = law.after, None
    else:
        return None

    def parts(formula: object) -> list[object]:
        if formula is None:
            return []
        if isinstance(formula, And):
            return [p for operand in formula.operands for p in parts(operand)]
        return [formula]

    after = And(tuple(parts(action) + parts(condition)))  # type: ignore[arg-type]
    where = (" where " + ", ".join(format_condition(c) for c in law.where)) if law.where else ""
    reward = f"`reward -c after {format_formula(after)}{where}.`"
    if condition is None:
        return (f"let the action have no effect where the condition holds, and a cost there: replace the law by "
                f"{reward} (c the cost of trying)")
    action_text = format_formula(action)
    condition_text = format_formula(condition)
    text = (f"let {action_text} have no effect where {condition_text} holds, and a cost there: replace the law by "
            f"{reward} (c the cost of trying")
    if effects and _names(condition) & _pbcp_variables(law.span.path):
        text += (f"), and let the laws that give {action_text} an effect ({join_and([str(x) for x in effects])}) not "
                 f"apply where {condition_text} holds")
    elif effects:
        if isinstance(condition, Literal) and condition.value is None:
            negation = format_formula(Literal(condition.term, None, not condition.tilde))
        else:
            negation = format_formula(Not(condition))
        text += (f"), and add `& {negation}` to the `after` part of the laws that give {action_text} an effect "
                 f"({join_and([str(x) for x in effects])})")
    else:
        text += f"; no law gives {action_text} an effect, so nothing else changes)"
    return text


def _effect_laws(explainer: Explainer, actions: set[str], exclude: int) -> list[SourceLocation]:
    """The laws whose head gives a fluent a value and whose body needs one of the actions."""
    found = []
    for index, statement in enumerate(explainer.statements):
        if index == exclude or is_constraint(statement):
            continue
        if not any(kind_of(name) == Kind.FLUENT for name, _ in _functions(statement.head)):
            continue
        if any(sign == ast.Sign.NoSign and name in actions for sign, name, _ in _body_atoms(statement)):
            found.append(explainer.laws[explainer.law_of[index]])
    return sorted(set(found))


def _element_predicate(element: ast.AST) -> str | None:
    literal = element.literal if element.ast_type == ast.ASTType.ConditionalLiteral else element
    if literal.ast_type != ast.ASTType.Literal or literal.atom.ast_type != ast.ASTType.SymbolicAtom:
        return None
    symbol = literal.atom.symbol
    return str(symbol.name) if symbol.ast_type == ast.ASTType.Function else None


def _element_text(element: ast.AST) -> str:
    """A body element as the user wrote it (as clingo prints it if the file cannot be read)."""
    begin, end = element.location.begin, element.location.end
    if begin.filename == end.filename and begin.line == end.line:
        text = source_span(SourceLocation(begin.filename, begin.line, begin.column, end.line, end.column))
        if text:
            return text
    return str(element)


def _lpmln_body(location: SourceLocation, rule: ast.AST) -> str:
    text = source_span(location)
    if text.startswith(":-") and text.endswith("."):
        return text[2:-1].strip()
    return "; ".join(str(element) for element in rule.body)


# ---------------------------------------------------------------------------------------
# Reading the statements (clingo's AST)
# ---------------------------------------------------------------------------------------


def is_constraint(statement: ast.AST) -> bool:
    head = statement.head
    return (head.ast_type == ast.ASTType.Literal and head.atom.ast_type == ast.ASTType.BooleanConstant
            and not head.atom.value)


def _body_atoms(statement: ast.AST) -> list[tuple[int, str, list[ast.AST]]]:
    """(sign, predicate, arguments) of the symbolic atoms of the body, conditional ones included."""
    result = []
    for element in statement.body:
        literal = element.literal if element.ast_type == ast.ASTType.ConditionalLiteral else element
        if literal.ast_type != ast.ASTType.Literal or literal.atom.ast_type != ast.ASTType.SymbolicAtom:
            continue
        symbol = literal.atom.symbol
        if symbol.ast_type == ast.ASTType.Function:
            result.append((literal.sign, symbol.name, list(symbol.arguments)))
    return result


def _functions(node: ast.AST) -> list[tuple[str, list[ast.AST]]]:
    """Every function term in a subtree (atoms included), with its arguments."""
    found: list[tuple[str, list[ast.AST]]] = []

    class _Visitor(ast.Transformer):
        def visit_Function(self, node: ast.AST) -> ast.AST:
            found.append((node.name, list(node.arguments)))
            return node

    _Visitor()(node)
    return found


def constraint_shape(statement: ast.AST) -> str | None:
    """"existence" (every value of one constant absent), "uniqueness" (two values of one
    constant), or None."""
    atoms = [(sign, name) for sign, name, _ in _body_atoms(statement) if kind_of(name) is not None]
    if not atoms or any(e.ast_type == ast.ASTType.Literal and e.atom.ast_type == ast.ASTType.BodyAggregate
                        for e in statement.body):
        return None
    names = {name for _, name in atoms}
    if len(names) != 1:
        return None
    if all(sign == ast.Sign.Negation for sign, _ in atoms):
        return "existence"
    if len(atoms) == 2 and all(sign == ast.Sign.NoSign for sign, _ in atoms):
        return "uniqueness"
    return None


def existence_predicate(statement: ast.AST) -> str | None:
    names = {name for sign, name, _ in _body_atoms(statement) if kind_of(name) is not None and sign == ast.Sign.Negation}
    return next(iter(names)) if len(names) == 1 else None


def free_head_variable(statement: ast.AST) -> str | None:
    """The variable of a constant's value in the head that no constant atom of the body
    restricts (only sort atoms bind it), as the user wrote it; None if there is none."""
    head = statement.head
    if head.ast_type != ast.ASTType.Literal or head.atom.ast_type != ast.ASTType.SymbolicAtom:
        return None
    symbol = head.atom.symbol
    if symbol.ast_type != ast.ASTType.Function or kind_of(symbol.name) is None or len(symbol.arguments) < 2:
        return None
    value = symbol.arguments[-2]
    if value.ast_type != ast.ASTType.Variable:
        return None
    for sign, name, arguments in _body_atoms(statement):
        if kind_of(name) is not None and sign == ast.Sign.NoSign and any(
                value.name == v for a in arguments for v in _variables(a)):
            return None
    for element in statement.body:  # X = Y with Y restricted also restricts X: give up then
        if (element.ast_type == ast.ASTType.Literal and element.atom.ast_type == ast.ASTType.Comparison
                and "=" in str(element) and "!=" not in str(element) and value.name in _variables(element)):
            return None
    name = str(value.name)
    return name[len(_USER_VARIABLE):] if name.startswith(_USER_VARIABLE) else name


def _variables(node: ast.AST) -> set[str]:
    found: set[str] = set()

    class _Visitor(ast.Transformer):
        def visit_Variable(self, node: ast.AST) -> ast.AST:
            found.add(str(node.name))
            return node

    _Visitor()(node)
    return found


def prefix_of(name: str | None) -> str | None:
    if name is None:
        return None
    return next((p for p in sorted(_CONSTANT_PREFIXES, key=len, reverse=True) if name.startswith(p)), None)


def kind_of(name: str | None) -> Kind | None:
    prefix = prefix_of(name)
    return next((kind for kind in SIGNATURE_KINDS if kind.prefix == prefix), None)


def lpmln_atom(constant: Constant) -> str:
    arguments = "".join(f"{a}, " for a in constant.arguments)
    name = constant.kind.prefix + constant.name
    return f"{name}({arguments}I)" if constant.by_presence else f"{name}({arguments}t, I)"


# ---------------------------------------------------------------------------------------
# pBC+ sources
# ---------------------------------------------------------------------------------------


def is_pbcp(program: LpmlnProgram) -> bool:
    return bool(program.sources) and all(is_pbcp_path(path) for path in program.sources)


def is_pbcp_path(path: str) -> bool:
    return Path(path).suffix.lower() == ".pbcp"


def _parsed(path: str) -> tuple[object, ...] | None:
    """The statements of a .pbcp file, parsed again (only on the way to an error)."""
    from ..lang.pbcp.parser import load_pbcp_file

    try:
        return load_pbcp_file(path).statements
    except (PbcpError, OSError):
        return None


def _pbcp_law(location: SourceLocation) -> object | None:
    from ..lang.pbcp.syntax import Law

    parsed = _parsed(location.path)
    if parsed is None:
        return None
    return next((s for s in parsed if isinstance(s, Law)
                 and (s.span.line, s.span.column) == (location.line, location.column)), None)


def _pbcp_variables(path: str) -> set[str]:
    """The variables declared in a .pbcp file."""
    from ..lang.pbcp.syntax import Declaration, VariableGroup

    parsed = _parsed(path) or ()
    return {name for statement in parsed if isinstance(statement, Declaration) and statement.kind == "variables"
            for group in statement.groups if isinstance(group, VariableGroup) for name in group.names}


def _names(node: object) -> set[str]:
    """The names (constants, objects, variables) in a pBC+ syntax tree."""
    from ..lang.pbcp.syntax import Name

    found: set[str] = set()
    if isinstance(node, Name):
        found.add(node.name)
    if dataclasses.is_dataclass(node) and not isinstance(node, type):
        for item in dataclasses.fields(node):
            value = getattr(node, item.name)
            for child in value if isinstance(value, tuple) else (value,):
                found |= _names(child)
    return found


def pbcp_declaration(location: SourceLocation) -> tuple[str, str | None] | None:
    """The kind (`sdFluent`, ...) and value sort (None: Boolean) of the constant declared at
    a location."""
    from ..lang.pbcp.syntax import ConstantGroup, Declaration

    parsed = _parsed(location.path)
    if parsed is None:
        return None
    for statement in parsed:
        if isinstance(statement, Declaration) and statement.kind == "constants":
            for group in statement.groups:
                if isinstance(group, ConstantGroup) and any(
                        (s.span.line, s.span.column) == (location.line, location.column) for s in group.signatures):
                    return group.kind.name, group.kind.sort
    return None


def join_and(items: Sequence[str]) -> str:
    items = list(items)
    if len(items) <= 2:
        return " and ".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]
