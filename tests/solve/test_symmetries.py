"""Symmetries: the interchangeable values the access layer reports are automorphisms of the
flat model (checked here on the flat tables, independently), the dialog's items, persons
and rooms are found, and values that look alike by name but differ in a table are not."""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pbcp_dd.model.access import planning_model
from pbcp_dd.model.factored import ACTION_PARENT, FactoredPomdp, Parent, Table, flatten
from pbcp_dd.model.flat import Assignment
from pbcp_dd.solve import solve
from tests.conftest import ELABORATIONS
from tests.solve.models import (
    BUSY,
    DIALOG_PBCP,
    TIGER_PBCP,
    TWO_TIGERS_PBCP,
    FlatView,
    assert_symmetries_hold,
    factored,
    variable,
)


def swapped(text: str, a: str, b: str) -> str:
    return re.sub(rf"\b({re.escape(a)}|{re.escape(b)})\b", lambda m: b if m.group(0) == a else a, text)


def assert_automorphism(view: FlatView, name: str, i: int, j: int) -> None:
    """Swapping values i and j of variable `name` (and the actions and observation values
    named after them) maps every table of the flat model onto itself."""
    model = view.planning
    values = next(v for v in model.hidden if v.name == name).values
    a, b = values[i], values[j]
    flat = view.flat

    def swap_assignment(assignment: Assignment, constants: set[str] | None) -> Assignment:
        return tuple((c, swapped(v, a, b) if constants is None or c in constants else v) for c, v in assignment)

    state_index = {s: k for k, s in enumerate(flat.states)}
    states = [state_index[swap_assignment(s, {name})] for s in flat.states]
    action_index = {n: k for k, n in enumerate(flat.actions)}
    actions = [action_index[swapped(n, a, b)] for n in flat.actions]
    observation_index = {o: k for k, o in enumerate(flat.observations)}
    observations = [observation_index[swap_assignment(o, None)] for o in flat.observations]
    trans = flat.trans_a_s_s2.to_dense()
    obs = flat.obs_a_s2_o.to_dense()
    reward = flat.expected_reward_a_s()
    pa, ps, po = np.array(actions), np.array(states), np.array(observations)
    assert np.max(np.abs(trans[np.ix_(pa, ps, ps)] - trans)) <= 1e-12
    assert np.max(np.abs(obs[np.ix_(pa, ps, po)] - obs)) <= 1e-12
    assert np.max(np.abs(reward[np.ix_(pa, ps)] - reward)) <= 1e-12
    assert np.max(np.abs(flat.initial[ps] - flat.initial)) <= 1e-12


def reported(view: FlatView) -> dict[str, list[tuple[int, ...]]]:
    model = view.planning
    result = {}
    for block, classes in zip(model.blocks, model.symmetries(), strict=True):
        names = "*".join(model.hidden[v].name for v in block.variables)
        result[names] = [tuple(c) for c in classes]
    return result


def assert_all_verified(view: FlatView) -> None:
    for name, classes in reported(view).items():
        for members in classes:
            for j in members[1:]:
                assert_automorphism(view, name, members[0], j)


@pytest.mark.parametrize(("files", "constants", "expected"), [
    ((DIALOG_PBCP,), {}, {"ItemReq": [(0, 1)], "PersonReq": [(0, 1)], "RoomReq": [(0, 1)]}),
    (BUSY, {}, {"ItemReq": [(0, 1)], "PersonReq": [(0, 1)], "RoomReq": [(0, 1)]}),
    ((DIALOG_PBCP,), {"n_items": "3", "n_rooms": "3"}, {"ItemReq": [(0, 1, 2)], "PersonReq": [(0, 1)],
                                                         "RoomReq": [(0, 1, 2)]}),
    ((DIALOG_PBCP, ELABORATIONS["noise"]), {}, {"ItemReq": [(0, 1)], "PersonReq": [(0, 1)], "RoomReq": [(0, 1)]}),
    # Alice finds some items interchangeable: the items and the persons are not symmetric any more
    ((DIALOG_PBCP, ELABORATIONS["interchangeable"]), {"n_items": "4"},
     {"ItemReq": [], "PersonReq": [], "RoomReq": [(0, 1)]}),
], ids=["dialog", "busy", "dialog-3i2p3r", "noise", "interchangeable"])
def test_the_dialog_items_persons_and_rooms(files, constants, expected) -> None:
    view = FlatView(factored(*files, **constants))
    assert reported(view) == expected
    assert_all_verified(view)


def test_the_tiger_is_symmetric_under_left_and_right() -> None:
    """Swapping the doors, together with Open(left)/Open(right) and Heard=left/right, leaves
    the tiger as it is: that is a true symmetry (V*(b) = V*(σb)); the flat check confirms it."""
    view = FlatView(factored(TIGER_PBCP))
    assert reported(view) == {"TigerPosition": [(0, 1)]}
    assert_all_verified(view)


