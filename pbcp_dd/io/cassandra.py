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

The reader builds sparse tables: it records the entries in order (single cells, blocks, and
for T and O the patterns an entry sets to zero) and resolves them with "last writer wins"
per cell, with numpy; rewards are resolved only on the transitions T(s, a, s2) > 0, so
`R: * : * : * : * -1` costs one pattern, not |A| |S|² |Ω| cells.  Flat models of 10^5 states
load in seconds.  Only entries that set a whole block to nonzero values (a `uniform`
matrix, a wildcard with a nonzero value) expand to that block, up to `_MAX_CELLS` cells.
"""

from __future__ import annotations

import bisect
import itertools
import json
import re
from collections.abc import Iterator
from pathlib import Path
from typing import TextIO

import numpy as np

from .. import __version__
from ..errors import FormatError, SourceLocation
from ..model.check import check_model
from ..model.flat import Assignment, FlatPomdp
from ..model.sparse import FloatArray, IntArray, SparseTensor3
from .files import read_text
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

_NUMBER = r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?(?![A-Za-z_])"
_NAME = r"[A-Za-z][A-Za-z0-9_-]*"
# One token, a comment, or (last) the rest of the text from a character that starts no token.
_TOKEN = re.compile(rf"#[^\n]*|{_NUMBER}|{_NAME}|:|\*|\S[\s\S]*")
_SINGLE = re.compile(rf"{_NUMBER}|{_NAME}|:|\*")
_COMMENT = re.compile(r"#[^\n]*")
_NUMBER_START = frozenset("0123456789+-.")

_SMALL = 64
"""Entries with a wildcard that set at most this many cells are expanded without numpy."""

_MAX_CELLS = 50_000_000
"""Most cells one entry of a file may set to nonzero values (a `uniform` matrix, or a wildcard
with a nonzero value, sets a whole block of cells)."""


class _Tokens:
    """The tokens of a `.pomdp` text as strings; locations are computed when an error needs one.

    Splitting the text at whitespace (with `:` and `*` spaced out and comments removed) gives
    the tokens of the grammar whenever every piece is a single token, which is checked on the
    distinct pieces only; otherwise the text is scanned with the token expression.
    """

    def __init__(self, text: str, path: str) -> None:
        self.text = text
        self.path = path
        self._starts: list[int] | None = None
        self._line_starts: list[int] | None = None
        self.marks = [c[len(_MARK):].strip() for c in _COMMENT.findall(text) if c.startswith(_MARK)]
        body = _COMMENT.sub("", text) if "#" in text else text
        tokens = body.replace(":", " : ").replace("*", " * ").split()
        if not all(_SINGLE.fullmatch(token) for token in set(tokens)):
            tokens = self._scan()
        self.tokens = tokens

    def _scan(self) -> list[str]:
        found = _TOKEN.findall(self.text)
        if found and found[-1][0] != "#" and not _SINGLE.fullmatch(found[-1]):
            raise FormatError(f"unexpected character {found[-1][0]!r}", self._at(len(self.text) - len(found[-1])))
        return [token for token in found if token[0] != "#"]

    def _at(self, offset: int) -> SourceLocation:
        if self._line_starts is None:
            self._line_starts = [0] + [m.end() for m in re.finditer("\n", self.text)]
        line = bisect.bisect_right(self._line_starts, offset) - 1
        return SourceLocation(self.path, line + 1, offset - self._line_starts[line] + 1)

    def location(self, index: int) -> SourceLocation:
        """Where token `index` starts (the end of the file for an index past the last token)."""
        if index >= len(self.tokens):
            return self.end()
        if self._starts is None:
            self._starts = [m.start() for m in _TOKEN.finditer(self.text) if m.group()[0] != "#"]
        return self._at(self._starts[index])

    def end(self) -> SourceLocation:
        line = self.location(len(self.tokens) - 1).line if self.tokens else 1
        return SourceLocation(self.path, line, 1)


def _key(coordinates: IntArray, dims: tuple[int, ...], axes: list[int]) -> IntArray:
    """Mixed-radix key of the columns `axes` of `coordinates` (order-preserving)."""
    key = np.zeros(coordinates.shape[0], dtype=np.int64)
    for axis in axes:
        key = key * dims[axis] + coordinates[:, axis]
    return key


def _last_per_key(key: IntArray, order: IntArray) -> tuple[IntArray, IntArray]:
    """Distinct keys, sorted, each with the largest `order` it comes with."""
    by_key = np.lexsort((order, key))
    key, order = key[by_key], order[by_key]
    last = np.ones(len(key), dtype=bool)
    last[:-1] = key[1:] != key[:-1]
    return key[last], order[last]


def _lookup(keys: IntArray, found: IntArray, queries: IntArray) -> IntArray:
    """`found` of each query's key among the sorted `keys`, -1 where it is absent."""
    if len(keys) == 0:
        return np.full(len(queries), -1, dtype=np.int64)
    position = np.minimum(np.searchsorted(keys, queries), len(keys) - 1)
    return np.where(keys[position] == queries, found[position], -1)


