"""The reader of Cassandra's `.pomdp` format (the whole format).

Counts or names, `start:` as a vector, `uniform`, a state, `include:` or `exclude:` lists;
`T`, `O` and `R` entries with `*` wildcards, rows, matrices, `uniform` and `identity`; later
entries overwrite earlier ones, as in Cassandra's and SARSOP's parsers (resolved by
:mod:`.cells`).  Rewards that depend on the observation are turned into
R(s, a, s2) = Σ_o O(s2, a, o) R(s, a, s2, o), which every solver sees the same way.
Single cells without wildcards are read inline, so flat models of 10^5 states load in
seconds.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from ...errors import FormatError, SourceLocation
from ...model.check import RowSumError, check_model
from ...model.flat import FlatPomdp
from ...model.sparse import FloatArray, SparseTensor3
from ..files import read_text
from .cells import Writes, expected_rewards, index_product
from .marks import action_names, assignments, filled_rows
from .tokens import NUMBER_START, Tokens


def _is_number(token: str) -> bool:
    """A number token (a lone sign is one only with the number after it: see `number`)."""
    return token[0] in NUMBER_START and token not in ("-", "+")


_SECTIONS = frozenset({"discount", "values", "states", "actions", "observations", "start", "T", "O", "R"})
"""Keywords that start a section of the file, not names."""

_SMALL = 64
"""Entries with a wildcard that set at most this many cells are expanded without numpy."""

_MAX_CELLS = 50_000_000
"""Most cells one entry of a file may set to nonzero values (a `uniform` matrix, or a wildcard
with a nonzero value, sets a whole block of cells)."""


_MAX_COUNT = 1_000_000
"""Most states (actions, observations) a count in the preamble may declare: a flat model
keeps a name and an index per state, about 1 KiB each with the tables' indexes (10^8 took
the reader past 11 GB before it had read a single entry)."""


class _Names(dict[str, int]):
    """Position of each name and of each index as written (``"3"``); ``"*"`` gives -1."""

    def __init__(self, names: list[str]) -> None:
        super().__init__((name, i) for i, name in enumerate(names))
        self.update((str(i), i) for i in range(len(names)))
        self["*"] = -1
        self.count = len(names)


class _Reader:
    """A recursive-descent reader over the tokens, one method per part of the grammar."""

    def __init__(self, text: str, path: str) -> None:
        self.t = Tokens(text, path)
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
        if token[0] not in NUMBER_START:
            raise FormatError(f"expected a number but found {token!r}", self.here())
        if token in ("-", "+"):  # the grammar allows a sign apart from its number (`- 5`)
            following = self.take("a number")
            if following[0] not in NUMBER_START or following[0] in "+-":
                raise FormatError(f"expected a number after {token!r} but found {following!r}", self.here())
            token += following
        try:
            return float(token)
        except ValueError:
            raise FormatError(f"{token!r} is not a number", self.here()) from None

    def numbers(self, count: int) -> FloatArray:
        chunk = self.tokens[self.i:self.i + count]
        if len(chunk) == count:
            try:
                values = np.array(chunk, dtype=np.float64)
            except ValueError:
                pass
            else:
                if np.all(np.isfinite(values)) or all(token[0] in NUMBER_START for token in chunk):
                    self.i += count
                    return values
        return np.array([self.number() for _ in range(count)], dtype=np.float64)

    # --- the file ----------------------------------------------------------------------

    def read(self) -> FlatPomdp:
        seen: set[str] = set()
        while (token := self.peek()) is not None and token in (
            "discount", "values", "states", "actions", "observations",
        ):
            where = self.here(0)
            self.take()
            self.expect_colon()
            if token in seen:
                raise FormatError(f"{token}: is given twice in the preamble", where,
                                  notes=["each of discount:, values:, states:, actions: and observations: "
                                         "is given once"])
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
                token = self.peek()
                if token is not None and token not in _SECTIONS:
                    # `discount: 0.9 0.8`: the preamble stopped at a token that starts nothing
                    raise FormatError(f"unexpected {token!r} in the preamble: expected discount:, values:, "
                                      "states:, actions: or observations:", self.here(0))
                where = self.here(0) if token is not None else SourceLocation(self.path, 1, 1)
                raise FormatError(f"missing `{needed}:` in the preamble", where)
        n_s, n_a, n_o = len(self.states), len(self.actions), len(self.observations)
        self.action_map = _Names(self.actions)
        self.state_map = _Names(self.states)
        self.observation_map = _Names(self.observations)
        self.initial = np.full(n_s, 1.0 / n_s)
        self.trans = Writes((n_a, n_s, n_s))
        self.obs = Writes((n_a, n_s, n_o))
        self.reward = Writes((n_a, n_s, n_s, n_o))
        self._entries()
        trans = self.trans.resolve()
        obs = self.obs.resolve()
        reward = expected_rewards(self.reward, trans, obs, cost=self.cost)
        model = FlatPomdp(
            discount=self.discount,
            states=tuple(assignments(self.t.marks, "state", self.states)),
            actions=tuple(action_names(self.t.marks, self.actions)),
            observations=tuple(assignments(self.t.marks, "observation", self.observations)),
            initial=self.initial,
            trans_a_s_s2=trans,
            obs_a_s2_o=obs,
            reward_a_s_s2=reward,
            filled_observation_rows=filled_rows(self.t.marks),
            notes=("`values: cost`: the R entries are costs, read as negative rewards (SARSOP's pomdpsol "
                   "ignores the line and reads them as rewards)",) if self.cost else (),
        )
        self._check_probabilities("T", trans)
        self._check_probabilities("O", obs)
        try:
            check_model(model, tolerance=1e-5)
        except RowSumError as error:
            raise self._located(error) from None
        return model

    def _located(self, error: RowSumError) -> FormatError:
        """A row of T or O that does not sum to one (within 1e-5, as in SARSOP), reported at
        the last statement that sets an entry of the row."""
        notes = [f"{error.count} row(s) of {error.table} are off by more than 1e-05",
                 "pbcp-dd never renormalizes a distribution"]
        where = self._last_statement(error.table, error.action, error.state)
        if where is not None:
            notes.insert(0, f"this is the last `{error.table}:` statement that sets an entry of that row")
        role = "state" if error.table == "T" else "next state"
        return FormatError(f"the {error.table} row of action {self.actions[error.action]} in {role} "
                           f"{self.states[error.state]} sums to {error.total:.10g}, not 1", where, notes=notes)

    def _check_probabilities(self, kind: str, table: SparseTensor3) -> None:
        """Every entry of T or O is a probability, reported at the last statement that sets
        an entry of its row (the row check would only say that the row's sum is off, or
        nothing, where another entry makes up for it)."""
        values = table.values
        bad = ~np.isfinite(values) | (values < 0) | (values > 1.0 + 1e-5)
        if not np.any(bad):
            return
        a, s, x = (int(v) for v in table.index[int(np.argmax(bad))])
        last = self.states[x] if kind == "T" else self.observations[x]
        role, what = ("state", "next state") if kind == "T" else ("next state", "observation")
        raise FormatError(f"the {kind} entry of action {self.actions[a]}, {role} {self.states[s]}, {what} {last} is "
                          f"{float(values[int(np.argmax(bad))])!r}, not a probability",
                          self._last_statement(kind, a, s),
                          notes=["probabilities lie between 0 and 1 (pbcp-dd never renormalizes a distribution)"])

    def _last_statement(self, kind: str, a: int, s: int) -> SourceLocation | None:
        """The last `kind:` statement (T or O) whose action and first state selector cover
        (a, s); a statement without a state selector (a matrix) covers every row."""
        tokens, found = self.tokens, None
        for i in range(len(tokens) - 2):
            if tokens[i] != kind or tokens[i + 1] != ":":
                continue
            if self.action_map.get(tokens[i + 2], -2) not in (-1, a):
                continue
            if i + 4 < len(tokens) and tokens[i + 3] == ":" and self.state_map.get(tokens[i + 4], -2) not in (-1, s):
                continue
            found = i
        return None if found is None else self.t.location(found)

    def _entries(self) -> None:
        """All entries after the preamble; single cells without wildcards are read inline."""
        tokens, n = self.tokens, len(self.tokens)
        action, state, observation = self.action_map.get, self.state_map.get, self.observation_map.get
        t_index, t_values = self.trans.run_index.extend, self.trans.run_values.append
        o_index, o_values = self.obs.run_index.extend, self.obs.run_values.append
        trans, obs = self.trans, self.obs
        r_index, r_values = self.reward.run_index.extend, self.reward.run_values.append
        i = self.i
        while i < n:
            head = tokens[i]
            if (head == "T" or head == "O") and i + 7 < n and tokens[i + 1] == ":" == tokens[i + 3] == tokens[i + 5]:
                a = action(tokens[i + 2])
                s = state(tokens[i + 4])
                x = (state if head == "T" else observation)(tokens[i + 6])
                value = tokens[i + 7]
                if a is not None and s is not None and x is not None and _is_number(value):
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
                if a is not None and s is not None and s2 is not None and o is not None and _is_number(value):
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
        elif _is_number(token):
            raise FormatError(f"unexpected number {token!r}: expected start:, T:, O: or R:", self.here(),
                              notes=["the entry before it has more numbers than it needs (a row or a matrix "
                                     "too long), or a `T:`, `O:` or `R:` is missing before this one"])
        elif not token[0].isalpha():
            raise FormatError(f"unexpected {token!r}", self.here())
        else:
            raise FormatError(f"unexpected {token!r}: expected start:, T:, O: or R:", self.here())

    # --- preamble --------------------------------------------------------------------

    def _names(self) -> list[str]:
        token = self.peek()
        if token is not None and token[0] in NUMBER_START:
            self.take()
            count = int(float(token)) if np.isfinite(float(token)) else 0
            if count <= 0 or float(token) != count:
                raise FormatError(f"expected a positive count, found {token}", self.here())
            if count > _MAX_COUNT:
                raise FormatError(
                    f"{token} is more than a flat model can hold (at most {_MAX_COUNT:,} states, actions or "
                    "observations)", self.here(),
                    notes=["a flat model names and indexes every state; write a model this large as factored "
                           "POMDPX, whose variables keep it compact"])
            return [str(i) for i in range(count)]
        names: list[str] = []
        while (token := self.peek()) is not None and token[0].isalpha() and not self._keyword_ahead():
            self.take()
            if token in names:
                raise FormatError(f"the name {token!r} is listed twice", self.here(),
                                  notes=["every state, action and observation needs a name of its own"])
            names.append(token)
        if not names:
            raise FormatError("expected a count or a list of names", self.here(0) if token is not None else None)
        return names

    def _keyword_ahead(self) -> bool:
        """The next token starts a section (a keyword followed by `:`, or `start`)."""
        if self.i + 1 < len(self.tokens):
            return self.tokens[self.i + 1] == ":" or self.tokens[self.i] == "start"
        return False

    def _start(self) -> FloatArray:
        n_s = len(self.states)
        token = self.take("`:`, include or exclude")
        if token in ("include", "exclude"):
            where = self.here(0)
            self.expect_colon()
            chosen = []
            while (nxt := self.peek()) is not None and (
                nxt[0] in NUMBER_START or (nxt[0].isalpha() and not self._keyword_ahead() and nxt not in _SECTIONS)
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
        if _is_number(token):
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

    def _matrix_entry(self, table: Writes, third: _Names, what: str) -> None:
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
            reset = name == "T" and self.peek() == "reset"
            if reset:  # the row is the start distribution (pomdp-solve's reset)
                self.take()
            if not reset and n2 <= _SMALL and (a >= 0 or table.dims[0] <= _SMALL) and (s >= 0 or n1 <= _SMALL):
                entries = [(k, v) for k, v in enumerate(self._short_row(n2)) if v != 0.0]
                for cell_a in range(table.dims[0]) if a < 0 else (a,):
                    for cell_s in range(n1) if s < 0 else (s,):
                        for k, v in entries:
                            table.run_index.extend((cell_a, cell_s, k))
                            table.run_values.append(v)
                return
            row = self.initial.copy() if reset else self._row(n2)
            nonzero = np.flatnonzero(row)
            ranges = table.ranges((a, s, -1))
            self._check_size(len(ranges[0]) * len(ranges[1]) * len(nonzero), name, where)
            cells = index_product([ranges[0], ranges[1], nonzero])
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
            table.block(index_product(table.ranges((a, -1, -1))), np.array(1.0 / n2))
            return
        matrix = self.numbers(n1 * n2).reshape(n1, n2)
        table.clear((a, -1, -1))
        rows, columns = np.nonzero(matrix)
        self._check_size(len(actions) * len(rows), name, where)
        cells = np.stack([np.repeat(actions, len(rows)), np.tile(rows, len(actions)), np.tile(columns, len(actions))], axis=1)
        table.block(cells.astype(np.int64), np.tile(matrix[rows, columns], len(actions)))

    def _cell(self, table: Writes, pattern: tuple[int, int, int], value: float, start: int) -> None:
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
                table.block(index_product(table.ranges(pattern)), np.array(value))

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
        if len(chunk) == count and all(_is_number(token) for token in chunk):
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
            cells = index_product([np.array([a]), np.array([s]), np.arange(n_s), np.arange(n_o)])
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
            self.reward.block(index_product([np.array([a]), np.array([s]), np.array([s2]), np.arange(n_o)]), row)
            return
        self.take()
        o = self._selector(self.observation_map, "observation")
        self.reward.run_index.extend((a, s, s2, o))
        self.reward.run_values.append(self.number())


def read_cassandra(text: str, path: str = "<input>") -> FlatPomdp:
    """Parse a `.pomdp` text into a flat model (rows must sum to one within 1e-5, as in SARSOP)."""
    return _Reader(text, path).read()


def load_cassandra(path: str | Path) -> FlatPomdp:
    """Read a `.pomdp` file."""
    text = read_text(path)
    return read_cassandra(text, str(path))