def test_a_compound_variable_gets_its_symmetries_from_the_tables() -> None:
    """The two tigers' positions form one compound variable, which no renaming of names
    relates; as the only state variable it is checked on the flat tables, and the swaps
    found there (with their action maps) hold on every table."""
    model = factored(TWO_TIGERS_PBCP)
    planning = planning_model(model)
    (classes,) = planning.symmetries()
    assert classes
    assert_symmetries_hold(flatten(model), np.random.default_rng(2), planning=planning)


def test_a_tiger_whose_names_tell_nothing_is_symmetric_by_its_tables() -> None:
    """SARSOP's Tiger.pomdpx names its doors tiger-left/tiger-right and its actions
    open-left/open-right: here the actions are a0, a1, a2.  The doors are found
    interchangeable from the tables, the policy acts through the tables' action map, and
    the bounds agree with the plain search's."""
    from pbcp_dd.solve import SolverOptions
    from tests.solve.models import worst_shortfall

    tiger = factored(TIGER_PBCP)
    model = dataclasses.replace(tiger, actions=tuple(f"a{k}" for k in range(len(tiger.actions))))
    planning = planning_model(model)
    assert planning.symmetries() == (((0, 1),),)
    assert_symmetries_hold(flatten(model), np.random.default_rng(3), planning=planning)
    with_symmetries = solve(model, options=SolverOptions(precision=0.01))
    without = solve(model, options=SolverOptions(precision=0.01, symmetries=False))
    assert with_symmetries.lower <= without.upper + 1e-9 and without.lower <= with_symmetries.upper + 1e-9
    assert worst_shortfall(with_symmetries) <= 1e-9 * max(1.0, abs(with_symmetries.lower))


def test_a_reward_that_favours_one_item_breaks_the_item_symmetry(tmp_path: Path) -> None:
    bonus = tmp_path / "bonus.pbcp"
    bonus.write_text(":- variables bi :: item; bp :: person; bx :: room.\n"
                     "reward 1 after ItemReq = Coke & Deliver(bi, bp, bx) & ~Terminated.\n")
    view = FlatView(factored(DIALOG_PBCP, bonus))
    assert reported(view) == {"ItemReq": [], "PersonReq": [(0, 1)], "RoomReq": [(0, 1)]}
    assert_all_verified(view)


def deliveries(*, rewards: tuple[float, float], initial: tuple[float, float] = (0.5, 0.5),
               accuracy: tuple[float, float] = (0.8, 0.8)) -> FactoredPomdp:
    """A request for coffee or coke, a question about it, two deliveries."""
    item = variable("Item", 2, values=["coffee", "coke"])
    heard = variable("Heard", 3, values=["coffee", "coke", "na"])
    actions = ("Ask", "Deliver(coffee)", "Deliver(coke)")
    observation = np.zeros((3, 2, 3))
    observation[0] = [[accuracy[0], 1 - accuracy[0], 0], [1 - accuracy[1], accuracy[1], 0]]
    observation[1:, :, 2] = 1.0
    reward = np.array([[-1.0, -1.0], [rewards[0], -5.0], [-5.0, rewards[1]]])
    return FactoredPomdp(0.9, actions, (item,), (heard,), (Table((), list(initial), "Item"),),
                         (Table((Parent.state("Item"),), np.eye(2), "Item"),),
                         (Table((ACTION_PARENT, Parent.next("Item")), observation, "Heard"),),
                         (Table((ACTION_PARENT, Parent.state("Item")), reward),))


@pytest.mark.parametrize(("model", "symmetric"), [
    (deliveries(rewards=(10, 10)), True),
    (deliveries(rewards=(10, 9)), False),
    (deliveries(rewards=(10, 10), initial=(0.6, 0.4)), False),
    (deliveries(rewards=(10, 10), accuracy=(0.8, 0.7)), False),
], ids=["equal", "reward", "initial", "observation"])
def test_values_alike_by_name_must_also_be_alike_in_every_table(model: FactoredPomdp, symmetric: bool) -> None:
    view = FlatView(model)
    assert reported(view) == {"Item": [(0, 1)] if symmetric else []}
    assert_all_verified(view)


def test_an_action_named_after_one_value_only_is_no_symmetry_by_names() -> None:
    """No renaming maps Deliver(coffee) to Serve(coke), so the names give no symmetry; the
    tables do (the model has one state variable), with the two deliveries swapped."""
    from pbcp_dd.model.access.symmetries import block_symmetries

    model = deliveries(rewards=(10, 10))
    renamed = FactoredPomdp(model.discount, ("Ask", "Deliver(coffee)", "Serve(coke)"), model.state_variables,
                            model.observation_variables, model.initial, model.transitions, model.observations,
                            model.rewards)
    planning = planning_model(renamed)
    assert block_symmetries(renamed, planning.hidden, planning.blocks) == ((),)
    assert planning.symmetries() == (((0, 1),),)
    assert list(planning.action_permutation((np.array([1, 0]),))) == [0, 2, 1]
    assert_symmetries_hold(flatten(renamed), np.random.default_rng(4), planning=planning)