def _product(ranges: list[IntArray]) -> IntArray:
    """All combinations of the index ranges, in lexicographic order, as rows."""
    grids = np.meshgrid(*ranges, indexing="ij")
    return np.stack([grid.ravel() for grid in grids], axis=1).astype(np.int64, copy=False)


class _Writes:
    """The entries of one table in the order they were given, resolved with "last writer wins".

    Entries are cells ``(index, value)`` (`run_index` and `run_values` collect single cells as
    they are read; `block` adds arrays) and, for T and O, clears of a pattern (an index or
    `-1` for `*` per axis) that set the whole pattern to zero.  A cell counts unless a later
    cell has the same index or a later clear covers it.
    """

    def __init__(self, dims: tuple[int, ...]) -> None:
        self.dims = dims
        self.run_index: list[int] = []
        self.run_values: list[float] = []
        self.index_chunks: list[IntArray] = []
        self.value_chunks: list[FloatArray] = []
        self.count = 0
        self.clears: list[tuple[int, ...]] = []

    def _flush(self) -> None:
        if self.run_values:
            self.index_chunks.append(np.array(self.run_index, dtype=np.int64).reshape(-1, len(self.dims)))
            self.value_chunks.append(np.array(self.run_values, dtype=np.float64))
            self.count += len(self.run_values)
            self.run_index.clear()
            self.run_values.clear()

    def block(self, index: IntArray, values: FloatArray) -> None:
        self._flush()
        self.index_chunks.append(index)
        self.value_chunks.append(np.broadcast_to(np.asarray(values, dtype=np.float64), (len(index),)))
        self.count += len(index)

    def clear(self, pattern: tuple[int, ...]) -> None:
        """Set every cell matching `pattern` to zero (cells written so far are overwritten)."""
        self.clears.append((*pattern, self.count + len(self.run_values)))

    def ranges(self, pattern: tuple[int, ...]) -> list[IntArray]:
        return [np.arange(n, dtype=np.int64) if p < 0 else np.array([p], dtype=np.int64)
                for p, n in zip(pattern, self.dims, strict=True)]

    def cells(self) -> tuple[IntArray, FloatArray, IntArray]:
        """All cells written (index, value, write number), before resolution."""
        self._flush()
        if not self.index_chunks:
            return (np.zeros((0, len(self.dims)), dtype=np.int64), np.zeros(0), np.zeros(0, dtype=np.int64))
        return (np.concatenate(self.index_chunks), np.concatenate(self.value_chunks),
                np.arange(self.count, dtype=np.int64))

    def resolve(self) -> SparseTensor3:
        """The table after every write (three axes): its nonzero cells."""
        index, values, order = self.cells()
        dims = self.dims
        if self.clears and len(index):
            clears = np.array(self.clears, dtype=np.int64)
            alive = np.ones(len(index), dtype=bool)
            shapes = (clears[:, 0] < 0) | (clears[:, 1] < 0) << 1 | (clears[:, 2] < 0) << 2
            for shape in np.unique(shapes).tolist():
                chosen = clears[shapes == shape]
                fixed = [axis for axis in range(3) if not shape >> axis & 1]
                if not fixed:
                    alive &= order >= chosen[:, 3].max()
                    continue
                keys, limits = _last_per_key(_key(chosen, dims, fixed), chosen[:, 3])
                alive &= order >= _lookup(keys, limits, _key(index, dims, fixed))
            index, values = index[alive], values[alive]
        key = _key(index, dims, [0, 1, 2])
        by_key = np.argsort(key, kind="stable")
        key = key[by_key]
        last = np.ones(len(key), dtype=bool)
        last[:-1] = key[1:] != key[:-1]
        chosen_cells = by_key[last]
        chosen_cells = chosen_cells[values[chosen_cells] != 0.0]
        return SparseTensor3((dims[0], dims[1], dims[2]), index[chosen_cells], values[chosen_cells])


