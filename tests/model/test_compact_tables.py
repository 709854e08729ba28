"""Tables given per action or by their nonzero cells: the whole array they stand for, and
`check_factored` catching cases that miss an action, misplace a parent or break a row."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pbcp_dd.compile import compile_factored
from pbcp_dd.errors import ModelError
from pbcp_dd.frontend import load_program
from pbcp_dd.model.factored import (
    ACTION_PARENT,
    ActionCase,
    FactoredPomdp,
    Parent,
    SparseEntries,
    Table,
    check_factored,
)
from tests.conftest import DIALOG_PBCP


@pytest.fixture(scope="module")
def dialog() -> FactoredPomdp:
    return compile_factored(load_program([DIALOG_PBCP], {"n_items": "3"}), 0.9)


def _per_action(table: Table) -> Table:
    """`table` (dense, the action first) as one case per action over all its other parents."""
    cases = [ActionCase((a,), table.parents[1:], table.values[a]) for a in range(table.shape[0])]
    return Table(table.parents, None, table.child, cases=cases, shape=table.shape)


def _replace_observation(model: FactoredPomdp, child: str, table: Table) -> FactoredPomdp:
    return dataclasses.replace(model, observations=tuple(table if t.child == child else t for t in model.observations))


def test_a_table_takes_one_form() -> None:
    with pytest.raises(TypeError, match="exactly one"):
        Table((), np.zeros(()), None, sparse=SparseEntries((), np.zeros((0, 0), dtype=np.int64), np.zeros(0)))
    with pytest.raises(TypeError, match="exactly one"):
        Table(())
    with pytest.raises(TypeError, match="action as its first parent"):
        Table((Parent.state("X"),), None, "X", cases=[], shape=(2, 2))
    table = Table((ACTION_PARENT,), np.array([1.0, 2.0]))
    with pytest.raises(AttributeError, match="immutable"):
        table.child = "X"  # type: ignore[misc]


def test_cases_stand_for_the_whole_array(dialog: FactoredPomdp) -> None:
    confirmed = next(t for t in dialog.observations if t.child == "Confirmed")
    again = _per_action(confirmed)
    assert again.shape == confirmed.shape and again.stored_entries() == confirmed.values.size
    assert np.array_equal(again.values, confirmed.values)
    for action in range(confirmed.shape[0]):
        assert np.array_equal(again.block(action), confirmed.values[action])
        assert again.block(action).flags.writeable is False
    check_factored(_replace_observation(dialog, "Confirmed", again))


def test_a_case_per_distinct_rows_over_fewer_parents(dialog: FactoredPomdp) -> None:
    confirmed = next(t for t in dialog.observations if t.child == "Confirmed")
    item = confirmed.parents.index(Parent.next("ItemReq"))
    rows: dict[bytes, list[int]] = {}
    for action in range(confirmed.shape[0]):
        rows.setdefault(confirmed.values[action].tobytes(), []).append(action)
    cases = []
    for actions in rows.values():
        block = confirmed.values[actions[0]]
        # keep the item axis only where the rows read it
        if np.all(block == np.take(block, [0], axis=item - 1)):
            cases.append(ActionCase(tuple(actions), tuple(p for p in confirmed.parents[1:] if p != Parent.next("ItemReq")),
                                    np.take(block, 0, axis=item - 1)))
        else:
            cases.append(ActionCase(tuple(actions), confirmed.parents[1:], block))
    compact = Table(confirmed.parents, None, confirmed.child, cases=cases, shape=confirmed.shape)
    assert compact.stored_entries() < confirmed.values.size
    assert np.array_equal(compact.values, confirmed.values)
    check_factored(_replace_observation(dialog, "Confirmed", compact))


def test_check_factored_reads_the_cases(dialog: FactoredPomdp) -> None:
    confirmed = next(t for t in dialog.observations if t.child == "Confirmed")
    whole = _per_action(confirmed)
    missing = Table(whole.parents, None, whole.child, cases=whole.cases[1:], shape=whole.shape)
    with pytest.raises(ModelError, match="do not give every action exactly once"):
        check_factored(_replace_observation(dialog, "Confirmed", missing))
    first = whole.cases[0]
    swapped = ActionCase(first.actions, first.parents[::-1], np.moveaxis(first.values, range(len(first.parents)),
                                                                          range(len(first.parents))[::-1]))
    misplaced = Table(whole.parents, None, whole.child, cases=(swapped, *whole.cases[1:]), shape=whole.shape)
    with pytest.raises(ModelError, match="in its order"):
        check_factored(_replace_observation(dialog, "Confirmed", misplaced))
    broken_values = np.array(first.values)
    broken_values[(0,) * (broken_values.ndim - 1)] *= 0.5
    broken = Table(whole.parents, None, whole.child, cases=(ActionCase(first.actions, first.parents, broken_values),
                                                            *whole.cases[1:]), shape=whole.shape)
    with pytest.raises(ModelError, match=rf"row of Confirmed for \{{action={dialog.actions[first.actions[0]]}.*not 1"):
        check_factored(_replace_observation(dialog, "Confirmed", broken))


def test_sparse_reward_cells(dialog: FactoredPomdp) -> None:
    term = max(dialog.rewards, key=lambda t: t.values.size)
    coordinates = np.argwhere(term.values != 0.0)
    sparse = Table(term.parents, sparse=SparseEntries(term.shape, coordinates, term.values[tuple(coordinates.T)]))
    assert np.array_equal(sparse.values, term.values) and sparse.stored_entries() == len(coordinates)
    check_factored(dataclasses.replace(dialog, rewards=tuple(sparse if t is term else t for t in dialog.rewards)))
    shuffled = Table(term.parents, sparse=SparseEntries(term.shape, coordinates[::-1], term.values[tuple(coordinates[::-1].T)]))
    with pytest.raises(ModelError, match="C order"):
        check_factored(dataclasses.replace(dialog, rewards=tuple(shuffled if t is term else t for t in dialog.rewards)))
    outside = coordinates.copy()
    outside[0, 0] = term.shape[0]
    with pytest.raises(ModelError, match="outside its shape"):
        check_factored(dataclasses.replace(dialog, rewards=(Table(term.parents, sparse=SparseEntries(
            term.shape, outside, term.values[tuple(coordinates.T)])),)))


def test_tables_pickle_and_copy_in_every_form(dialog: FactoredPomdp) -> None:
    import copy
    import pickle

    confirmed = next(t for t in dialog.observations if t.child == "Confirmed")
    term = max(dialog.rewards, key=lambda t: t.values.size)
    coordinates = np.argwhere(term.values != 0.0)
    forms = [confirmed, _per_action(confirmed),
             Table(term.parents, sparse=SparseEntries(term.shape, coordinates, term.values[tuple(coordinates.T)]))]
    for table in forms:
        for again in (pickle.loads(pickle.dumps(table)), copy.deepcopy(table), copy.copy(table)):
            assert again.parents == table.parents and again.child == table.child and again.shape == table.shape
            assert again.is_dense == table.is_dense
            assert np.array_equal(again.values, table.values)
    restored = pickle.loads(pickle.dumps(dialog))
    check_factored(restored)


def test_a_table_per_action_that_gets_a_required_parent_is_written_as_the_dense_one(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """SARSOP needs every previous-state variable as a parent of some transition table; the
    writer adds it to a table given per action by broadcasting the cases along it."""
    import io

    from pbcp_dd.io import pomdpx
    from pbcp_dd.io.pomdpx import write_pomdpx
    from pbcp_dd.model.factored import Variable

    monkeypatch.setattr(pomdpx, "_DENSE_LIMIT", 0)  # each action's rows, as large tables are written

    x = Variable("X", ("a", "b"), ("X",), (("a",), ("b",)))
    actions = ("Reset", "Keep")
    dense = np.array([[0.5, 0.5], [0.9, 0.1]])  # X' does not read X: no X@0 parent anywhere
    per_action = Table((ACTION_PARENT,), None, "X", cases=[ActionCase((0,), (), dense[0]), ActionCase((1,), (), dense[1])],
                       shape=(2, 2))
    observation = Variable("O", ("o",), ("O",), (("o",),))

    def model(transition: Table) -> FactoredPomdp:
        return FactoredPomdp(0.9, actions, (x,), (observation,), (Table((), [1.0, 0.0], "X"),), (transition,),
                             (Table((ACTION_PARENT,), np.ones((2, 1)), "O"),), (Table((ACTION_PARENT,), [1.0, -1.0]),))

    texts = []
    for transition in (Table((ACTION_PARENT,), dense, "X"), per_action):
        out = io.StringIO()
        write_pomdpx(model(transition), out)
        texts.append(out.getvalue())
    assert "<Var>X_1</Var><Parent>action X_0</Parent>" in texts[0]
    assert texts[0] == texts[1]
