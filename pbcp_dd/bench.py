"""Compile benchmarks on the dialog family for `pbcp-dd bench` (the committed figures come from experiments/scaling.py).

Every measurement runs in a fresh Python process (so that peak memory is its own) and is
repeated; the table reports medians.  The symbolic compiler is measured end to end
(reading the program, grounding, diagrams, the factored model, writing POMDPX), the
enumeration methods as long as they finish under a cap.
"""

from __future__ import annotations

import json
import math
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

DEFAULT_SIZES = ("2i2p2r", "2i3p2r", "3i3p2r", "4i3p2r", "5i5p5r", "6i6p6r", "8i8p8r", "10i10p10r")
PAPER_COMPOSITIONAL = {"2i2p2r": 13.611, "2i3p2r": 22.723, "3i3p2r": 41.944, "4i3p2r": 176.652}
PAPER_NAIVE = {"2i2p2r": 2950.495}


def parse_size(text: str) -> tuple[int, int, int]:
    match = re.fullmatch(r"(\d+)i(\d+)p(\d+)r", text)
    if match is None:
        raise ValueError(f"cannot read domain size {text!r}; write it like 2i3p2r")
    return int(match.group(1)), int(match.group(2)), int(match.group(3))


@dataclass
class Measurement:
    """Medians over the repetitions of one (domain, method) pair."""

    domain: str
    method: str
    status: str
    seconds: float | None = None
    runs: list[float] = field(default_factory=list)
    peak_mib: float | None = None
    details: dict[str, float] = field(default_factory=dict)


def _worker(encoding: str, method: str, size: str) -> dict[str, object]:
    """Run one compilation in this process and return its figures."""
    import resource

    from .compile import compile_flat
    from .frontend import load_program

    items, persons, rooms = parse_size(size)
    constants = {"n_items": str(items), "n_persons": str(persons), "n_rooms": str(rooms)}
    figures: dict[str, float] = {}
    started = time.perf_counter()
    program = load_program([encoding], constants)
    if method == "factored":
        from .compile.factor import factored_model
        from .compile.symbolic import SymbolicCompilation
        from .io.pomdpx import write_pomdpx

        compilation = SymbolicCompilation(program, statistics=figures.__setitem__)
        model = factored_model(compilation, 0.95)
        with tempfile.TemporaryFile("w+", encoding="ISO-8859-1", errors="xmlcharrefreplace") as out:
            write_pomdpx(model, out)
            figures["pomdpx_bytes"] = out.tell()
        figures["d1_answer_sets"] = float(compilation.d1.answer_sets.count())
        figures["states"] = float(model.state_space_size)
        figures["actions"] = float(len(model.actions))
        figures["table_entries"] = float(model.table_entries())
    else:
        flat = compile_flat(program, 0.95, method, statistics=figures.__setitem__)
        figures["states"], figures["actions"], figures["observations"] = (float(x) for x in flat.sizes)
    elapsed = time.perf_counter() - started
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"seconds": elapsed, "peak_mib": peak, "figures": figures}


def measure(encoding: str, method: str, size: str, *, repeat: int, cap: float) -> Measurement:
    """Median time and the largest peak memory of `repeat` fresh-process runs."""
    runs, peaks = [], []
    details: dict[str, float] = {}
    for _ in range(repeat):
        try:
            result = subprocess.run(
                [sys.executable, "-m", "pbcp_dd.bench", "--worker", encoding, method, size],
                capture_output=True, text=True, timeout=cap,
            )
        except subprocess.TimeoutExpired:
            return Measurement(size, method, f"> {cap:g} s")
        if result.returncode != 0:
            message = (result.stderr.strip().splitlines() or ["failed"])[-1]
            return Measurement(size, method, f"failed: {message}")
        data = json.loads(result.stdout.strip().splitlines()[-1])
        runs.append(float(data["seconds"]))
        peaks.append(float(data["peak_mib"]))
        details = {k: float(v) for k, v in data["figures"].items()}
    return Measurement(size, method, "ok", statistics.median(runs), runs, max(peaks), details)