class _Names(dict[str, int]):
    """Position of each name and of each index as written (``"3"``); ``"*"`` gives -1."""

    def __init__(self, names: list[str]) -> None:
        super().__init__((name, i) for i, name in enumerate(names))
        self.update((str(i), i) for i in range(len(names)))
        self["*"] = -1
        self.count = len(names)


class _Reader:
    def __init__(self, text: str, path: str) -> None:
        self.t = _Tokens(text, path)
        self.tokens = self.t.tokens
        self.i = 0
        self.path = path
        self.discount = 1.0
        self.cost = False
        self.states: list[str] = []
        self.actions: list[str] = []
        self.observations: list[str] = []

    # --- tokens ------------------------------------------------------------------------

    def peek(self) -> str | None:
        return self.tokens[self.i] if self.i < len(self.tokens) else None

    def take(self, expected: str = "a token") -> str:
        if self.i >= len(self.tokens):
            raise FormatError(f"unexpected end of file, expected {expected}", self.t.end())
        self.i += 1
        return self.tokens[self.i - 1]

    def here(self, back: int = 1) -> SourceLocation:
        """The location of the token `back` tokens before the cursor (the one just taken)."""
        return self.t.location(self.i - back)

    def expect_colon(self) -> None:
        token = self.take("`:`")
        if token != ":":
            raise FormatError(f"expected `:` but found {token!r}", self.here())

    def number(self) -> float:
        token = self.take("a number")
        if token[0] not in _NUMBER_START:
            raise FormatError(f"expected a number but found {token!r}", self.here())
        return float(token)

    def numbers(self, count: int) -> FloatArray:
        chunk = self.tokens[self.i:self.i + count]
        if len(chunk) == count:
            try:
                values = np.array(chunk, dtype=np.float64)
            except ValueError:
                pass
            else:
                if np.all(np.isfinite(values)) or all(token[0] in _NUMBER_START for token in chunk):
                    self.i += count
                    return values
        return np.array([self.number() for _ in range(count)], dtype=np.float64)

    # --- the file ----------------------------------------------------------------------

    def read(self) -> FlatPomdp:
        seen: set[str] = set()
        while (token := self.peek()) is not None and token in (
            "discount", "values", "states", "actions", "observations",
        ):
            self.take()
            self.expect_colon()
            seen.add(token)
            if token == "discount":
                self.discount = self.number()
            elif token == "values":
                value = self.take("reward or cost")
                if value not in ("reward", "cost"):
                    raise FormatError(f"values must be reward or cost, not {value!r}", self.here())
                self.cost = value == "cost"
            else:
                setattr(self, token, self._names())
        for needed in ("states", "actions", "observations"):
            if needed not in seen:
                raise FormatError(f"missing `{needed}:` in the preamble", SourceLocation(self.path, 1, 1))
        n_s, n_a, n_o = len(self.states), len(self.actions), len(self.observations)
        self.action_map = _Names(self.actions)
        self.state_map = _Names(self.states)
        self.observation_map = _Names(self.observations)
        self.initial = np.full(n_s, 1.0 / n_s)
        self.trans = _Writes((n_a, n_s, n_s))
        self.obs = _Writes((n_a, n_s, n_o))
        self.reward = _Writes((n_a, n_s, n_s, n_o))
        self._entries()
        trans = self.trans.resolve()
        obs = self.obs.resolve()
        reward = self._expected_rewards(trans, obs)
        model = FlatPomdp(
            discount=self.discount,
            states=tuple(self._assignments("state", self.states)),
            actions=tuple(self._action_names()),
            observations=tuple(self._assignments("observation", self.observations)),
            initial=self.initial,
            trans_a_s_s2=trans,
            obs_a_s2_o=obs,
            reward_a_s_s2=reward,
            filled_observation_rows=self._filled(),
        )
        check_model(model, tolerance=1e-5)
        return model

    def _entries(self) -> None:
        """All entries after the preamble; single cells without wildcards are read inline."""
        tokens, n = self.tokens, len(self.tokens)
        action, state, observation = self.action_map.get, self.state_map.get, self.observation_map.get
        t_index, t_values = self.trans.run_index.extend, self.trans.run_values.append
        o_index, o_values = self.obs.run_index.extend, self.obs.run_values.append
        trans, obs = self.trans, self.obs
        r_index, r_values = self.reward.run_index.extend, self.reward.run_values.append
        number_start = _NUMBER_START
        i = self.i
        while i < n:
            head = tokens[i]
            if (head == "T" or head == "O") and i + 7 < n and tokens[i + 1] == ":" == tokens[i + 3] == tokens[i + 5]:
                a = action(tokens[i + 2])
                s = state(tokens[i + 4])
                x = (state if head == "T" else observation)(tokens[i + 6])
                value = tokens[i + 7]
                if a is not None and s is not None and x is not None and value[0] in number_start:
                    if a < 0 or s < 0 or x < 0:
                        self._cell(trans if head == "T" else obs, (a, s, x), float(value), i)
                    elif head == "T":
                        t_index((a, s, x))
                        t_values(float(value))
                    else:
                        o_index((a, s, x))
                        o_values(float(value))
                    i += 8
                    continue
            elif head == "R" and i + 9 < n and tokens[i + 1] == ":" == tokens[i + 3] == tokens[i + 5] == tokens[i + 7]:
                a = action(tokens[i + 2])
                s = state(tokens[i + 4])
                s2 = state(tokens[i + 6])
                o = observation(tokens[i + 8])
                value = tokens[i + 9]
                if a is not None and s is not None and s2 is not None and o is not None and value[0] in number_start:
                    r_index((a, s, s2, o))
                    r_values(float(value))
                    i += 10
                    continue
            self.i = i
            self._entry()
            i = self.i
        self.i = i

    def _entry(self) -> None:
        token = self.take()
        if token == "start":
            self.initial = self._start()
        elif token == "T":
            self.expect_colon()
            self._matrix_entry(self.trans, self.state_map, "state")
        elif token == "O":
            self.expect_colon()
            self._matrix_entry(self.obs, self.observation_map, "observation")
        elif token == "R":
            self.expect_colon()
            self._reward_entry()
        elif not token[0].isalpha():
            raise FormatError(f"unexpected {token!r}", self.here())
        else:
            raise FormatError(f"unexpected {token!r}: expected start:, T:, O: or R:", self.here())

    # --- preamble --------------------------------------------------------------------

    def _names(self) -> list[str]:
        token = self.peek()
        if token is not None and token[0] in _NUMBER_START:
            self.take()
            count = int(float(token)) if np.isfinite(float(token)) else 0
            if count <= 0 or float(token) != count:
                raise FormatError(f"expected a positive count, found {token}", self.here())
            return [str(i) for i in range(count)]
        names: list[str] = []
        while (token := self.peek()) is not None and token[0].isalpha() and not self._keyword_ahead():
            self.take()
            names.append(token)
        if not names:
            raise FormatError("expected a count or a list of names", self.here(0) if token is not None else None)
        if len(set(names)) != len(names):
            raise FormatError("a name is listed twice", self.here(0) if token is not None else None)
        return names

    def _keyword_ahead(self) -> bool:
        if self.i + 1 < len(self.tokens):
            return self.tokens[self.i + 1] == ":" or self.tokens[self.i] == "start"
        return False

    def _start(self) -> FloatArray:
        n_s = len(self.states)
        token = self.take("`:`, include or exclude")
        if token in ("include", "exclude"):
            where = self.here()
            self.expect_colon()
            chosen = []
            while (nxt := self.peek()) is not None and (
                nxt[0] in _NUMBER_START or (nxt[0].isalpha() and not self._keyword_ahead() and nxt in self.state_map)
            ):
                self.take()
                chosen.append(self._index(nxt, self.state_map, "state"))
            vector = np.zeros(n_s)
            if token == "include":
                vector[chosen] = 1.0
            else:
                vector[:] = 1.0
                vector[chosen] = 0.0
            if vector.sum() == 0:
                raise FormatError("the start distribution is empty", where)
            return vector / vector.sum()
        if token != ":":
            raise FormatError(f"expected `:` after start, found {token!r}", self.here())
        nxt = self.peek()
        if nxt == "uniform":
            self.take()
            return np.full(n_s, 1.0 / n_s)
        if nxt is not None and nxt[0].isalpha():
            self.take()
            vector = np.zeros(n_s)
            vector[self._index(nxt, self.state_map, "state")] = 1.0
            return vector
        return self.numbers(n_s)

    # --- entries ---------------------------------------------------------------------

    def _index(self, token: str, names: _Names, what: str) -> int:
        """The index of the token just taken (not `*`)."""
        if token[0] in _NUMBER_START:
            value = float(token)
            if not value.is_integer() or not 0 <= value < names.count:
                raise FormatError(f"{what} index {token} is out of range", self.here())
            return int(value)
        found = names.get(token)
        if found is None or found < 0:
            raise FormatError(f"unknown {what} {token!r}", self.here())
        return found

    def _selector(self, names: _Names, what: str) -> int:
        """An index, or -1 for `*`."""
        token = self.take(what)
        if token == "*":
            return -1
        return self._index(token, names, what)

    def _check_size(self, count: int, table: str, start: int) -> None:
        """Refuse an entry (starting at token `start`) that sets more than `_MAX_CELLS` cells."""
        if count > _MAX_CELLS:
            raise FormatError(
                f"this entry sets {count} entries of {table} to nonzero values, more than the reader holds",
                self.t.location(start), notes=[f"the .pomdp reader stores at most {_MAX_CELLS} entries per entry of the file"],
            )

    def _matrix_entry(self, table: _Writes, third: _Names, what: str) -> None:
        """`T:` or `O:` (after the colon): a cell, a row, or a matrix."""
        name = "T" if table is self.trans else "O"
        where = self.i - 2
        a = self._selector(self.action_map, "action")
        n1, n2 = table.dims[1], table.dims[2]
        if self.peek() == ":":
            self.take()
            s = self._selector(self.state_map, "state")
            if self.peek() == ":":
                self.take()
                x = self._selector(third, what)
                self._cell(table, (a, s, x), self.number(), where)
                return
            table.clear((a, s, -1))
            if n2 <= _SMALL and (a >= 0 or table.dims[0] <= _SMALL) and (s >= 0 or n1 <= _SMALL):
                entries = [(k, v) for k, v in enumerate(self._short_row(n2)) if v != 0.0]
                for cell_a in range(table.dims[0]) if a < 0 else (a,):
                    for cell_s in range(n1) if s < 0 else (s,):
                        for k, v in entries:
                            table.run_index.extend((cell_a, cell_s, k))
                            table.run_values.append(v)
                return
            row = self._row(n2)
            nonzero = np.flatnonzero(row)
            ranges = table.ranges((a, s, -1))
            self._check_size(len(ranges[0]) * len(ranges[1]) * len(nonzero), name, where)
            cells = _product([ranges[0], ranges[1], nonzero])
            table.block(cells, np.tile(row[nonzero], len(ranges[0]) * len(ranges[1])))
            return
        token = self.peek()
        actions = table.ranges((a, -1, -1))[0]
        if token == "identity":
            self.take()
            if n1 != n2:
                raise FormatError("identity needs a square matrix", self.here())
            table.clear((a, -1, -1))
            diagonal = np.arange(n1, dtype=np.int64)
            cells = np.stack([np.repeat(actions, n1), np.tile(diagonal, len(actions)), np.tile(diagonal, len(actions))], axis=1)
            table.block(cells, np.array(1.0))
            return
        if token == "uniform":
            self.take()
            self._check_size(len(actions) * n1 * n2, name, where)
            table.block(_product(table.ranges((a, -1, -1))), np.array(1.0 / n2))
            return
        matrix = self.numbers(n1 * n2).reshape(n1, n2)
        table.clear((a, -1, -1))
        rows, columns = np.nonzero(matrix)
        self._check_size(len(actions) * len(rows), name, where)
        cells = np.stack([np.repeat(actions, len(rows)), np.tile(rows, len(actions)), np.tile(columns, len(actions))], axis=1)
        table.block(cells.astype(np.int64), np.tile(matrix[rows, columns], len(actions)))

    def _cell(self, table: _Writes, pattern: tuple[int, int, int], value: float, start: int) -> None:
        """`T: a : s : s2 value` or `O: a : s2 : o value` (-1 for `*`), starting at token `start`."""
        if min(pattern) >= 0:
            table.run_index.extend(pattern)
            table.run_values.append(value)
        elif value == 0.0:
            table.clear(pattern)
        else:
            axes = [range(n) if p < 0 else range(p, p + 1) for p, n in zip(pattern, table.dims, strict=True)]
            count = len(axes[0]) * len(axes[1]) * len(axes[2])
            self._check_size(count, "T" if table is self.trans else "O", start)
            if count <= _SMALL:
                for cell in itertools.product(*axes):
                    table.run_index.extend(cell)
                table.run_values.extend([value] * count)
            else:
                table.block(_product(table.ranges(pattern)), np.array(value))

    def _row(self, length: int) -> FloatArray:
        if self.peek() == "uniform":
            self.take()
            return np.full(length, 1.0 / length)
        return self.numbers(length)

    def _short_row(self, length: int) -> list[float]:
        """`_row` as a list, for short rows."""
        if self.peek() == "uniform":
            self.take()
            return [1.0 / length] * length
        return self._short_numbers(length)

    def _short_numbers(self, count: int) -> list[float]:
        """`numbers` as a list, for a few numbers."""
        chunk = self.tokens[self.i:self.i + count]
        if len(chunk) == count and all(token[0] in _NUMBER_START for token in chunk):
            self.i += count
            return [float(token) for token in chunk]
        return [self.number() for _ in range(count)]

    def _reward_entry(self) -> None:
        """`R:` (after the colon): patterns over (a, s, s2, o) with -1 for `*`."""
        n_s, n_o = len(self.states), len(self.observations)
        a = self._selector(self.action_map, "action")
        self.expect_colon()
        s = self._selector(self.state_map, "state")
        if self.peek() != ":":
            matrix = self.numbers(n_s * n_o)
            cells = _product([np.array([a]), np.array([s]), np.arange(n_s), np.arange(n_o)])
            self.reward.block(cells, matrix)
            return
        self.take()
        s2 = self._selector(self.state_map, "state")
        if self.peek() != ":":
            if n_o <= _SMALL:
                for o, value in enumerate(self._short_numbers(n_o)):
                    self.reward.run_index.extend((a, s, s2, o))
                    self.reward.run_values.append(value)
                return
            row = self.numbers(n_o)
            self.reward.block(_product([np.array([a]), np.array([s]), np.array([s2]), np.arange(n_o)]), row)
            return
        self.take()
        o = self._selector(self.observation_map, "observation")
        self.reward.run_index.extend((a, s, s2, o))
        self.reward.run_values.append(self.number())

    # --- rewards -----------------------------------------------------------------------

    def _expected_rewards(self, trans: SparseTensor3, obs: SparseTensor3) -> SparseTensor3:
        """R(s, a, s2) on the transitions T(s, a, s2) > 0 from the R entries (last one wins).

        Where the reward depends on the observation, R(s, a, s2) = Σ_o O(s2, a, o) R(s, a, s2, o)
        over the observations O gives; where it does not, the reward itself (exactly).
        """
        n_a, n_s, n_o = len(self.actions), len(self.states), len(self.observations)
        positive = trans.values > 0
        cells = trans.index[positive]
        patterns, values, _ = self.reward.cells()
        result = np.zeros(len(cells), dtype=np.float64)
        if len(patterns) and len(cells):
            by_observation = bool(np.any(patterns[:, 3] >= 0))
            if by_observation:
                # one query per (transition, observation with O(s2, a, o) > 0)
                rows = obs.index[:, 0] * n_s + obs.index[:, 1]
                wanted = cells[:, 0] * n_s + cells[:, 2]
                low = np.searchsorted(rows, wanted, side="left")
                counts = np.searchsorted(rows, wanted, side="right") - low
                owner = np.repeat(np.arange(len(cells)), counts)
                firsts = np.cumsum(counts) - counts
                position = np.repeat(low - firsts, counts) + np.arange(int(counts.sum()))
                queries = np.concatenate([cells[owner], obs.index[position, 2:3]], axis=1)
                probabilities = obs.values[position]
            else:
                queries = np.concatenate([cells, np.full((len(cells), 1), -1, dtype=np.int64)], axis=1)
            best = self._last_reward_entry(patterns, queries, (n_a, n_s, n_s, n_o))
            rewards = np.where(best >= 0, values[np.maximum(best, 0)], 0.0)
            if by_observation:
                some = counts > 0
                if np.any(some):
                    starts = firsts[some]
                    low_r = np.minimum.reduceat(rewards, starts)
                    high_r = np.maximum.reduceat(rewards, starts)
                    with np.errstate(invalid="ignore", over="ignore"):  # check_model reports inf and nan
                        expected = np.add.reduceat(probabilities * rewards, starts)
                    result[some] = np.where(low_r == high_r, low_r, expected)
            else:
                result = rewards
        if self.cost:
            result = -result
        keep = result != 0.0
        return SparseTensor3(trans.shape, cells[keep], result[keep].astype(np.float64, copy=False))

    @staticmethod
    def _last_reward_entry(patterns: IntArray, queries: IntArray, dims: tuple[int, ...]) -> IntArray:
        """For each query (a, s, s2, o), the number of the last pattern matching it, or -1."""
        best = np.full(len(queries), -1, dtype=np.int64)
        wild = patterns < 0
        shapes = wild[:, 0] | wild[:, 1] << 1 | wild[:, 2] << 2 | wild[:, 3] << 3
        numbers = np.arange(len(patterns), dtype=np.int64)
        for shape in np.unique(shapes).tolist():
            chosen = shapes == shape
            fixed = [axis for axis in range(4) if not shape >> axis & 1]
            if not fixed:
                best = np.maximum(best, numbers[chosen].max())
                continue
            keys, last = _last_per_key(_key(patterns[chosen], dims, fixed), numbers[chosen])
            best = np.maximum(best, _lookup(keys, last, _key(queries, dims, fixed)))
        return best

    # --- pbcp-dd annotations ---------------------------------------------------------------

    def _marked(self, kind: str) -> dict[int, str]:
        found: dict[int, str] = {}
        prefix = kind + " "
        for mark in self.t.marks:
            if not mark.startswith(prefix):
                continue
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
            if not mark.startswith("filled"):
                continue
            parts = mark.split()
            if len(parts) == 3 and parts[0] == "filled" and parts[1].isdigit() and parts[2].isdigit():
                rows.append((int(parts[1]), int(parts[2])))
        return tuple(rows)


def read_cassandra(text: str, path: str = "<input>") -> FlatPomdp:
    """Parse a `.pomdp` text into a flat model (rows must sum to one within 1e-5, as in SARSOP)."""
    return _Reader(text, path).read()


def load_cassandra(path: str | Path) -> FlatPomdp:
    """Read a `.pomdp` file."""
    text = read_text(path)
    return read_cassandra(text, str(path))
