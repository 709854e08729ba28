"""Scaling against naive enumeration: compile time and peak memory by method and size.

    python experiments/scaling.py [--quick] [--out DIR] [--jobs N] [--cap S] [--families dialog corridor rocksample]

Three families, each compiled by the three methods in a fresh process per cell (its own
CPU seconds and peak resident memory), stopped at ``--cap`` seconds (default 600: the
issue's 10 minutes) or ``--memory-gib``:

* the dialog (``encodings/dialog/dialog.pbcp``) from 2i2p2r to 20i20p20r;
* the deterministic corridor of N cells (``encodings/corridor/corridor.pbcp``, no pf
  constant: the case where enumeration has few models per state);
* RockSample(n, k) (``encodings/rocksample/rocksample.pbcp``), rocks at cells drawn with a
  fixed seed, the robot starting in the middle of the west column.

``enumerate`` lists every stable model of D1 (the prototype's naive method),
``compositional`` enumerates per group of actions, ``symbolic`` is the factored compile end
to end (read, ground, diagrams, factored model, POMDPX file).  Sizes are run smallest
first; a method that fails at one size is not tried at larger ones of the family.  The
number of D1 answer sets (what enumeration would have to list) is counted on the BDD.
Writes ``scaling.{md,json,csv}`` and ``scaling.png`` (log-log, with fitted exponents of
CPU seconds against |S|·|A|).
"""

from __future__ import annotations

import json
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from experiments.study import (
    ENCODINGS,
    NOT_RUN,
    Cell,
    arguments,
    command_line,
    compile_in_child,
    fit_exponent,
    header,
    markdown_table,
    pyplot,
    run_cells,
    write_outputs,
)

STUDY = "scaling"
GENERATION = "generation"
"""The cells' directory: compile cells are shared with table1.py (its rows of the project's
dialog are cells of this study), so that no figure is computed twice."""
METHODS = ("enumerate", "compositional", "symbolic")
FAMILIES = ("dialog", "corridor", "rocksample")
SIZES: dict[str, tuple[str, ...]] = {
    "dialog": ("2i2p2r", "3i3p3r", "4i4p4r", "5i5p5r", "6i6p6r", "8i8p8r", "10i10p10r", "14i14p14r", "20i20p20r"),
    # (table1.py adds 2i3p2r, 3i3p2r and 4i3p2r to the same cells)
    "corridor": ("10", "20", "40", "80", "160", "320", "640", "1000"),
    "rocksample": ("3x2", "4x3", "5x4", "6x6", "7x8", "9x10", "11x11"),
}
QUICK_SIZES: dict[str, tuple[str, ...]] = {"dialog": ("2i2p2r",), "corridor": ("10", "20"), "rocksample": ("3x2",)}

def rocksample_map(n: int, k: int, seed: int = 0) -> str:
    """An elaboration of rocksample.pbcp: an n x n grid, k rocks at distinct cells drawn
    with `seed`, the robot at (0, n // 2) (RockSample(7, 8) keeps SARSOP's own map)."""
    if (n, k) == (7, 8):
        return ""
    rng = np.random.default_rng(seed)
    cells = rng.choice(n * n, size=k, replace=False)
    rocks = "; ".join(f"rock_x({r}) = {int(c) % n}, rock_y({r}) = {int(c) // n}" for r, c in enumerate(sorted(cells)))
    return f":- parameters n = {n}, k = {k}, start_x = 0, start_y = {n // 2}.\n:- parameters {rocks}.\n"


def inputs(family: str, size: str, directory: Path) -> tuple[list[Path], dict[str, str]]:
    """The input files and -c constants of one (family, size)."""
    if family == "dialog":
        i, p, r = (int(x) for x in size.replace("i", " ").replace("p", " ").replace("r", "").split())
        return [ENCODINGS / "dialog" / "dialog.pbcp"], {"n_items": str(i), "n_persons": str(p), "n_rooms": str(r)}
    if family == "corridor":
        return [ENCODINGS / "corridor" / "corridor.pbcp"], {"n": size}
    if family == "rocksample":
        n, k = (int(x) for x in size.split("x"))
        files = [ENCODINGS / "rocksample" / "rocksample.pbcp"]
        extra = rocksample_map(n, k)
        if extra:
            path = directory / "map.pbcp"
            path.write_text(extra)
            files.append(path)
        return files, {}
    raise ValueError(family)


