"""The prototype's own files (github:ywang485/pbcplus2pomdp), read where they lie.

Needs ``$PBCPLUS2POMDP_DIR`` (a checkout of the prototype, which has no licence: nothing of
it is copied here); skipped without it.  Every input set compiles, in every method with the
same model, or stops with a message naming the laws at fault; Table 1's counts come out of
the authors' naive files; the grouped folders are the naive files plus C(m); the eb1 sweep's
penalty is read back from the rewards; the authors' models are reproduced from
``encodings/dialog/dialog.pbcp`` + ``authors.pbcp``.
"""

from __future__ import annotations

import functools
import os
import re
import warnings
from pathlib import Path

import pytest

from experiments.prototype import InputSet, compile_input, input_sets, same_model
from experiments.prototype_dialog import COMPARISONS, Comparison, compare
from pbcp_dd.compile import compile_flat
from pbcp_dd.errors import AssumptionViolation
from pbcp_dd.frontend import load_program
from pbcp_dd.model.diff import diff_models
from pbcp_dd.model.flat import FlatPomdp

ROOT = os.environ.get("PBCPLUS2POMDP_DIR")
pytestmark = pytest.mark.skipif(not ROOT, reason="$PBCPLUS2POMDP_DIR (a pbcplus2pomdp checkout) is not set")
DIALOG = Path(ROOT or ".") / "examples" / "dialog"

TABLE_1 = {"2i2p2r": (16, 18, 9), "2i3p2r": (24, 23, 10), "3i3p2r": (36, 30, 11), "4i3p2r": (48, 37, 12)}
GROUPED = [
    "dialog-comp",
    *(f"eb1-unavailable-item/dialog-comp-{size}-{p}" for size in ("2i3p2r", "4i3p2r") for p in (0, 20, 40, 60, 80)),
    "eb2-preference/no-preference", "eb2-preference/with-preference",
    "eb3-noise/20", "eb3-noise/20-noise", "eb3-noise/40", "eb3-noise/40-noise",
]


def _sets() -> dict[str, InputSet]:
    return {entry.name: entry for entry in input_sets(ROOT)} if ROOT else {}


@functools.cache
def _model(name: str, method: str = "symbolic", at_most_one_action: bool = True) -> FlatPomdp:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return compile_input(_sets()[name], method, at_most_one_action=at_most_one_action)


def test_every_input_set_is_found() -> None:
    names = sorted(_sets())
    assert names == sorted(["tiger.lpmln", "two_tiger.lpmln", *(f"dialog/dialog-{s}.lpmln" for s in TABLE_1),
                            *(f"dialog/{g}" for g in GROUPED)])
    comp = _sets()["dialog/dialog-comp"]
    assert comp.init is not None and comp.init.name == "dialog_init.lpmln"


@pytest.mark.parametrize("size", sorted(TABLE_1))
def test_naive_dialog_files_violate_assumption_1(size: str) -> None:
    path = DIALOG / f"dialog-{size}.lpmln"
    with pytest.raises(AssumptionViolation) as caught, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        compile_flat(load_program([path]), 0.95)
    assert re.match(r"Assumption 1 violated: actions Ask2ConfirmItem\(\w+\) and Deliver\(\w+,alice,r1\) are "
                    r"executed together", caught.value.message)
    shared = [n for n in caught.value.notes if "does not forbid" in n]
    assert shared and all(n.startswith(f"{path}:") for n in shared)
    assert any("`#false :- act_Ask2ConfirmItem(It,t,I); act_Deliver(It,P,R,t,I).` does not forbid" in n
               and "share the variable It" in n for n in shared)


@pytest.mark.parametrize("size", sorted(TABLE_1))
def test_table_1_counts_from_the_naive_files_with_at_most_one_action(size: str) -> None:
    assert _model(f"dialog/dialog-{size}.lpmln").sizes == TABLE_1[size]


@pytest.mark.parametrize("name", ["tiger.lpmln", "two_tiger.lpmln"])
@pytest.mark.parametrize("at_most_one", [False, True])
def test_tigers_in_every_method(name: str, at_most_one: bool) -> None:
    models = [_model(name, m, at_most_one) for m in ("symbolic", "enumerate", "compositional")]
    assert all(same_model(models[0], m) for m in models[1:])
    assert models[0].sizes == {"tiger.lpmln": (2, 4, 3), "two_tiger.lpmln": (6, 5, 13)}[name]


@pytest.mark.parametrize("size", sorted(TABLE_1))
def test_naive_dialog_files_symbolic_and_compositional_agree(size: str) -> None:
    name = f"dialog/dialog-{size}.lpmln"
    assert same_model(_model(name), _model(name, "compositional"))


def test_grouped_folders_in_every_method() -> None:
    """All three methods on the smallest folder; symbolic and compositional on dialog-comp
    (experiments/prototype.py runs all three on every folder)."""
    name = "dialog/eb1-unavailable-item/dialog-comp-2i3p2r-40"
    assert same_model(_model(name), _model(name, "enumerate"))
    assert same_model(_model(name), _model(name, "compositional"))
    assert same_model(_model("dialog/dialog-comp"), _model("dialog/dialog-comp", "compositional"))


