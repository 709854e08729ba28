"""Parse .pbcp text into the syntax tree (lark, LALR(1), positions on every node).

lark is a maintained parser generator with a grammar file, exact positions and the set
of tokens a parser state accepts, which the error messages list.
"""

from __future__ import annotations

import re
from fractions import Fraction
from functools import cache
from pathlib import Path
from typing import Any

from lark import Lark, Token, Transformer, v_args
from lark.exceptions import (
    UnexpectedCharacters,
    UnexpectedEOF,
    UnexpectedInput,
    UnexpectedToken,
    VisitError,
)

from ...errors import InputError, SourceLocation
from ..hints import (
    UNICODE_OPERATORS,
    character_hint,
    comment_hint,
    decimal_comma_hint,
    did_you_mean,
)
from ..source import read_source
from .syntax import (
    And,
    Arithmetic,
    Call,
    Choice,
    Comparison,
    Condition,
    ConstantGroup,
    ConstantSignature,
    Declaration,
    Distribution,
    Entry,
    Interval,
    KindWord,
    Law,
    Literal,
    Minus,
    Name,
    Not,
    NotApplicable,
    Number,
    ObjectGroup,
    ObjectItem,
    Or,
    Parameter,
    Program,
    Reference,
    SortName,
    Span,
    Truth,
    VariableGroup,
)

GRAMMAR = Path(__file__).with_name("grammar.lark")

_READABLE = {
    "NAME": "a name", "NUMBER": "a number", "DOT": "`.` (the end of the statement)", "$END": "the end of the file",
    "COMPARE": "a comparison (!=, <, <=, >, >=)", "SUM_OP": "+ or -", "PRODUCT_OP": "* or /", "POWER_OP": "**", "EQUALS": "`=`",
    # the words of `exactly one action.` and `at least one action.` (regular expressions)
    "EXACTLY": "`exactly`", "AT": "`at`", "LEAST": "`least`", "ONE": "`one`", "ACTION": "`action`",
    "IF": "`if`", "AFTER": "`after`", "UNLESS": "`unless`", "WHERE": "`where`",
}


_WORDS = {"if", "after", "unless", "where"}
"""Keywords that the lexer reads as names where no keyword can stand (they are shown as keywords)."""


@cache
def _parser() -> Lark:
    return Lark(GRAMMAR.read_text(encoding="utf-8"), parser="lalr", propagate_positions=True,
                maybe_placeholders=False)


def _literal_text(name: str) -> str:
    if name in _READABLE:
        return _READABLE[name]
    for terminal in _parser().terminals:
        if terminal.name == name:
            pattern = terminal.pattern
            if pattern.type == "str":
                return f"`{pattern.value}`"
    return name.lower()


MAX_NESTING = 100
"""Most parentheses (brackets, braces) open at once: the parser and the translator recurse
into nested expressions, and Python's stack ends a few hundred levels down."""


def _check_nesting(text: str, path: str) -> None:
    """A located error where more than :data:`MAX_NESTING` brackets are open at once."""
    depth = 0
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "%":  # a comment: %* ... *%, or to the end of the line
            block = text.startswith("%*", i)
            end = text.find("*%" if block else "\n", i + 2 if block else i)
            i = n if end < 0 else end + (2 if block else 0)
            continue
        if c in "([{":
            depth += 1
            if depth > MAX_NESTING:
                line = text.count("\n", 0, i) + 1
                raise InputError(f"more than {MAX_NESTING} parentheses are open here",
                                 SourceLocation(path, line, i - text.rfind("\n", 0, i)),
                                 notes=["split the formula or the expression: name a part with an sdFluent or a "
                                        "parameter"])
        elif c in ")]}":
            depth = max(0, depth - 1)
        i += 1


def parse_pbcp(text: str, path: str = "<input>") -> Program:
    """Parse a pBC+ action description; raise InputError with the position and what was expected."""
    _check_nesting(text, path)
    try:
        tree = _parser().parse(text)
    except UnexpectedInput as error:
        raise _syntax_error(error, text, path) from None
    try:
        statements = _ToSyntax(path).transform(tree)
    except VisitError as error:
        if isinstance(error.orig_exc, InputError):
            raise error.orig_exc from None
        raise
    return Program(tuple(statements), path, text)


def load_pbcp_file(path: str | Path) -> Program:
    return parse_pbcp(read_source(Path(path)), str(path))


