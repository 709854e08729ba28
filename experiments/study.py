"""What every study of `experiments/` shares: a list of independent cells, cached results,
parallel runs, the header, the writers and the plots.

A study is a list of :class:`Cell` (one configuration each, described by JSON-able
parameters) and a worker, a module-level function ``worker(cell) -> dict``.  :func:`run_cells`
runs the cells that have no result yet under ``OUT/cells/STUDY/KEY.json`` (so an interrupted
study resumes where it stopped, and a finished cell is never computed again), through
joblib (``--jobs``; ``--jobs 1`` runs in this process) with a tqdm progress bar on stderr.
Because a cell is plain data and a worker a plain function, the same list can be handed to
another scheduler: ``dask.bag.from_sequence(cells).map(worker)`` or
``ray.get([ray.remote(worker).remote(c) for c in cells])`` give the same dictionaries.

Timings are CPU seconds (``time.process_time`` of the worker, ``resource.getrusage`` of
its children): the machine is shared, and wall seconds grow with the other jobs.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import platform
import resource
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"
ENCODINGS = ROOT / "encodings"

SKIPPED = "skipped"
"""The status prefix of a cell that could not run here (no prototype checkout, no pomdpsol)."""


@dataclass(frozen=True)
class Cell:
    """One independent configuration of a study."""

    study: str
    key: str
    """Unique within the study; the file name of the cached result."""
    params: Mapping[str, Any] = field(default_factory=dict)

    def path(self, out: Path) -> Path:
        return out / "cells" / self.study / f"{self.key}.json"


Worker = Callable[[Cell], dict[str, Any]]


def _run_one(worker: Worker, cell: Cell, out: Path) -> dict[str, Any]:
    started = time.perf_counter()
    try:
        result = worker(cell)
    except Exception as error:  # a failed cell is a row that says so, not a lost study
        result = {"status": f"error: {type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''}"}
    result = {"key": cell.key, **dict(cell.params), **result, "cell_wall_seconds": time.perf_counter() - started}
    path = cell.path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(".tmp")
    temporary.write_text(json.dumps(result, indent=1, sort_keys=True, default=_json_default) + "\n")
    temporary.replace(path)
    return result


def _json_default(value: object) -> object:
    if hasattr(value, "item"):  # numpy scalars
        return value.item()  # type: ignore[attr-defined]
    raise TypeError(f"cannot write {type(value).__name__} as JSON")


NOT_RUN = "not run"
"""The status of a cell without a result when a study is rendered with --only-cached."""


def run_cells(cells: Sequence[Cell], worker: Worker, out: Path, *, jobs: int = 1, description: str = "",
              compute: bool = True) -> list[dict[str, Any]]:
    """The results of all cells, in the order of `cells`; only cells without a cached result
    run (none with `compute` False: they get the status "not run")."""
    keys = [c.key for c in cells]
    if len(set(keys)) != len(keys):
        raise ValueError("cell keys must be unique within a study")
    from tqdm import tqdm

    cached: dict[str, dict[str, Any]] = {}
    for cell in cells:
        if cell.path(out).is_file():
            result = json.loads(cell.path(out).read_text())
            # a cell skipped for want of a tool runs again once the tool is there
            if not str(result.get("status", "")).startswith(SKIPPED):
                cached[cell.key] = result
    todo = [c for c in cells if c.key not in cached]
    fresh: dict[str, dict[str, Any]] = {}
    if not compute:
        return [cached.get(c.key) or {"key": c.key, **dict(c.params), "status": NOT_RUN} for c in cells]
    bar = tqdm(total=len(cells), initial=len(cached), desc=description or (cells[0].study if cells else ""),
               file=sys.stderr, disable=None)
    if jobs == 1 or len(todo) <= 1:
        for cell in todo:
            bar.set_postfix_str(cell.key)
            fresh[cell.key] = _run_one(worker, cell, out)
            bar.update()
    else:
        from joblib import Parallel, delayed

        parallel = Parallel(n_jobs=jobs, return_as="generator_unordered")
        for result in parallel(delayed(_run_one)(worker, c, out) for c in todo):
            fresh[result["key"]] = result
            bar.set_postfix_str(result["key"])
            bar.update()
    bar.close()
    return [cached.get(c.key) or fresh[c.key] for c in cells]


# ---- measuring ------------------------------------------------------------------------------


@dataclass(frozen=True)
class ChildRun:
    """A command run in a fresh process: its output, CPU seconds and whether it was stopped."""

    returncode: int | None
    stdout: str
    stderr: str
    cpu_seconds: float
    wall_seconds: float
    timed_out: bool


def _limits(gib: float | None, cpu_seconds: float | None) -> Callable[[], None] | None:
    if gib is None and cpu_seconds is None:
        return None

    def apply() -> None:
        if gib is not None:
            limit = int(gib * (1 << 30))
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        if cpu_seconds is not None:
            # SIGXCPU at the soft limit (the default action ends the process), SIGKILL at the hard one
            soft = max(1, math.ceil(cpu_seconds))
            resource.setrlimit(resource.RLIMIT_CPU, (soft, soft + 5))

    return apply


def run_child(command: Sequence[str], *, timeout: float, memory_gib: float | None = None,
              cpu_seconds: float | None = None, env: Mapping[str, str] | None = None,
              cwd: Path | None = None) -> ChildRun:
    """Run `command` with a wall-clock timeout, an address-space limit and a CPU-time limit
    (on a shared machine a wall-clock cap measures the other jobs); the CPU seconds reported
    are the child's (and its children's) user + system time."""
    environment = dict(os.environ, OPENBLAS_NUM_THREADS="1", **(env or {}))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    process = subprocess.Popen(list(command), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env=environment, cwd=cwd, preexec_fn=_limits(memory_gib, cpu_seconds))
    try:
        stdout, stderr = process.communicate(timeout=timeout)
        timed_out = False
    except subprocess.TimeoutExpired:
        process.kill()
        stdout, stderr = process.communicate()
        timed_out = True
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return ChildRun(None if timed_out else process.returncode, stdout, stderr, cpu,
                    time.perf_counter() - started, timed_out)


def last_line(text: str, width: int = 140) -> str:
    lines = [line for line in text.strip().splitlines() if line.strip()]
    line = lines[-1].strip() if lines else "?"
    return line if len(line) <= width else line[: width - 1] + "…"


# ---- the header, writers, plots ----------------------------------------------------------


def versions() -> dict[str, str]:
    found = {}
    for name in ("pbcp-dd", "clingo", "dd", "numpy", "scipy", "joblib", "matplotlib"):
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _commit() -> str:
    try:
        done = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT,
                              timeout=10)
        return done.stdout.strip() or "?"
    except (OSError, subprocess.TimeoutExpired):
        return "?"


def header(title: str, command: str, notes: Iterable[str] = ()) -> str:
    """The opening of a study's markdown summary: command, machine, versions, date."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    pinned = ", ".join(f"{k} {v}" for k, v in versions().items())
    lines = [f"# {title}", "", f"`{command}`", "",
             f"- machine: {_cpu_model()}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
             f"load average {load:.1f} when the summary was written (the machine is shared)",
             f"- Python {platform.python_version()}; {pinned}; commit {_commit()}",
             f"- date: {time.strftime('%Y-%m-%d %H:%M %Z')}",
             "- times are CPU seconds (user + system of the process that did the work) unless a column says wall"]
    lines += [f"- {note}" for note in notes]
    return "\n".join(lines) + "\n"


