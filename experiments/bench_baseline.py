"""Baseline: generation time, peak memory and answer-set counts of the enumeration methods.

Each (method, domain) pair runs in a fresh Python process, so that peak memory is its own,
and is stopped after a time cap.  Prints a table and writes
experiments/results/baseline.{json,md}.

    python experiments/bench_baseline.py                  # the dialog domains of Table 1
    python experiments/bench_baseline.py --cap 60 --sizes 2i2p2r 3i3p2r
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"
DIALOG = ROOT / "encodings" / "dialog" / "dialog.lpmln"
DEFAULT_SIZES = ["2i2p2r", "2i3p2r", "3i3p2r", "4i3p2r"]
# the paper's Table 1 (pbcplus2pomdp on an i5-2400): naive and compositional generation time
PAPER = {"2i2p2r": ("49m10.495s", "0m13.611s"), "2i3p2r": ("> 1 hr", "0m22.723s"),
         "3i3p2r": ("> 1 hr", "0m41.944s"), "4i3p2r": ("> 1 hr", "2m56.652s")}

WORKER = r"""
import json, resource, sys, time
from pbcp_dd.compile import compile_flat
from pbcp_dd.lang.lpmln import load_lpmln
path, method, items, persons, rooms = sys.argv[1:6]
stats = {}
start = time.perf_counter()
program = load_lpmln([path], {"n_items": items, "n_persons": persons, "n_rooms": rooms})
model = compile_flat(program, 0.9, method, statistics=stats.__setitem__)
elapsed = time.perf_counter() - start
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"seconds": elapsed, "peak_mib": peak, "sizes": model.sizes, **stats}))
"""


def parse_size(text: str) -> tuple[int, int, int]:
    match = re.fullmatch(r"(\d+)i(\d+)p(\d+)r", text)
    if match is None:
        raise SystemExit(f"cannot read domain size {text!r}; write it like 2i3p2r")
    return int(match.group(1)), int(match.group(2)), int(match.group(3))


def run(method: str, size: str, cap: float) -> dict[str, object]:
    items, persons, rooms = parse_size(size)
    started = time.perf_counter()
    try:
        result = subprocess.run(
            [sys.executable, "-c", WORKER, str(DIALOG), method, str(items), str(persons), str(rooms)],
            capture_output=True, text=True, timeout=cap, cwd=ROOT,
        )
    except subprocess.TimeoutExpired:
        return {"method": method, "domain": size, "status": f"> {cap:g} s"}
    if result.returncode != 0:
        return {"method": method, "domain": size, "status": "failed", "error": result.stderr.strip()[-500:]}
    data = json.loads(result.stdout.strip().splitlines()[-1])
    data.update(method=method, domain=size, status="ok", wall_seconds=time.perf_counter() - started)
    return data


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", nargs="+", default=DEFAULT_SIZES)
    parser.add_argument("--methods", nargs="+", default=["enumerate", "compositional"])
    parser.add_argument("--cap", type=float, default=600.0, help="seconds per run (default 600)")
    parser.add_argument("--no-save", action="store_true", help="print only")
    arguments = parser.parse_args()

    rows = []
    for size in arguments.sizes:
        for method in arguments.methods:
            row = run(method, size, arguments.cap)
            rows.append(row)
            print(_line(row), flush=True)
    table = _table(rows)
    print()
    print(table)
    if not arguments.no_save:
        RESULTS.mkdir(parents=True, exist_ok=True)
        meta = {"python": platform.python_version(), "machine": platform.machine(),
                "processor": platform.processor() or platform.machine(), "cap_seconds": arguments.cap}
        (RESULTS / "baseline.json").write_text(json.dumps({"meta": meta, "runs": rows}, indent=1) + "\n")
        (RESULTS / "baseline.md").write_text(
            "# Baseline: enumeration methods on the dialog domain\n\n"
            f"`python experiments/bench_baseline.py` on {meta['machine']}, Python {meta['python']}; "
            f"each run in its own process, capped at {arguments.cap:g} s.\n\n" + table + "\n")


def _line(row: dict[str, object]) -> str:
    if row["status"] != "ok":
        return f"{row['domain']:>8} {row['method']:<14} {row['status']}"
    return (f"{row['domain']:>8} {row['method']:<14} {row['seconds']:9.2f} s {row['peak_mib']:8.1f} MiB "
            f"{row.get('d1_models', 0):>12,} D1 models")


def _table(rows: list[dict[str, object]]) -> str:
    lines = ["| domain | S/A/O | method | time (s) | peak memory (MiB) | D1 answer sets enumerated | paper (naive / compo) |",
             "| --- | --- | --- | ---: | ---: | ---: | --- |"]
    for row in rows:
        paper = " / ".join(PAPER.get(str(row["domain"]), ("", "")))
        if row["status"] != "ok":
            lines.append(f"| {row['domain']} | | {row['method']} | {row['status']} | | | {paper} |")
            continue
        sizes = "/".join(str(x) for x in row["sizes"])  # type: ignore[attr-defined]
        lines.append(f"| {row['domain']} | {sizes} | {row['method']} | {row['seconds']:.2f} | "
                     f"{row['peak_mib']:.0f} | {row.get('d1_models', 0):,} | {paper} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
