"""Table 1 of the paper, extended: generation and solving time on the dialog family.

    python experiments/table1.py [--quick] [--out DIR] [--jobs N] [--cap S] [--solve-timeout S]

Rows: the authors' models (pbcplus2pomdp's ``examples/dialog/dialog-{2i2p2r,2i3p2r,3i3p2r,
4i3p2r}.lpmln`` from ``$PBCPLUS2POMDP_DIR``, read with ``--at-most-one-action``: free
questions, 0.8 accuracy, rewards also after termination) and the project's
``encodings/dialog/dialog.pbcp`` at the same sizes and beyond (5i5p5r, 10i10p10r).  For each:
|S|, |A|, |Ω|; generation time by enumeration and by the compositional method (each stopped
at ``--cap`` seconds) and by the symbolic compiler to factored POMDPX, end to end; solving
time to precision 0.1 at discount 0.9, 0.8 and 0.7 by pbcp-dd's solver and, in the same
run, by SARSOP's ``pomdpsol`` when it is on PATH (each stopped at ``--solve-timeout``; the
gap reached is shown).  The project's rows are solved in the busy setting
(``busy.pbcp``: no idle action), since with the paper's costs doing nothing is optimal in
``dialog.pbcp`` (value 0).  Every cell runs in a fresh process (its own CPU seconds and peak
memory).  Writes ``table1.{md,json,csv}`` and ``table1.png``.
"""

from __future__ import annotations

import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from experiments import bench_solve, scaling
from experiments.study import (
    ENCODINGS,
    SKIPPED,
    Cell,
    arguments,
    command_line,
    compile_in_child,
    header,
    markdown_table,
    prototype_root,
    pyplot,
    run_cells,
    write_outputs,
)

STUDY = "table1"
DIALOG = ENCODINGS / "dialog"
AUTHORS_SIZES = ("2i2p2r", "2i3p2r", "3i3p2r", "4i3p2r")
PROJECT_SIZES = (*AUTHORS_SIZES, "5i5p5r", "10i10p10r")
DISCOUNTS = (0.9, 0.8, 0.7)
GENERATION = ("enumerate", "compositional", "symbolic")
SOLVERS = ("pbcp-dd", "SARSOP")

PAPER: dict[str, dict[str, str]] = {
    "2i2p2r": {"naive": "49m10.495s", "compo": "0m13.611s", "0.9": "0m6.123s", "0.8": "0m0.680s", "0.7": "0m0.249s"},
    "2i3p2r": {"naive": "> 1hr", "compo": "0m22.723s", "0.9": "4m43.572s", "0.8": "0m21.939s", "0.7": "0m2.294s"},
    "3i3p2r": {"naive": "> 1hr", "compo": "0m41.944s", "0.9": "> 1hr", "0.8": "8m14.415s", "0.7": "0m37.944s"},
    "4i3p2r": {"naive": "> 1hr", "compo": "2m56.652s", "0.9": "> 1hr", "0.8": "> 1hr", "0.7": "10m50.248s"},
}
"""Table 1 of the paper (pbcplus2pomdp and APPL on the authors' machine)."""


def sizes_of(size: str) -> dict[str, str]:
    i, p, r = (int(x) for x in size.replace("i", " ").replace("p", " ").replace("r", "").split())
    return {"n_items": str(i), "n_persons": str(p), "n_rooms": str(r)}


def observations_of(size: str) -> int:
    """|Ω| of the dialog: the all-NA observation, one per item, person and room, yes and no."""
    n = sizes_of(size)
    return 3 + sum(int(v) for v in n.values())


# ---- the cells ------------------------------------------------------------------------------

def model_files(model: str, size: str, root: str | None, busy: bool) -> tuple[list[str], dict[str, str], bool]:
    """Input files, -c constants and whether C(m) is added, for a row of the table."""
    if model == "authors":
        assert root is not None
        return [str(Path(root) / "examples" / "dialog" / f"dialog-{size}.lpmln")], {}, True
    files = [str(DIALOG / "dialog.pbcp"), *([str(DIALOG / "busy.pbcp")] if busy else [])]
    return files, sizes_of(size), False


