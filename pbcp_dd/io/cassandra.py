"""Cassandra's `.pomdp` format: writer and reader.

The writer emits named states, actions and observations, sparse `T:`/`O:`/`R:` entries with
probabilities printed in full (shortest round-trip) precision, and `values: reward` (SARSOP
ignores `values: cost` and would maximize costs).  Comments starting with ``# pbcp-dd:``
carry each state's and observation's assignment as JSON, so that reading a file pbcp-dd
wrote gives back the same model.

The reader accepts the whole format: counts or names, `start:` as a vector, `uniform`, a
state, `include:` or `exclude:` lists; `T`, `O` and `R` entries with `*` wildcards, rows,
matrices, `uniform` and `identity`; later entries overwrite earlier ones, as in Cassandra's
and SARSOP's parsers.  Rewards that depend on the observation are turned into
R(s, a, s2) = Σ_o O(s2, a, o) R(s, a, s2, o), which every solver sees the same way.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np

from .. import __version__
from ..errors import FormatError, SourceLocation
from ..model.check import check_model
from ..model.flat import Assignment, FlatPomdp
from ..model.sparse import SparseTensor3
from .names import unique_identifiers

_MARK = "# pbcp-dd:"


def format_number(value: float) -> str:
    """Shortest text that reads back as the same double."""
    if value == int(value) and abs(value) < 1e15:
        return str(int(value)) if value != 0 else "0"
    return repr(float(value))


def write_cassandra(model: FlatPomdp, out: TextIO, *, source: str | None = None) -> None:
    """Write `model` in Cassandra's format (after :func:`check_model`)."""
    check_model(model)
    state_names = unique_identifiers((_render(s) for s in model.states), "s")
    action_names = unique_identifiers(model.actions, "a")
    observation_names = unique_identifiers((_render(o) for o in model.observations), "o")
    write = out.write
    write(f"# POMDP of Definition 1 (Wang, Zhang and Lee 2019), written by pbcp-dd {__version__}\n")
    if source:
        write(f"# from {source}\n")
    write(f"# |S| = {len(model.states)}, |A| = {len(model.actions)}, |O| = {len(model.observations)}\n")
    for i, state in enumerate(model.states):
        write(f"{_MARK} state {i} {json.dumps([list(p) for p in state])}\n")
    for i, action in enumerate(model.actions):
        write(f"{_MARK} action {i} {json.dumps(action)}\n")
    for i, observation in enumerate(model.observations):
        write(f"{_MARK} observation {i} {json.dumps([list(p) for p in observation])}\n")
    if model.filled_observation_rows:
        write("# Observation rows left undefined by Definition 1 (the next state is not reachable by the\n")
        write("# action) were given the all-NA observation:\n")
        for a, s2 in model.filled_observation_rows:
            write(f"{_MARK} filled {a} {s2}\n")
    write(f"discount: {format_number(model.discount)}\n")
    write("values: reward\n")
    write("states: " + " ".join(state_names) + "\n")
    write("actions: " + " ".join(action_names) + "\n")
    write("observations: " + " ".join(observation_names) + "\n")
    write("start: " + " ".join(format_number(float(p)) for p in model.initial) + "\n\n")
    for a, s, s2, p in model.trans_a_s_s2.items():
        write(f"T: {action_names[a]} : {state_names[s]} : {state_names[s2]} {format_number(p)}\n")
    write("\n")
    for a, s2, o, p in model.obs_a_s2_o.items():
        write(f"O: {action_names[a]} : {state_names[s2]} : {observation_names[o]} {format_number(p)}\n")
    write("\n")
    for a, s, s2, r in model.reward_a_s_s2.items():
        write(f"R: {action_names[a]} : {state_names[s]} : {state_names[s2]} : * {format_number(r)}\n")


def save_cassandra(model: FlatPomdp, path: str | Path, *, source: str | None = None) -> None:
    """Write `model` to a `.pomdp` file."""
    check_model(model)
    with open(path, "w", encoding="utf-8") as out:
        write_cassandra(model, out, source=source)


def _render(assignment: Assignment) -> str:
    return ", ".join(f"{c}={v}" for c, v in assignment) or "empty"


# ---------------------------------------------------------------------------------------
# Reader
# ---------------------------------------------------------------------------------------

_TOKEN = re.compile(r"\s*(?:(#[^\n]*)|([-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?)(?![A-Za-z_])|([A-Za-z][A-Za-z0-9_-]*)|(:)|(\*))")


