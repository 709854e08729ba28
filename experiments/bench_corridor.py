"""A deterministic corridor: the symbolic compiler where no pf constant breaks the structure.

A robot moves Left or Right along N cells (pBC+, no pf constant, no observation).  Before
each step's subprogram ("exactly one cell") was conjoined into the laws that mention it,
the answer-set conjunction remembered every subset of cells: 16 s at 22 cells, minutes at
40.  For each N: the flat symbolic compile, the factored one and the enumeration, each in a
fresh process (median of --repeat runs, capped), and the peak memory.  Writes
experiments/results/corridor.{json,md}.

    python experiments/bench_corridor.py
    python experiments/bench_corridor.py --cells 10 40 160 --repeat 1
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"
CELLS = [10, 20, 40, 80, 160, 320]

CORRIDOR = """\
:- sorts cell.
:- objects 1..{n} :: cell.
:- constants Pos :: inertialFluent(cell); Left, Right :: exogenousAction.
:- variables c, c1 :: cell.
noconcurrency.
caused Pos = c1 after Right & Pos = c where c1 = c + 1.
caused Pos = c1 after Left & Pos = c where c1 = c - 1.
reward 1 if Pos = {n} after Right.
"""

_RUN = """
import json, resource, sys, time
from pbcp_dd.cli import main
started = time.perf_counter()
code = main(sys.argv[1:])
print(json.dumps({"code": code, "seconds": time.perf_counter() - started,
                  "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def run(arguments: list[str], cap: float) -> dict[str, object]:
    try:
        done = subprocess.run([sys.executable, "-c", _RUN, *arguments], capture_output=True, text=True, timeout=cap)
    except subprocess.TimeoutExpired:
        return {"status": f"> {cap:.0f} s"}
    lines = done.stdout.strip().splitlines()
    if done.returncode != 0 or not lines:
        return {"status": "error: " + (done.stderr.strip().splitlines() or ["?"])[-1]}
    result = json.loads(lines[-1])
    return {"status": "ok" if result["code"] == 0 else "failed", **result}


def measure(path: Path, output: Path, method: str, repeat: int, cap: float) -> dict[str, object]:
    arguments = ["compile", str(path), "-o", str(output), "-q"]
    if method == "factored":
        arguments.append("--factored")
    else:
        arguments += ["--method", method]
    runs = [run(arguments, cap) for _ in range(repeat)]
    good = [r for r in runs if r.get("status") == "ok"]
    if len(good) < len(runs):
        return next(r for r in runs if r.get("status") != "ok")
    return {"status": "ok", "seconds": statistics.median(float(r["seconds"]) for r in good),  # type: ignore[arg-type]
            "peak_mib": max(float(r["peak_mib"]) for r in good)}  # type: ignore[arg-type]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cells", nargs="+", type=int, default=CELLS)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--cap", type=float, default=300.0)
    parser.add_argument("--no-save", action="store_true")
    arguments = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        for n in arguments.cells:
            path = Path(scratch) / f"corridor{n}.pbcp"
            path.write_text(CORRIDOR.format(n=n))
            row: dict[str, object] = {"cells": n}
            for method, suffix in (("symbolic", "json"), ("factored", "pomdpx"), ("enumerate", "json")):
                result = measure(path, Path(scratch) / f"out.{suffix}", method, arguments.repeat, arguments.cap)
                row[method] = result
            rows.append(row)
            print(json.dumps(row), flush=True)
    table = render(rows)
    print(table)
    if not arguments.no_save:
        RESULTS.mkdir(parents=True, exist_ok=True)
        (RESULTS / "corridor.json").write_text(json.dumps(rows, indent=1) + "\n")
        (RESULTS / "corridor.md").write_text(table + "\n")


def _cell(result: object, key: str) -> str:
    assert isinstance(result, dict)
    if result.get("status") != "ok":
        return str(result.get("status"))
    value = float(result[key])
    return f"{value:.2f}" if key == "seconds" else f"{value:.0f}"


def render(rows: list[dict[str, object]]) -> str:
    lines = [
        "# Deterministic corridor: symbolic compile without pf constants",
        "",
        f"`python experiments/bench_corridor.py` on {platform.machine()}, Python {platform.python_version()}; "
        "fresh processes, median of the runs, capped.",
        "",
        "| cells | symbolic flat (s) | peak MiB | symbolic factored (s) | peak MiB | enumerate (s) | peak MiB |",
        "| ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for row in rows:
        cells = [str(row["cells"])]
        for method in ("symbolic", "factored", "enumerate"):
            cells += [_cell(row[method], "seconds"), _cell(row[method], "peak_mib")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