def _syntax_error(error: UnexpectedInput, text: str, path: str) -> InputError:
    line, column = getattr(error, "line", 0) or 0, getattr(error, "column", 0) or 0
    lines = text.splitlines()
    if isinstance(error, UnexpectedCharacters):
        position = error.pos_in_stream if error.pos_in_stream is not None else -1
        character = text[position] if 0 <= position < len(text) else "?"
        if text.startswith("%*", position):
            return InputError("this `%*` block comment is not closed: no `*%` follows",
                              SourceLocation(path, line, column),
                              notes=["close it with `*%`, or write `%` for a comment up to the end of the line"])
        hint = character_hint(character, UNICODE_OPERATORS)
        return InputError(f"unexpected character {character!r}", SourceLocation(path, line, column),
                          notes=[hint or "names are letters, digits, _ and '; comments start with %"])
    accepted = getattr(error, "accepts", None) or getattr(error, "expected", None) or set()
    expected = sorted({_literal_text(name) for name in accepted})
    if isinstance(error, UnexpectedEOF) or (isinstance(error, UnexpectedToken) and error.token.type == "$END"):
        lines = text.splitlines() or [""]
        location = SourceLocation(path, len(lines), len(lines[-1]) + 1)
        return InputError("unexpected end of the file", location,
                          notes=[f"expected {_one_of(expected)}", "every declaration and law ends with `.`"])
    assert isinstance(error, UnexpectedToken)
    token = error.token
    notes = [f"expected {_one_of(expected)}"]
    starts_line = bool(token.line and token.line <= len(lines)
                       and not lines[token.line - 1][: max(0, (token.column or 1) - 1)].strip())
    if "`.` (the end of the statement)" in expected and starts_line:
        notes.append("is a `.` missing at the end of the previous law?")
    if token.type == "NAME" and str(token) in ("and", "or"):
        notes.append("write conjunction as & and disjunction as |")
    if token.type == "NAME" and str(token) == "most" and "`least`" in expected:
        notes.append("at most one action at a time is written `noconcurrency.`")
    elif token.type == "NAME" and str(token) not in ("and", "or") and len(expected) > 1:
        keywords = [e.strip("`") for e in expected if re.fullmatch(r"`[a-z]+`", e)]
        notes += did_you_mean(str(token), keywords, quote="`")
    source_line = lines[token.line - 1] if token.line and token.line <= len(lines) else ""
    missing_head = re.search(r"\b(caused|default|initially|observed)\s+(after|if|unless|where)\s*$",
                             source_line[: max(0, (token.column or 1) - 1)])
    if missing_head:
        law, word = missing_head.groups()
        notes.append(f"`{law}` needs a head before `{word}` (here `{word}` is read as the name of a constant), "
                     f"e.g. `{law} c {word} ...`")
    missing_value = re.search(r"\breward\s+(after|if|unless|where)\s*$", source_line[: max(0, (token.column or 1) - 1)])
    if missing_value:
        word = missing_value.group(1)
        notes.append(f"`reward` needs a value before `{word}` (here `{word}` is read as the value), "
                     f"e.g. `reward 1 {word} ...`")
    before = source_line[: max(0, (token.column or 1) - 1)]
    if str(token) in ("+", "-", "*", "/") and re.search(r"\.\.\s*[\w']+\s*$", before):
        notes.append(f"an interval bound with arithmetic goes in parentheses, e.g. `..(n {token} 1)`")
    for hint in (comment_hint(source_line, token.column or 1), decimal_comma_hint(source_line, token.column or 1)):
        if hint is not None:
            notes.append(hint)
    return InputError(f"unexpected {_describe(token)}", SourceLocation(path, token.line or line, token.column or column), notes)


def _describe(token: Token) -> str:
    if token.type == "NAME" and str(token) not in _WORDS:
        return f"name {str(token)!r}"
    if token.type == "NUMBER":
        return f"number {token}"
    return f"{str(token)!r}"


def _one_of(options: list[str]) -> str:
    if not options:
        return "something else"
    if len(options) == 1:
        return options[0]
    return "one of " + ", ".join(options)


def _fraction(text: str) -> Fraction:
    return Fraction(text)


