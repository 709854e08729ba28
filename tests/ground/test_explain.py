"""Naming the laws of a program without stable models."""

from __future__ import annotations

from pathlib import Path

import pytest

from pbcp_dd.compile import compile_flat
from pbcp_dd.errors import AssumptionViolation, InputError
from pbcp_dd.frontend import load_program
from pbcp_dd.ground.explain import conflicting_laws, describe_laws

FLIP = """\
{fl_X(t,0); fl_X(f,0)} = 1.
fl_X(V,I+1) :- fl_X(V,I), not -fl_X(V,I+1), I < m.
-fl_X(V,I+1) :- act_Flip(I), fl_X(V,I), I < m.
fl_X(t,I+1) :- act_Flip(I), fl_X(f,I), I < m.
fl_X(f,I+1) :- act_Flip(I), fl_X(t,I), I < m.
{act_Flip(I)} :- I = 0..m-1.
:- not 1 {fl_X(t,I); fl_X(f,I)} 1, I = 0..m.
"""


def _write(tmp_path: Path, text: str, name: str = "case.lpmln") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_minimal_set_of_rules_is_named(tmp_path: Path) -> None:
    path = _write(tmp_path, FLIP + ":- fl_X(t,0).\n:- fl_X(f,0).\n% unrelated\nfoo :- not bar.\n")
    laws = conflicting_laws(load_program([path]), 0)
    assert laws is not None
    # the two constraints and what makes X have a value (its choice, or its existence
    # constraint, line 1 or 7: either makes a minimal set); nothing else is needed
    lines = [law.line for law in laws]
    assert lines in ([1, 8, 9], [7, 8, 9])
    notes = describe_laws(laws)
    assert notes[1:] == [f"{path}:8:1: :- fl_X(t,0).", f"{path}:9:1: :- fl_X(f,0)."]


def test_satisfiable_programs_have_no_conflict(tmp_path: Path) -> None:
    assert conflicting_laws(load_program([_write(tmp_path, FLIP)]), 1) is None


@pytest.mark.parametrize("method", ["symbolic", "enumerate", "compositional"])
def test_every_method_names_the_laws(tmp_path: Path, method: str) -> None:
    path = _write(tmp_path, FLIP + ":- fl_X(V,1), act_Flip(0).\n:- not act_Flip(I), I = 0..m-1.\n")
    with pytest.raises(InputError) as info:
        compile_flat(load_program([path]), 0.95, method)
    text = info.value.render()
    assert text.splitlines()[0] == ("error: D1 has no stable model, so there is no transition from any state, "
                                    "not even without an action")
    assert "these laws cannot hold together (whatever the other laws say):" in text
    assert f"{path}:8:1: :- fl_X(V,1), act_Flip(0)." in text and f"{path}:9:1: :- not act_Flip(I), I = 0..m-1." in text


def test_initial_state_conflicts_are_named(tmp_path: Path) -> None:
    path = _write(tmp_path, FLIP + "#program init.\n:- fl_X(t,0).\n:- fl_X(f,0).\n")
    with pytest.raises(AssumptionViolation) as info:
        compile_flat(load_program([path]), 0.95, "symbolic")
    text = info.value.render()
    assert f"{path}:9:1: :- fl_X(t,0)." in text and f"{path}:10:1: :- fl_X(f,0)." in text


def test_pbcp_laws_and_declarations_are_named(tmp_path: Path) -> None:
    path = _write(tmp_path, ":- constants Power :: rigid; Light :: inertialFluent; Toggle :: exogenousAction.\n"
                            "caused Power.\ncaused ~Power.\ncaused Light after Toggle & ~Light.\n", "case.pbcp")
    with pytest.raises(InputError) as info:
        compile_flat(load_program([path]), 0.95, "symbolic")
    notes = info.value.notes
    assert notes[0] == "these laws cannot hold together (whatever the other laws say):"
    assert list(notes[1:-1]) == [f"{path}:1:14: Power :: rigid; Light :: inertialFluent; Toggle :: exogenousAction.",
                           f"{path}:2:1: caused Power.", f"{path}:3:1: caused ~Power."]