@dataclass(frozen=True)
class _Token:
    kind: str  # "num", "name", ":", "*"
    text: str
    line: int
    column: int


class _Tokens:
    def __init__(self, text: str, path: str) -> None:
        self.path = path
        self.tokens: list[_Token] = []
        self.marks: list[str] = []
        line_starts = [0] + [i + 1 for i, c in enumerate(text) if c == "\n"]
        position, line = 0, 0
        n = len(text)
        while position < n:
            match = _TOKEN.match(text, position)
            if match is None or match.end() == position:
                rest = text[position:].lstrip()
                if not rest:
                    break
                offset = n - len(rest)
                while line + 1 < len(line_starts) and line_starts[line + 1] <= offset:
                    line += 1
                raise FormatError(f"unexpected character {rest[0]!r}",
                                  SourceLocation(path, line + 1, offset - line_starts[line] + 1))
            start = match.start(match.lastindex or 0)
            while line + 1 < len(line_starts) and line_starts[line + 1] <= start:
                line += 1
            column = start - line_starts[line] + 1
            comment, number, name, colon, star = match.groups()
            if comment is not None:
                if comment.startswith(_MARK):
                    self.marks.append(comment[len(_MARK):].strip())
            elif number is not None:
                self.tokens.append(_Token("num", number, line + 1, column))
            elif name is not None:
                self.tokens.append(_Token("name", name, line + 1, column))
            elif colon is not None:
                self.tokens.append(_Token(":", ":", line + 1, column))
            elif star is not None:
                self.tokens.append(_Token("*", "*", line + 1, column))
            position = match.end()
        self.position = 0

    def peek(self) -> _Token | None:
        return self.tokens[self.position] if self.position < len(self.tokens) else None

    def take_optional(self) -> _Token | None:
        token = self.peek()
        if token is not None:
            self.position += 1
        return token

    def take(self, expected: str = "a token") -> _Token:
        token = self.peek()
        if token is None:
            raise FormatError(f"unexpected end of file, expected {expected}", SourceLocation(self.path, self._last_line(), 1))
        self.position += 1
        return token

    def _last_line(self) -> int:
        return self.tokens[-1].line if self.tokens else 1

    def location(self, token: _Token) -> SourceLocation:
        return SourceLocation(self.path, token.line, token.column)

    def expect_colon(self) -> None:
        token = self.take("`:`")
        if token.kind != ":":
            raise FormatError(f"expected `:` but found {token.text!r}", self.location(token))

    def number(self) -> float:
        token = self.take("a number")
        if token.kind != "num":
            raise FormatError(f"expected a number but found {token.text!r}", self.location(token))
        return float(token.text)

    def numbers(self, count: int) -> list[float]:
        return [self.number() for _ in range(count)]


