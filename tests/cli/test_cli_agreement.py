"""The README, the encodings' headers and the CLI agree: what the documentation shows runs."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from pbcp_dd.cli import build_parser, main
from tests.conftest import DIALOG, TIGER

ROOT = Path(__file__).resolve().parents[2]
ELABORATIONS = ROOT / "encodings" / "dialog"


def run(capsys: pytest.CaptureFixture[str], *arguments: object) -> tuple[int, str, str]:
    code = main([str(a) for a in arguments])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_diff_gives_an_elaborations_own_parameter_to_b(capsys) -> None:
    pbcp = ELABORATIONS / "dialog.pbcp"
    code, out, err = run(capsys, "diff", pbcp, "-e", ELABORATIONS / "noise.pbcp", "-c", "noisy=0", "-q")
    assert code == 0, err
    assert "the models are identical" in out
    # a parameter of both goes to both: n_items=3 changes A and B alike
    code, out, _ = run(capsys, "diff", pbcp, "-e", ELABORATIONS / "noise.pbcp", "-c", "n_items=3", "-q")
    assert code == 0 and re.search(r"states\s+24\s+24", out)


def test_diff_reports_a_parameter_that_neither_side_declares(capsys) -> None:
    code, _, err = run(capsys, "diff", ELABORATIONS / "dialog.pbcp", "-e", ELABORATIONS / "noise.pbcp",
                       "-c", "noisey=0", "-q")
    assert code == 1
    assert "error: -c noisey=...: the description has no parameter noisey" in err
    assert "noise_drop, noisy" in err


HEADERS = sorted([*(ROOT / "encodings").rglob("*.pbcp"), *(ROOT / "encodings").rglob("*.lpmln")])


@pytest.mark.parametrize("path", HEADERS, ids=lambda p: str(p.relative_to(ROOT / "encodings")))
def test_every_command_in_an_encodings_header_runs(path: Path, tmp_path: Path, monkeypatch, capsys) -> None:
    """The `pbcp-dd ...` commands that the headers show run (in a scratch directory, with
    the encodings where the header says)."""
    lines = path.read_text().splitlines()
    commands: list[str] = []
    for i, line in enumerate(lines):
        if line.lstrip("% ").startswith("pbcp-dd "):
            text = line.lstrip("% ")
            j = i
            while text.endswith("\\"):
                j += 1
                text = text[:-1] + lines[j][1:].strip()
            commands.append(text)
    (tmp_path / "encodings").symlink_to(ROOT / "encodings")
    monkeypatch.chdir(tmp_path)
    for command in commands:
        code, _, err = run(capsys, *command.split()[1:], "-q")
        assert code == 0, (command, err)


def test_the_elaborations_compile_at_the_sizes_the_readme_gives(tmp_path: Path, capsys) -> None:
    readme = (ROOT / "README.md").read_text()
    for name, constants in [("unavailable", ["-c", "n_items=3"]), ("interchangeable", ["-c", "n_items=4"]),
                            ("noise", []), ("busy", [])]:
        row = next(line for line in readme.splitlines() if line.startswith(f"| `{name}.pbcp`"))
        for constant in constants[1::2]:
            assert f"`-c {constant}`" in row, (name, row)
        code, _, err = run(capsys, "compile", DIALOG.with_suffix(".pbcp"), ELABORATIONS / f"{name}.pbcp", *constants,
                           "-o", tmp_path / f"{name}.json", "-q")
        assert code == 0, (name, err)


def test_verbose_prints_notes_stages_and_sizes(tmp_path: Path, capsys) -> None:
    code, _, err = run(capsys, "compile", TIGER, "-o", tmp_path / "t.pomdp", "-v")
    assert code == 0
    assert re.search(r"seconds per stage: front end [\d.]+, symbolic compiler [\d.]+, pomdp writer [\d.]+", err)
    assert re.search(r"nonzero entries: T \d+, O \d+, R \d+", err)
    code, _, err = run(capsys, "compile", TIGER, "-o", tmp_path / "t.pomdpx", "--factored", "-v")
    assert code == 0
    assert "POMDPX writer" in err and re.search(r"transition tables: \d+, \d+ entries", err)
    assert "state variables: " in err


def test_bench_runs_no_enumeration_unless_asked() -> None:
    arguments = build_parser().parse_args(["bench", "--sizes", "2i2p2r"])
    assert arguments.enumerate_up_to == 0 and arguments.compositional_up_to == 0


def test_ci_runs_the_readmes_test_command_verbatim() -> None:
    """CI installs and tests exactly as the README says (the test extra includes the interop
    extra, so pyRDDLGym and pomdp-py are installed and their tests run)."""
    readme = (ROOT / "README.md").read_text()
    command = 'python3 -m pip install ".[test]" && python3 -m pytest'
    assert f"```sh\n{command}\n```" in readme
    assert command in (ROOT / ".ci" / "run").read_text().splitlines()
    pyproject = (ROOT / "pyproject.toml").read_text()
    test_extra = pyproject.split("test = [", 1)[1].split("\n]", 1)[0]
    assert '"pbcp-dd[interop]"' in test_extra
