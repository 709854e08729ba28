"""An input without laws is an error worded for its language (it used to give a one-state POMDP)."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from pbcp_dd.cli import main
from pbcp_dd.compile import compile_flat
from pbcp_dd.errors import InputError, PbcpWarning
from pbcp_dd.frontend import load_program

PBCP = ("{path}:1:1: error: the description declares no constant and states no law, so there is nothing to compile\n"
        "  note: a pBC+ description declares its constants (`:- constants Pos :: inertialFluent(door).`) and states "
        "laws about them (`caused ...`, `observed ...`, `reward ...`), each ending with `.`; comments start with %")
LPMLN = ("{path}:1:1: error: the program has no rule, so there is nothing to compile\n"
         "  note: an LPMLN program in the prototype's style consists of rules about fl_, act_, obs_, pf_ and initpf_ "
         "atoms with the time step last, e.g. `fl_Pos(D, I+1) :- fl_Pos(D, I), astep(I).`, each ending with `.`; "
         "comments start with %")


@pytest.mark.parametrize(("name", "text", "expected"), [
    ("empty.pbcp", "", PBCP),
    ("comments.pbcp", "% a description to come\n%* and a block *%\n", PBCP),
    ("sorts-only.pbcp", ":- sorts door.\n:- objects Left, Right :: door.\n", PBCP),
    ("empty.lpmln", "", LPMLN),
    ("directives.lpmln", "% nothing yet\n#const n = 3.\n#show fl_Pos/2.\n", LPMLN),
])
def test_an_input_without_laws_is_an_error(tmp_path: Path, capsys, name: str, text: str, expected: str) -> None:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_program([path])
    assert info.value.render() == expected.format(path=path)
    assert main(["compile", str(path), "-o", str(tmp_path / "out.pomdp")]) == 1
    assert capsys.readouterr().err.strip() == expected.format(path=path)
    assert not (tmp_path / "out.pomdp").exists()


def test_translate_refuses_an_empty_description(tmp_path: Path, capsys) -> None:
    path = tmp_path / "empty.pbcp"
    path.write_text("")
    assert main(["translate", str(path)]) == 1
    assert capsys.readouterr().err.strip() == PBCP.format(path=path)


def test_an_empty_elaboration_is_fine(tmp_path: Path) -> None:
    description = tmp_path / "d.pbcp"
    description.write_text(":- constants F :: inertialFluent; A :: exogenousAction.\ncaused F after A.\n")
    elaboration = tmp_path / "e.pbcp"
    elaboration.write_text("% nothing changes\n")
    assert compile_flat(load_program([description, elaboration]), 0.9).sizes == (2, 2, 1)


def test_constants_without_instances_are_reported_in_pbcp_words(tmp_path: Path) -> None:
    path = tmp_path / "no-objects.pbcp"
    path.write_text(":- sorts cell.\n:- constants Visited(cell) :: inertialFluent.\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PbcpWarning)
        model = compile_flat(load_program([path]), 0.9)
    assert model.sizes == (1, 1, 1)
    assert f"{path}: no constant has an instance (the sorts of their arguments have no objects), so the POMDP has " \
           "one state, the action none and one observation" in [str(w.message) for w in caught]
