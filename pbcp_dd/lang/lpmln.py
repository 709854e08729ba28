"""Front end for LPMLN programs in the style of the prototype (lpmln2asp).

The input is clingo syntax in which a rule may be preceded by a weight:

* ``@log(p) rule``  -- weight ln(p), where p is a constant expression (``0.85``, ``4/30``,
  ``(1-acc)/3`` with ``acc`` a ``#const`` or ``-c`` constant);
* ``W rule``        -- a real weight W written as a number (``2.5``, ``-1``, ``1e-3``);
* ``rule``          -- a hard rule.

An integer directly followed by ``{``, ``#``, a comparison, ``;``, ``,`` or ``)`` is clingo's
lower bound of a choice or aggregate (``1 { a; b } 2.``), not a weight; write ``1.0`` for a
weight on such a rule.

Weights are removed from the text by replacing them with blanks (so that every line and
column stays where it was), the text is parsed with clingo's parser, and each soft rule is
rewritten as described in :mod:`pbcp_dd.lang.program`.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import clingo
from clingo import ast
from clingo.ast import Location, Position
from clingo.symbol import Number

from ..errors import InputError, SourceLocation, UnsupportedError, UsageError
from .hints import LPMLN_OPERATORS, character_hint, comment_hint, decimal_comma_hint
from .program import BASE_PART, INIT_PART, UNSAT_PREDICATE, LpmlnProgram, SoftRule
from .source import read_source

_NUMBER = re.compile(r"[+-]?(?:\d+\.\d+|\d+\.(?![.\d])|\.\d+|\d+)(?:[eE][+-]?\d+)?")
_INTEGER = re.compile(r"[+-]?\d+")
_NUMERIC_CONSTANT = re.compile(r"^\s*[+-]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?(?:\s*/\s*\d+)?\s*$")
_CLINGO_BOUND_FOLLOWERS = ("{", "#", "<", ">", "=", "!", ";", ",", ")", ".", "(")
_CLINGO_MESSAGE = re.compile(r"^<string>:(\d+):(\d+)(?:-(?:\d+:)?\d+)?: (\w+): (.*)$", re.S)


# ---------------------------------------------------------------------------------------
# Public entry points
# ---------------------------------------------------------------------------------------


def load_lpmln(
    paths: Sequence[str | Path],
    constants: Mapping[str, str] | None = None,
    *,
    init: Sequence[str | Path] = (),
    at_most_one_action: bool = False,
) -> LpmlnProgram:
    """Read and parse LPMLN files (together one program), with `-c` style constants.

    `init` files hold D_init, as if they began with `#program init.` (the prototype's
    fourth argument); `at_most_one_action` adds the paper's C(m) to every grounding.
    """
    sources: list[tuple[str, str]] = []
    seen: set[Path] = set()
    for path in paths:
        _read_with_includes(Path(path), sources, seen, including=None)
    init_sources: list[tuple[str, str]] = []
    for path in init:
        if Path(path).resolve() in seen:
            raise UsageError(f"{path} is given both as a program file and as the D_init file",
                             notes=["give the D_init file once, after --init"])
        _read_with_includes(Path(path), init_sources, seen, including=None)
    program = _build([*sources, *init_sources], dict(constants or {}),
                     init_paths=frozenset(path for path, _ in init_sources))
    if at_most_one_action:
        program = dataclasses.replace(program, at_most_one_action=True)
    return program


def parse_lpmln(
    text: str, path: str = "<input>", constants: Mapping[str, str] | None = None
) -> LpmlnProgram:
    """Parse LPMLN program text; `path` names it in messages and anchors `#include`."""
    sources: list[tuple[str, str]] = [(path, text)]
    seen: set[Path] = set()
    for include, location in _scan(text, path).includes:
        target = Path(include)
        if not target.is_absolute():
            target = Path(path).parent / target
        _read_with_includes(target, sources, seen, location)
    return _build(sources, dict(constants or {}))


def clingo_constant_arguments(constants: Mapping[str, str]) -> list[str]:
    """Return clingo `-c` arguments; numbers that clingo cannot hold become strings.

    clingo terms have no decimals, so ``-c acc=0.7`` is passed as the string ``"0.7"``;
    weights and utility values accept such strings as numbers.
    """
    args: list[str] = []
    for name, value in constants.items():
        text = value.strip()
        if _NUMERIC_CONSTANT.match(text) and not _INTEGER.fullmatch(text):
            text = '"' + text.replace(" ", "") + '"'
        args.extend(["-c", f"{name}={text}"])
    return args


def parse_constant_assignment(text: str) -> tuple[str, str]:
    """Split a command-line `NAME=VALUE` into its parts, checking the name."""
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or not re.fullmatch(r"_*[a-z][A-Za-z0-9_']*", name) or not value.strip():
        raise UsageError(
            f"cannot read constant definition {text!r}",
            notes=["write -c NAME=VALUE with NAME a clingo constant name, e.g. -c n_items=3"],
        )
    if name == "m":
        raise UsageError(
            "the constant m is the maximum time step and is set by pbcp-dd itself",
            notes=["m is 0 when D0 is grounded and 1 for D1; remove -c m=..."],
        )
    term = clingo_constant_arguments({name: value})[1].split("=", 1)[1]
    try:
        clingo.parse_term(term, logger=lambda code, message: None)
    except (RuntimeError, ValueError):
        raise UsageError(
            f"cannot read the value of -c {name}={value.strip()}",
            notes=["write a number (3, 0.85, 1/3), a name (a), a string (\"x\") or a term such as f(1,2)"],
        ) from None
    return name, value.strip()


# ---------------------------------------------------------------------------------------
# Reading files and #include
# ---------------------------------------------------------------------------------------


def _read_with_includes(
    path: Path,
    sources: list[tuple[str, str]],
    seen: set[Path],
    including: SourceLocation | None,
) -> None:
    resolved = path.resolve()
    text = read_source(path, including)
    if resolved in seen:
        return
    seen.add(resolved)
    name = str(path)
    sources.append((name, text))
    for include, location in _scan(text, name).includes:
        target = Path(include)
        if not target.is_absolute():
            target = path.parent / target
        _read_with_includes(target, sources, seen, location)


# ---------------------------------------------------------------------------------------
# Scanning: statement boundaries, weight prefixes, #include
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Weight:
    text: str
    expression: str | None  # the argument of @log(...), or None for a plain number
    location: SourceLocation
    rule_line: int
    rule_column: int


@dataclass(frozen=True)
class _Scan:
    text: str  # input with weights and includes blanked out
    weights: tuple[_Weight, ...]
    includes: tuple[tuple[str, SourceLocation], ...]


class _Positions:
    """Offsets to clingo-style (line, byte column) positions."""

    def __init__(self, text: str, path: str) -> None:
        self.text = text
        self.path = path
        self.line_starts = [0] + [i + 1 for i, c in enumerate(text) if c == "\n"]

    def at(self, offset: int) -> tuple[int, int]:
        lo, hi = 0, len(self.line_starts) - 1
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if self.line_starts[mid] <= offset:
                lo = mid
            else:
                hi = mid - 1
        start = self.line_starts[lo]
        return lo + 1, len(self.text[start:offset].encode("utf-8")) + 1

    def location(self, offset: int) -> SourceLocation:
        line, column = self.at(offset)
        return SourceLocation(self.path, line, column)


def _scan(text: str, path: str) -> _Scan:
    positions = _Positions(text, path)
    out = list(text)
    weights: list[_Weight] = []
    includes: list[tuple[str, SourceLocation]] = []
    n = len(text)
    i = 0

    def blank(start: int, end: int) -> None:
        for k in range(start, end):
            if out[k] != "\n":
                out[k] = " "

    while True:
        i = _skip_layout(text, i, positions)
        if i >= n:
            break
        start = i
        if text.startswith("#script", i):
            end = text.find("#end", i)
            if end < 0:
                raise InputError("#script without #end", positions.location(i),
                                 notes=["end the script with #end."])
            i = end + len("#end")
            i = _skip_layout(text, i, positions)
            if i < n and text[i] == ".":
                i += 1
            continue
        if text.startswith("#include", i):
            i = _statement_end(text, i, positions)
            statement = text[start:i]
            match = re.fullmatch(r'#include\s*"((?:[^"\\]|\\.)*)"\s*\.', statement, re.S)
            if match is None:
                raise UnsupportedError(
                    "only `#include \"file\".` is supported", positions.location(start),
                    notes=["library includes such as #include <incmode>. are not part of LPMLN input"],
                )
            includes.append((match.group(1), positions.location(start)))
            blank(start, i)
            continue
        weight, rule_start = _weight_prefix(text, i, positions)
        if weight is not None:
            if rule_start >= n or text[rule_start] == ".":
                raise InputError(
                    "a weight must be followed by a rule", weight.location,
                    notes=["write `@log(0.85) head :- body.` or `2.5 head :- body.`"],
                )
            weights.append(weight)
            blank(start, rule_start)
            i = rule_start
        i = _statement_end(text, i, positions)
    return _Scan("".join(out), tuple(weights), tuple(includes))


def _skip_layout(text: str, i: int, positions: _Positions) -> int:
    """Skip white space and comments."""
    n = len(text)
    while i < n:
        c = text[i]
        if c.isspace():
            i += 1
        elif text.startswith("%*", i):
            end = text.find("*%", i + 2)
            if end < 0:
                raise InputError("unterminated block comment %* ... *%", positions.location(i),
                                 notes=["close the comment with *%"])
            i = end + 2
        elif c == "%":
            end = text.find("\n", i)
            i = n if end < 0 else end + 1
        else:
            break
    return i


def _statement_end(text: str, i: int, positions: _Positions) -> int:
    """Return the offset just after the `.` that ends the statement starting at `i`."""
    n = len(text)
    while i < n:
        c = text[i]
        if c == '"':
            i += 1
            while i < n and text[i] != '"':
                i += 2 if text[i] == "\\" else 1
            i += 1
        elif text.startswith("%*", i) or c == "%":
            i = _skip_layout(text, i, positions)
        elif c == ".":
            if text.startswith("..", i):
                i += 2
            elif i > 0 and text[i - 1].isdigit() and i + 1 < n and text[i + 1].isdigit():
                i += 1
            else:
                return i + 1
        else:
            i += 1
    return n


def _weight_prefix(text: str, i: int, positions: _Positions) -> tuple[_Weight | None, int]:
    """Recognize a weight at a statement start; return it and where the rule starts."""
    n = len(text)
    if text.startswith("@log", i) and not (i + 4 < n and (text[i + 4].isalnum() or text[i + 4] == "_")):
        j = i + 4
        while j < n and text[j] in " \t":
            j += 1
        if j >= n or text[j] != "(":
            raise InputError("expected `(` after @log", positions.location(j),
                             notes=["write the weight of a rule as @log(p), e.g. @log(0.85)"])
        depth, k = 0, j
        while k < n:
            if text[k] == "(":
                depth += 1
            elif text[k] == ")":
                depth -= 1
                if depth == 0:
                    break
            elif text[k] in ".\n" and text[k:k + 2] != ".." and not _decimal_point(text, k):
                break
            k += 1
        if k >= n or text[k] != ")":
            raise InputError("unbalanced parentheses in @log(...)", positions.location(i),
                             notes=["a weight reads @log(p) with p a constant expression"])
        rule_start = _skip_layout(text, k + 1, positions)
        line, column = positions.at(rule_start)
        weight = _Weight(text[i:k + 1], text[j + 1:k], positions.location(i), line, column)
        return weight, rule_start
    match = _NUMBER.match(text, i)
    if match is None:
        return None, i
    end = match.end()
    if end < n and (text[end].isalnum() or text[end] in "_'\""):
        return None, i  # part of a term such as 1x (clingo will complain)
    rest = _skip_layout(text, end, positions)
    if rest >= n:
        return None, i
    if _INTEGER.fullmatch(match.group()) and text.startswith(_CLINGO_BOUND_FOLLOWERS, rest):
        return None, i  # clingo's lower bound: 1 { a; b } 2.
    if text.startswith("..", rest) or (text[rest] == "." and _INTEGER.fullmatch(match.group())):
        return None, i
    line, column = positions.at(rest)
    return _Weight(match.group(), None, positions.location(i), line, column), rest


def _decimal_point(text: str, k: int) -> bool:
    return 0 < k < len(text) - 1 and text[k - 1].isdigit() and text[k + 1].isdigit()


# ---------------------------------------------------------------------------------------
# Weight expressions: numbers, constants, + - * / and parentheses, evaluated exactly
# ---------------------------------------------------------------------------------------


class _WeightExpression:
    """Recursive-descent evaluator for the argument of @log(...)."""

    _TOKEN = re.compile(r"\s*(?:(\d+\.\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?|\d+(?:[eE][+-]?\d+)?)|([A-Za-z_][A-Za-z0-9_']*)|(.))")

    def __init__(self, text: str, constants: Mapping[str, Fraction], location: SourceLocation) -> None:
        self.location = location
        self.constants = constants
        self.text = text
        self.tokens: list[tuple[str, str]] = []
        for match in self._TOKEN.finditer(text):
            number, name, other = match.groups()
            if number is not None:
                self.tokens.append(("num", number))
            elif name is not None:
                self.tokens.append(("name", name))
            elif other is not None and not other.isspace():
                self.tokens.append(("op", other))
        self.pos = 0

    def error(self, message: str, *notes: str) -> InputError:
        return InputError(message, self.location, notes=[
            *notes, "a weight is @log(p) with p built from numbers, #const constants, + - * / and parentheses",
        ])

    def peek(self) -> tuple[str, str] | None:
        return self.tokens[self.pos] if self.pos < len(self.tokens) else None

    def take(self) -> tuple[str, str]:
        token = self.peek()
        if token is None:
            raise self.error("unexpected end of the weight expression")
        self.pos += 1
        return token

    def evaluate(self) -> Fraction:
        value = self.sum()
        token = self.peek()
        if token is not None:
            comma = decimal_comma_hint(self.text, self.text.find(",") + 1) if token[1] == "," else None
            raise self.error(f"unexpected {token[1]!r} in the weight expression", *([comma] if comma else []))
        return value

    def sum(self) -> Fraction:
        value = self.product()
        while (token := self.peek()) is not None and token[1] in "+-" and token[0] == "op":
            self.pos += 1
            value = value + self.product() if token[1] == "+" else value - self.product()
        return value

    def product(self) -> Fraction:
        value = self.unary()
        while (token := self.peek()) is not None and token[0] == "op" and token[1] in "*/":
            self.pos += 1
            start = self.pos
            right = self.unary()
            if token[1] == "*":
                value *= right
            else:
                if right == 0:
                    raise self.error("division by zero in the weight expression", *self._zero_notes(start))
                value /= right
        return value

    def _zero_notes(self, start: int) -> list[str]:
        """What the divisor (tokens from `start` on) is, and the constants it was computed from."""
        divisor = " ".join(text for _, text in self.tokens[start:self.pos]).replace("( ", "(").replace(" )", ")")
        names = sorted({text for kind, text in self.tokens[start:self.pos] if kind == "name"})
        notes = [f"the divisor `{divisor}` is 0"]
        if names:
            values = ", ".join(f"{name} = {self.constants[name]}" for name in names)
            notes.append(f"with {values}: change the constants (#const or -c NAME=VALUE)")
        return notes

    def unary(self) -> Fraction:
        token = self.take()
        if token == ("op", "-"):
            return -self.unary()
        if token == ("op", "+"):
            return self.unary()
        if token == ("op", "("):
            value = self.sum()
            if self.take() != ("op", ")"):
                raise self.error("expected `)` in the weight expression")
            return value
        if token[0] == "num":
            return Fraction(token[1])
        if token[0] == "name":
            if token[1] not in self.constants:
                raise InputError(
                    f"unknown constant {token[1]!r} in a weight", self.location,
                    notes=["weights may use constants defined by #const or -c with a numeric value",
                           "variables of the rule cannot appear in its weight"],
                )
            return self.constants[token[1]]
        raise self.error(f"unexpected {token[1]!r} in the weight expression")


def _numeric_constants(
    statements: Sequence[ast.AST], constants: Mapping[str, str]
) -> dict[str, Fraction]:
    values: dict[str, Fraction] = {}
    for statement in statements:
        if statement.ast_type == ast.ASTType.Definition:
            if statement.name == "m":
                raise InputError(
                    "the constant m is the maximum time step and is set by pbcp-dd itself",
                    _location(statement.location),
                    notes=["m is 0 when D0 is grounded and 1 for D1; remove this #const"])
            value = _numeric_term(statement.value)
            if value is not None:
                values[statement.name] = value
    for name, text in constants.items():
        try:
            values[name] = Fraction(text.strip().strip('"').replace(" ", ""))
        except (ValueError, ZeroDivisionError):
            values.pop(name, None)
    return values


def _numeric_term(term: ast.AST) -> Fraction | None:
    if term.ast_type == ast.ASTType.SymbolicTerm:
        symbol = term.symbol
        if symbol.type == symbol.type.Number:
            return Fraction(symbol.number)
        if symbol.type == symbol.type.String:
            try:
                return Fraction(symbol.string.replace(" ", ""))
            except (ValueError, ZeroDivisionError):
                return None
    if term.ast_type == ast.ASTType.UnaryOperation and term.operator_type == ast.UnaryOperator.Minus:
        inner = _numeric_term(term.argument)
        return None if inner is None else -inner
    return None


def _evaluate_weight(weight: _Weight, constants: Mapping[str, Fraction]) -> tuple[float, Fraction | None]:
    try:
        value, probability = _weight_value(weight, constants)
    except (OverflowError, ValueError):
        value = math.inf
    if not math.isfinite(value) or abs(value) > _WEIGHT_LIMIT:
        raise InputError(
            f"the weight {weight.text.strip()} is out of range", weight.location,
            notes=[f"weights must lie within ±{_WEIGHT_LIMIT:g} (a probability within e^-{_WEIGHT_LIMIT:g}..1); "
                   "for a rule that must hold, drop the weight"])
    return value, probability


_WEIGHT_LIMIT = 700.0
"""|w| beyond this makes e^w overflow or underflow a double."""


def _weight_value(weight: _Weight, constants: Mapping[str, Fraction]) -> tuple[float, Fraction | None]:
    if weight.expression is None:
        return float(Fraction(weight.text)), None
    if not weight.expression.strip():
        raise InputError("empty @log()", weight.location,
                         notes=["write the probability or positive number inside, e.g. @log(0.85)"])
    value = _WeightExpression(weight.expression, constants, weight.location).evaluate()
    if value <= 0:
        raise InputError(
            f"@log needs a positive argument, got {weight.expression.strip()} = {value}",
            weight.location,
            notes=["@log(p) stands for the weight ln(p); a probability of 0 is a hard constraint `:- body.`"],
        )
    return math.log(value), value


# ---------------------------------------------------------------------------------------
# Parsing with clingo and rewriting the soft rules
# ---------------------------------------------------------------------------------------


def _build(sources: Sequence[tuple[str, str]], constants: dict[str, str],
           init_paths: frozenset[str] = frozenset()) -> LpmlnProgram:
    for name in constants:
        parse_constant_assignment(f"{name}={constants[name]}")
    scanned: list[tuple[str, _Scan, list[ast.AST]]] = []
    for path, text in sources:
        scan = _scan(text, path)
        statements = _clingo_parse(scan.text, path)
        if path in init_paths:  # a D_init file: its statements belong to the init part
            start = Position(path, 1, 1)
            statements.insert(1 if statements else 0, ast.Program(Location(start, start), INIT_PART, []))
        scanned.append((path, scan, statements))

    all_statements = [s for _, _, stmts in scanned for s in stmts]
    numeric = _numeric_constants(all_statements, constants)

    result: list[ast.AST] = []
    soft_rules: list[SoftRule] = []
    head_locations: dict[tuple[str, int], SourceLocation] = {}
    parts: set[str] = {BASE_PART}
    initpf_outside: list[tuple[SourceLocation, str]] = []
    for _path, scan, statements in scanned:
        by_position = {(w.rule_line, w.rule_column): w for w in scan.weights}
        matched: set[tuple[int, int]] = set()
        part = BASE_PART  # every file starts in the base part, as in clingo
        for statement in statements:
            location = _location(statement.location)
            key = (statement.location.begin.line, statement.location.begin.column)
            weight = by_position.get(key)
            _check_statement(statement, location, parts)
            if statement.ast_type == ast.ASTType.Program:
                part = statement.name
            elif part != INIT_PART and (initpf := _initpf_atom(statement)) is not None:
                initpf_outside.append((weight.location if weight is not None else location, initpf))
            if weight is not None:
                matched.add(key)
                if statement.ast_type != ast.ASTType.Rule:
                    raise InputError(
                        "a weight can only precede a rule", weight.location,
                        notes=["directives such as #show, #const or #external take no weight"],
                    )
                value, probability = _evaluate_weight(weight, numeric)
                for rewritten in _rewrite_soft_rule(statement, value, probability, weight, soft_rules):
                    _index_heads(rewritten, head_locations)
                    result.append(rewritten)
            else:
                _index_heads(statement, head_locations)
                result.append(statement)
        for key, weight in by_position.items():
            if key not in matched:
                raise InputError(
                    "a weight must be followed by a rule", weight.location,
                    notes=["write `@log(0.85) head :- body.` or `2.5 head :- body.`"],
                )
    if initpf_outside:
        raise _initpf_outside_init(initpf_outside, INIT_PART in parts)
    if sources and not any(s.ast_type == ast.ASTType.Rule for s in result):
        raise InputError(
            "the program has no rule, so there is nothing to compile", SourceLocation(sources[0][0], 1, 1),
            notes=["an LPMLN program in the prototype's style consists of rules about fl_, act_, obs_, pf_ and "
                   "initpf_ atoms with the time step last, e.g. `fl_Pos(D, I+1) :- fl_Pos(D, I), astep(I).`, "
                   "each ending with `.`; comments start with %"])
    return LpmlnProgram(
        statements=tuple(result),
        soft_rules=tuple(soft_rules),
        sources=tuple(path for path, _ in sources),
        constants=dict(constants),
        head_locations=head_locations,
        parts=frozenset(parts),
    )


def _clingo_parse(text: str, path: str) -> list[ast.AST]:
    statements: list[ast.AST] = []
    messages: list[str] = []
    _check_ascii(text, path)

    def logger(_code: object, message: str) -> None:
        messages.append(message)

    try:
        ast.parse_string(text, statements.append, logger=logger, message_limit=1)
    except RuntimeError:
        raise _clingo_error(messages, path, text) from None
    relocate = _Relocate(path)
    return [relocate(statement) for statement in statements]


def _clingo_error(messages: Sequence[str], path: str, source: str = "") -> InputError:
    for message in messages:
        match = _CLINGO_MESSAGE.match(message.strip())
        if match and match.group(3) == "error":
            text = match.group(4).strip()
            location = SourceLocation(path, int(match.group(1)), int(match.group(2)))
            notes = []
            if text.startswith("syntax error"):
                notes.append("the input is clingo syntax; a rule may be preceded by a weight, "
                             "@log(p) or a number")
            lines = source.splitlines()
            line = lines[location.line - 1] if 0 < location.line <= len(lines) else ""
            column = len(line.encode("utf-8")[:location.column - 1].decode("utf-8", "replace")) + 1
            notes += [hint for hint in (comment_hint(line, column), decimal_comma_hint(line, column)) if hint]
            return InputError(text, location, notes)
    detail = " ".join(m.strip() for m in messages) or "syntax error"
    return InputError(detail.replace("<string>", path))


def _check_ascii(text: str, path: str) -> None:
    """clingo reads ASCII outside strings and comments (and aborts the process on some other
    characters): refuse them first, with the ASCII spelling of typeset operators."""
    positions = _Positions(text, path)
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "%":
            i = _skip_layout(text, i, positions)
        elif c == '"':
            i += 1
            while i < n and text[i] != '"':
                i += 2 if text[i] == "\\" else 1
            i += 1
        elif c.isascii():
            i += 1
        else:
            hint = character_hint(c, LPMLN_OPERATORS)
            raise InputError(f"unexpected character {c!r}", positions.location(i), notes=[
                hint or "clingo syntax is ASCII outside strings and comments: names are letters, digits, _ and '"])


class _Relocate(ast.Transformer):
    """Give every AST node the real file name instead of clingo's `<string>`."""

    def __init__(self, path: str) -> None:
        self.path = path

    def visit(self, ast: ast.AST, *args: Any, **kwargs: Any) -> ast.AST:
        node = ast
        update = self.visit_children(node)
        if "location" in node.keys():  # noqa: SIM118 (AST is not a dict)
            loc = node.location
            update["location"] = Location(
                Position(self.path, loc.begin.line, loc.begin.column),
                Position(self.path, loc.end.line, loc.end.column),
            )
        return node.update(**update)