def compile_row(model: str, size: str, method: str, root: str | None, *, busy: bool, cap: float,
                output: Path | None, discount: float = 0.9) -> dict[str, Any]:
    files, constants, at_most_one = model_files(model, size, root, busy)
    return compile_in_child(files, constants, method, cap=cap, at_most_one_action=at_most_one, output=output,
                            discount=discount)


def worker(cell: Cell) -> dict[str, Any]:
    """One cell: a generation (method) or a solver run (solver, discount)."""
    p = cell.params
    root = p.get("root")
    if p["model"] == "authors" and root is None:
        return {"status": f"{SKIPPED}: set PBCPLUS2POMDP_DIR to a pbcplus2pomdp checkout"}
    with tempfile.TemporaryDirectory() as scratch:
        directory = Path(scratch)
        if p["task"] == "generate":
            return compile_row(p["model"], p["size"], p["method"], root, busy=False, cap=p["cap"],
                                    output=directory / "model.pomdpx")
        if p["solver"] == "SARSOP" and not p["sarsop"]:
            return {"status": f"{SKIPPED}: pomdpsol is not on PATH"}
        path = directory / "model.pomdpx"
        compiled = compile_row(p["model"], p["size"], "symbolic", root, busy=p["model"] == "project",
                                    cap=p["cap"], output=path, discount=p["discount"])
        if compiled["status"] != "ok":
            return {"status": f"not compiled: {compiled['status']}"}
        case = bench_solve.Case(cell.key, "file", p["discount"], 0.1, p["timeout"], "")
        if p["solver"] == "pbcp-dd":
            run = bench_solve.run_pbcp(case, path, directory)
        else:
            bench_solve.SARSOP_MEMORY_GIB = int(p["sarsop_memory_gib"])
            run = bench_solve.run_sarsop(case, path, directory)
        if run.status != "ok":
            return {"status": run.status}
        return {"status": "ok", "cpu_seconds": run.cpu_seconds, "wall_seconds": run.seconds, "lower": run.lower,
                "upper": run.upper, "gap": run.gap, "stop": run.stop, "peak_mib": run.peak_mib}


def generation_cells(quick: bool, cap: float) -> list[Cell]:
    """The compile cells of the project's rows: those of scaling.py (one figure, one cell)."""
    return [scaling.generation_cell("dialog", size, method, cap, 6.0)
            for size in (("2i2p2r",) if quick else PROJECT_SIZES) for method in GENERATION]


def cells(quick: bool, cap: float, timeout: float, root: Path | None, sarsop: bool, memory: float) -> list[Cell]:
    authors = AUTHORS_SIZES[:1] if quick else AUTHORS_SIZES
    project = ("2i2p2r",) if quick else PROJECT_SIZES
    discounts = DISCOUNTS
    rows = [("authors", s) for s in authors] + [("project", s) for s in project]
    out = []
    for model, size in rows:
        common = {"model": model, "size": size, "root": str(root) if root else None, "cap": cap}
        if model == "authors":  # the project's rows are scaling.py's cells (generation_cells)
            for method in GENERATION:
                out.append(Cell(STUDY, f"{model}-{size}-generate-{method}",
                                {**common, "task": "generate", "method": method}))
        for discount in discounts:
            for solver in SOLVERS:
                out.append(Cell(STUDY, f"{model}-{size}-solve-{solver}-{discount}",
                                {**common, "task": "solve", "solver": solver, "discount": discount,
                                 "timeout": timeout, "sarsop": sarsop, "sarsop_memory_gib": memory}))
    return out


# ---- the table ------------------------------------------------------------------------------

def _not_ok(result: dict[str, Any] | None) -> str | None:
    """What a cell that did not run to the end shows ("" for no cell), or None."""
    if result is None:
        return ""
    status = result.get("status", "")
    if status.startswith(SKIPPED):
        return "skipped"
    return None if status == "ok" else status


