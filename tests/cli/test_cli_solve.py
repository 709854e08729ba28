"""pbcp-dd solve, simulate and policy-graph: output, logs, policies between the commands,
model files, and every user error as one paragraph with exit status 1."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from pbcp_dd.cli import main
from pbcp_dd.io.cassandra import save_cassandra
from pbcp_dd.io.pomdpx import save_pomdpx
from tests.solve.models import BUSY, TIGER_PBCP, factored, flat, two_questions

TIGER = str(TIGER_PBCP)
BUSY_FILES = [str(f) for f in BUSY]
STOP = re.compile(r"^stop: (?P<stop>[a-z ]+); lower (?P<lower>\S+), upper (?P<upper>\S+), gap (?P<gap>\S+) "
                  r"after \S+ s \(\S+ s CPU\), \d+ trials, \d+ backups")


def run(capsys: pytest.CaptureFixture[str], *arguments: object) -> tuple[int, str, str]:
    code = main([str(a) for a in arguments])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def final(out: str) -> re.Match[str]:
    match = STOP.match(out.splitlines()[-1])
    assert match, out
    return match


def test_solve_prints_the_progress_table_and_the_stop_line(capsys) -> None:
    code, out, err = run(capsys, "solve", TIGER, "--precision", "0.001")
    assert code == 0
    lines = out.splitlines()
    assert lines[0].split() == ["time", "(s)", "trials", "backups", "alphas", "points", "lower", "upper", "gap"]
    rows = [line.split() for line in lines[1:-1]]
    assert rows and all(len(row) == 8 for row in rows)
    match = final(out)
    assert match["stop"] == "precision reached"
    assert float(match["lower"]) <= 19.37137 <= float(match["upper"]) + 1e-5 and float(match["gap"]) <= 0.001
    assert "compiled" in err and "note: hidden: 2 values in 1 belief block(s): TigerPosition (2)" in err


def test_quiet_prints_only_the_stop_line(capsys) -> None:
    code, out, err = run(capsys, "solve", TIGER, "-q", "--precision", "0.1")
    assert code == 0 and len(out.splitlines()) == 1 and err == ""
    final(out)


def test_the_log_is_json_lines(tmp_path: Path, capsys) -> None:
    log = tmp_path / "run.jsonl"
    code, out, _ = run(capsys, "solve", TIGER, "--log", log, "-q")
    assert code == 0
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(records) >= 2
    keys = {"seconds", "trials", "backups", "alpha_vectors", "lower", "upper", "gap"}
    for record in records[:-1]:
        assert keys <= set(record) and "stop" not in record
        assert record["gap"] == pytest.approx(record["upper"] - record["lower"])
    assert keys | {"stop"} <= set(records[-1]) and records[-1]["stop"] == "precision reached"
    assert [r["trials"] for r in records] == sorted(r["trials"] for r in records)
    assert records[-1]["upper"] == pytest.approx(float(final(out)["upper"]), rel=1e-5)


def test_a_written_policy_is_simulated_and_drawn(tmp_path: Path, capsys) -> None:
    policy = tmp_path / "busy.policy"
    code, out, _ = run(capsys, "solve", *BUSY_FILES, "--discount", "0.9", "-o", policy, "-q")
    assert code == 0 and f"written to {policy}" in out
    lower = float(final(out)["lower"])
    code, out, _ = run(capsys, "simulate", *BUSY_FILES, "--discount", "0.9", "--policy", policy, "--trials", "300",
                       "--seed", "2", "-q")
    assert code == 0
    assert out.splitlines()[0] == "trials: 300 (300 ended in an absorbing state)"
    mean, half = (float(v) for v in re.search(r"^discounted reward: (\S+) ± (\S+)$", out, re.M).groups())
    assert abs(mean - lower) <= 3 * half
    code, again, _ = run(capsys, "simulate", *BUSY_FILES, "--discount", "0.9", "--policy", policy, "--trials", "300",
                         "--seed", "2", "-q")
    assert again == out  # the seed makes it reproducible
    code, out, _ = run(capsys, "simulate", *BUSY_FILES, "--discount", "0.9", "--policy", policy, "--trials", "100",
                       "--start", "ItemReq=coke", "-q")
    assert code == 0 and "Deliver(coke," in out
    graph = tmp_path / "busy.dot"
    code, _, _ = run(capsys, "policy-graph", *BUSY_FILES, "--discount", "0.9", "--policy", policy, "-o", graph, "-q",
                     "--depth", "3")
    text = graph.read_text()
    assert code == 0 and text.startswith("digraph policy {") and "Terminated=f" in text
    code, out, _ = run(capsys, "policy-graph", *BUSY_FILES, "--discount", "0.9", "--policy", policy, "-o", "-", "-q",
                       "--depth", "3")
    assert code == 0 and out == text


@pytest.mark.parametrize("suffix", [".pomdp", ".pomdpx"])
def test_model_files(suffix: str, tmp_path: Path, capsys) -> None:
    path = tmp_path / f"tiger{suffix}"
    if suffix == ".pomdp":
        save_cassandra(flat(TIGER_PBCP), path)
    else:
        save_pomdpx(factored(TIGER_PBCP), path)
    policy = tmp_path / "tiger.policy"
    code, out, err = run(capsys, "solve", path, "-o", policy)
    assert code == 0 and "compiled" not in err
    match = final(out)
    assert float(match["lower"]) <= 19.37137 <= float(match["upper"]) + 1e-5
    code, out, _ = run(capsys, "simulate", path, "--policy", policy, "--trials", "20", "--steps", "30", "-q")
    assert code == 0 and out.startswith("trials: 20 (0 ended in an absorbing state)")


def test_pomdp_solve_alpha_vectors(tmp_path: Path, capsys) -> None:
    """-o NAME.alpha writes pomdp-solve's vectors; simulate reads them (flat models only)."""
    path = tmp_path / "tiger.pomdp"
    save_cassandra(flat(TIGER_PBCP), path)
    policy = tmp_path / "tiger.alpha"
    code, out, _ = run(capsys, "solve", path, "-o", policy, "--precision", "0.01", "-q")
    assert code == 0 and f"written to {policy}" in out
    lower = float(final(out)["lower"])
    lines = policy.read_text().split("\n")
    assert lines[0] in ("0", "1", "2") and lines[2] == ""
    code, out, _ = run(capsys, "simulate", path, "--policy", policy, "--trials", "1000", "--steps", "120", "-q")
    assert code == 0
    mean, half = (float(v) for v in re.search(r"^discounted reward: (\S+) ± (\S+)$", out, re.M).groups())
    assert abs(mean - lower) <= 3 * half + 0.1  # steps past 120 weigh 0.95^120 = 0.002 each
    code, out, err = run(capsys, "solve", *BUSY_FILES, "-o", tmp_path / "busy.alpha", "-q")
    assert code == 1 and "has fully observable variables" in err and "-o model.pomdp" in err


