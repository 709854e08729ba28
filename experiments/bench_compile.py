"""Compile benchmark of the symbolic compiler on the dialog family (issue: symbolic compiler).

Measures, in fresh processes and as the median of 3 runs, the end-to-end factored compile
(read, ground, diagrams, factored model, POMDPX), peak memory, BDD and ADD sizes, the flat
symbolic compile for small domains and the compositional enumeration where it finishes
under the cap; enumeration times come from experiments/results/baseline.json
(bench_baseline.py, minutes per domain) unless --enumerate-up-to asks for fresh runs.
Prints the table, the growth with the domain size, and writes experiments/results/compile.{json,md}
(and compile_scaling.png when matplotlib is installed).

    python experiments/bench_compile.py
    python experiments/bench_compile.py --sizes 2i2p2r 4i3p2r 10i10p10r --repeat 5

`--domains` measures instead the rows of issue 11 (large fluent domains): the factored compile
of the corridor (320 and 1,000 cells), RockSample(7, 8) and (11, 11) and the dialog at
10i10p10r and 20i20p20r, end to end through the command line in fresh processes, in CPU
seconds (steadier than wall time on a shared machine) with the peak memory and the issue's
target for each; writes experiments/results/compile_domains.{json,md}.

    python experiments/bench_compile.py --domains
    python experiments/bench_compile.py --domains corridor320 rocksample7_8
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

from pbcp_dd.bench import DEFAULT_SIZES, growth, load_baseline, parse_size, run, save, table

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"
DIALOG = ROOT / "encodings" / "dialog" / "dialog.lpmln"


def dialog_size(domain: str) -> float:
    """|S|·|A| of a dialog domain: i·p·r·2 states, 3 + i + p + r + i·p·r + 1 actions."""
    i, p, r = parse_size(domain)
    return float(i * p * r * 2 * (3 + i + p + r + i * p * r + 1))


def plot(rows: list, path: Path, baseline: dict[tuple[str, str], float]) -> bool:
    """Compile time against the number of states × actions, log-log (needs matplotlib)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    figure, axis = plt.subplots(figsize=(6, 4))
    for method, label in (("factored", "symbolic, factored (end to end)"), ("symbolic", "symbolic, flat"),
                          ("compositional", "compositional enumeration"), ("enumerate", "enumeration")):
        measured = {dialog_size(r.domain): r.seconds for r in rows if r.method == method and r.status == "ok" and r.seconds}
        earlier = {dialog_size(d): t for (d, m), t in baseline.items() if m == method and dialog_size(d) not in measured}
        points = sorted({**earlier, **measured}.items())
        if points:
            axis.loglog([p[0] for p in points], [p[1] for p in points], marker="o", label=label)
    axis.set_xlabel("|S| · |A| (dialog domain)")
    axis.set_title("points without a fresh run come from experiments/results/baseline.json", fontsize=8)
    axis.set_ylabel("compile time (s)")
    axis.grid(True, which="both", alpha=0.3)
    axis.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    return True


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

ROCKSAMPLE = ROOT / "encodings" / "rocksample" / "rocksample.pbcp"
# the map of SARSOP's RockSample_11_11.pomdpx (its <Description>), read after rocksample.pbcp
ROCKSAMPLE_11_11 = """\
:- parameters n = 11, k = 11, start_x = 0, start_y = 5.
:- parameters
    rock_x(0) = 0, rock_y(0) = 3;  rock_x(1) = 0, rock_y(1) = 7;  rock_x(2) = 1, rock_y(2) = 8;
    rock_x(3) = 2, rock_y(3) = 4;  rock_x(4) = 3, rock_y(4) = 3;  rock_x(5) = 3, rock_y(5) = 8;
    rock_x(6) = 4, rock_y(6) = 3;  rock_x(7) = 5, rock_y(7) = 8;  rock_x(8) = 6, rock_y(8) = 1;
    rock_x(9) = 9, rock_y(9) = 3;  rock_x(10) = 9, rock_y(10) = 9.
"""

# name -> (what, target CPU seconds, target peak GiB)
DOMAINS: dict[str, tuple[str, float, float]] = {
    "corridor320": ("deterministic corridor, 320 cells", 2.0, 2.0),
    "corridor1000": ("deterministic corridor, 1,000 cells", 10.0, 2.0),
    "rocksample7_8": ("RockSample(7, 8)", 5.0, 2.0),
    "rocksample11_11": ("RockSample(11, 11)", 30.0, 2.0),
    "dialog10": ("dialog 10i10p10r (LPMLN)", 15.0, 2.0),
    "dialog20": ("dialog 20i20p20r (LPMLN)", 60.0, 4.0),
}

