"""Progress shows the stage a long compile is in on a terminal, and nothing otherwise."""

from __future__ import annotations

import io
import sys

import pytest

from pbcp_dd.compile import compile_factored
from pbcp_dd.frontend import load_program
from pbcp_dd.progress import QUIET, Progress
from tests.conftest import TIGER_PBCP


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_stages_show_on_a_terminal_only(monkeypatch: pytest.MonkeyPatch) -> None:
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    compile_factored(load_program([TIGER_PBCP]), 0.9, progress=Progress(True))
    shown = terminal.getvalue()
    for stage in ("grounding D0 and D1", "answer sets of D1 as a BDD", "weighted counts", "factored tables"):
        assert stage in shown
    quiet = _Terminal()
    monkeypatch.setattr(sys, "stderr", quiet)
    compile_factored(load_program([TIGER_PBCP]), 0.9, progress=QUIET)
    assert quiet.getvalue() == ""


def test_no_stage_lines_where_stderr_is_not_a_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    pipe = io.StringIO()
    monkeypatch.setattr(sys, "stderr", pipe)
    with Progress(True).stage("anything"):
        pass
    assert pipe.getvalue() == ""
