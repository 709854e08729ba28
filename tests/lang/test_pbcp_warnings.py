"""Descriptions that follow the semantics but probably not the author's intent get a warning:
a Boolean statically determined fluent that the static laws cause only one way."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from pbcp_dd.compile import compile_flat
from pbcp_dd.errors import PbcpWarning
from pbcp_dd.lang.pbcp import load_pbcp

HEAD = ":- constants Locked :: inertialFluent; Blocked :: sdFluent; T :: exogenousAction.\ncaused Locked after T.\n"


def messages(text: str, directory: Path) -> tuple[list[str], int]:
    path = directory / "door.pbcp"
    path.write_text(HEAD + text)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PbcpWarning)
        model = compile_flat(load_pbcp([path]), 0.9, "symbolic")
    return [str(w.message) for w in caught], model.sizes[0]


def test_a_forgotten_default_is_warned_about(tmp_path: Path) -> None:
    found, states = messages("caused Blocked if Locked.\n", tmp_path)
    assert states == 1  # Locked = f has no value of Blocked: that state is not in S
    assert any("door.pbcp:1:" in m and "the statically determined fluent Blocked is caused only to be true" in m
               and "add `default ~Blocked.`" in m for m in found), found


@pytest.mark.parametrize("text", ["caused Blocked if Locked.\ndefault ~Blocked.\n",
                                  "caused Blocked if Locked.\ncaused ~Blocked if ~Locked.\n"])
def test_both_values_caused_is_not(text: str, tmp_path: Path) -> None:
    found, states = messages(text, tmp_path)
    assert states == 2
    assert not any("statically determined" in m for m in found), found


def test_an_object_left_out_by_its_condition_is_named(tmp_path: Path) -> None:
    from pbcp_dd.errors import InputError

    path = tmp_path / "items.pbcp"
    path.write_text(":- parameters n = 3.\n:- sorts item.\n:- objects A, B, C if n >= 4 :: item.\n"
                    ":- constants I :: inertialFluent(item); T :: exogenousAction.\ncaused I = C after T.\n")
    with pytest.raises(InputError) as error:
        compile_flat(load_pbcp([path]), 0.9, "symbolic")
    assert str(error.value).startswith(f"{path}:5:12: error: the object C of item is left out: its condition "
                                       "`n >= 4` is false")
    assert compile_flat(load_pbcp([path], {"n": "4"}), 0.9, "symbolic").sizes[0] == 3


def test_a_law_without_a_head_says_so(tmp_path: Path) -> None:
    from pbcp_dd.errors import InputError

    path = tmp_path / "headless.pbcp"
    path.write_text(":- constants L :: inertialFluent; T :: exogenousAction.\ncaused after T.\n")
    with pytest.raises(InputError) as error:
        load_pbcp([path])
    assert any("`caused` needs a head before `after`" in note for note in error.value.notes)