def _location(location: ast.Location) -> SourceLocation:
    return SourceLocation(
        location.begin.filename, location.begin.line, location.begin.column,
        location.end.line, location.end.column,
    )


def _check_statement(statement: ast.AST, location: SourceLocation, parts: set[str]) -> None:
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


def _initpf_atom(statement: ast.AST) -> str | None:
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


def _initpf_outside_init(rules: Sequence[tuple[SourceLocation, str]], has_init: bool) -> InputError:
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


def _index_heads(statement: ast.AST, index: dict[tuple[str, int], SourceLocation]) -> None:
    if statement.ast_type != ast.ASTType.Rule:
        return
    location = _location(statement.location)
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


# --- soft rules --------------------------------------------------------------------------


def _rewrite_soft_rule(
    rule: ast.AST,
    weight: float,
    probability: Fraction | None,
    source: _Weight,
    soft_rules: list[SoftRule],
) -> list[ast.AST]:
    """Translate one weighted rule into hard rules with a `__pbcp_unsat` atom per instance."""
    rewritten: list[ast.AST] = []
    for instance in rule.unpool(other=True, condition=False):
        instance = _name_globals(instance)
        index = len(soft_rules)
        soft_rules.append(SoftRule(index, weight, source.text, source.location, probability))
        loc = instance.location
        variables = _global_variables(instance)
        unsat = ast.SymbolicAtom(ast.Function(loc, UNSAT_PREDICATE, [
            ast.SymbolicTerm(loc, Number(index)),
            ast.Function(loc, "", [ast.Variable(loc, v) for v in variables], False),
        ], False))
        body = list(instance.body)
        rewritten.append(ast.Rule(loc, instance.head, [*body, ast.Literal(loc, ast.Sign.Negation, unsat)]))
        negated_head = _negate_head(instance.head, _location(loc))
        if negated_head is None:
            continue  # the head is #true: the rule is always satisfied
        rewritten.append(ast.Rule(loc, ast.Literal(loc, ast.Sign.NoSign, unsat), [*body, *negated_head]))
    return rewritten


