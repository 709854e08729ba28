"""D_init is the `#program init.` part: rules with initpf atoms elsewhere are refused."""

from __future__ import annotations

from pathlib import Path

import pytest

from pbcp_dd.compile import compile_flat
from pbcp_dd.errors import InputError
from pbcp_dd.frontend import load_program

# a fluent X that nothing changes, and an initpf constant Start whose every value pins X = t
DYNAMICS = """\
astep(0..m-1).
step(0..m).
boolean(t; f).
:- fl_X(V1, I), fl_X(V2, I), V1 != V2.
:- not fl_X(t, I), not fl_X(f, I), step(I).
{fl_X(B, 0)} :- boolean(B).
{fl_X(B, I+1)} :- fl_X(B, I), astep(I).
{act_Wait(I)} :- astep(I).
utility(-1, I+1, wait) :- act_Wait(I).
"""
INITIAL = """\
:- initpf_Start(V1, 0), initpf_Start(V2, 0), V1 != V2.
:- not initpf_Start(t, 0), not initpf_Start(f, 0).
@log(0.3) initpf_Start(t, 0).
@log(0.7) initpf_Start(f, 0).
:- initpf_Start(V, 0), not fl_X(t, 0).
"""
WHY = ("  note: initpf constants exist only in D_init, the program of the initial belief (the paper's "
       "translation puts the initpf declarations and the initial static laws that mention them there); in D0 "
       "and D1 the rule would restrict the states and the transitions instead\n")


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "start.lpmln"
    path.write_text(text)
    return path


def test_initpf_rules_outside_program_init_are_an_error(tmp_path: Path) -> None:
    # before, they stayed in D0, which lost the state X = f: a one-state POMDP, without a word
    path = _write(tmp_path, DYNAMICS + INITIAL)
    with pytest.raises(InputError) as info:
        load_program([path])
    assert info.value.render() == (
        f"{path}:10:1: error: this rule mentions the initpf atom initpf_Start(V1,0) outside D_init\n"
        + WHY +
        "  note: move it under `#program init.` (the rules after a line `#program init.` form D_init, up to a "
        "`#program base.`)\n"
        f"  note: 4 more rule(s) mention initpf atoms outside D_init: {path}:11:1, {path}:12:1, {path}:13:1, "
        f"{path}:14:1")


def test_initpf_rules_after_program_base_are_outside_d_init(tmp_path: Path) -> None:
    path = _write(tmp_path, DYNAMICS + "#program init.\n" + INITIAL + "#program base.\n@log(0.5) initpf_Start(t, 0).\n")
    with pytest.raises(InputError) as info:
        load_program([path])
    assert info.value.render() == (
        f"{path}:17:1: error: this rule mentions the initpf atom initpf_Start(t,0) outside D_init\n"
        + WHY + "  note: move it under `#program init.`")


def test_an_initpf_atom_in_a_condition_is_found(tmp_path: Path) -> None:
    path = _write(tmp_path, DYNAMICS + "#program init.\n" + INITIAL
                  + "#program base.\nok :- #count { V : initpf_Start(V, 0) } = 1.\n")
    with pytest.raises(InputError) as info:
        load_program([path])
    assert info.value.render().splitlines()[0] == (
        f"{path}:17:1: error: this rule mentions the initpf atom initpf_Start(V,0) outside D_init")


def test_initpf_rules_under_program_init_give_the_initial_belief(tmp_path: Path) -> None:
    model = compile_flat(load_program([_write(tmp_path, DYNAMICS + "#program init.\n" + INITIAL)]), 0.95)
    assert len(model.states) == 2
    assert [float(p) for p in model.initial] == [0.0, 1.0]