def generation_cell(family: str, size: str, method: str, cap: float, memory: float) -> Cell:
    """The compile cell of (family, size, method), shared by scaling.py and table1.py."""
    return Cell(GENERATION, f"{family}-{size}-{method}",
                {"family": family, "size": size, "method": method, "cap": cap, "memory_gib": memory})


def worker(cell: Cell) -> dict[str, Any]:
    p = cell.params
    with tempfile.TemporaryDirectory() as scratch:
        files, constants = inputs(p["family"], p["size"], Path(scratch))
        return compile_in_child(files, constants, p["method"], cap=p["cap"], discount=0.95,
                                output=Path(scratch) / "model.pomdpx" if p["method"] == "symbolic" else None,
                                memory_gib=p["memory_gib"], count=p["method"] == "symbolic")


def run(families: Sequence[str], quick: bool, cap: float, memory: float, out: Path, jobs: int,
        compute: bool = True) -> list[dict[str, Any]]:
    """Wave by wave (the k-th size of every family): a (family, method) that failed stops."""
    sizes = {f: (QUICK_SIZES if quick else SIZES)[f] for f in families}
    stopped: set[tuple[str, str]] = set()
    results: list[dict[str, Any]] = []
    for wave in range(max(len(s) for s in sizes.values())):
        todo = [generation_cell(family, sizes[family][wave], method, cap, memory) for family in families if wave < len(sizes[family]) for method in METHODS
                if (family, method) not in stopped]
        done = run_cells(todo, worker, out, jobs=jobs, description=f"{STUDY} (size {wave + 1})", compute=compute)
        for result in done:
            if result["status"] not in ("ok", NOT_RUN):
                stopped.add((result["family"], result["method"]))
        results += done
    return results


def rows_of(results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    by = {r["key"]: r for r in results}
    rows = []
    every = {family: SIZES[family] + QUICK_SIZES[family] for family in FAMILIES}
    pairs = sorted(dict.fromkeys((r["family"], r["size"]) for r in results),
                   key=lambda fs: (FAMILIES.index(fs[0]), every[fs[0]].index(fs[1])))
    for family, size in pairs:
        symbolic = by.get(f"{family}-{size}-symbolic", {})
        flat = next((by[f"{family}-{size}-{m}"] for m in ("enumerate", "compositional")
                     if by.get(f"{family}-{size}-{m}", {}).get("status") == "ok"), {})
        row: dict[str, Any] = {"family": family, "size": size,
                               "states": symbolic.get("states") or flat.get("states"),
                               "actions": symbolic.get("actions") or flat.get("actions"),
                               "d1_answer_sets": symbolic.get("d1_answer_sets")}
        if row["d1_answer_sets"] is not None:
            count = int(row["d1_answer_sets"])
            row["d1_answer_sets"] = f"{count:.3e}" if count >= 10**6 else str(count)
        for method in METHODS:
            result = by.get(f"{family}-{size}-{method}")
            if result is None:
                row[method] = "not run (failed at a smaller size)"
                continue
            row[f"{method}_status"] = result["status"]
            if result["status"] == "ok":
                row[method] = f"{result['cpu_seconds']:.2f}"
                row[f"{method}_cpu_seconds"] = result["cpu_seconds"]
                row[f"{method}_peak_mib"] = round(result["peak_mib"], 1)
            else:
                row[method] = result["status"]
        symbolic_cpu, enumerate_cpu = row.get("symbolic_cpu_seconds"), row.get("enumerate_cpu_seconds")
        if symbolic_cpu and enumerate_cpu:
            row["enumerate_over_symbolic"] = round(enumerate_cpu / symbolic_cpu, 2)
        rows.append(row)
    return rows


def exponents(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, float | None]]:
    """Per family and method: the slope of log CPU seconds against log |S|·|A|."""
    found: dict[str, dict[str, float | None]] = {}
    for family in dict.fromkeys(r["family"] for r in rows):
        found[family] = {}
        for method in METHODS:
            points = [(r["states"] * r["actions"], r[f"{method}_cpu_seconds"]) for r in rows
                      if r["family"] == family and r.get(f"{method}_cpu_seconds") and r["states"] and r["actions"]]
            found[family][method] = fit_exponent([p[0] for p in points], [p[1] for p in points])
    return found