def test_symmetries_do_not_change_the_bounds() -> None:
    from pbcp_dd.solve import SolverOptions

    model = factored(*BUSY, discount=0.9)
    with_symmetries = solve(model, options=SolverOptions(precision=0.01))
    without = solve(model, options=SolverOptions(precision=0.01, symmetries=False))
    assert with_symmetries.lower <= without.upper + 1e-9 and without.lower <= with_symmetries.upper + 1e-9


@pytest.mark.parametrize("seed", [None, 4])
def test_a_flat_model_solved_in_its_canonical_form(seed: int | None) -> None:
    """The rooms of a flat file (numbered at random with a seed): with the symmetries found
    from the tables the bounds agree with those of the plain search, and the policy, which
    maps canonical actions back through the tables' action permutations, is at most its own
    backup wherever it goes (a wrong action map breaks that)."""
    from pbcp_dd.solve import SolverOptions
    from tests.solve.models import model_of, rooms, shuffled, worst_shortfall

    tables = rooms(4)
    if seed is not None:
        tables, _ = shuffled(tables, seed)
    model = model_of(tables)
    with_symmetries = solve(model, options=SolverOptions(precision=0.01))
    without = solve(model, options=SolverOptions(precision=0.01, symmetries=False))
    assert any(planning_model(model).symmetries())
    assert with_symmetries.lower <= without.upper + 1e-9 and without.lower <= with_symmetries.upper + 1e-9
    assert with_symmetries.upper - with_symmetries.lower <= 0.01
    assert worst_shortfall(with_symmetries) <= 1e-9 * max(1.0, abs(with_symmetries.lower))


@pytest.mark.parametrize("name", ["busy 4i3p2r", "busy 10 items", "deliveries", "hallway2"])
def test_the_digest_prefilter_finds_the_same_classes(name: str, monkeypatch) -> None:
    """Values of different table digests are never compared; with every pair compared the
    classes are the same (Hallway2's 92 cells took 10 s that way)."""
    from pbcp_dd.model.access import symmetries

    if name == "hallway2":
        root = os.environ.get("SARSOP_DIR")
        path = Path(root or "", "examples", "POMDPX", "Hallway2.pomdpx")
        if not root or not path.is_file():
            pytest.skip("SARSOP_DIR with examples/POMDPX/Hallway2.pomdpx is needed")
        from pbcp_dd.io.pomdpx import load_pomdpx

        model = load_pomdpx(path)
    elif name == "deliveries":
        model = deliveries(rewards=(10, 10))
    else:
        constants = {"n_items": "4", "n_persons": "3", "n_rooms": "2"} if "4i" in name else \
            {"n_items": "10", "n_persons": "2", "n_rooms": "2"}
        model = factored(*BUSY, discount=0.9, **constants)
    found = {}
    for limit in (0, 10**9):
        monkeypatch.setattr(symmetries, "DIGEST_FROM", limit)
        found[limit] = planning_model(model).symmetries()
    assert found[0] == found[10**9]
    assert any(found[0])


def _fully_permuted(values: np.ndarray, perms: dict[int, list[int]]) -> np.ndarray:
    for axis, perm in perms.items():
        values = np.take(values, perm, axis=axis)
    return values


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_the_invariance_check_on_moved_slices_agrees_with_the_full_permutation(data) -> None:
    """`_invariant` reads only the slices at moved indices; a table is invariant exactly when
    the whole permuted table equals it (swaps along some axes, tables made invariant by
    averaging, then perturbed at one entry or not)."""
    from pbcp_dd.model.access.symmetries import _invariant

    shape = data.draw(st.lists(st.integers(1, 4), min_size=1, max_size=4))
    axes = data.draw(st.lists(st.sampled_from(range(len(shape))), unique=True, max_size=len(shape)))
    perms: dict[int, list[int]] = {}
    for axis in axes:
        perm = list(range(shape[axis]))
        if shape[axis] >= 2:
            i, j = data.draw(st.lists(st.integers(0, shape[axis] - 1), min_size=2, max_size=2, unique=True))
            perm[i], perm[j] = j, i
        perms[axis] = perm
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    values = rng.integers(0, 3, size=shape).astype(np.float64)
    if data.draw(st.booleans()):
        values = (values + _fully_permuted(values, perms)) / 2  # the swaps are involutions
    if data.draw(st.booleans()):
        index = tuple(int(rng.integers(n)) for n in shape)
        values[index] += data.draw(st.sampled_from([1e-13, 1e-9, 1.0]))
    expected = bool(np.allclose(_fully_permuted(values, perms), values, rtol=0.0, atol=1e-12))
    assert _invariant(values, perms) == expected