def _negate_head(head: ast.AST, location: SourceLocation) -> list[ast.AST] | None:
    """Body literals that hold exactly when `head` is false (None: the head is always true)."""
    kind = head.ast_type
    if kind == ast.ASTType.Literal:
        atom = head.atom
        if atom.ast_type == ast.ASTType.BooleanConstant:
            return [] if not atom.value else None
        return [head.update(sign=_flip(head.sign))]
    if kind == ast.ASTType.Disjunction:
        body = []
        for element in head.elements:
            literal = element.literal.update(sign=_flip(element.literal.sign))
            if len(element.condition) == 0:
                body.append(literal)
            else:
                body.append(ast.ConditionalLiteral(element.location, literal, element.condition))
        return body
    if kind == ast.ASTType.Aggregate:
        return [ast.Literal(head.location, ast.Sign.Negation, head)]
    raise UnsupportedError(
        "a weighted rule with a #sum/#count head is not supported", location,
        notes=["give the weight to a rule with an atom, a disjunction or a choice `{...}` as head"],
    )


def _flip(sign: int) -> int:
    return ast.Sign.Negation if sign != ast.Sign.Negation else ast.Sign.DoubleNegation


class _VariableCollector(ast.Transformer):
    def __init__(self) -> None:
        self.names: list[str] = []

    def visit_Variable(self, node: ast.AST) -> ast.AST:
        if node.name != "_" and node.name not in self.names:
            self.names.append(node.name)
        return node