def test_discount_on_a_model_file_prints_a_note(tmp_path: Path, capsys) -> None:
    path = tmp_path / "tiger.pomdp"
    save_cassandra(flat(TIGER_PBCP), path)
    code, out, err = run(capsys, "solve", path, "--discount", "0.9", "--precision", "0.01")
    assert code == 0
    assert f"note: --discount 0.9 replaces the discount 0.95 of {path}" in err.splitlines()
    assert float(final(out)["lower"]) < 10  # the tiger is worth less at 0.9 (8.49 or so)
    code, _, err = run(capsys, "solve", path, "--discount", "0.95", "--precision", "0.01")
    assert code == 0 and "replaces" not in err  # the same discount: nothing to say
    code, _, err = run(capsys, "solve", path, "--discount", "0.9", "-q", "--precision", "0.01")
    assert code == 0 and err == ""


def test_a_policy_written_for_a_model_with_blocks_out_of_order_reads_back(tmp_path: Path, capsys) -> None:
    path = tmp_path / "q.pomdpx"
    save_pomdpx(two_questions(joint_question=False, third=True), path)
    policy = tmp_path / "q.policy"
    assert run(capsys, "solve", path, "--precision", "0.3", "-o", policy, "-q")[0] == 0
    code, out, _ = run(capsys, "simulate", path, "--policy", policy, "--trials", "50", "-q")
    assert code == 0 and out.startswith("trials: 50 (0 ended in an absorbing state)")