_RUN = """
import json, resource, sys, time
from pbcp_dd.cli import main
started, cpu = time.perf_counter(), time.process_time()
code = main(sys.argv[1:])
print(json.dumps({"code": code, "wall": time.perf_counter() - started, "cpu": time.process_time() - cpu,
                  "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def _domain_arguments(name: str, scratch: Path) -> list[str]:
    if name.startswith("corridor"):
        path = scratch / f"{name}.pbcp"
        path.write_text(CORRIDOR.format(n=int(name[len("corridor"):])))
        return [str(path)]
    if name == "rocksample7_8":
        return [str(ROCKSAMPLE)]
    if name == "rocksample11_11":
        path = scratch / "map_11_11.pbcp"
        path.write_text(ROCKSAMPLE_11_11)
        return [str(ROCKSAMPLE), str(path)]
    size = int(name[len("dialog"):])
    return [str(DIALOG), "-c", f"n_items={size}", "-c", f"n_persons={size}", "-c", f"n_rooms={size}"]


def measure_domains(names: list[str], repeat: int, cap: float) -> list[dict[str, object]]:
    """The factored compile of each domain (median CPU seconds of `repeat` fresh processes)."""
    rows: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory() as directory:
        scratch = Path(directory)
        for name in names:
            arguments = ["compile", *_domain_arguments(name, scratch), "--factored", "-o", str(scratch / "out.pomdpx"), "-q"]
            runs = []
            status = "ok"
            for _ in range(repeat):
                try:
                    done = subprocess.run([sys.executable, "-c", _RUN, *arguments], capture_output=True, text=True,
                                          timeout=cap)
                except subprocess.TimeoutExpired:
                    status = f"> {cap:.0f} s"
                    break
                lines = done.stdout.strip().splitlines()
                if done.returncode != 0 or not lines:
                    status = "error: " + (done.stderr.strip().splitlines() or ["?"])[-1]
                    break
                runs.append(json.loads(lines[-1]))
            row: dict[str, object] = {"domain": name, "status": status}
            if status == "ok":
                runs.sort(key=lambda r: float(r["cpu"]))
                middle = runs[len(runs) // 2]
                row.update(cpu=middle["cpu"], wall=middle["wall"], peak_mib=max(float(r["peak_mib"]) for r in runs))
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
    return rows


def domains_table(rows: list[dict[str, object]]) -> str:
    lines = [
        "# Compile benchmark: large fluent domains (issue 11)",
        "",
        f"`python experiments/bench_compile.py --domains` on {platform.machine()}, Python "
        f"{platform.python_version()}; factored compile end to end (`pbcp-dd compile --factored`), "
        "median CPU seconds of fresh processes (the machine is shared; wall time in brackets).",
        "",
        "| domain | CPU s (wall s) | peak MiB | target | met |",
        "| --- | ---: | ---: | --- | --- |",
    ]
    for row in rows:
        what, seconds, gib = DOMAINS[str(row["domain"])]
        target = f"<= {seconds:g} s, <= {gib:g} GiB"
        if row["status"] != "ok":
            lines.append(f"| {what} | {row['status']} | | {target} | no |")
            continue
        cpu, wall, peak = float(row["cpu"]), float(row["wall"]), float(row["peak_mib"])  # type: ignore[arg-type]
        met = "yes" if cpu <= seconds and peak <= gib * 1024 else "no"
        lines.append(f"| {what} | {cpu:.2f} ({wall:.2f}) | {peak:.0f} | {target} | {met} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", nargs="+", default=list(DEFAULT_SIZES))
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--cap", type=float, default=600.0, help="seconds per run")
    parser.add_argument("--enumerate-up-to", type=int, default=0, metavar="STATES",
                        help="run the enumeration for domains with at most this many states (default: use the baseline)")
    parser.add_argument("--compositional-up-to", type=int, default=50, metavar="STATES")
    parser.add_argument("--no-save", action="store_true")
    parser.add_argument("--domains", nargs="*", choices=sorted(DOMAINS), metavar="DOMAIN",
                        help=f"measure the large-domain rows instead ({', '.join(DOMAINS)}; default all)")
    arguments = parser.parse_args()
    if arguments.domains is not None:
        rows_d = measure_domains(arguments.domains or list(DOMAINS), arguments.repeat, arguments.cap)
        rendered_d = domains_table(rows_d)
        print(rendered_d)
        if not arguments.no_save:
            RESULTS.mkdir(parents=True, exist_ok=True)
            (RESULTS / "compile_domains.json").write_text(json.dumps(rows_d, indent=1) + "\n")
            (RESULTS / "compile_domains.md").write_text(rendered_d + "\n")
        return
    baseline = load_baseline(RESULTS / "baseline.json")
    rows = run(str(DIALOG), arguments.sizes, repeat=arguments.repeat, cap=arguments.cap,
               enumerate_up_to=arguments.enumerate_up_to, compositional_up_to=arguments.compositional_up_to,
               baseline=baseline)
    rendered = (
        f"# Compile benchmark: dialog domain\n\n`python experiments/bench_compile.py` on {platform.machine()}, "
        f"Python {platform.python_version()}; medians of {arguments.repeat} fresh-process runs.\n\n"
        + table(rows, baseline) + "\n\n## Growth of the factored compile time\n\n" + growth(rows) + "\n"
    )
    print(rendered)
    if not arguments.no_save:
        save(rows, RESULTS, rendered)
        if plot(rows, RESULTS / "compile_scaling.png", baseline):
            print(f"plot: {RESULTS / 'compile_scaling.png'}")


if __name__ == "__main__":
    main()
