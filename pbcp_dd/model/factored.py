"""The factored POMDP: state and observation variables with conditional probability tables.

A state variable is a fluent constant, or several fluents merged into one *compound*
variable when their next values are correlated given the state and the action (they share
a pf constant or a joint constraint): then no CPT needs a parent in its own time slice,
which SARSOP forbids for hidden variables.  Each CPT lists only the parents it really
depends on.  The reward is a sum of terms, each over its own parents.

Parents name a slice: ``Parent(Slice.ACTION)``, ``Parent(Slice.STATE, v)`` (the current value
of state variable v) or ``Parent(Slice.NEXT, v)`` (its next value).  A table's array has one axis
per parent, in order, and for CPTs a last axis over the child's values.
"""

from __future__ import annotations

import enum
import itertools
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ..errors import ModelError
from .check import ROW_TOLERANCE, check_model
from .flat import Assignment, FlatPomdp
from .sparse import SparseTensor3

ACTION = "action"


class Slice(enum.Enum):
    """The time slice a parent of a table lives in."""

    ACTION = "action"
    STATE = "state"
    """The current value of a state variable (time step i)."""
    NEXT = "next"
    """The next value of a state variable (time step i + 1)."""


@dataclass(frozen=True)
class Variable:
    """A state or observation variable: one constant, or a compound of several.

    `assignments[i]` gives, for value i, the value of each constant in `constants`.
    """

    name: str
    values: tuple[str, ...]
    constants: tuple[str, ...]
    assignments: tuple[tuple[str, ...], ...]
    fully_observable: bool = False

    @property
    def size(self) -> int:
        return len(self.values)

    @property
    def is_compound(self) -> bool:
        return len(self.constants) > 1


@dataclass(frozen=True)
class Parent:
    """A parent of a table: the action, or a state variable now (`state`) or next (`next`)."""

    slice: Slice
    variable: str = ACTION

    def __post_init__(self) -> None:
        if not isinstance(self.slice, Slice):
            raise TypeError(f"Parent.slice must be a Slice, not {self.slice!r}")

    def __str__(self) -> str:
        return ACTION if self.slice is Slice.ACTION else f"{self.variable}@{0 if self.slice is Slice.STATE else 1}"

    @staticmethod
    def state(variable: str) -> Parent:
        """The current value of `variable`."""
        return Parent(Slice.STATE, variable)

    @staticmethod
    def next(variable: str) -> Parent:
        """The next value of `variable`."""
        return Parent(Slice.NEXT, variable)


ACTION_PARENT = Parent(Slice.ACTION)


@dataclass(frozen=True, eq=False)
class ActionCase:
    """The rows of a table shared by some actions, over the parents they depend on.

    `parents` are a subsequence of the table's parents after the action; `values` has one axis
    per parent and, for a CPT, a last axis over the child's values."""

    actions: tuple[int, ...]
    parents: tuple[Parent, ...]
    values: npt.NDArray[np.float64]

    def __post_init__(self) -> None:
        values = np.array(self.values, dtype=np.float64)
        values.flags.writeable = False
        object.__setattr__(self, "values", values)


@dataclass(frozen=True, eq=False)
class SparseEntries:
    """The nonzero cells of a table: `coordinates[i]` (one index per axis) holds `amounts[i]`;
    the coordinates are distinct and in C order."""

    shape: tuple[int, ...]
    coordinates: npt.NDArray[np.int64]
    amounts: npt.NDArray[np.float64]

    def dense(self) -> npt.NDArray[np.float64]:
        """The whole array, zero outside the cells."""
        array = np.zeros(self.shape, dtype=np.float64)
        if len(self.amounts):
            array[tuple(self.coordinates.T)] = self.amounts
        return array