# --- user errors -----------------------------------------------------------------------------


def _write_discount_one(tmp_path: Path) -> None:
    save_cassandra(flat(TIGER_PBCP).with_discount(1.0), tmp_path / "undiscounted.pomdp")


def _write_tiger_policy(tmp_path: Path) -> None:
    save_pomdpx(factored(TIGER_PBCP), tmp_path / "tiger.pomdpx")
    assert main(["solve", str(tmp_path / "tiger.pomdpx"), "-q", "--precision", "0.5", "-o",
                 str(tmp_path / "tiger.policy")]) == 0


ERRORS = [
    (["solve", TIGER, "--precision", "0"], "error: the precision must be a positive number, not 0.0"),
    (["solve", TIGER, "--precision", "-1"], "error: the precision must be a positive number, not -1.0"),
    (["solve", TIGER, "--precision", "nan"], "error: the precision must be a positive number, not nan"),
    (["solve", TIGER, "--precision", "inf"], "error: the precision must be a positive number, not inf"),
    (["solve", TIGER, "--precision", "x"], "error: argument --precision: invalid float value: 'x'"),
    (["solve", TIGER, "--timeout", "-1"], "error: the timeout must be a non-negative number of seconds, not -1.0"),
    (["solve", TIGER, "--discount", "1"], "error: --discount 1.0 is not in [0, 1)"),
    (["solve", TIGER, "--discount", "-0.5"], "error: --discount -0.5 is not in [0, 1)"),
    (["solve", "undiscounted.pomdp"], "undiscounted.pomdp:11:1: error: the discount 1 is not below 1: the solver needs a discounted model"),
    (["solve", "undiscounted.pomdp", "-c", "n=1"], "error: -c, --init and --at-most-one-action apply to descriptions, not to model files"),
    (["solve", "undiscounted.pomdp", TIGER], "error: give one model file (.pomdpx or .pomdp), or the files of a description"),
    (["solve", TIGER, "-o", "no/such/dir/x.policy"],
     "error: cannot write 'no/such/dir/x.policy': the directory 'no/such/dir' does not exist"),
    (["solve", TIGER, "--log", "."], "error: cannot write '.': it is a directory"),
    (["solve", "missing.pomdpx"], "error: cannot read 'missing.pomdpx': No such file or directory"),
    (["simulate", "tiger.pomdpx", "--policy", "tiger.policy", "--start", "TigerPosition"],
     "error: --start 'TigerPosition' is not CONSTANT=VALUE"),
    (["simulate", "tiger.pomdpx", "--policy", "tiger.policy", "--start", "Tiger=left"],
     "error: 'Tiger' is not a state constant of the model"),
    (["simulate", "tiger.pomdpx", "--policy", "tiger.policy", "--start", "TigerPosition=left", "--start", "A=b"],
     "error: 'A' is not a state constant of the model"),
    (["simulate", "tiger.pomdpx", "--policy", "tiger.policy", "--start", "TigerPosition=left", "--start",
      "TigerPosition=right"], "error: --start gives TigerPosition two values, left and right"),
    (["simulate", "tiger.pomdpx", "--policy", "tiger.policy", "--start", "TigerPosition=middle"],
     "error: 'middle' is not a value of TigerPosition"),
    (["simulate", "tiger.pomdpx", "--policy", "tiger.policy", "--trials", "0"], "error: --trials must be at least 1, not 0"),
    (["simulate", "tiger.pomdpx", "--policy", "none.policy"], "error: cannot read 'none.policy': No such file or directory"),
    (["simulate", "tiger.pomdpx"], "error: the following arguments are required: --policy"),
    (["simulate", *BUSY_FILES, "--policy", "tiger.policy"],
     "error: tiger.policy:3:1: the policy is for a model with 2 hidden state(s) and 1 observed value(s), "
     "this model has 8 and 2"),
    (["policy-graph", "tiger.pomdpx", "--policy", "tiger.policy", "-o", "-", "--depth", "-1"],
     "error: --depth must be at least 0 and --max-nodes at least 1"),
    (["policy-graph", "tiger.pomdpx", "--policy", "tiger.policy"],
     "error: the following arguments are required: -o/--output"),
]