def markdown_table(rows: Sequence[Mapping[str, Any]], columns: Sequence[tuple[str, str]]) -> str:
    """A markdown table of `rows` with (key, heading) columns; None and missing keys are empty."""
    lines = ["| " + " | ".join(h for _, h in columns) + " |", "|" + "---|" * len(columns)]
    for row in rows:
        lines.append("| " + " | ".join(_cell(row.get(k)) for k, _ in columns) + " |")
    return "\n".join(lines)


def _cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        if math.isnan(value):
            return ""
        return f"{value:.4g}"
    return str(value).replace("|", "\\|")


def write_outputs(out: Path, name: str, rows: Sequence[Mapping[str, Any]], summary: str) -> list[Path]:
    """OUT/NAME.json (every row), OUT/NAME.csv (the scalar columns) and OUT/NAME.md."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{name}.json", out / f"{name}.csv", out / f"{name}.md"]
    paths[0].write_text(json.dumps(list(rows), indent=1, sort_keys=True, default=_json_default) + "\n")
    columns = sorted({k for row in rows for k, v in row.items() if not isinstance(v, (dict, list))})
    with paths[1].open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: row.get(k) for k in columns})
    paths[2].write_text(summary if summary.endswith("\n") else summary + "\n")
    return paths


def pyplot() -> Any:
    """matplotlib's pyplot on the Agg backend (files only, no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def fit_exponent(xs: Sequence[float], ys: Sequence[float]) -> float | None:
    """The slope of log y against log x (least squares); None with fewer than two points."""
    points = [(math.log(x), math.log(y)) for x, y in zip(xs, ys, strict=True) if x > 0 and y > 0]
    if len(points) < 2 or len({p[0] for p in points}) < 2:
        return None
    mean_x = sum(p[0] for p in points) / len(points)
    mean_y = sum(p[1] for p in points) / len(points)
    numerator = sum((p[0] - mean_x) * (p[1] - mean_y) for p in points)
    denominator = sum((p[0] - mean_x) ** 2 for p in points)
    return numerator / denominator