class Table:
    """A CPT (`child` set, last axis over its values) or a reward term (`child` None).

    The array `values` has one axis per parent.  A large table can be given without it:
    per action (`cases`, with the full `shape`: the actions that share rows, each case over
    the parents it needs; the action is then the first parent) or by its nonzero cells
    (`sparse`).  `values` is then built when first read, so every consumer sees the same
    array; the POMDPX writer, the checks and the statistics read the compact form and never
    build it (a dialog with 8,000 deliveries has observation tables of 400 million cells)."""

    __slots__ = ("_case_of", "_shape", "_values", "cases", "child", "parents", "sparse")
    parents: tuple[Parent, ...]
    child: str | None
    cases: tuple[ActionCase, ...] | None
    sparse: SparseEntries | None
    _shape: tuple[int, ...]
    _values: npt.NDArray[np.float64] | None
    _case_of: dict[int, int] | None

    def __init__(self, parents: Sequence[Parent], values: npt.ArrayLike | None = None, child: str | None = None, *,
                 cases: Sequence[ActionCase] | None = None, shape: Sequence[int] | None = None,
                 sparse: SparseEntries | None = None) -> None:
        given = sum(x is not None for x in (values, cases, sparse))
        if given != 1:
            raise TypeError("a Table takes exactly one of values, cases and sparse")
        parents = tuple(parents)
        dense = None
        if values is not None:
            dense = np.array(values, dtype=np.float64)
            dense.flags.writeable = False
            full = tuple(dense.shape)
        elif sparse is not None:
            full = tuple(sparse.shape)
        else:
            if not parents or parents[0] != ACTION_PARENT or shape is None:
                raise TypeError("a Table given per action has the action as its first parent and a shape")
            full = tuple(shape)
        setter = object.__setattr__
        setter(self, "parents", parents)
        setter(self, "child", child)
        setter(self, "cases", None if cases is None else tuple(cases))
        setter(self, "sparse", sparse)
        setter(self, "_shape", full)
        setter(self, "_values", dense)
        setter(self, "_case_of", None)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"Table is immutable (cannot set {name})")

    def __reduce__(self) -> tuple[object, ...]:
        # pickle and copy rebuild through the constructor (the slots are not settable)
        if self.cases is not None:
            return (_table_per_action, (self.parents, self.child, self.cases, self._shape))
        if self.sparse is not None:
            return (_table_sparse, (self.parents, self.child, self.sparse))
        return (Table, (self.parents, self._values, self.child))

    def __repr__(self) -> str:
        form = "per action" if self.cases is not None else "sparse" if self.sparse is not None else "dense"
        return f"Table(parents={[str(p) for p in self.parents]}, child={self.child!r}, {form})"

    @property
    def is_dense(self) -> bool:
        """Whether the table was given as one array (not per action nor by its nonzero cells)."""
        return self.cases is None and self.sparse is None

    @property
    def shape(self) -> tuple[int, ...]:
        """The shape of `values` (known without building it)."""
        return self._shape

    @property
    def values(self) -> npt.NDArray[np.float64]:
        """The whole array (built from the cases or the sparse cells the first time)."""
        if self._values is None:
            dense = self._build()
            dense.flags.writeable = False
            object.__setattr__(self, "_values", dense)
        assert self._values is not None
        return self._values

    def stored_entries(self) -> int:
        """The numbers the table holds: its size, or those of its cases or nonzero cells."""
        if self.sparse is not None:
            return len(self.sparse.amounts)
        if self.cases is not None:
            return sum(int(c.values.size) for c in self.cases)
        return int(np.prod(self._shape, dtype=np.int64))

    def block(self, action: int) -> npt.NDArray[np.float64]:
        """The rows of `action` over the parents after the action (and the child), read-only
        (a broadcast view for a table given per action); the first parent is the action."""
        if self.cases is not None:
            return self.expanded(self.cases[self.case_of(action)])
        return self.values[action]

    def case_of(self, action: int) -> int:
        """The index of the case that holds `action`'s rows (a table given per action)."""
        if self._case_of is None:
            assert self.cases is not None
            object.__setattr__(self, "_case_of", {a: k for k, case in enumerate(self.cases) for a in case.actions})
        assert self._case_of is not None
        return self._case_of[action]

    def expanded(self, case: ActionCase) -> npt.NDArray[np.float64]:
        """`case.values` as a read-only view over all the parents after the action."""
        rest = self.parents[1:]
        tail = case.values.shape[len(case.parents):]
        axes = [case.values.shape[case.parents.index(p)] if p in case.parents else 1 for p in rest]
        return np.broadcast_to(case.values.reshape((*axes, *tail)), self._shape[1:])

    def _build(self) -> npt.NDArray[np.float64]:
        if self.sparse is not None:
            return self.sparse.dense()
        dense = np.zeros(self._shape, dtype=np.float64)
        assert self.cases is not None
        for case in self.cases:
            dense[list(case.actions)] = self.expanded(case)
        return dense

    def index(self, action: int, now: Sequence[int] | None, nxt: Sequence[int] | None,
              position: Mapping[str, int]) -> tuple[int, ...]:
        """The index of the row for `action` and the state values `now` / next `nxt` (value
        indices of the state variables, placed by `position`); each is needed only where a
        parent is of its slice."""
        index = []
        for parent in self.parents:
            if parent.slice is Slice.ACTION:
                index.append(action)
            elif parent.slice is Slice.STATE:
                assert now is not None
                index.append(now[position[parent.variable]])
            else:
                assert nxt is not None
                index.append(nxt[position[parent.variable]])
        return tuple(index)