def _seconds(result: dict[str, Any] | None) -> str:
    shown = _not_ok(result)
    if shown is not None or result is None:
        return shown or ""
    return f"{result['cpu_seconds']:.2f}"


def _solve(result: dict[str, Any] | None) -> str:
    shown = _not_ok(result)
    if shown is not None or result is None:
        return shown or ""
    if result.get("stop") == "precision reached":
        return f"{result['cpu_seconds']:.2f}"
    return f"gap {result['gap']:.3g} after {result['cpu_seconds']:.1f} ({result['stop']})"


def rows_of(results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (model, size) with the columns of the extended table."""
    by = {r["key"]: r for r in results}
    rows: list[dict[str, Any]] = []
    order = {size: i for i, size in enumerate(PROJECT_SIZES)}
    for model, size in sorted(dict.fromkeys((r["model"], r["size"]) for r in results),
                              key=lambda m: (m[0] != "authors", order.get(m[1], len(order)))):
        def get(suffix: str, model: str = model, size: str = size) -> dict[str, Any] | None:
            return by.get(f"{model}-{size}-{suffix}")

        symbolic = get("generate-symbolic") or {}
        flat = next((get(f"generate-{m}") for m in ("enumerate", "compositional")
                     if (get(f"generate-{m}") or {}).get("status") == "ok"), None)
        states = symbolic.get("states") or (flat or {}).get("states")
        actions = symbolic.get("actions") or (flat or {}).get("actions")
        observations = (flat or {}).get("observations") or (observations_of(size) if model == "project" or states else None)
        row: dict[str, Any] = {"model": model, "size": size, "states": states, "actions": actions,
                               "observations": observations}
        if model == "project" and actions:
            row["busy_actions"] = actions - 1
        for method in GENERATION:
            row[f"generate_{method}"] = _seconds(get(f"generate-{method}"))
        for discount in DISCOUNTS:
            for solver in SOLVERS:
                row[f"solve_{solver}_{discount}"] = _solve(get(f"solve-{solver}-{discount}"))
        paper = PAPER.get(size, {}) if model == "authors" else {}
        row["paper_naive"], row["paper_compo"] = paper.get("naive"), paper.get("compo")
        for discount in DISCOUNTS:
            row[f"paper_{discount}"] = paper.get(str(discount))
        rows.append(row)
    return rows


def plot(results: Sequence[dict[str, Any]], path: Path) -> None:
    """Generation and solving CPU seconds against |S|·|A|, log-log, one line per method."""
    plt = pyplot()
    by = {r["key"]: r for r in results}
    figure, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for model, marker in (("authors", "s"), ("project", "o")):
        sizes = list(dict.fromkeys(r["size"] for r in results if r["model"] == model))
        product = {}
        for size in sizes:
            symbolic = by.get(f"{model}-{size}-generate-symbolic", {})
            if symbolic.get("status") == "ok":
                product[size] = symbolic["states"] * symbolic["actions"]
        for method in GENERATION:
            points = [(product[s], by[f"{model}-{s}-generate-{method}"]["cpu_seconds"]) for s in sizes
                      if s in product and by.get(f"{model}-{s}-generate-{method}", {}).get("status") == "ok"]
            if points:
                axes[0].loglog(*zip(*points, strict=True), marker=marker, label=f"{model}: {method}")
        for solver in SOLVERS:
            for discount in DISCOUNTS:
                points = [(product[s], by[f"{model}-{s}-solve-{solver}-{discount}"]["cpu_seconds"]) for s in sizes
                          if s in product and by.get(f"{model}-{s}-solve-{solver}-{discount}", {}).get("status") == "ok"
                          and by[f"{model}-{s}-solve-{solver}-{discount}"].get("stop") == "precision reached"]
                if points:
                    axes[1].loglog(*zip(*points, strict=True), marker=marker, linestyle="-" if solver == "pbcp-dd" else "--",
                                   label=f"{model}: {solver} γ={discount}")
    axes[0].set_title("POMDP generation (CPU s)")
    axes[1].set_title("solving to precision 0.1 (CPU s; runs that reached it)")
    for axis in axes:
        axis.set_xlabel("|S| · |A|")
        axis.grid(True, which="both", alpha=0.3)
        if axis.get_legend_handles_labels()[0]:
            axis.legend(fontsize=6)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def summary(rows: Sequence[dict[str, Any]], command: str, cap: float, timeout: float, quick: bool) -> str:
    notes = [f"generation stopped at {cap:g} CPU seconds per cell, solving at {timeout:g} s "
             "per run (pbcp-dd's --timeout is wall clock, SARSOP's CPU time); a cell computed by an earlier run keeps "
             "the limits it ran under (in its JSON; a stopped cell's status says which limit stopped it)",
             "not run: the cell has no result yet (the study was stopped before it; rerun the command to compute it)",
             "authors' rows: pbcplus2pomdp's naive files with --at-most-one-action (C(m)); project rows: dialog.pbcp "
             "for generation, dialog.pbcp + busy.pbcp for solving (no idle action; |A| one less)",
             "|Ω| of the project's rows beyond what a flat compile checked: 3 + items + persons + rooms",
             "symbolic = the factored compile end to end (read, ground, diagrams, factored model, POMDPX file)"]
    if quick:
        notes.append("QUICK variant: a few cells only, short caps; not the study's figures")
    sizes = markdown_table(rows, [("model", "model"), ("size", "size"), ("states", "|S|"), ("actions", "|A|"),
                                  ("observations", "|Ω|"), ("generate_enumerate", "enumerate"),
                                  ("generate_compositional", "compositional"), ("generate_symbolic", "symbolic factored"),
                                  ("paper_naive", "paper naive"), ("paper_compo", "paper compo")])
    solving = markdown_table(rows, [("model", "model"), ("size", "size"),
                                    *((f"solve_{s}_{d}", f"{s} γ={d}") for d in DISCOUNTS for s in SOLVERS),
                                    *((f"paper_{d}", f"paper APPL γ={d}") for d in DISCOUNTS)])
    return (header("Table 1, extended: generation and solving on the dialog family", command, notes)
            + "\n## Generation (CPU seconds)\n\n" + sizes
            + "\n\n## Solving to precision 0.1 (CPU seconds, or the gap reached)\n\n" + solving
            + "\n\n![generation and solving time](table1.png)\n")


def main(argv: Sequence[str] | None = None) -> int:
    def extra(parser: Any) -> None:
        parser.add_argument("--cap", type=float, default=None, help="seconds per generation (default 600, quick 5)")
        parser.add_argument("--solve-timeout", type=float, default=None,
                            help="seconds per solver run (default 120, quick 5)")
        parser.add_argument("--sarsop-memory-gib", type=float, default=4.0)

    options = arguments(__doc__.splitlines()[0], argv, extra)
    cap = options.cap or (5.0 if options.quick else 600.0)
    timeout = options.solve_timeout or (5.0 if options.quick else 120.0)
    import shutil

    sarsop = shutil.which("pomdpsol") is not None
    todo = cells(options.quick, cap, timeout, prototype_root(), sarsop, options.sarsop_memory_gib)
    compiled = run_cells(generation_cells(options.quick, cap), scaling.worker, options.out, jobs=options.jobs,
                         description=f"{STUDY} (generation)", compute=not options.only_cached)
    results = [{**r, "key": f"project-{r['size']}-generate-{r['method']}", "model": "project", "task": "generate"}
               for r in compiled]
    results += run_cells(todo, worker, options.out, jobs=options.jobs, description=STUDY,
                         compute=not options.only_cached)
    rows = rows_of(results)
    plot(results, options.out / "table1.png")
    text = summary(rows, command_line("table1.py", argv), cap, timeout, options.quick)
    write_outputs(options.out, "table1", rows, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