def _global_parts(rule: ast.AST) -> list[ast.AST]:
    """The parts of a rule whose variables are global (not local to an aggregate element)."""
    parts: list[ast.AST] = []
    head = rule.head
    if head.ast_type == ast.ASTType.Literal:
        parts.append(head)
    elif head.ast_type in (ast.ASTType.Aggregate, ast.ASTType.HeadAggregate):
        parts.extend(g for g in (head.left_guard, head.right_guard) if g is not None)
    for literal in rule.body:
        if literal.ast_type != ast.ASTType.Literal:
            continue  # conditional literals are local
        atom = literal.atom
        if atom.ast_type in (ast.ASTType.Aggregate, ast.ASTType.BodyAggregate):
            parts.extend(g for g in (atom.left_guard, atom.right_guard) if g is not None)
        else:
            parts.append(literal)
    return parts


def _global_variables(rule: ast.AST) -> list[str]:
    collector = _VariableCollector()
    for part in _global_parts(rule):
        collector(part)
    return collector.names


class _GlobalNamer(ast.Transformer):
    """Name anonymous variables and turn intervals into variables, in global positions.

    Each ground instance of a soft rule is a soft rule of its own, so `_` and intervals
    (which clingo expands into several instances) must become named variables that the
    `__pbcp_unsat` atom can carry.
    """

    def __init__(self, counter: list[int], intervals: list[tuple[str, ast.AST]]) -> None:
        self.counter = counter
        self.intervals = intervals

    def fresh(self, prefix: str) -> str:
        self.counter[0] += 1
        return f"_Pbcp{prefix}{self.counter[0]}"

    def visit_Variable(self, node: ast.AST) -> ast.AST:
        if node.name == "_":
            return node.update(name=self.fresh("Anon"))
        return node

    def visit_Interval(self, node: ast.AST) -> ast.AST:
        name = self.fresh("Interval")
        self.intervals.append((name, node))
        return ast.Variable(node.location, name)

    def visit_Comparison(self, node: ast.AST) -> ast.AST:
        return node  # `X = 1..3` already binds X to each value of the interval


def _name_globals(rule: ast.AST) -> ast.AST:
    counter = [0]
    intervals: list[tuple[str, ast.AST]] = []
    namer = _GlobalNamer(counter, intervals)
    head = rule.head
    if head.ast_type == ast.ASTType.Literal:
        head = namer(head)
    body: list[ast.AST] = []
    for literal in rule.body:
        if literal.ast_type == ast.ASTType.Literal and literal.atom.ast_type not in (
            ast.ASTType.Aggregate, ast.ASTType.BodyAggregate,
        ):
            literal = namer(literal)
        body.append(literal)
    for name, interval in intervals:
        loc = interval.location
        body.append(ast.Literal(loc, ast.Sign.NoSign, ast.Comparison(
            ast.Variable(loc, name), [ast.Guard(ast.ComparisonOperator.Equal, interval)])))
    return rule.update(head=head, body=body)

