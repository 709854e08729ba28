"""Solver benchmark: `pbcp-dd solve` beside SARSOP's `pomdpsol`, same model files, same machine.

Every case is a model file (the dialog domains compiled once by pbcp-dd into factored POMDPX,
SARSOP's own example files from $SARSOP_DIR/examples/POMDPX, the generated large model);
both solvers get the same file, precision and time limit, each in a fresh process.  pbcp-dd
reports wall and CPU seconds (its --timeout is wall clock); SARSOP's --timeout and its
Time column are CPU seconds, so the ratio compares CPU seconds.  Peak memory is pbcp-dd's
(the child's maximum resident set).

    python experiments/bench_solve.py                      # all cases
    python experiments/bench_solve.py --cases tiger dialog-2i2p2r
    python experiments/bench_solve.py --no-sarsop

The aloha case needs Cassandra's pomdp-solve (github:cassandra/pomdp-solve) checked out
beside the project, in $POMDP_SOLVE_DIR.

Writes experiments/results/solve.{json,md}; cases not run keep their earlier rows there.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"
DIALOG = ROOT / "encodings" / "dialog"


@dataclass(frozen=True)
class Case:
    name: str
    source: str
    """"dialog:NiNpNr", "sarsop:FILE" (from $SARSOP_DIR/examples/POMDPX), "pomdp-solve:FILE"
    (Cassandra's classic files, from $POMDP_SOLVE_DIR/examples/pomdp-files) or "large"."""
    discount: float | None
    precision: float
    timeout: float
    target: str
    """What the issue asks for, in words."""
    target_seconds: float | None = None
    memory_gib: float | None = None
    """pbcp-dd's memory limit (PBCP_DD_GROUNDING_MEMORY_GIB) for the case, if not the default."""
    write_policy: bool = True
    """False where SARSOP's format cannot hold the policy (solved on the reachable states only)."""


CASES = [
    Case("tiger", "sarsop:Tiger.pomdpx", 0.95, 0.01, 60, "gap <= 0.01 in <= 0.5 s", 0.5),
    Case("dialog-2i2p2r", "dialog:2i2p2r", 0.9, 0.1, 120, "gap 0.1 in <= 1.6 s (10x faster than SARSOP)", 1.6),
    Case("dialog-4i3p2r", "dialog:4i3p2r", 0.9, 0.1, 600, "gap 0.1 in <= 120 s", 120),
    Case("dialog-10i10p10r", "dialog:10i10p10r", 0.9, 0.1, 600, "gap 0.1 in <= 10 min, no |S|^2 array", 600),
    Case("room-10", "room:10", 0.9, 0.1, 120,
         "10i10p10r with the item and person known (10 rooms, 11 states): its smallest part, gap 0.1"),
    Case("rocksample-7-8", "sarsop:RockSample_7_8.pomdpx", 0.95, 1e-3, 60,
         "bounds after 60 s beside SARSOP's; LB within 5% of SARSOP's"),
    Case("aloha-10max", "pomdp-solve:aloha-10max.POMDP", None, 1e-3, 60,
         "a discount of 0.999 (slotted Aloha, 30 states): bounds after 60 s beside SARSOP's"),
    Case("coin-0.999", "coin:0.999", 0.999, 0.01, 60,
         "(a probe's x17) a coin flipped and bet on at 0.999: bounds after 60 s beside SARSOP's"),
    Case("large", "large", None, 0.1, 600, "10^7 states, certified gap reported, peak <= 2 GiB", memory_gib=2,
         write_policy=False),
]


@dataclass
class Run:
    case: str
    solver: str
    status: str
    seconds: float | None = None
    cpu_seconds: float | None = None
    lower: float | None = None
    upper: float | None = None
    stop: str = ""
    trials: int | None = None
    backups: int | None = None
    peak_mib: float | None = None

    @property
    def gap(self) -> float | None:
        return None if self.lower is None or self.upper is None else self.upper - self.lower


SOURCES = {"sarsop": ("SARSOP_DIR", ("examples", "POMDPX")),
           "pomdp-solve": ("POMDP_SOLVE_DIR", ("examples", "pomdp-files"))}
"""Checkouts beside the project that hold other tools' model files (never copied here)."""


def model_file(case: Case, directory: Path) -> Path | None:
    """The POMDPX file of a case (compiled or generated into `directory`), None if unavailable."""
    kind, _, argument = case.source.partition(":")
    if kind in ("sarsop", "pomdp-solve"):
        variable, folder = SOURCES[kind]
        root = os.environ.get(variable)
        path = Path(root, *folder, argument) if root else None
        return path if path is not None and path.is_file() else None
    if kind == "dialog":
        items, persons, rooms = (int(n) for n in re.findall(r"\d+", argument))
        path = directory / f"busy-{argument}.pomdpx"
        subprocess.run([sys.executable, "-m", "pbcp_dd", "compile", str(DIALOG / "dialog.pbcp"), str(DIALOG / "busy.pbcp"),
                        "-c", f"n_items={items}", "-c", f"n_persons={persons}", "-c", f"n_rooms={rooms}",
                        "--discount", str(case.discount), "--factored", "-o", str(path), "-q"], check=True)
        return path
    if kind == "room":
        path = directory / f"room-{argument}.pomdp"
        path.write_text(room_only(int(argument), case.discount or 0.9))
        return path
    if kind == "coin":
        path = directory / "coin.pomdp"
        path.write_text(coin_game(float(argument)))
        return path
    if kind == "large":
        sys.path.insert(0, str(ROOT))
        from pbcp_dd.io.pomdpx import save_pomdpx
        from tests.solve.large_models import large_model

        path = directory / "large.pomdpx"
        save_pomdpx(large_model(), path)
        return path
    raise ValueError(case.source)


def room_only(rooms: int, discount: float) -> str:
    """The busy dialog's face with the item and the person known, as a flat .pomdp: only the
    room is uncertain (uniform); WhichRoom (cost 4) hears the right room with odds 8 : 1
    against each wrong one, ConfirmRoom(r) (cost 2) is answered right with probability 0.8,
    Deliver(r) earns 20 in the right room and -30 in a wrong one and ends the dialog (then
    nothing earns or costs anything).  Every face of 10i10p10r with two blocks known is this
    problem, so the 10-minute target needs it solved to well within 0.1."""
    states = [f"r{i}" for i in range(rooms)] + ["done"]
    actions = ["which"] + [f"confirm{i}" for i in range(rooms)] + [f"deliver{i}" for i in range(rooms)]
    lines = [f"discount: {discount}", "values: reward", "states: " + " ".join(states),
             "actions: " + " ".join(actions),
             "observations: " + " ".join([f"heard{i}" for i in range(rooms)] + ["yes", "no", "none"]),
             "start: " + " ".join([repr(1 / rooms)] * rooms + ["0"])]
    for a in actions:
        target = "done" if a.startswith("deliver") else None
        lines += [f"T: {a} : {s} : {target or s} 1" for s in states]
    odds = rooms - 1 + 8
    for a in actions:
        for s2 in states:
            if s2 == "done" or a.startswith("deliver"):
                lines.append(f"O: {a} : {s2} : none 1")
            elif a == "which":
                lines += [f"O: {a} : {s2} : heard{j} {(8 if f'r{j}' == s2 else 1) / odds!r}" for j in range(rooms)]
            else:
                right = a[len("confirm"):] == s2[1:]
                lines += [f"O: {a} : {s2} : yes {0.8 if right else 0.2}", f"O: {a} : {s2} : no {0.2 if right else 0.8}"]
    for a in actions:
        for s in states:
            if a == "which":
                r = -4
            elif a.startswith("confirm"):
                r = -2
            else:
                r = 0 if s == "done" else (20 if a[len("deliver"):] == s[1:] else -30)
            lines.append(f"R: {a} : {s} : * : * {r}")
    return "\n".join(lines) + "\n"


def coin_game(discount: float) -> str:
    """A coin, fair or biased (90% heads), equally likely; `flip` (cost 0.1) shows a face,
    the bets pay 1 when right and cost 2 when wrong, and draw a new coin (the face stays).
    The beliefs go round b0 -> flips -> bet -> b0, and a known coin does not stay known:
    the fast informed bound's corners (450 at 0.999) are far above V* (about 66)."""
    states = ["fair_heads", "fair_tails", "biased_heads", "biased_tails"]
    lines = [f"discount: {discount}", "values: reward", "states: " + " ".join(states),
             "actions: flip bet_fair bet_biased", "observations: heads tails",
             "start: 0.5 0 0.5 0"]
    for s in states:
        coin, face = s.split("_")
        heads = 0.5 if coin == "fair" else 0.9
        lines += [f"T: flip : {s} : {coin}_heads {heads}", f"T: flip : {s} : {coin}_tails {1 - heads:.1f}"]
        for bet in ("bet_fair", "bet_biased"):
            lines += [f"T: {bet} : {s} : fair_{face} 0.5", f"T: {bet} : {s} : biased_{face} 0.5"]
            lines.append(f"R: {bet} : {s} : * : * {1 if bet == 'bet_' + coin else -2}")
        lines.append(f"R: flip : {s} : * : * -0.1")
    for s in states:
        lines.append(f"O: * : {s} : {s.split('_')[1]} 1")
    return "\n".join(lines) + "\n"


_CHILD = """
import json, resource, sys
from pbcp_dd.cli import main
status = main(sys.argv[2:])
json.dump({"status": status, "peak_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}, open(sys.argv[1], "w"))
"""


def run_pbcp(case: Case, path: Path, directory: Path) -> Run:
    log, info = directory / f"{case.name}.jsonl", directory / f"{case.name}.json"
    command = [sys.executable, "-c", _CHILD, str(info), "solve", str(path), "--precision", str(case.precision),
               "--timeout", str(case.timeout), "--log", str(log), "-q"]
    if case.write_policy:
        command += ["-o", str(directory / f"{case.name}.policy")]
    if case.discount is not None:
        command += ["--discount", str(case.discount)]
    environment = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    if case.memory_gib is not None:
        environment["PBCP_DD_GROUNDING_MEMORY_GIB"] = str(case.memory_gib)
    done = subprocess.run(command, capture_output=True, text=True, env=environment)
    if done.returncode != 0 or not log.is_file():
        return Run(case.name, "pbcp-dd", "error: " + (done.stderr.strip().splitlines() or ["?"])[-1])
    last = json.loads(log.read_text().strip().splitlines()[-1])
    peak = json.loads(info.read_text())["peak_kib"] / 1024
    return Run(case.name, "pbcp-dd", "ok", last["seconds"], last["cpu_seconds"], last["lower"], last["upper"],
               last["stop"], last["trials"], last["backups"], round(peak, 1))


_SARSOP_ROW = re.compile(r"^\s*([\d.]+)\s+(\d+)\s+(\d+)\s+(-?[\d.e+-]+)\s+(-?[\d.e+-]+)\s+([\d.e+-]+)\s+\d+\s+\d+\s*$")


SARSOP_MEMORY_GIB = 12


def _limit_sarsop() -> None:
    import resource

    limit = SARSOP_MEMORY_GIB << 30
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def run_sarsop(case: Case, path: Path, directory: Path) -> Run:
    if shutil.which("pomdpsol") is None:
        return Run(case.name, "SARSOP", "skipped: pomdpsol is not on PATH")
    model = path
    if case.discount is not None:
        model = directory / f"{case.name}-sarsop.pomdpx"
        text = path.read_text(encoding="ISO-8859-1")
        model.write_text(re.sub(r"<Discount>[^<]*</Discount>", f"<Discount>{case.discount}</Discount>", text),
                         encoding="ISO-8859-1")
    started = time.perf_counter()
    before = os.times()
    try:
        # SARSOP builds flat tables of the hidden states: bound its address space (it may
        # otherwise take the machine's memory on the large case) and its wall time
        done = subprocess.run(["pomdpsol", str(model), "--precision", str(case.precision), "--timeout",
                               str(case.timeout), "-o", str(directory / f"{case.name}-sarsop.policy")],
                              capture_output=True, text=True, cwd=directory, preexec_fn=_limit_sarsop,
                              timeout=2 * case.timeout + 600)
    except subprocess.TimeoutExpired:
        return Run(case.name, "SARSOP", f"failed: no result after {2 * case.timeout + 600:.0f} s (wall)")
    after = os.times()
    rows = [m for line in done.stdout.splitlines() if (m := _SARSOP_ROW.match(line))]
    if not rows:
        tail = (done.stderr.strip().splitlines() or done.stdout.strip().splitlines() or ["?"])[-1][:120]
        return Run(case.name, "SARSOP", f"failed (exit {done.returncode}, {SARSOP_MEMORY_GIB} GiB address space): {tail}")
    seconds, trials, backups, lower, upper, _ = rows[-1].groups()
    stop = "precision reached" if "target precision reached" in done.stdout else (
        "timeout" if "Preset timeout reached" in done.stdout or "timeout" in done.stdout.lower() else "other")
    if done.returncode != 0:
        tail = (done.stderr.strip().splitlines() or ["?"])[-1].strip()[:80]
        stop = f"ended with exit {done.returncode} ({tail}; {SARSOP_MEMORY_GIB} GiB address space): its last bounds"
    cpu = (after.children_user + after.children_system) - (before.children_user + before.children_system)
    del seconds
    return Run(case.name, "SARSOP", "ok", time.perf_counter() - started, cpu, float(lower), float(upper), stop,
               int(trials), int(backups))


def _number(value: float | None, digits: int = 4) -> str:
    return "" if value is None else f"{value:.{digits}g}" if abs(value) >= 1e4 else f"{value:.{digits}f}"


def _relative(ours: float, theirs: float) -> str:
    """How much higher (better) our lower bound is, relative to SARSOP's magnitude."""
    return f"{100 * (ours - theirs) / abs(theirs):+.1f}% of |SARSOP's|" if theirs else "SARSOP's is 0"


def render(runs: list[Run], cases: list[Case]) -> str:
    lines = ["| case | solver | CPU s | wall s | lower | upper | gap | stop | trials | backups | peak MiB |",
             "|---|---|---:|---:|---:|---:|---:|---|---:|---:|---:|"]
    for run in runs:
        if run.status != "ok":
            lines.append(f"| {run.case} | {run.solver} | | | | | | {run.status} | | | |")
            continue
        lines.append(f"| {run.case} | {run.solver} | {_number(run.cpu_seconds, 2)} | {_number(run.seconds, 2)} | "
                     f"{_number(run.lower)} | {_number(run.upper)} | {_number(run.gap)} | {run.stop} | "
                     f"{run.trials or ''} | {run.backups or ''} | {run.peak_mib or ''} |")
    lines += ["", "| case | target | pbcp-dd | SARSOP / pbcp-dd |", "|---|---|---|---|"]
    for case in cases:
        ours = next((r for r in runs if r.case == case.name and r.solver == "pbcp-dd" and r.status == "ok"), None)
        theirs = next((r for r in runs if r.case == case.name and r.solver == "SARSOP" and r.status == "ok"), None)
        if ours is None:
            continue
        met = ""
        if case.target_seconds is not None and ours.stop == "precision reached":
            met = "met" if (ours.cpu_seconds or 0) <= case.target_seconds else "not met"
        verdict = f"gap {_number(ours.gap)} after {_number(ours.cpu_seconds, 2)} CPU s {met}".strip()
        failed = next((r for r in runs if r.case == case.name and r.solver == "SARSOP" and r.status != "ok"), None)
        if theirs is None:
            ratio = f"SARSOP {failed.status}" if failed is not None else "SARSOP not run"
        elif ours.stop == theirs.stop == "precision reached":
            ratio = f"{(theirs.cpu_seconds or 0) / max(ours.cpu_seconds or 1e-9, 1e-9):.2g}x (CPU seconds to the same precision)"
        else:
            ratio = (f"SARSOP gap {_number(theirs.gap)} ({theirs.stop}, {_number(theirs.cpu_seconds, 1)} CPU s)"
                     + (f"; LB ours - SARSOP's {ours.lower - theirs.lower:+.4g} ({_relative(ours.lower, theirs.lower)})"
                        if ours.lower is not None and theirs.lower is not None else ""))
        lines.append(f"| {case.name} | {case.target} | {verdict} | {ratio} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", nargs="+", default=[c.name for c in CASES], choices=[c.name for c in CASES])
    parser.add_argument("--no-sarsop", action="store_true", help="run pbcp-dd only")
    parser.add_argument("--no-save", action="store_true")
    parser.add_argument("--render", action="store_true", help="run nothing: rewrite solve.md from solve.json")
    arguments = parser.parse_args()
    cases = [c for c in CASES if c.name in arguments.cases]
    runs: list[Run] = []
    if arguments.render:
        cases = []
    with tempfile.TemporaryDirectory() as scratch:
        directory = Path(scratch)
        for case in cases:
            path = model_file(case, directory)
            if path is None:
                kind = case.source.partition(":")[0]
                variable = SOURCES.get(kind, ("SARSOP_DIR",))[0]
                runs.append(Run(case.name, "pbcp-dd", f"skipped: set {variable} to a checkout of {kind}"))
                continue
            print(f"{case.name}: pbcp-dd ...", file=sys.stderr, flush=True)
            runs.append(run_pbcp(case, path, directory))
            if not arguments.no_sarsop:
                print(f"{case.name}: SARSOP ...", file=sys.stderr, flush=True)
                runs.append(run_sarsop(case, path, directory))
            print(render(runs, cases), file=sys.stderr)
    if (arguments.render or not arguments.no_save) and (RESULTS / "solve.json").is_file():
        # (case, solver) pairs not run this time keep their earlier rows (the table covers every case)
        earlier = [Run(**row) for row in json.loads((RESULTS / "solve.json").read_text())]
        ran = {(r.case, r.solver) for r in runs}
        runs = [r for r in earlier if (r.case, r.solver) not in ran and r.case in {c.name for c in CASES}] + runs
        runs.sort(key=lambda r: ([c.name for c in CASES].index(r.case), r.solver != "pbcp-dd"))
        cases = [c for c in CASES if any(r.case == c.name for r in runs)]
    table = render(runs, cases)
    rendered = (f"# Solver benchmark\n\n`python experiments/bench_solve.py` on {platform.machine()}, "
                f"{os.cpu_count()} cores, Python {platform.python_version()}, {time.strftime('%Y-%m-%d')}; "
                "one fresh process per run, both solvers on the same POMDPX file.  CPU seconds are the "
                "comparable figure (SARSOP's --timeout counts CPU seconds, pbcp-dd's wall-clock seconds; "
                "wall seconds grow when other jobs share the machine).\n\n" + table + "\n")
    print(rendered)
    if not arguments.no_save:
        RESULTS.mkdir(parents=True, exist_ok=True)
        (RESULTS / "solve.json").write_text(json.dumps([asdict(r) for r in runs], indent=1) + "\n")
        (RESULTS / "solve.md").write_text(rendered)


if __name__ == "__main__":
    main()