@pytest.mark.parametrize(("arguments", "message"), ERRORS, ids=[" ".join(a[:1] + a[-2:]) for a, _ in ERRORS])
def test_user_errors(arguments: list[str], message: str, capsys, tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    _write_discount_one(tmp_path)
    if arguments[0] != "solve":
        _write_tiger_policy(tmp_path)
    capsys.readouterr()
    code, out, err = run(capsys, *arguments)
    assert code == 1 and out == ""
    assert "Traceback" not in err
    lines = err.splitlines()
    errors = [line for line in lines if not line.startswith(("compiled ", "warning: "))]
    # one paragraph: the error, then its notes
    assert errors[0] == message
    assert all(line.startswith("  note: ") for line in errors[1:])
    assert not (tmp_path / "x.policy").exists()


def test_a_partly_expanded_policy_is_announced_and_simulated_as_solved(tmp_path: Path, capsys, monkeypatch) -> None:
    """Where the frames of the symmetries are too many for the expansion, the file's
    expansion covers the beliefs from b0 only: the note says so, and pbcp-dd's simulate runs
    the canonical vectors the file marks, exactly as the Python API runs the solved policy."""
    import pbcp_dd.solve.policy as policy_module
    from pbcp_dd.solve import read_policy, simulate, solve

    monkeypatch.setattr(policy_module, "EXPANSION_LIMIT", 60)  # 2i2p2r: 8 frames, so 8 x vectors > 60
    policy = tmp_path / "busy.policy"
    code, out, err = run(capsys, "solve", *BUSY_FILES, "--discount", "0.9", "--precision", "0.1", "-o", policy)
    assert code == 0
    assert re.search(r"policy of \d+ canonical vectors and an expansion of \d+ written to", out)
    assert "note: the policy is solved on canonical beliefs" in err and "pbcp-dd simulate" in err
    code, out, _ = run(capsys, "simulate", *BUSY_FILES, "--discount", "0.9", "--policy", policy, "--trials", "200",
                       "--seed", "4", "-q")
    assert code == 0
    solution = solve(factored(*BUSY, discount=0.9), precision=0.1)
    read = read_policy(policy, solution.model)
    assert read.canonical is not None
    for x in solution.policy.vectors:  # the same seed: the same run, its vectors in the file
        assert np.array_equal(read.vectors[x], solution.policy.vectors[x])
        assert np.array_equal(read.actions[x], solution.policy.actions[x])
    expected = simulate(solution.model, read, trials=200, seed=4)
    assert out.splitlines()[:len(expected.lines())] == expected.lines()


def test_an_alpha_file_of_a_canonical_policy_is_called_its_expansion(tmp_path: Path, capsys, monkeypatch) -> None:
    """A .alpha file holds the expansion only (the format has no place for the canonical
    vectors): the stop line and the note say so, and name the .policy file as the keeper."""
    import pbcp_dd.solve.policy as policy_module

    monkeypatch.setattr(policy_module, "EXPANSION_LIMIT", 3)  # the tiger's 2 frames x 4 vectors > 3
    path = tmp_path / "tiger.pomdp"
    save_cassandra(flat(TIGER_PBCP), path)
    alpha = tmp_path / "tiger.alpha"
    code, out, err = run(capsys, "solve", path, "--precision", "0.01", "-o", alpha)
    assert code == 0 and "interchangeable values" in err
    assert re.search(r"the expansion of a policy of \d+ canonical vectors, \d+ vectors, written to .*tiger\.alpha$", out)
    assert "canonical vectors and an expansion" not in out
    assert "a .policy file keeps the canonical vectors too" in err