class _Reader:
    def __init__(self, text: str, path: str) -> None:
        self.t = _Tokens(text, path)
        self.path = path
        self.discount = 1.0
        self.cost = False
        self.states: list[str] = []
        self.actions: list[str] = []
        self.observations: list[str] = []

    def read(self) -> FlatPomdp:
        t = self.t
        seen: set[str] = set()
        while (token := t.peek()) is not None and token.kind == "name" and token.text in (
            "discount", "values", "states", "actions", "observations",
        ):
            t.take()
            t.expect_colon()
            seen.add(token.text)
            if token.text == "discount":
                self.discount = t.number()
            elif token.text == "values":
                value = t.take("reward or cost")
                if value.text not in ("reward", "cost"):
                    raise FormatError(f"values must be reward or cost, not {value.text!r}", t.location(value))
                self.cost = value.text == "cost"
            else:
                setattr(self, token.text, self._names(token.text[0]))
        for needed in ("states", "actions", "observations"):
            if needed not in seen:
                raise FormatError(f"missing `{needed}:` in the preamble", SourceLocation(self.path, 1, 1))
        n_s, n_a, n_o = len(self.states), len(self.actions), len(self.observations)
        if n_a * n_s * n_s * n_o > 50_000_000:
            raise FormatError(
                f"the model is too large for the .pomdp reader ({n_s} states, {n_a} actions, {n_o} observations)",
                SourceLocation(self.path, 1, 1),
                notes=["the reader builds dense tables; use the factored .pomdpx format for large models"],
            )
        initial = np.full(n_s, 1.0 / n_s)
        trans = np.zeros((n_a, n_s, n_s))
        obs = np.zeros((n_a, n_s, n_o))
        reward = np.zeros((n_a, n_s, n_s, n_o))
        while (token := t.take_optional()) is not None:
            if token.kind != "name":
                raise FormatError(f"unexpected {token.text!r}", t.location(token))
            if token.text == "start":
                initial = self._start()
            elif token.text == "T":
                t.expect_colon()
                self._matrix_entry(trans, self.actions, self.states, self.states)
            elif token.text == "O":
                t.expect_colon()
                self._matrix_entry(obs, self.actions, self.states, self.observations)
            elif token.text == "R":
                t.expect_colon()
                self._reward_entry(reward)
            else:
                raise FormatError(f"unexpected {token.text!r}: expected start:, T:, O: or R:", t.location(token))
        if self.cost:
            reward = -reward
        # R(s, a, s2) = Σ_o O(s2, a, o) R(s, a, s2, o); exact where R does not depend on o
        constant_in_o = np.all(reward == reward[..., :1], axis=-1)
        expected = np.einsum("ato,asto->ast", obs, reward)
        reward_a_s_s2 = np.where(trans > 0, np.where(constant_in_o, reward[..., 0], expected), 0.0)
        model = FlatPomdp(
            discount=self.discount,
            states=tuple(self._assignments("state", self.states)),
            actions=tuple(self._action_names()),
            observations=tuple(self._assignments("observation", self.observations)),
            initial=initial,
            trans_a_s_s2=SparseTensor3.from_dense(trans),
            obs_a_s2_o=SparseTensor3.from_dense(obs),
            reward_a_s_s2=SparseTensor3.from_dense(reward_a_s_s2),
            filled_observation_rows=self._filled(),
        )
        check_model(model, tolerance=1e-5)
        return model

    # --- preamble --------------------------------------------------------------------

    def _names(self, prefix: str) -> list[str]:
        t = self.t
        token = t.peek()
        if token is not None and token.kind == "num":
            t.take()
            count = int(float(token.text))
            if count <= 0 or float(token.text) != count:
                raise FormatError(f"expected a positive count, found {token.text}", t.location(token))
            return [str(i) for i in range(count)]
        names: list[str] = []
        while (token := t.peek()) is not None and token.kind == "name" and not self._keyword_ahead():
            t.take()
            names.append(token.text)
        if not names:
            raise FormatError("expected a count or a list of names", t.location(token) if token else None)
        if len(set(names)) != len(names):
            raise FormatError("a name is listed twice", t.location(token) if token else None)
        return names

    def _keyword_ahead(self) -> bool:
        t = self.t
        if t.position + 1 < len(t.tokens):
            nxt = t.tokens[t.position + 1]
            return nxt.kind == ":" or t.tokens[t.position].text in ("start",)
        return False

    def _start(self) -> np.ndarray:
        t = self.t
        n_s = len(self.states)
        token = t.take("`:`, include or exclude")
        if token.kind == "name" and token.text in ("include", "exclude"):
            t.expect_colon()
            chosen = []
            while (nxt := t.peek()) is not None and (nxt.kind in ("num",) or (nxt.kind == "name" and not self._keyword_ahead() and nxt.text in self.states)):
                chosen.append(self._index(t.take(), self.states, "state"))
            vector = np.zeros(n_s)
            if token.text == "include":
                vector[chosen] = 1.0
            else:
                vector[:] = 1.0
                vector[chosen] = 0.0
            if vector.sum() == 0:
                raise FormatError("the start distribution is empty", t.location(token))
            return vector / vector.sum()
        if token.kind != ":":
            raise FormatError(f"expected `:` after start, found {token.text!r}", t.location(token))
        nxt = t.peek()
        if nxt is not None and nxt.kind == "name" and nxt.text == "uniform":
            t.take()
            return np.full(n_s, 1.0 / n_s)
        if nxt is not None and nxt.kind == "name":
            t.take()
            vector = np.zeros(n_s)
            vector[self._index(nxt, self.states, "state")] = 1.0
            return vector
        return np.array(t.numbers(n_s))

    # --- entries ---------------------------------------------------------------------

    def _index(self, token: _Token, names: list[str], what: str) -> int:
        if token.kind == "num":
            value = float(token.text)
            if value != int(value) or not 0 <= int(value) < len(names):
                raise FormatError(f"{what} index {token.text} is out of range", self.t.location(token))
            return int(value)
        if token.kind == "name" and token.text in names:
            return names.index(token.text)
        raise FormatError(f"unknown {what} {token.text!r}", self.t.location(token))

    def _selector(self, names: list[str], what: str) -> slice | int:
        token = self.t.take(what)
        if token.kind == "*":
            return slice(None)
        return self._index(token, names, what)

    def _matrix_entry(self, table: np.ndarray, first: list[str], second: list[str], third: list[str]) -> None:
        t = self.t
        a = self._selector(first, "action")
        if t.peek() is not None and t.peek().kind == ":":  # type: ignore[union-attr]
            t.take()
            s = self._selector(second, "state")
            if t.peek() is not None and t.peek().kind == ":":  # type: ignore[union-attr]
                t.take()
                s2 = self._selector(third, "state" if third is second else "observation")
                table[a, s, s2] = t.number()
                return
            table[a, s, :] = self._row(len(third))
            return
        token = t.peek()
        if token is not None and token.kind == "name" and token.text == "identity":
            t.take()
            if len(second) != len(third):
                raise FormatError("identity needs a square matrix", t.location(token))
            table[a] = np.eye(len(second))
            return
        if token is not None and token.kind == "name" and token.text == "uniform":
            t.take()
            table[a] = 1.0 / len(third)
            return
        table[a] = np.array(t.numbers(len(second) * len(third))).reshape(len(second), len(third))

    def _row(self, length: int) -> np.ndarray:
        t = self.t
        token = t.peek()
        if token is not None and token.kind == "name" and token.text == "uniform":
            t.take()
            return np.full(length, 1.0 / length)
        return np.array(t.numbers(length))

    def _reward_entry(self, reward: np.ndarray) -> None:
        t = self.t
        a = self._selector(self.actions, "action")
        t.expect_colon()
        s = self._selector(self.states, "state")
        if t.peek() is None or t.peek().kind != ":":  # type: ignore[union-attr]
            reward[a, s] = np.array(t.numbers(len(self.states) * len(self.observations))).reshape(
                len(self.states), len(self.observations))
            return
        t.take()
        s2 = self._selector(self.states, "state")
        if t.peek() is None or t.peek().kind != ":":  # type: ignore[union-attr]
            reward[a, s, s2] = np.array(t.numbers(len(self.observations)))
            return
        t.take()
        o = self._selector(self.observations, "observation")
        reward[a, s, s2, o] = t.number()

    # --- pbcp-dd annotations ---------------------------------------------------------------

    def _marked(self, kind: str) -> dict[int, str]:
        found: dict[int, str] = {}
        for mark in self.t.marks:
            parts = mark.split(" ", 2)
            if len(parts) == 3 and parts[0] == kind and parts[1].isdigit():
                found[int(parts[1])] = parts[2]
        return found

    def _assignments(self, kind: str, names: list[str]) -> Iterator[Assignment]:
        marked = self._marked(kind)
        for i, name in enumerate(names):
            payload = marked.get(i)
            if payload is not None:
                try:
                    yield tuple((str(c), str(v)) for c, v in json.loads(payload))
                    continue
                except (ValueError, TypeError):
                    pass
            yield ((kind, name),)

    def _action_names(self) -> Iterator[str]:
        marked = self._marked("action")
        for i, name in enumerate(self.actions):
            payload = marked.get(i)
            try:
                yield str(json.loads(payload)) if payload is not None else name
            except ValueError:
                yield name

    def _filled(self) -> tuple[tuple[int, int], ...]:
        rows = []
        for mark in self.t.marks:
            parts = mark.split()
            if len(parts) == 3 and parts[0] == "filled" and parts[1].isdigit() and parts[2].isdigit():
                rows.append((int(parts[1]), int(parts[2])))
        return tuple(rows)


def read_cassandra(text: str, path: str = "<input>") -> FlatPomdp:
    """Parse a `.pomdp` text into a flat model (rows must sum to one within 1e-5, as in SARSOP)."""
    return _Reader(text, path).read()


def load_cassandra(path: str | Path) -> FlatPomdp:
    """Read a `.pomdp` file."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise FormatError(f"cannot read {str(path)!r}: {error.strerror or error}") from None
    return read_cassandra(text, str(path))