def plot(rows: Sequence[dict[str, Any]], slopes: dict[str, dict[str, float | None]], path: Path) -> None:
    plt = pyplot()
    families = list(dict.fromkeys(r["family"] for r in rows))
    figure, axes = plt.subplots(2, len(families), figsize=(4.5 * len(families), 7.5), squeeze=False)
    for column, family in enumerate(families):
        for method, marker in zip(METHODS, ("s", "^", "o"), strict=True):
            points = [(r["states"] * r["actions"], r[f"{method}_cpu_seconds"], r[f"{method}_peak_mib"]) for r in rows
                      if r["family"] == family and r.get(f"{method}_cpu_seconds") and r["states"] and r["actions"]]
            if not points:
                continue
            slope = slopes[family][method]
            label = method + (f" (exponent {slope:.2f})" if slope is not None else "")
            xs = [p[0] for p in points]
            axes[0][column].loglog(xs, [max(p[1], 1e-3) for p in points], marker=marker, label=label)
            axes[1][column].loglog(xs, [p[2] for p in points], marker=marker, label=method)
        axes[0][column].set_title(f"{family}: compile CPU s")
        axes[1][column].set_title(f"{family}: peak MiB")
        for axis in (axes[0][column], axes[1][column]):
            axis.set_xlabel("|S| · |A|")
            axis.grid(True, which="both", alpha=0.3)
            if axis.get_legend_handles_labels()[0]:
                axis.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def summary(rows: Sequence[dict[str, Any]], slopes: dict[str, dict[str, float | None]], command: str, cap: float,
            memory: float, quick: bool) -> str:
    notes = [f"each cell in a fresh process, stopped at {cap:g} CPU seconds or {memory:g} GiB; a method that failed at one "
             "size is not run at larger ones of the family; a cell computed by an earlier run keeps the cap it ran "
             "under (the `cap` of its JSON; a stopped cell's status says which limit stopped it)",
             "symbolic = factored compile end to end (read, ground, diagrams, factored model, POMDPX); enumerate and "
             "compositional = the flat model; peak = the process's maximum resident set",
             "D1 answer sets: counted on the BDD of D1 (what `--method enumerate` lists one by one)",
             "RockSample maps other than (7, 8): rocks at cells drawn by numpy's default_rng(0), robot at (0, n // 2)"]
    if quick:
        notes.append("QUICK variant: the smallest sizes only; not the study's figures")
    table = markdown_table(rows, [("family", "family"), ("size", "size"), ("states", "|S|"), ("actions", "|A|"),
                                  ("d1_answer_sets", "D1 answer sets"), ("enumerate", "enumerate s"),
                                  ("enumerate_peak_mib", "MiB"), ("compositional", "compositional s"),
                                  ("compositional_peak_mib", "MiB"), ("symbolic", "symbolic s"),
                                  ("symbolic_peak_mib", "MiB"), ("enumerate_over_symbolic", "enumerate / symbolic")])
    fits = ["| family | " + " | ".join(METHODS) + " |", "|---|" + "---|" * len(METHODS)]
    for family, by_method in slopes.items():
        fits.append(f"| {family} | " + " | ".join("" if by_method[m] is None else f"{by_method[m]:.2f}"
                                                   for m in METHODS) + " |")
    return (header("Scaling against naive enumeration", command, notes) + "\n" + table
            + "\n\n## Growth exponents\n\nSlope of log(CPU seconds) against log(|S|·|A|), least squares over the sizes "
              "each method finished (small sizes are dominated by the start-up of about 0.5 s, which flattens the "
              "slope).\n\n" + "\n".join(fits) + "\n\n![scaling](scaling.png)\n")


def main(argv: Sequence[str] | None = None) -> int:
    def extra(parser: Any) -> None:
        parser.add_argument("--cap", type=float, default=None, help="seconds per cell (default 600, quick 5)")
        parser.add_argument("--memory-gib", type=float, default=6.0, help="memory per cell (default 6 GiB)")
        parser.add_argument("--families", nargs="+", choices=FAMILIES, default=list(FAMILIES))

    options = arguments(__doc__.splitlines()[0], argv, extra)
    cap = options.cap or (5.0 if options.quick else 600.0)
    results = run(options.families, options.quick, cap, options.memory_gib, options.out, options.jobs,
                  compute=not options.only_cached)
    rows = rows_of(results)
    slopes = exponents(rows)
    plot(rows, slopes, options.out / "scaling.png")
    text = summary(rows, slopes, command_line("scaling.py", argv), cap, options.memory_gib, options.quick)
    write_outputs(options.out, "scaling", rows, text)
    (options.out / "scaling_exponents.json").write_text(json.dumps(slopes, indent=1, sort_keys=True) + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