def _table_per_action(parents: tuple[Parent, ...], child: str | None, cases: tuple[ActionCase, ...],
                      shape: tuple[int, ...]) -> Table:
    return Table(parents, None, child, cases=cases, shape=shape)


def _table_sparse(parents: tuple[Parent, ...], child: str | None, sparse: SparseEntries) -> Table:
    return Table(parents, None, child, sparse=sparse)


@dataclass(frozen=True, eq=False)
class FactoredPomdp:
    """A POMDP given by CPTs over state variables, observation variables and reward terms."""

    discount: float
    actions: tuple[str, ...]
    state_variables: tuple[Variable, ...]
    observation_variables: tuple[Variable, ...]
    initial: tuple[Table, ...]
    transitions: tuple[Table, ...]
    observations: tuple[Table, ...]
    rewards: tuple[Table, ...]
    notes: tuple[str, ...] = field(default=(), compare=False)
    filled_observation_rows: int = field(default=0, compare=False)
    """Rows (a, s') Definition 1 leaves undefined (s' never reached under a) that the
    observation tables give the all-NA observation, as the flat model does."""

    def state_variable(self, name: str) -> Variable:
        return next(v for v in self.state_variables if v.name == name)

    def observation_variable(self, name: str) -> Variable:
        return next(v for v in self.observation_variables if v.name == name)

    def size(self, parent: Parent) -> int:
        if parent.slice is Slice.ACTION:
            return len(self.actions)
        return self.state_variable(parent.variable).size

    @property
    def state_space_size(self) -> int:
        return int(np.prod([v.size for v in self.state_variables], dtype=np.float64))

    def table_entries(self) -> int:
        """The numbers all tables hold (cells, or those of their cases or nonzero cells)."""
        return sum(t.stored_entries() for t in (*self.initial, *self.transitions, *self.observations, *self.rewards))


def check_factored(model: FactoredPomdp, tolerance: float = ROW_TOLERANCE) -> None:
    """Raise ModelError unless shapes, parents and distributions are consistent."""
    states = {v.name: v for v in model.state_variables}
    observations = {v.name: v for v in model.observation_variables}
    if not model.actions:
        raise ModelError("the factored model has no actions")

    def check_table(table: Table, kind: str, allowed: set[Slice], children: dict[str, Variable] | None) -> None:
        for parent in table.parents:
            if parent.slice not in allowed:
                raise ModelError(f"the {kind} table of {table.child} has a parent {parent} in a slice it may not use",
                                 notes=["transitions depend on the action and the previous state, observations also "
                                        "on the next state; a parent in the same slice (SARSOP's intra-slice "
                                        "parents) is not read"])
            if parent.slice is not Slice.ACTION and parent.variable not in states:
                raise ModelError(f"unknown state variable {parent.variable} among the parents of {table.child}")
        shape = tuple(model.size(p) for p in table.parents)
        if children is not None:
            if table.child not in children:
                raise ModelError(f"unknown variable {table.child} in the {kind} function")
            shape = (*shape, children[table.child].size)
        if table.shape != shape:
            raise ModelError(f"the {kind} table of {table.child} has shape {table.shape}, expected {shape}")
        for actions, parents, values in _parts(table):
            check_part(table, kind, children is not None, actions, parents, values)

    def check_part(table: Table, kind: str, distribution: bool, actions: Sequence[int] | None,
                   parents: Sequence[Parent], values: npt.NDArray[np.float64]) -> None:
        """One array of a table: the whole of it, one case (`actions`, over `parents`) or the
        nonzero cells (`parents` empty, a flat vector)."""
        if not np.all(np.isfinite(values)):
            raise ModelError(f"the {kind} table of {table.child} has a value that is not finite")
        if not distribution:
            return
        if np.any(values < 0):
            raise ModelError(f"the {kind} table of {table.child} has a negative probability")
        sums = values.sum(axis=-1)
        bad = np.argwhere(np.abs(sums - 1.0) > tolerance)
        if len(bad):
            index = tuple(int(i) for i in bad[0])
            pairs = [] if actions is None else [f"action={model.actions[actions[0]]}"]
            pairs += [f"{p}={_parent_value(model, p, i)}" for p, i in zip(parents, index, strict=True)]
            raise ModelError(f"the {kind} row of {table.child} for {{{', '.join(pairs)}}} sums to "
                             f"{float(sums[index])!r}, not 1")

    for kind, tables, allowed, children in (
        ("initial", model.initial, {Slice.STATE}, states),
        ("transition", model.transitions, {Slice.ACTION, Slice.STATE}, states),
        ("observation", model.observations, {Slice.ACTION, Slice.NEXT}, observations),
    ):
        seen = [t.child for t in tables]
        if sorted(seen) != sorted(children):  # type: ignore[type-var]
            raise ModelError(f"the {kind} function needs exactly one table per variable")
        for table in tables:
            check_table(table, kind, allowed, children)
    for table in model.rewards:
        check_table(table, "reward", {Slice.ACTION, Slice.STATE, Slice.NEXT}, None)