def arguments(description: str, argv: Sequence[str] | None, extra: Callable[[argparse.ArgumentParser], None] | None = None
              ) -> argparse.Namespace:
    """The options every study takes: --quick, --out, --jobs (and the study's own)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--quick", action="store_true",
                        help="the small variant CI runs (seconds per cell, a fraction of the configurations)")
    parser.add_argument("--out", type=Path, default=None,
                        help="output directory (default experiments/results, or experiments/results/quick with --quick); "
                             "cells already there are not recomputed")
    parser.add_argument("--jobs", type=int, default=1, help="cells run in parallel through joblib (default 1)")
    parser.add_argument("--only-cached", action="store_true",
                        help="compute nothing: write the summary from the cells already in the output directory "
                             "(the others are marked \"not run\")")
    if extra is not None:
        extra(parser)
    parsed = parser.parse_args(argv)
    if parsed.out is None:
        parsed.out = RESULTS / "quick" if parsed.quick else RESULTS
    return parsed


def command_line(script: str, argv: Sequence[str] | None) -> str:
    given = list(sys.argv[1:] if argv is None else argv)
    shown = [a for a in given]
    return " ".join(["python", f"experiments/{script}", *shown])


def prototype_root() -> Path | None:
    """The pbcplus2pomdp checkout named by $PBCPLUS2POMDP_DIR, if it is there."""
    root = os.environ.get("PBCPLUS2POMDP_DIR")
    if root and (Path(root) / "examples" / "dialog").is_dir():
        return Path(root)
    return None


# ---- compiling in a fresh process ------------------------------------------------------------

_COMPILE = r"""
import json, resource, sys, time, warnings
warnings.simplefilter("ignore")
from pbcp_dd.frontend import load_program
spec = json.loads(sys.argv[1])
started = time.process_time()
program = load_program(spec["files"], spec["constants"], at_most_one_action=spec["at_most_one_action"])
out = {}
if spec["method"] == "symbolic":
    from pbcp_dd.compile.factor import factored_model
    from pbcp_dd.compile.symbolic import SymbolicCompilation
    from pbcp_dd.io.pomdpx import save_pomdpx
    from pbcp_dd.model.factored import check_factored
    compilation = SymbolicCompilation(program)
    model = factored_model(compilation, spec["discount"])
    check_factored(model)
    if spec["output"]:
        save_pomdpx(model, spec["output"])
    out.update(states=model.state_space_size, actions=len(model.actions))
    seconds = time.process_time() - started
    if spec["count"]:
        out["d1_answer_sets"] = str(compilation.d1.answer_sets.count())
else:
    from pbcp_dd.compile import compile_flat
    model = compile_flat(program, spec["discount"], spec["method"])
    out.update(states=model.sizes[0], actions=model.sizes[1], observations=model.sizes[2])
    seconds = time.process_time() - started
out.update(cpu_seconds=seconds, peak_mib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
print(json.dumps(out))
"""


def compile_in_child(files: Sequence[str | Path], constants: Mapping[str, str], method: str, *, cap: float,
                     at_most_one_action: bool = False, output: Path | None = None, discount: float = 0.9,
                     memory_gib: float = 6.0, count: bool = False) -> dict[str, Any]:
    """Compile in a fresh process by `method` ("symbolic": the factored model end to end, to
    POMDPX when `output` is given; "enumerate" / "compositional": the flat model), stopped
    after `cap` CPU seconds (or 4 `cap` + 120 wall seconds) or past `memory_gib`.  The result: status, cpu_seconds (of the
    compilation, reading the input included), peak_mib, sizes, and with `count` the number
    of D1 answer sets (as a decimal string: it exceeds 2^64)."""
    spec = {"files": [str(f) for f in files], "constants": dict(constants), "at_most_one_action": at_most_one_action,
            "method": method, "cap": cap, "discount": discount, "output": str(output) if output else None,
            "count": count}
    run = run_child([sys.executable, "-c", _COMPILE, json.dumps(spec)], timeout=4 * cap + 120, cpu_seconds=cap,
                    memory_gib=memory_gib + 1, env={"PBCP_DD_GROUNDING_MEMORY_GIB": str(memory_gib)}, cwd=ROOT)
    if run.timed_out:
        return {"status": f"stopped after {run.wall_seconds:.0f} s wall ({run.cpu_seconds:.0f} CPU s)",
                "cpu_seconds": run.cpu_seconds}
    if run.returncode in (-signal.SIGXCPU, -signal.SIGKILL) and run.cpu_seconds >= 0.9 * cap - 1:
        return {"status": f"> {cap:g} CPU s", "cpu_seconds": run.cpu_seconds}
    if run.returncode != 0:
        message = last_line(run.stderr)
        if "memory" in message.lower() or "bad_alloc" in message:
            return {"status": f"> {memory_gib:g} GiB", "cpu_seconds": run.cpu_seconds, "message": message}
        return {"status": f"failed: {message}", "cpu_seconds": run.cpu_seconds}
    return {"status": "ok", **json.loads(run.stdout.strip().splitlines()[-1])}
