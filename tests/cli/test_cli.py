"""The command line: outputs, and every user error as one paragraph with exit status 1."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pbcp_dd.cli import main
from pbcp_dd.io.cassandra import load_cassandra
from tests.conftest import DIALOG, TIGER


def run(capsys: pytest.CaptureFixture[str], *arguments: str) -> tuple[int, str, str]:
    code = main([str(a) for a in arguments])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_compile_pomdp_and_json(tmp_path: Path, capsys) -> None:
    target = tmp_path / "tiger.pomdp"
    code, _, err = run(capsys, "compile", TIGER, "-o", target, "--discount", "0.9")
    assert code == 0 and "wrote" in err and "2 states, 3 actions, 3 observations" in err
    assert load_cassandra(target).discount == 0.9
    code, _, _ = run(capsys, "compile", TIGER, "-o", tmp_path / "tiger.json", "--method", "compositional", "-q")
    assert code == 0 and json.loads((tmp_path / "tiger.json").read_text())["actions"][0] == "Listen"


def test_compile_to_stdout(capsys) -> None:
    code, out, _ = run(capsys, "compile", TIGER, "-o", "-", "--format", "json", "-q")
    assert code == 0 and json.loads(out)["discount"] == 0.95


def test_constants_on_the_command_line(tmp_path: Path, capsys) -> None:
    target = tmp_path / "d.json"
    code, _, err = run(capsys, "compile", DIALOG, "-c", "n_items=3", "-c", "item_odds=3",
                       "--method", "compositional", "-o", target)
    assert code == 0 and "24 states" in err
    data = json.loads(target.read_text())
    which = data["actions"].index("WhichItem")
    correct = [p for a, s2, o, p in data["O"] if a == "WhichItem" and data["observations"][o]["ItemObs"] == data["states"][s2]["ItemReq"]]
    assert which >= 0 and correct and all(abs(p - 0.6) < 1e-12 for p in correct)


def test_info(capsys) -> None:
    code, out, _ = run(capsys, "info", TIGER)
    assert code == 0
    assert "states |S| = 2, actions |A| = 3, observations |Ω| = 3" in out
    assert "D1: 36 ground atoms, 81 ground rules, 72 answer sets" in out
    assert "variable order: actions(6)" in out
    assert "pf constant Listen: {f, t}" in out


ERRORS = [
    (["compile", "missing.lpmln", "-o", "x.pomdp"], "error: cannot open 'missing.lpmln': no such file"),
    (["compile", "notes.txt", "-o", "x.pomdp"], "error: cannot tell the input language of 'notes.txt' from its extension"),
    (["compile", TIGER, "-o", "x.txt"], "error: cannot tell the output format from 'x.txt'"),
    (["compile", TIGER, "-o", "-"], "error: writing to stdout needs --format"),
    (["compile", TIGER, "-o", "x.pomdp", "-c", "3x=1"], "error: cannot read constant definition '3x=1'"),
    (["compile", TIGER, "-o", "x.pomdp", "-c", "m=3"], "error: the constant m is the maximum time step and is set by pbcp-dd itself"),
    (["compile", TIGER, "-o", "x.pomdp", "--discount", "1.5"], "error: --discount 1.5 is not in [0, 1]"),
    (["compile", TIGER, "-o", "x.pomdp", "--method", "magic"],
     "error: argument --method: invalid choice: 'magic'"),
    (["compile", TIGER], "error: the following arguments are required: -o/--output"),
    (["compile", TIGER, "-o", "x.pomdp", "--factored"], "error: the factored model is written as POMDPX or RDDL, not as pomdp"),
    (["compile", TIGER, "-o", "x.pomdpx", "--method", "enumerate"],
     "error: the factored model comes from the symbolic compiler, not from --method enumerate"),
    (["frobnicate"], "error: argument COMMAND: invalid choice: 'frobnicate'"),
    (["compile", TIGER, "-o", "no/such/dir/x.pomdp"], "error: cannot write 'no/such/dir/x.pomdp': the directory 'no/such/dir' does not exist"),
    (["compile", TIGER, "-o", "/proc/x.json"], "error: cannot write '/proc/x.json': No such file or directory"),
    (["compile", TIGER, "--format", "json", "-o", "."], "error: cannot write '.': it is a directory"),
    (["compile", TIGER, "-o", "x.json", "-c", "n=3)"], "error: cannot read the value of -c n=3)"),
    (["compile", TIGER, "-o", "x.json", "-c", "n=a b"], "error: cannot read the value of -c n=a b"),
    (["compile", "missing.lpmln", "-o", "x.json"], "error: cannot open 'missing.lpmln': no such file"),
    (["compile", ".", "-o", "x.json", "--format", "json"], "error: cannot tell the input language of '.' from its extension"),
]


@pytest.mark.parametrize(("arguments", "message"), ERRORS)
def test_user_errors(arguments: list[str], message: str, capsys, tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("hello")
    code, _, err = run(capsys, *arguments)
    assert code == 1
    first = err.splitlines()[0]
    # argparse words its own messages differently across Python versions after the choice
    assert first == message or (first.startswith(message) and "invalid choice" in message)
    assert "Traceback" not in err


def test_input_errors_have_locations(tmp_path: Path, capsys) -> None:
    source = tmp_path / "bad.lpmln"
    source.write_text("a.\nb :- a,, c.\n")
    code, _, err = run(capsys, "compile", source, "-o", tmp_path / "x.pomdp")
    assert code == 1
    assert err.startswith(f"{source}:2:8: error: syntax error")
    assert not (tmp_path / "x.pomdp").exists()


def test_assumption_violations_exit_with_status_one(tmp_path: Path, capsys) -> None:
    source = tmp_path / "concurrent.lpmln"
    source.write_text(TIGER.read_text().replace(":- not 1 { act_Listen", "% :- not 1 { act_Listen"))
    code, _, err = run(capsys, "compile", source, "-o", tmp_path / "x.pomdp")
    assert code == 1
    assert err.startswith("error: Assumption 1 violated: actions Listen and Open(left) are executed together")


def test_no_partial_output_on_error(tmp_path: Path, capsys) -> None:
    target = tmp_path / "x.json"
    target.write_text("old")
    source = tmp_path / "bad.lpmln"
    source.write_text("fl_X(a).")
    assert run(capsys, "compile", source, "-o", target)[0] == 1
    assert target.read_text() == "old"


def test_module_entry_point_prints_no_traceback(tmp_path: Path) -> None:
    result = subprocess.run([sys.executable, "-m", "pbcp_dd", "compile", str(tmp_path / "none.lpmln"), "-o", "x.json"],
                            capture_output=True, text=True)
    assert result.returncode == 1
    assert result.stderr.startswith("error: cannot open")
    assert "Traceback" not in result.stderr


def test_no_command_prints_help(capsys) -> None:
    assert main([]) == 1
    assert "usage: pbcp-dd" in capsys.readouterr().err


def test_clingo_warnings_are_shown_with_their_location(tmp_path: Path, capsys) -> None:
    """A misspelled atom makes a rule never fire: clingo says so, and so do we (not with -q)."""
    source = tmp_path / "typo.lpmln"
    source.write_text(
        "{fl_X(t,0); fl_X(f,0)} = 1.\n"
        "fl_X(V,I+1) :- fl_X(V,I), not -fl_X(V,I+1), I < m.\n"
        "-fl_X(V,I+1) :- act_Flip(I), fl_X(V,I), I < m.\n"
        "fl_X(t,I+1) :- act_Flip(I), fl_X(f,I), I < m.\n"
        "fl_X(f,I+1) :- act_Flip(I), fl_x(t,I), I < m.\n"
        "{act_Flip(I)} :- I = 0..m-1.\n"
        ":- not 1 {fl_X(t,I); fl_X(f,I)} 1, I = 0..m.\n")
    for method in ("symbolic", "enumerate", "compositional"):
        code, _, err = run(capsys, "compile", source, "-o", tmp_path / "x.json", "--method", method)
        assert code == 1 and "Assumption 2 violated" in err  # the typo breaks the flip
        assert f"warning: {source}:5:29: atom does not occur in any rule head: fl_x(t,I)" in err, method
    code, _, err = run(capsys, "compile", source, "-o", tmp_path / "x.json", "-q")
    assert code == 1 and "warning:" not in err  # (the notes name files under this test's directory)


@pytest.mark.parametrize("value", ["0.85", "1/3", ".5", "2e-1", "-3", '"x"', "f(1,2)", "a"])
def test_constant_values_clingo_accepts_or_numbers(value: str, capsys, tmp_path: Path) -> None:
    code, _, err = run(capsys, "compile", TIGER, "-o", tmp_path / "x.json", "-c", f"unused={value}", "-q")
    assert code == 0, err