class _ToSyntax(Transformer):  # type: ignore[type-arg,unused-ignore]
    """Tree -> syntax nodes; every node gets the span of its rule."""

    def __init__(self, path: str) -> None:
        super().__init__()
        self.path = path

    def _span(self, meta: Any) -> Span:
        if getattr(meta, "empty", True):
            return Span(self.path, 0, 0, 0, 0)
        return Span(self.path, meta.line, meta.column, meta.end_line, meta.end_column)

    @staticmethod
    def _values(children: list[Any]) -> list[Any]:
        return [c for c in children if not isinstance(c, Token) or c.type in ("NAME", "NUMBER", "COMPARE", "SUM_OP", "PRODUCT_OP", "POWER_OP", "EQUALS")]

    def start(self, children: list[Any]) -> list[Any]:
        return children

    # --- declarations -----------------------------------------------------------------

    @v_args(meta=True)
    def sorts(self, meta: Any, children: list[Any]) -> Declaration:
        return Declaration("sorts", tuple(c for c in children if isinstance(c, SortName)), self._span(meta))

    @v_args(meta=True)
    def sort_name(self, meta: Any, children: list[Any]) -> SortName:
        return SortName(str(children[0]), self._span(meta))

    @v_args(meta=True)
    def objects(self, meta: Any, children: list[Any]) -> Declaration:
        return Declaration("objects", tuple(c for c in children if isinstance(c, ObjectGroup)), self._span(meta))

    @v_args(meta=True)
    def object_group(self, meta: Any, children: list[Any]) -> ObjectGroup:
        items = tuple(c for c in children if isinstance(c, ObjectItem))
        sort = str([c for c in children if isinstance(c, Token) and c.type == "NAME"][-1])
        return ObjectGroup(items, sort, self._span(meta))

    @v_args(meta=True)
    def object_item(self, meta: Any, children: list[Any]) -> ObjectItem:
        term = children[0]
        condition = next((c for c in children if isinstance(c, Condition)), None)
        return ObjectItem(term, condition, self._span(meta))

    @v_args(meta=True)
    def constants(self, meta: Any, children: list[Any]) -> Declaration:
        return Declaration("constants", tuple(c for c in children if isinstance(c, ConstantGroup)), self._span(meta))

    @v_args(meta=True)
    def constant_group(self, meta: Any, children: list[Any]) -> ConstantGroup:
        signatures = tuple(c for c in children if isinstance(c, ConstantSignature))
        kind = next(c for c in children if isinstance(c, KindWord))
        return ConstantGroup(signatures, kind, self._span(meta))

    @v_args(meta=True)
    def constant_signature(self, meta: Any, children: list[Any]) -> ConstantSignature:
        names = [str(c) for c in children if isinstance(c, Token) and c.type == "NAME"]
        return ConstantSignature(names[0], tuple(names[1:]), self._span(meta))

    @v_args(meta=True)
    def kind(self, meta: Any, children: list[Any]) -> KindWord:
        names = [str(c) for c in children if isinstance(c, Token) and c.type == "NAME"]
        return KindWord(names[0], names[1] if len(names) > 1 else None, self._span(meta))

    @v_args(meta=True)
    def variables(self, meta: Any, children: list[Any]) -> Declaration:
        return Declaration("variables", tuple(c for c in children if isinstance(c, VariableGroup)), self._span(meta))

    @v_args(meta=True)
    def variable_group(self, meta: Any, children: list[Any]) -> VariableGroup:
        names = [str(c) for c in children if isinstance(c, Token) and c.type == "NAME"]
        return VariableGroup(tuple(names[:-1]), names[-1], self._span(meta))

    @v_args(meta=True)
    def parameters(self, meta: Any, children: list[Any]) -> Declaration:
        return Declaration("parameters", tuple(c for c in children if isinstance(c, Parameter)), self._span(meta))

    @v_args(meta=True)
    def parameter(self, meta: Any, children: list[Any]) -> Parameter:
        name = next(c for c in children if isinstance(c, Token) and c.type == "NAME")
        *indices, value = [c for c in children if not isinstance(c, Token)]
        return Parameter(str(name), value, self._span(meta), tuple(indices))

    @v_args(meta=True)
    def remove(self, meta: Any, children: list[Any]) -> Declaration:
        return Declaration("remove", tuple(c for c in children if not isinstance(c, Token)), self._span(meta))

    # --- laws ---------------------------------------------------------------------------

    def _law(self, kind: str, meta: Any, children: list[Any], **fields: Any) -> Law:
        parts: dict[str, Any] = {}
        for child in children:
            if isinstance(child, tuple) and len(child) == 2 and child[0] in ("if", "after", "unless", "where"):
                parts[child[0]] = child[1]
        return Law(kind, if_=parts.get("if"), after=parts.get("after"), unless=parts.get("unless", ()),
                   where=parts.get("where", ()), span=self._span(meta), **fields)

    @v_args(meta=True)
    def caused(self, meta: Any, children: list[Any]) -> Law:
        head = next(c for c in children if isinstance(c, tuple) and c and c[0] == "head")
        return self._law("caused", meta, children, head=head[1])

    @v_args(meta=True)
    def inertial(self, meta: Any, children: list[Any]) -> Law:
        return self._law("inertial", meta, children, constants=tuple(c for c in children if isinstance(c, Name)))

    @v_args(meta=True)
    def exogenous(self, meta: Any, children: list[Any]) -> Law:
        return self._law("exogenous", meta, children, constants=tuple(c for c in children if isinstance(c, Name)))

    @v_args(meta=True)
    def default(self, meta: Any, children: list[Any]) -> Law:
        return self._law("default", meta, children, head=(next(c for c in children if isinstance(c, Literal)),))

    @v_args(meta=True)
    def nonexecutable(self, meta: Any, children: list[Any]) -> Law:
        formula = next(c for c in children if not isinstance(c, (Token, tuple)))
        return self._law("nonexecutable", meta, children, formula=formula)

    @v_args(meta=True)
    def initially(self, meta: Any, children: list[Any]) -> Law:
        return self._law("initially", meta, children, head=(next(c for c in children if isinstance(c, Literal)),))

    @v_args(meta=True)
    def observed(self, meta: Any, children: list[Any]) -> Law:
        return self._law("observed", meta, children, head=(next(c for c in children if isinstance(c, Literal)),))

    @v_args(meta=True)
    def reward(self, meta: Any, children: list[Any]) -> Law:
        value = next(c for c in children if not isinstance(c, (Token, tuple)))
        return self._law("reward", meta, children, value=value)

    @v_args(meta=True)
    def noconcurrency(self, meta: Any, children: list[Any]) -> Law:
        return Law("noconcurrency", span=self._span(meta))

    @v_args(meta=True)
    def exactly_one_action(self, meta: Any, children: list[Any]) -> Law:
        return Law("exactly_one_action", span=self._span(meta))

    @v_args(meta=True)
    def at_least_one_action(self, meta: Any, children: list[Any]) -> Law:
        return Law("at_least_one_action", span=self._span(meta))

    def if_part(self, children: list[Any]) -> tuple[str, Any]:
        return ("if", children[-1])

    def after_part(self, children: list[Any]) -> tuple[str, Any]:
        return ("after", children[-1])

    def unless_part(self, children: list[Any]) -> tuple[str, Any]:
        return ("unless", tuple(c for c in children if not isinstance(c, Token)))

    def where_part(self, children: list[Any]) -> tuple[str, Any]:
        return ("where", tuple(c for c in children if isinstance(c, Condition)))

    def head(self, children: list[Any]) -> tuple[str, Any]:
        return ("head", tuple(children))

    @v_args(meta=True)
    def head_true(self, meta: Any, children: list[Any]) -> Truth:
        return Truth(True, self._span(meta))

    @v_args(meta=True)
    def head_false(self, meta: Any, children: list[Any]) -> Truth:
        return Truth(False, self._span(meta))

    @v_args(meta=True)
    def choice(self, meta: Any, children: list[Any]) -> Choice:
        return Choice(children[0], self._span(meta))

    @v_args(meta=True)
    def distribution_head(self, meta: Any, children: list[Any]) -> Distribution:
        term, entries = children[0], children[-1]
        return Distribution(term, entries, self._span(meta))

    def distribution(self, children: list[Any]) -> tuple[Entry, ...]:
        return tuple(c for c in children if isinstance(c, Entry))

    @v_args(meta=True)
    def entry(self, meta: Any, children: list[Any]) -> Entry:
        values = [c for c in children if not isinstance(c, Token)]
        return Entry(values[0], values[1], tuple(c for c in values[2:] if isinstance(c, Condition)), self._span(meta))

    # --- formulas -------------------------------------------------------------------------

    @v_args(meta=True)
    def disjunction(self, meta: Any, children: list[Any]) -> Any:
        operands = tuple(c for c in children if not isinstance(c, Token))
        return operands[0] if len(operands) == 1 else Or(operands, self._span(meta))

    @v_args(meta=True)
    def conjunction(self, meta: Any, children: list[Any]) -> Any:
        operands = tuple(c for c in children if not isinstance(c, Token))
        return operands[0] if len(operands) == 1 else And(operands, self._span(meta))

    @v_args(meta=True)
    def negation(self, meta: Any, children: list[Any]) -> Not:
        return Not(children[-1], self._span(meta))

    @v_args(meta=True)
    def formula_true(self, meta: Any, children: list[Any]) -> Truth:
        return Truth(True, self._span(meta))

    @v_args(meta=True)
    def formula_false(self, meta: Any, children: list[Any]) -> Truth:
        return Truth(False, self._span(meta))

    @v_args(meta=True)
    def comparison(self, meta: Any, children: list[Any]) -> Comparison:
        left, operator, right = children
        return Comparison(str(operator), left, right, self._span(meta))

    @v_args(meta=True)
    def bare(self, meta: Any, children: list[Any]) -> Literal:
        return Literal(children[0], None, False, self._span(meta))

    @v_args(meta=True)
    def tilde(self, meta: Any, children: list[Any]) -> Literal:
        return Literal(children[-1], None, True, self._span(meta))

    @v_args(meta=True)
    def equality(self, meta: Any, children: list[Any]) -> Literal:
        return Literal(children[0], children[-1], False, self._span(meta))

    @v_args(meta=True)
    def equality_true(self, meta: Any, children: list[Any]) -> Literal:
        return Literal(children[0], Truth(True, self._span(meta)), False, self._span(meta))

    @v_args(meta=True)
    def equality_false(self, meta: Any, children: list[Any]) -> Literal:
        return Literal(children[0], Truth(False, self._span(meta)), False, self._span(meta))

    @v_args(meta=True)
    def condition(self, meta: Any, children: list[Any]) -> Condition:
        left, operator, right = children
        return Condition(str(operator), left, right, self._span(meta))

    # --- terms and expressions ---------------------------------------------------------------

    @v_args(meta=True)
    def compound(self, meta: Any, children: list[Any]) -> Name:
        name = str(children[0])
        arguments = tuple(c for c in children[1:] if not isinstance(c, Token))
        return Name(name, arguments, self._span(meta))

    @v_args(meta=True)
    def number(self, meta: Any, children: list[Any]) -> Number:
        return Number(_fraction(str(children[0])), self._span(meta))

    @v_args(meta=True)
    def negative_number(self, meta: Any, children: list[Any]) -> Number:
        return Number(-_fraction(str(children[-1])), self._span(meta))

    @v_args(meta=True)
    def na(self, meta: Any, children: list[Any]) -> NotApplicable:
        return NotApplicable(self._span(meta))

    @v_args(meta=True)
    def interval(self, meta: Any, children: list[Any]) -> Interval:
        low, high = [c for c in children if not isinstance(c, Token)]
        return Interval(low, high, self._span(meta))

    @v_args(meta=True)
    def arithmetic(self, meta: Any, children: list[Any]) -> Any:
        result = children[0]
        for i in range(1, len(children), 2):
            result = Arithmetic(str(children[i]), result, children[i + 1], self._span(meta))
        return result

    @v_args(meta=True)
    def minus(self, meta: Any, children: list[Any]) -> Minus:
        return Minus(children[-1], self._span(meta))

    @v_args(meta=True)
    def expr_number(self, meta: Any, children: list[Any]) -> Number:
        return Number(_fraction(str(children[0])), self._span(meta))

    @v_args(meta=True)
    def expr_negative(self, meta: Any, children: list[Any]) -> Minus:
        number = next(c for c in children if isinstance(c, Token) and c.type == "NUMBER")
        return Minus(Number(_fraction(str(number)), self._span(meta)), self._span(meta))

    @v_args(meta=True)
    def expr_name(self, meta: Any, children: list[Any]) -> Reference:
        return Reference(str(children[0]), self._span(meta))

    @v_args(meta=True)
    def expr_call(self, meta: Any, children: list[Any]) -> Call:
        return Call(str(children[0]), tuple(c for c in children[1:] if not isinstance(c, Token)), self._span(meta))
