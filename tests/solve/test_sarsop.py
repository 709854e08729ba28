"""Cross-checks with SARSOP (skipped without `pomdpsol` on PATH; SARSOP's own examples
need $SARSOP_DIR): the bounds overlap, SARSOP's evaluator and simulator run pbcp-dd's
policies (the MOMDP form, hidden states in declaration order) and find their value, and
pbcp-dd runs SARSOP's policies."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from pbcp_dd.io.pomdpx import load_pomdpx, save_pomdpx
from pbcp_dd.model.access import planning_model
from pbcp_dd.model.factored import FactoredPomdp
from pbcp_dd.solve import read_policy, simulate, solve
from tests.solve.models import BUSY, TIGER_PBCP, TWO_TIGERS_PBCP, factored, two_questions
from tests.solve.sarsop_runs import POMDPSOL, Printed, sarsop

POMDPEVAL = shutil.which("pomdpeval")
POMDPSIM = shutil.which("pomdpsim")
SARSOP_DIR = os.environ.get("SARSOP_DIR")

pytestmark = pytest.mark.skipif(POMDPSOL is None, reason="SARSOP's pomdpsol is not on PATH")
needs_examples = pytest.mark.skipif(not SARSOP_DIR, reason="$SARSOP_DIR (SARSOP's sources, for its examples) is not set")


def evaluation(tool: str | None, model: Path, policy: Path, tmp_path: Path, *, steps: int,
               runs: int = 2000) -> tuple[float, float, float]:
    """The mean discounted reward pomdpeval or pomdpsim reports, with its 95% interval."""
    assert tool is not None
    result = subprocess.run([tool, str(model), "--policy-file", str(policy), "--simLen", str(steps),
                             "--simNum", str(runs), "--srand", "1"], capture_output=True, text=True, cwd=tmp_path,
                            timeout=600)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    row = re.findall(r"^\s*\d+\s+(-?[\d.e+-]+)\s+\((-?[\d.e+-]+),\s*(-?[\d.e+-]+)\)", result.stdout, re.M)[-1]
    mean, low, high = (float(v) for v in row)
    return mean, low, high


def assert_overlap(ours_lower: float, ours_upper: float, low: Printed, high: Printed) -> None:
    assert low.value - low.rounding <= ours_upper + 1e-9, (ours_lower, ours_upper, low, high)
    assert ours_lower <= high.value + high.rounding + 1e-9, (ours_lower, ours_upper, low, high)


CASES = {
    "tiger": (lambda: factored(TIGER_PBCP), 1e-3, 1e-3, 30),
    "two-tigers": (lambda: factored(TWO_TIGERS_PBCP), 0.01, 0.01, 15),
    "busy-2i2p2r-0.9": (lambda: factored(*BUSY, discount=0.9), 1e-3, 1e-3, 10),
}


@pytest.mark.parametrize("name", list(CASES))
def test_the_bounds_overlap_sarsops(name: str, tmp_path: Path) -> None:
    build, ours, theirs, seconds = CASES[name]
    model: FactoredPomdp = build()
    path = tmp_path / f"{name}.pomdpx"
    save_pomdpx(model, path)
    low, high, _ = sarsop(path, tmp_path, precision=theirs, timeout=seconds)
    solution = solve(model, precision=ours)
    assert_overlap(solution.lower, solution.upper, low, high)
    # and the file SARSOP solved is the model pbcp-dd solved
    again = solve(load_pomdpx(path), precision=ours)
    assert abs(again.lower - solution.lower) <= ours and abs(again.upper - solution.upper) <= ours


@needs_examples
@pytest.mark.parametrize(("example", "seconds"), [("Tiger", 30), ("RockSample_7_8", 20)])
def test_sarsops_examples(example: str, seconds: float, tmp_path: Path) -> None:
    assert SARSOP_DIR is not None
    path = Path(SARSOP_DIR) / "examples" / "POMDPX" / f"{example}.pomdpx"
    low, high, _ = sarsop(path, tmp_path, precision=1e-3, timeout=seconds)
    solution = solve(load_pomdpx(path), precision=1e-3, timeout=seconds)
    assert_overlap(solution.lower, solution.upper, low, high)


EVALUATED = {
    # model, precision, simulation length (the discounted tail beyond it is below 1e-2)
    "tiger": (lambda: factored(TIGER_PBCP), 1e-3, 300),
    "busy-2i2p2r-0.9": (lambda: factored(*BUSY, discount=0.9), 1e-3, 80),
    # hidden states written in declaration order although the blocks put C beside A
    "blocks-out-of-order": (lambda: two_questions(joint_question=False, third=True), 0.2, 120),
}


@pytest.mark.skipif(POMDPEVAL is None, reason="SARSOP's pomdpeval is not on PATH")
@pytest.mark.parametrize("name", list(EVALUATED))
def test_pomdpeval_finds_the_value_of_our_policy(name: str, tmp_path: Path) -> None:
    build, precision, steps = EVALUATED[name]
    model = build()
    path, policy = tmp_path / f"{name}.pomdpx", tmp_path / f"{name}.policy"
    save_pomdpx(model, path)
    solution = solve(model, precision=precision)
    solution.policy.write(policy)
    _, low, high = evaluation(POMDPEVAL, path, policy, tmp_path, steps=steps)
    # the policy is worth at least its lower bound and at most V* <= upper
    assert low - solution.gap <= solution.lower <= high, (solution.lower, solution.upper, low, high)


@pytest.mark.skipif(POMDPSIM is None, reason="SARSOP's pomdpsim is not on PATH")
def test_pomdpsim_runs_our_momdp_policy(tmp_path: Path) -> None:
    """The busy dialog's Terminated is fully observable: the policy has vectors for two
    observed values (obsValue 0 and 1)."""
    model = factored(*BUSY, discount=0.9)
    path, policy = tmp_path / "busy.pomdpx", tmp_path / "busy.policy"
    save_pomdpx(model, path)
    solution = solve(model, precision=1e-3)
    assert sorted(solution.policy.vectors) == [0, 1]
    solution.policy.write(policy)
    text = policy.read_text()
    assert 'numObsValue="2"' in text
    # solved on canonical beliefs: the file marks those vectors, and SARSOP skips the marks
    assert solution.policy.canonical is not None and 'form="canonical"' in text and ' symmetries="' in text
    _, low, high = evaluation(POMDPSIM, path, policy, tmp_path, steps=80)
    assert low - solution.gap <= solution.lower <= high


def test_pbcp_dd_runs_sarsops_momdp_policy(tmp_path: Path) -> None:
    model = factored(*BUSY, discount=0.9)
    path = tmp_path / "busy.pomdpx"
    save_pomdpx(model, path)
    low, high, policy_path = sarsop(path, tmp_path, precision=1e-3, timeout=10)
    planning = planning_model(load_pomdpx(path))
    policy = read_policy(policy_path, planning)
    result = simulate(planning, policy, trials=2000, seed=1)
    assert result.ended_absorbing == 2000
    half = result.discounted.half_width
    assert low.value - low.rounding - 3 * half <= result.discounted.mean <= high.value + high.rounding + 3 * half
