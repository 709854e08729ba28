"""An action no state allows is left out of A with a warning that names the laws ruling it out."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from pbcp_dd.cli import main
from pbcp_dd.compile import compile_flat
from pbcp_dd.errors import PbcpWarning
from pbcp_dd.frontend import load_program

CONTRADICTORY = """\
:- sorts door.
:- objects Left, Right :: door.
:- constants Tiger :: inertialFluent(door); Listen, Open :: exogenousAction.
noconcurrency.
caused Tiger = Left after Listen.
caused Tiger = Right after Listen.
reward -1 after Open.
"""
CONTRADICTORY_LPMLN = """\
astep(0..m-1).
step(0..m).
door(left; right).
:- fl_Tiger(X1, I), fl_Tiger(X2, I), X1 != X2.
:- not fl_Tiger(left, I), not fl_Tiger(right, I), step(I).
{fl_Tiger(D, 0)} :- door(D).
{fl_Tiger(D, I+1)} :- fl_Tiger(D, I), astep(I).
{act_Listen(I)} :- astep(I).
fl_Tiger(left, I+1) :- act_Listen(I).
fl_Tiger(right, I+1) :- act_Listen(I).
"""
ADVICE = ("  note: if the action should be possible, change these laws: effects that contradict each other need "
          "conditions that exclude each other, and a nonexecutable law a condition that some state makes false")


def _warnings_of(path: Path, method: str) -> tuple[list[str], tuple[str, ...]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PbcpWarning)
        model = compile_flat(load_program([path]), 0.9, method)
    return [str(w.message) for w in caught if "left out of A" in str(w.message)], model.actions


@pytest.mark.parametrize("method", ["symbolic", "enumerate", "compositional"])
def test_contradictory_effects_name_the_laws_that_contradict_each_other(tmp_path: Path, method: str) -> None:
    path = tmp_path / "tiger.pbcp"
    path.write_text(CONTRADICTORY)
    messages, actions = _warnings_of(path, method)
    assert actions == ("none", "Open")
    assert messages == [
        f"{path}:6:1: 1 action(s) can be executed in no state and are left out of A: Listen\n"
        "  note: these laws cannot hold together when Listen is executed, in any state (whatever the other laws say):\n"
        f"  note: {path}:3:14: Tiger :: inertialFluent(door); Listen, Open :: exogenousAction.\n"
        f"  note: {path}:5:1: caused Tiger = Left after Listen.\n"
        f"  note: {path}:6:1: caused Tiger = Right after Listen.\n" + ADVICE]


def test_contradictory_effects_in_lpmln_name_the_rules(tmp_path: Path) -> None:
    path = tmp_path / "tiger.lpmln"
    path.write_text(CONTRADICTORY_LPMLN)
    messages, actions = _warnings_of(path, "symbolic")
    assert actions == ("none",)
    assert messages == [
        f"{path}:10:1: 1 action(s) can be executed in no state and are left out of A: Listen\n"
        "  note: these laws cannot hold together when Listen is executed, in any state (whatever the other laws say):\n"
        f"  note: {path}:4:1: :- fl_Tiger(X1, I), fl_Tiger(X2, I), X1 != X2.\n"
        f"  note: {path}:9:1: fl_Tiger(left, I+1) :- act_Listen(I).\n"
        f"  note: {path}:10:1: fl_Tiger(right, I+1) :- act_Listen(I).\n" + ADVICE]


def test_a_nonexecutable_law_that_always_applies_is_named(tmp_path: Path) -> None:
    path = tmp_path / "tiger.pbcp"
    path.write_text(CONTRADICTORY.replace("caused Tiger = Right after Listen.", "nonexecutable Open if true."))
    messages, _ = _warnings_of(path, "symbolic")
    assert messages == [
        f"{path}:6:1: 1 action(s) can be executed in no state and are left out of A: Open\n"
        "  note: this law cannot hold when Open is executed, in any state (whatever the other laws say):\n"
        f"  note: {path}:6:1: nonexecutable Open if true.\n" + ADVICE]


def test_the_command_line_warns_and_writes_the_pomdp_without_the_action(tmp_path: Path, capsys) -> None:
    path = tmp_path / "tiger.pbcp"
    path.write_text(CONTRADICTORY)
    assert main(["compile", str(path), "-o", str(tmp_path / "out.pomdp")]) == 0
    err = capsys.readouterr().err
    assert err.startswith(f"warning: {path}:6:1: 1 action(s) can be executed in no state and are left out of A: "
                          "Listen\n  note: these laws cannot hold together when Listen is executed")
