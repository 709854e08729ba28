"""The interop checks of issue 14 with their numbers: pyRDDLGym against the compiled model,
POMCP (pomdp-py) against the solver's certified bounds, one fixed policy in both simulators.

    python experiments/interop.py                 # the tests' sample sizes, and POMCP with more trials
    python experiments/interop.py --pomcp-trials 80

The statistics are the tests' own (tests/interop/); this prints their figures and writes
experiments/results/interop.md.  CPU seconds (time.process_time) per part.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pbcp_dd.solve import simulate, solve

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the checks are the tests' own
from tests.interop import test_pomdp_py as pp  # noqa: E402
from tests.interop import test_rddl as rd  # noqa: E402

RESULTS = ROOT / "experiments" / "results"


def _p(value: float) -> str:
    return f"{value:.3g}" if value > 0 else "0 (below double precision)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pomcp-trials", type=int, default=300)
    parser.add_argument("--pomcp-sims", type=int, default=300)
    parser.add_argument("--pomcp-depth", type=int, default=3)
    arguments = parser.parse_args()
    lines = ["# Interop checks (issue 14)", "", "Written by `python experiments/interop.py`; CPU seconds.", ""]

    lines += ["## pyRDDLGym's simulator against the compiled T, O, R, b0", "",
              "| model | episodes x steps | visited (s, a) | tested (>= 25 samples) | smallest p | failures | CPU s |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    with tempfile.TemporaryDirectory() as scratch:
        for name, (episodes, length) in sorted(rd.SAMPLED.items()):
            model = rd.compiled(name)
            start = time.process_time()
            samples = rd.sample(model, rd.environment(model, Path(scratch), seed=1), episodes=episodes, length=length, seed=2)
            verdict = rd.check(model, samples)
            seconds = time.process_time() - start
            lines.append(f"| {name} | {episodes} x {length} | {len(samples.outcomes)} | {verdict.tested} | "
                         f"{verdict.smallest_p:.3g} | {len(verdict.failures)} | {seconds:.1f} |")
            print(lines[-1], flush=True)
        for accuracy in (0.80, 0.75):
            wrong = pp._tiger_with_listening_accuracy(accuracy)
            episodes, length = rd.SAMPLED["tiger.pbcp"]
            samples = rd.sample(wrong, rd.environment(wrong, Path(scratch), seed=1), episodes=episodes, length=length, seed=2)
            verdict = rd.check(rd.compiled("tiger.pbcp"), samples)
            lines.append(f"| tiger hearing right {accuracy:.0%} (not 85%), checked against the compiled tiger | "
                         f"{episodes} x {length} | {len(samples.outcomes)} | {verdict.tested} | {verdict.smallest_p:.3g} | "
                         f"{len(verdict.failures)} | |")
            print(lines[-1], flush=True)

    model = pp.tiger()
    start = time.process_time()
    solution = solve(model, precision=0.01, timeout=60)
    solve_seconds = time.process_time() - start
    start = time.process_time()
    returns, steps = pp._geometric_pomcp_returns(model, trials=arguments.pomcp_trials, sims=arguments.pomcp_sims,
                                                 depth=arguments.pomcp_depth, seed=1)
    seconds = time.process_time() - start
    half = 1.96 * float(returns.std(ddof=1)) / math.sqrt(len(returns))
    lines += ["", "## POMCP (pomdp-py) on the tiger, discount 0.95, against the solver", "",
              f"pbcp-dd's solver: lower {solution.lower:.4f}, upper {solution.upper:.4f} ({solve_seconds:.2f} CPU s).",
              "",
              f"POMCP, {arguments.pomcp_sims} simulations per step, depth {arguments.pomcp_depth}, 500 particles, "
              f"exploration 50: {returns.mean():.3f} ± {half:.3f} (95%) over {len(returns)} trials of geometric length "
              f"(stop with probability 0.05 after each step: the mean undiscounted reward estimates V(b0) without bias), "
              f"{steps} steps, {seconds:.1f} CPU s; the interval "
              f"{'meets' if returns.mean() - half <= solution.upper and returns.mean() + half >= solution.lower else 'misses'}"
              " [lower, upper]."]
    print(lines[-1], flush=True)

    with tempfile.TemporaryDirectory() as scratch:
        path = Path(scratch) / "tiger.policy"
        solution.policy.write(path)
        ours = simulate(solution.model, solution.policy, trials=2000, steps=10, seed=3)
        theirs, _ = pp._pomdp_py_returns(model, path, trials=2000, steps=10, seed=4)
        wrong, _ = pp._pomdp_py_returns(pp._tiger_with_listening_accuracy(0.75), path, trials=2000, steps=10, seed=4)
    lines += ["", "## The solver's tiger policy, 2000 trials of 10 steps in each simulator", "",
              f"pbcp-dd: {ours.undiscounted}; pomdp-py (its AlphaVectorPolicy reading the .policy file, its exact "
              f"Histogram update): {np.mean(theirs):.4f} ± {1.96 * np.std(theirs, ddof=1) / math.sqrt(len(theirs)):.4f}; "
              f"two-sample chi-square of the trials' rewards p = {_p(pp._same_distribution(list(ours.returns), theirs))}; "
              f"against pomdp-py on a tiger hearing right 75%: p = {_p(pp._same_distribution(list(ours.returns), wrong))}."]
    print(lines[-1], flush=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "interop.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