def _parts(table: Table) -> Iterator[tuple[Sequence[int] | None, Sequence[Parent], npt.NDArray[np.float64]]]:
    """The arrays a table is given by, with the actions and parents they are over."""
    if table.sparse is not None:
        if table.child is not None:
            raise ModelError(f"the table of {table.child} is a distribution: give it whole or per action, not sparse")
        entries = table.sparse
        coordinates = entries.coordinates
        if coordinates.shape != (len(entries.amounts), len(entries.shape)) or (
                len(coordinates) and (coordinates.min() < 0 or np.any(coordinates.max(axis=0) >= entries.shape))):
            raise ModelError("the sparse cells of a reward table lie outside its shape")
        if len(coordinates) > 1:
            cells = np.ravel_multi_index(tuple(coordinates.T), entries.shape)
            if not np.all(np.diff(cells) > 0):
                raise ModelError("the sparse cells of a reward table are not distinct and in C order")
        yield None, (), entries.amounts
    elif table.cases is not None:
        seen = sorted(a for case in table.cases for a in case.actions)
        if seen != list(range(table.shape[0])):
            raise ModelError(f"the cases of the table of {table.child} do not give every action exactly once")
        rest = list(table.parents[1:])
        tail = table.shape[len(table.parents):]
        for case in table.cases:
            positions = [rest.index(p) if p in rest else -1 for p in case.parents]
            if -1 in positions or positions != sorted(set(positions)):
                raise ModelError(f"a case of the table of {table.child} has parents that are not among the "
                                 "table's, in its order")
            expected = (*(table.shape[1 + i] for i in positions), *tail)
            if case.values.shape != expected:
                raise ModelError(f"a case of the table of {table.child} has shape {case.values.shape}, "
                                 f"expected {expected}")
            yield case.actions, case.parents, case.values
    else:
        yield None, table.parents, table.values


def _parent_value(model: FactoredPomdp, parent: Parent, index: int) -> str:
    if parent.slice is Slice.ACTION:
        return model.actions[index]
    return model.state_variable(parent.variable).values[index]


# ---------------------------------------------------------------------------------------
# Flattening
# ---------------------------------------------------------------------------------------


