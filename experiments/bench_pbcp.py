"""The pBC+ front end against its LPMLN twin on the dialog family (issue: pBC+ language).

For each domain: the end-to-end factored compile of encodings/dialog/dialog.pbcp and of
dialog.lpmln (fresh processes, median of --repeat runs, as `pbcp-dd bench` measures it),
their ratio, and the time of the pBC+ front end alone (parse, checks, translation, the
pf-declaration check, the LPMLN parse of the translation; median in this process).
Writes experiments/results/pbcp.{json,md}.

    python experiments/bench_pbcp.py
    python experiments/bench_pbcp.py --sizes 2i2p2r 10i10p10r --repeat 5
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

from pbcp_dd.bench import measure, parse_size
from pbcp_dd.frontend import load_program

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"
TWINS = {"pbcp": ROOT / "encodings" / "dialog" / "dialog.pbcp", "lpmln": ROOT / "encodings" / "dialog" / "dialog.lpmln"}
SIZES = ["2i2p2r", "4i3p2r", "4i3p3r", "6i6p6r", "8i8p8r", "10i10p10r"]


def front_end_seconds(path: Path, size: str, repeat: int) -> float:
    items, persons, rooms = parse_size(size)
    constants = {"n_items": str(items), "n_persons": str(persons), "n_rooms": str(rooms)}
    runs = []
    for _ in range(repeat):
        started = time.perf_counter()
        load_program([path], constants)
        runs.append(time.perf_counter() - started)
    return statistics.median(runs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", nargs="+", default=SIZES)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--cap", type=float, default=600.0)
    parser.add_argument("--no-save", action="store_true")
    arguments = parser.parse_args()
    rows = []
    for size in arguments.sizes:
        row: dict[str, object] = {"domain": size}
        for name, path in TWINS.items():
            result = measure(str(path), "factored", size, repeat=arguments.repeat, cap=arguments.cap)
            row[f"{name}_seconds"] = result.seconds
            row[f"{name}_peak_mib"] = result.peak_mib
            row[f"{name}_status"] = result.status
            row["states"], row["actions"] = result.details.get("states"), result.details.get("actions")
            row[f"{name}_front_end_seconds"] = front_end_seconds(path, size, arguments.repeat)
        rows.append(row)
        print(json.dumps(row), flush=True)
    lines = [
        "# pBC+ front end: dialog.pbcp against its LPMLN twin dialog.lpmln",
        "",
        f"`python experiments/bench_pbcp.py` on {platform.machine()}, Python {platform.python_version()}; "
        f"factored compile end to end in fresh processes, median of {arguments.repeat}.",
        "",
        "| domain | states / actions | .lpmln compile (s) | .pbcp compile (s) | pbcp / lpmln | .lpmln front end (s) | .pbcp front end (s) | peak MiB lpmln / pbcp |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for row in rows:
        lp, pb = row["lpmln_seconds"], row["pbcp_seconds"]
        ratio = f"{pb / lp:.2f}" if isinstance(lp, float) and isinstance(pb, float) and lp > 0 else "-"
        lines.append(
            f"| {row['domain']} | {int(row['states'] or 0)} / {int(row['actions'] or 0)} | "
            f"{_number(lp)} | {_number(pb)} | {ratio} | {_number(row['lpmln_front_end_seconds'])} | "
            f"{_number(row['pbcp_front_end_seconds'])} | {_number(row['lpmln_peak_mib'], 0)} / {_number(row['pbcp_peak_mib'], 0)} |")
    rendered = "\n".join(lines)
    print(rendered)
    if not arguments.no_save:
        RESULTS.mkdir(parents=True, exist_ok=True)
        (RESULTS / "pbcp.json").write_text(json.dumps(rows, indent=1) + "\n")
        (RESULTS / "pbcp.md").write_text(rendered + "\n")


def _number(value: object, digits: int = 3) -> str:
    return f"{value:.{digits}f}" if isinstance(value, float) else "-"


if __name__ == "__main__":
    main()