def table(rows: Sequence[Measurement], baseline: dict[tuple[str, str], float]) -> str:
    """The results as a markdown table, with ratios against the enumeration methods."""
    by = {(m.domain, m.method): m for m in rows}
    domains = list(dict.fromkeys(m.domain for m in rows))
    lines = [
        "| domain | states / actions | D1 answer sets | D1 BDD nodes | factored compile (s) | peak MiB | "
        "flat symbolic (s) | compositional (s) | enumerate (s) | enumerate / symbolic | compositional / symbolic | "
        "paper compositional (s) |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for domain in domains:
        factored = by.get((domain, "factored"))
        if factored is None:
            continue

        def seconds(method: str, domain: str = domain) -> tuple[str, float | None]:
            m = by.get((domain, method))
            if m is not None and m.status == "ok" and m.seconds is not None:
                return f"{m.seconds:.3f}", m.seconds
            if (domain, method) in baseline:
                value = baseline[domain, method]
                return f"{value:.2f} (baseline)", value
            return (m.status if m is not None else "-"), None

        d = factored.details
        flat_text, flat_seconds = seconds("symbolic")
        compositional_text, compositional_seconds = seconds("compositional")
        enumerate_text, enumerate_seconds = seconds("enumerate")
        reference = flat_seconds if flat_seconds is not None else factored.seconds
        ratio_e = f"{enumerate_seconds / reference:.0f}x" if enumerate_seconds and reference else "-"
        ratio_c = f"{compositional_seconds / reference:.1f}x" if compositional_seconds and reference else "-"
        paper = PAPER_COMPOSITIONAL.get(domain)
        lines.append(
            f"| {domain} | {int(d.get('states', 0))} / {int(d.get('actions', 0))} | {d.get('d1_answer_sets', 0):.3g} | "
            f"{int(d.get('d1_bdd_nodes', 0))} | "
            + (f"{factored.seconds:.3f}" if factored.seconds is not None else factored.status)
            + f" | {factored.peak_mib or 0:.0f} | {flat_text} | {compositional_text} | {enumerate_text} | "
            f"{ratio_e} | {ratio_c} | {paper if paper is not None else '-'} |"
        )
    return "\n".join(lines)


def growth(rows: Sequence[Measurement]) -> str:
    """How the factored compile time grows with the domain: time against |S|·|A|."""
    points = [(m.details.get("states", 0) * m.details.get("actions", 0), m.seconds, m.domain)
              for m in rows if m.method == "factored" and m.status == "ok" and m.seconds]
    points.sort()
    lines = ["| domain | |S|·|A| | time (s) | time ratio to previous | size ratio to previous | exponent |",
             "| --- | ---: | ---: | ---: | ---: | ---: |"]
    previous = None
    for size, seconds, domain in points:
        if previous is None or size <= previous[0]:
            lines.append(f"| {domain} | {size:.0f} | {seconds:.3f} | | | |")
        else:
            time_ratio, size_ratio = seconds / previous[1], size / previous[0]
            exponent = math.log(time_ratio) / math.log(size_ratio) if size_ratio > 1 and time_ratio > 0 else float("nan")
            lines.append(f"| {domain} | {size:.0f} | {seconds:.3f} | {time_ratio:.2f} | {size_ratio:.2f} | {exponent:.2f} |")
        previous = (size, seconds)
    return "\n".join(lines)


def load_baseline(path: Path) -> dict[tuple[str, str], float]:
    """Enumeration times from an earlier run (a JSON list of measurements; they take minutes)."""
    if not path.exists():
        return {}
    data = json.loads(path.read_text())
    return {(run["domain"], run["method"]): float(run["seconds"]) for run in data.get("runs", [])
            if run.get("status") == "ok"}


def run(
    encoding: str,
    sizes: Sequence[str],
    *,
    repeat: int = 3,
    cap: float = 600.0,
    enumerate_up_to: int = 0,
    compositional_up_to: int = 0,
    flat_up_to: int = 64,
    baseline: dict[tuple[str, str], float] | None = None,
    echo: bool = True,
) -> list[Measurement]:
    """Measure the factored compile for every size, the flat symbolic and the enumeration
    methods for domains with at most the given number of states."""
    rows = []
    for size in sizes:
        items, persons, rooms = parse_size(size)
        states = items * persons * rooms * 2
        plan = ["factored"]
        if states <= flat_up_to:
            plan.append("symbolic")
        if states <= compositional_up_to:
            plan.append("compositional")
        if states <= enumerate_up_to:
            plan.append("enumerate")
        for method in plan:
            result = measure(encoding, method, size, repeat=repeat if method != "enumerate" else 1, cap=cap)
            rows.append(result)
            if echo:
                shown = f"{result.seconds:.3f} s" if result.seconds is not None else result.status
                print(f"{size:>10} {method:<14} {shown:>12}  peak {result.peak_mib or 0:7.1f} MiB", file=sys.stderr, flush=True)
    return rows


def save(rows: Sequence[Measurement], directory: Path, rendered: str) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "compile.json").write_text(json.dumps([asdict(r) for r in rows], indent=1) + "\n")
    (directory / "compile.md").write_text(rendered + "\n")


def main(argv: Sequence[str] | None = None) -> None:
    arguments = list(sys.argv[1:] if argv is None else argv)
    if arguments[:1] == ["--worker"]:
        print(json.dumps(_worker(*arguments[1:4])))
        return
    raise SystemExit("use `pbcp-dd bench` or experiments/scaling.py")


if __name__ == "__main__":
    main()