def flatten(
    model: FactoredPomdp,
    states: Sequence[Assignment] | None = None,
    observations: Sequence[Assignment] | None = None,
    filled_observation_rows: Sequence[tuple[int, int]] = (),
) -> FlatPomdp:
    """The flat POMDP of a factored one.

    `states` and `observations` (assignments to the constants) restrict the product spaces,
    for instance to the S and Ω of Definition 1; by default every combination is a state.
    """
    state_names = [v.name for v in model.state_variables]
    if states is None:
        state_values = list(itertools.product(*(range(v.size) for v in model.state_variables)))
        states = [_assignment(model.state_variables, values) for values in state_values]
    else:
        state_values = [_values_of(model.state_variables, s) for s in states]
    if observations is None:
        observation_values = list(itertools.product(*(range(v.size) for v in model.observation_variables)))
        observations = [_assignment(model.observation_variables, values) for values in observation_values]
    else:
        observation_values = [_values_of(model.observation_variables, o) for o in observations]
    state_index = {values: i for i, values in enumerate(state_values)}
    observation_index = {values: i for i, values in enumerate(observation_values)}
    position = {name: i for i, name in enumerate(state_names)}
    n_s, n_a, n_o = len(states), len(model.actions), len(observations)

    def lookup(table: Table, action: int, now: Sequence[int] | None, nxt: Sequence[int] | None) -> npt.NDArray[np.float64]:
        return table.values[table.index(action, now, nxt, position)]

    by_child = {t.child: t for t in model.transitions}
    transition_tables = [by_child[name] for name in state_names]
    trans: dict[tuple[int, int, int], float] = {}
    for a in range(n_a):
        for s, now in enumerate(state_values):
            rows = [lookup(t, a, now, None) for t in transition_tables]
            for target, p in _joint_row(rows, state_index, "the factored transition leads outside the given states"):
                trans[a, s, target] = p
    reward: dict[tuple[int, int, int], float] = {}
    for (a, s, s2) in trans:
        total = sum(float(lookup(t, a, state_values[s], state_values[s2])) for t in model.rewards)
        if total:
            reward[a, s, s2] = total
    by_observation = {t.child: t for t in model.observations}
    observation_tables = [by_observation[v.name] for v in model.observation_variables]
    obs: dict[tuple[int, int, int], float] = {}
    for a in range(n_a):
        for s2, nxt in enumerate(state_values):
            rows = [lookup(t, a, None, nxt) for t in observation_tables]
            for target, p in _joint_row(rows, observation_index,
                                        "the factored observation function leaves the given observations"):
                obs[a, s2, target] = p
    by_initial = {t.child: t for t in model.initial}
    initial = np.zeros(n_s, dtype=np.float64)
    for s, now in enumerate(state_values):
        p = 1.0
        for name in state_names:
            table = by_initial[name]
            p *= float(lookup(table, 0, now, None)[now[position[name]]])
        initial[s] = p
    flat = FlatPomdp(
        discount=model.discount,
        states=tuple(states),
        actions=model.actions,
        observations=tuple(observations),
        initial=initial,
        trans_a_s_s2=SparseTensor3.from_entries((n_a, n_s, n_s), trans),
        obs_a_s2_o=SparseTensor3.from_entries((n_a, n_s, n_o), obs),
        reward_a_s_s2=SparseTensor3.from_entries((n_a, n_s, n_s), reward),
        filled_observation_rows=tuple(filled_observation_rows),
        state_constants=tuple(c for v in model.state_variables for c in v.constants),
        observation_constants=tuple(c for v in model.observation_variables for c in v.constants),
    )
    check_model(flat)
    return flat



def _joint_row(rows: Sequence[np.ndarray], index: Mapping[tuple[int, ...], int], outside: str) -> Iterator[tuple[int, float]]:
    """The nonzero entries of the product of independent per-variable rows, as (index of
    the joint value, probability); mass on joint values outside `index` is an error."""
    supports = [np.nonzero(row)[0] for row in rows]
    for choice in itertools.product(*supports):
        p = float(np.prod([row[v] for row, v in zip(rows, choice, strict=True)]))
        target = index.get(tuple(int(v) for v in choice))
        if target is None:
            if p > ROW_TOLERANCE:
                raise ModelError(f"{outside} (probability {p})")
            continue
        if p:
            yield target, p

def _assignment(variables: Sequence[Variable], values: Sequence[int]) -> Assignment:
    pairs: list[tuple[str, str]] = []
    for variable, value in zip(variables, values, strict=True):
        pairs.extend(zip(variable.constants, variable.assignments[value], strict=True))
    return tuple(pairs)


def _values_of(variables: Sequence[Variable], assignment: Assignment) -> tuple[int, ...]:
    lookup = dict(assignment)
    values = []
    for variable in variables:
        wanted = tuple(lookup[c] for c in variable.constants)
        try:
            values.append(variable.assignments.index(wanted))
        except ValueError:
            raise ModelError(f"{variable.name} has no value for {dict(zip(variable.constants, wanted, strict=True))}") from None
    return tuple(values)
