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
"""

from __future__ import annotations

import argparse
import platform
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", nargs="+", default=list(DEFAULT_SIZES))
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--cap", type=float, default=600.0, help="seconds per run")
    parser.add_argument("--enumerate-up-to", type=int, default=0, metavar="STATES",
                        help="run the enumeration for domains with at most this many states (default: use the baseline)")
    parser.add_argument("--compositional-up-to", type=int, default=50, metavar="STATES")
    parser.add_argument("--no-save", action="store_true")
    arguments = parser.parse_args()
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