@pytest.mark.parametrize("folder", GROUPED)
def test_grouped_folders_compile(folder: str) -> None:
    model = _model(f"dialog/{folder}")
    assert model.sizes == ((24, 23, 10) if "2i3p2r" in folder else (48, 37, 12))
    assert model.actions[0] == "none"  # act_noact of actions/dialog_noaction.lpmln
    assert model.initial.tolist() == [1 / model.sizes[0]] * model.sizes[0]  # dialog_init.lpmln: uniform


def test_the_grouped_folder_is_the_naive_file_with_at_most_one_action_but_for_question_costs() -> None:
    """dialog-comp and dialog-4i3p2r.lpmln + C(m): the same T, O and b0; the rewards differ
    exactly by the question costs of the folder (the naive file's questions are free)."""
    diff = diff_models(_model("dialog/dialog-4i3p2r.lpmln"), _model("dialog/dialog-comp"))
    assert diff.sizes_a == diff.sizes_b and not diff.actions_only_a and not diff.states_only_a
    assert {c.function for c in diff.changes} == {"R"}
    costs = {"AskWhich": -4.0, "Ask2Confirm": -2.0}
    for change in diff.changes:
        action = change.key.split(",")[0].removeprefix("a=")
        cost = next(v for k, v in costs.items() if action.startswith(k))
        assert all(b - a == cost for _, a, b in change.entries), change
    assert len(diff.changes) == 48 * (3 + 9)  # every state, every question


@pytest.mark.parametrize("size", ["2i3p2r", "4i3p2r"])
@pytest.mark.parametrize("penalty", [0, 20, 40, 60, 80])
def test_eb1_penalty_is_read_back_from_the_rewards(size: str, penalty: int) -> None:
    model = _model(f"dialog/eb1-unavailable-item/dialog-comp-{size}-{penalty}")
    state = {s: i for i, s in enumerate(model.states)}
    action = {a: i for i, a in enumerate(model.actions)}
    s = state[(("ItemRequested", "coke"), ("PersonRequested", "alice"), ("RoomRequested", "r1"),
               ("Terminated", "f"))]
    s2 = state[(("ItemRequested", "coke"), ("PersonRequested", "alice"), ("RoomRequested", "r1"),
                ("Terminated", "t"))]
    rewards = model.reward_a_s_s2
    entries = {(a, x, y): v for (a, x, y), v in zip(rewards.index.tolist(), rewards.values.tolist(), strict=True)}
    assert entries.get((action["Deliver(coffee,alice,r1)"], s, s2), 0.0) == -penalty
    # wrong item and wrong person: one utility atom when the penalties are equal (20)
    both = entries[(action["Deliver(coffee,bob,r1)"], s, s2)]
    assert both == (-20.0 if penalty == 20 else -(penalty + 20.0))
    assert entries[(action["Deliver(coke,alice,r1)"], s, s2)] == 20.0


def _comparison(authors: str) -> Comparison:
    return next(c for c in COMPARISONS if c.authors == authors)


def test_the_paper_s_text_differs_from_the_authors_files() -> None:
    diff = compare(Path(ROOT or "."), _comparison("dialog-2i2p2r.lpmln"), reproduce=False)
    assert {c.function for c in diff.changes} == {"O", "R", "b0"}  # the same transitions


@pytest.mark.parametrize("authors", ["dialog-2i2p2r.lpmln", "dialog-3i3p2r.lpmln", "dialog-comp",
                                     "eb1-unavailable-item/dialog-comp-2i3p2r-40", "eb3-noise/20"])
def test_the_authors_models_are_reproduced_by_dialog_pbcp(authors: str) -> None:
    diff = compare(Path(ROOT or "."), _comparison(authors), reproduce=True)
    assert diff.identical, diff.changes[:3]


def test_the_noisy_eb3_folders_hear_r1_in_either_room() -> None:
    """The authors' eb3 *-noise files give pf_AnswerWhichRoom(r2, r1) 0.7 and (r2, r2) 0.3: the
    answer is r1 with 0.7 whatever the room, which dialog.pbcp's odds cannot say (a bug of
    the files, found by the comparison); everything else is reproduced."""
    diff = compare(Path(ROOT or "."), _comparison("eb3-noise/20-noise"), reproduce=True)
    assert diff.changes
    for change in diff.changes:
        assert change.function == "O" and change.key.startswith("a=WhichRoom, s2=") and "RoomReq=r2" in change.key
        assert sorted((name.split("RoomObs=")[1], a, b) for name, a, b in change.entries) == [
            ("r1", 0.7, 0.3), ("r2", 0.3, 0.7)]


def test_a_grouped_folder_read_as_one_program_violates_assumption_1_in_every_method() -> None:
    """Issue 12's crash: `pbcp-dd compile dialog_noaction.lpmln actions/*.lpmln` ended in an
    IndexError in the symbolic compiler; every method now reports the same violation."""
    folder = DIALOG / "dialog-comp"
    files = [folder / "dialog_noaction.lpmln", *sorted((folder / "actions").glob("*.lpmln"))]
    messages = set()
    for method in ("symbolic", "enumerate", "compositional"):
        with pytest.raises(AssumptionViolation) as caught, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            compile_flat(load_program(files), 0.95, method)
        messages.add(caught.value.render())
    assert len(messages) == 1
    assert messages.pop().startswith("error: Assumption 1 violated: actions Ask2ConfirmItem(burger) and "
                                     "Ask2ConfirmPerson(alice) are executed together")
