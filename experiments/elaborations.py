"""The elaborations of the paper's Section 5.2: static against adaptive policies.

    python experiments/elaborations.py [--quick] [--out DIR] [--jobs N] [--solve-timeout S] [--experiments E1 E2 E3]

For each experiment and parameter point two policies act in the elaborated world:

* the **adaptive** policy, computed for the elaborated POMDP (the world's own model);
* the **static** policy, computed for the unelaborated POMDP and executed in the elaborated
  world (see "How the static policy acts" below).

Each point is run twice: on the authors' folders of pbcplus2pomdp (``eb1-unavailable-item``,
``eb2-preference``, ``eb3-noise`` under ``$PBCPLUS2POMDP_DIR/examples/dialog``, the
reference; skipped without the checkout) and on the project's ``.pbcp`` description with
``authors.pbcp`` and the elaboration set to the same parameters.  Policies come from
pbcp-dd's solver (``--solve-timeout`` wall seconds, precision 0.01; the paper gave APPL 120
s); "generation" is compile + solve CPU seconds.

* **E1** (items unavailable): discount 0.95, c1 = 4, c2 = 2, r = 20, p2 = 20, p3 = 30, p1 in
  0, 20, 40, 60, 80; static = the 4i3p2r model, world = 2i3p2r (burger and cookies gone):
  the authors' ``dialog-comp-{4i3p2r,2i3p2r}-P1`` folders; the project's dialog.pbcp at
  4i3p2r and the same with ``:- remove Burger.  :- remove Cookies.``.  1000 trials.
* **E2** (interchangeable items): discount 0.99, c1 = 6, c2 = 4, r = 5, p1 = 5, p2 = 20,
  p3 = 30, the authors' reward structure (a right item earns 20 wherever it goes, so a correct
  delivery nets 25; pepsi for coke 15 - 5 = 10, coffee 0, burger -25); static =
  ``no-preference``, world = ``with-preference``; the project's interchangeable.pbcp with
  ``preferences=2`` (its Cookies plays the authors' pepsi).  10,000 trials with the requested
  item fixed to coke in the world's start (simulation only).
* **E3** (noise): c1 = 4, c2 = 2, r = 20, p2 = 20, p3 = 30, discount swept over 0.8, 0.85,
  0.9, 0.95, 0.99 (the paper's figure is missing from its text: the sweep is ours); static =
  ``eb3-noise/20``, world = ``eb3-noise/20-noise`` (every answer 0.1 less likely to be right);
  the project's noise.pbcp, which lowers only the item answers (see the summary).  1000 trials.

How the static policy acts (written into the summary): the world's true state is a state
of the elaborated model; the static agent tracks its belief in the unelaborated model with
pbcp-dd's exact updater and picks the action of its policy's best alpha vector.  States,
actions and observations of the two models are matched by name (the assignment of every
constant).  An action the world has is drawn from the world's T, O and R; an action the
world lacks (asking to confirm, or delivering, an unavailable item) is drawn from the
unelaborated model at the same state (that state exists there: an elaborated state is an
unelaborated one with fewer values), its successor must be a world state again (otherwise
the cell fails).  A world observation the static model cannot name fails the cell.  A
trial starts from the world's b0 conditioned on the dialog not having ended (Terminated =
f; the authors' b0 is uniform over ended states too), the agent from its model's b0; it
ends at the first delivery (the world's Terminated becomes true) or after 50 steps.
Rewards are the world's expected R(s, a) (the step's expectation over the successors);
"total reward" is their undiscounted sum over the trial, "QA cost" the sum over the
questions (as a positive cost).
"""

from __future__ import annotations

import math
import re
import sys
import tempfile
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from experiments.study import (
    ENCODINGS,
    SKIPPED,
    Cell,
    arguments,
    command_line,
    header,
    markdown_table,
    prototype_root,
    pyplot,
    run_cells,
    write_outputs,
)

STUDY = "elaborations"
DIALOG = ENCODINGS / "dialog"
STEPS = 50
E1_P1 = (0, 20, 40, 60, 80)
E3_DISCOUNTS = (0.8, 0.85, 0.9, 0.95, 0.99)
GROUPED = {"c1": "4", "c2": "2", "item_odds": "7", "person_odds": "8", "room_odds": "4"}
"""The parameters of the authors' grouped folders on top of authors.pbcp (see
experiments/prototype_dialog.py, which checks that they reproduce the folders)."""
NOISE = {"item_odds": "50/9", "person_odds": "14/3", "room_odds": "7/3", "confirm_acc": "7/10"}
"""The answer odds of the authors' eb3-noise/*-noise folders (every answer 0.1 less right)."""


@dataclass(frozen=True)
class Source:
    """How to compile one model: an authors' folder, or project files with constants."""

    authors: str | None = None
    files: tuple[str, ...] = ()
    constants: tuple[tuple[str, str], ...] = ()
    extra: str = ""
    """pBC+ text of an elaboration written on the fly (read after `files`)."""


def _sizes(items: int) -> dict[str, str]:
    return {"n_items": str(items), "n_persons": "3", "n_rooms": "2"}


def sources(experiment: str, point: float | None, origin: str) -> tuple[Source, Source]:
    """(unelaborated, elaborated) models of one experiment point."""
    project = (str(DIALOG / "dialog.pbcp"), str(DIALOG / "authors.pbcp"))
    if experiment == "E1":
        p1 = int(point or 0)
        if origin == "authors":
            return (Source(f"eb1-unavailable-item/dialog-comp-4i3p2r-{p1}"),
                    Source(f"eb1-unavailable-item/dialog-comp-2i3p2r-{p1}"))
        constants = tuple({**_sizes(4), **GROUPED, "p1": str(p1)}.items())
        return (Source(files=project, constants=constants),
                Source(files=project, constants=constants, extra=":- remove Burger.\n:- remove Cookies.\n"))
    if experiment == "E2":
        if origin == "authors":
            return Source("eb2-preference/no-preference"), Source("eb2-preference/with-preference")
        constants = {**_sizes(4), **GROUPED, "c1": "6", "c2": "4", "r": "5", "p1": "5"}
        return (Source(files=(*project, str(DIALOG / "interchangeable.pbcp")),
                       constants=tuple({**constants, "preferences": "0"}.items())),
                Source(files=(*project, str(DIALOG / "interchangeable.pbcp")),
                       constants=tuple({**constants, "preferences": "2"}.items())))
    if experiment == "E3":
        if origin == "authors":
            return Source("eb3-noise/20"), Source("eb3-noise/20-noise")
        constants = {**_sizes(4), **GROUPED, "r": "20"}
        return (Source(files=(*project, str(DIALOG / "noise.pbcp")), constants=tuple({**constants, "noisy": "0"}.items())),
                Source(files=(*project, str(DIALOG / "noise.pbcp")), constants=tuple({**constants, "noisy": "1"}.items())))
    raise ValueError(experiment)


DISCOUNT = {"E1": 0.95, "E2": 0.99}
SETTINGS = {"E1": ("paper",), "E2": ("paper", "busy"), "E3": ("paper", "busy")}
"""Where the paper's parameters make doing nothing optimal (E2's static model, E3: the policy idles at b0), the
experiment runs in the busy setting too (the idle action taken out of both models)."""
TRIALS = {"E1": 1000, "E2": 10_000, "E3": 1000}


def compile_source(source: Source, discount: float, root: Path | None, directory: Path) -> Any:
    from experiments.prototype_dialog import authors_model, project_model

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if source.authors is not None:
            assert root is not None
            return authors_model(root, source.authors, discount)
        files = [Path(f) for f in source.files]
        if source.extra:
            path = directory / "elaboration.pbcp"
            path.write_text(source.extra)
            files.append(path)
        return project_model(files, dict(source.constants), discount)


def without_idle(model: Any) -> Any:
    """The busy setting: the model without its idle action ``none`` (what busy.pbcp's
    `exactly one action.` does to A; every other action keeps its T, O and R)."""
    import dataclasses

    from pbcp_dd.model.sparse import SparseTensor3

    if "none" not in model.actions:
        return model
    idle = model.actions.index("none")

    def drop(table: SparseTensor3) -> SparseTensor3:
        keep = table.index[:, 0] != idle
        index = table.index[keep].copy()
        index[:, 0] -= index[:, 0] > idle
        shape = (table.shape[0] - 1, table.shape[1], table.shape[2])
        return SparseTensor3(shape, index, table.values[keep].copy())

    return dataclasses.replace(model, actions=model.actions[:idle] + model.actions[idle + 1:],
                               trans_a_s_s2=drop(model.trans_a_s_s2), obs_a_s2_o=drop(model.obs_a_s2_o),
                               reward_a_s_s2=drop(model.reward_a_s_s2),
                               filled_observation_rows=tuple((a - (a > idle), s) for a, s in model.filled_observation_rows
                                                             if a != idle))


# ---- simulation -----------------------------------------------------------------------------

def _key(assignment: Sequence[tuple[str, str]]) -> tuple[tuple[str, str], ...]:
    return tuple(sorted(assignment))


def _constant(state: Mapping[str, str], suffix: str) -> str | None:
    """The value of the constant ending in `suffix` (ItemReq / ItemRequested)."""
    for name, value in state.items():
        if name.startswith(suffix):
            return value
    return None


def _deliver(action: str) -> tuple[str, str, str] | None:
    match = re.fullmatch(r"Deliver\((\w+),(\w+),(\w+)\)", action.replace(" ", ""))
    return (match.group(1), match.group(2), match.group(3)) if match else None


def run_trials(world: Any, agent: Any, policy: Any, agent_planning: Any, *, trials: int, seed: int,
               start: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Simulate `policy` (computed for `agent`) in `world` as the module docstring defines."""
    from pbcp_dd.model.access import planning_model
    from pbcp_dd.solve.belief import initial_beliefs, update

    world_planning = planning_model(world)
    agent_state = {_key(s): i for i, s in enumerate(agent.states)}
    world_state = {_key(s): i for i, s in enumerate(world.states)}
    agent_obs = {_key(o): i for i, o in enumerate(agent.observations)}
    world_action = {a: i for i, a in enumerate(world.actions)}
    states = [dict(s) for s in world.states]
    weights = np.array(world.initial, dtype=np.float64)
    terminated = np.array([_constant(s, "Terminated") == "t" for s in states])
    weights = weights * ~terminated
    for constant, value in (start or {}).items():
        weights = weights * np.array([_constant(s, constant) == value for s in states])
    if weights.sum() <= 0:
        raise ValueError("no world start state is left after fixing the start")
    _, belief0 = initial_beliefs(agent_planning)[0]
    rng = np.random.default_rng(seed)
    totals, costs, discounted, lengths = np.zeros(trials), np.zeros(trials), np.zeros(trials), np.zeros(trials)
    correct = 0
    delivered: dict[str, int] = {}
    foreign = 0
    for trial in range(trials):
        s = int(rng.choice(len(weights), p=weights / weights.sum()))
        belief = belief0
        total = cost = plain_discounted = 0.0
        step = 0
        for step in range(STEPS):
            a = policy.action(belief)
            name = agent.actions[a]
            if name in world_action:
                _, s2, o, r = world_planning.sample_step(rng, 0, s, world_action[name])
                o_agent = agent_obs.get(_key(world.observations[o]))
                if o_agent is None:
                    raise ValueError(f"the static model has no observation {world.observation_name(o)}")
            else:  # an action the world lacks: the unelaborated model at the same state
                foreign += 1
                _, s2_agent, o_agent, r = agent_planning.sample_step(rng, 0, agent_state[_key(world.states[s])], a)
                s2_found = world_state.get(_key(agent.states[s2_agent]))
                if s2_found is None:
                    raise ValueError(f"{name} leads out of the world's states")
                s2 = s2_found
            total += r
            plain_discounted += world.discount ** step * r
            delivery = _deliver(name)
            if delivery is None and name != "none":
                cost -= r
            belief = update(agent_planning, belief, a, 0, o_agent)
            if delivery is not None and _constant(states[s2], "Terminated") == "t":
                item, person, room = delivery
                delivered[item] = delivered.get(item, 0) + 1
                truth = states[s]
                if (item, person, room) == (_constant(truth, "Item"), _constant(truth, "Person"), _constant(truth, "Room")):
                    correct += 1
                s = s2
                step += 1
                break
            s = s2
        else:
            step = STEPS
        totals[trial], costs[trial], discounted[trial], lengths[trial] = total, cost, plain_discounted, step
    return {"trials": trials, "total_reward": _estimate(totals), "qa_cost": _estimate(costs),
            "discounted_reward": _estimate(discounted), "steps": _estimate(lengths), "correct_deliveries": correct,
            "deliveries": dict(sorted(delivered.items())), "undelivered": trials - sum(delivered.values()),
            "foreign_actions": foreign}


def _estimate(samples: np.ndarray) -> dict[str, float]:
    n = len(samples)
    half = 1.96 * float(np.std(samples, ddof=1)) / math.sqrt(n) if n > 1 else math.inf
    return {"mean": float(np.mean(samples)), "ci95": half}


# ---- the cells ------------------------------------------------------------------------------

def worker(cell: Cell) -> dict[str, Any]:
    from pbcp_dd.model.access import planning_model
    from pbcp_dd.solve import solve
    from pbcp_dd.solve.belief import initial_beliefs

    p = cell.params
    root = Path(p["root"]) if p.get("root") else None
    if p["origin"] == "authors" and root is None:
        return {"status": f"{SKIPPED}: set PBCPLUS2POMDP_DIR to a pbcplus2pomdp checkout"}
    unelaborated, elaborated = sources(p["experiment"], p.get("point"), p["origin"])
    discount = p["discount"]
    with tempfile.TemporaryDirectory() as scratch:
        started = time.process_time()
        world = compile_source(elaborated, discount, root, Path(scratch))
        world_seconds = time.process_time() - started
        if p["policy"] == "adaptive":
            agent, compile_seconds = world, world_seconds
        else:
            started = time.process_time()
            agent = compile_source(unelaborated, discount, root, Path(scratch))
            compile_seconds = time.process_time() - started
    if p["setting"] == "busy":
        world, agent = without_idle(world), without_idle(agent)
    planning = planning_model(agent)
    solution = solve(planning, precision=0.01, timeout=p["timeout"], seed=0)
    simulated = run_trials(world, agent, solution.policy, planning, trials=p["trials"], seed=p["seed"],
                           start={"Item": "coke"} if p["experiment"] == "E2" else None)
    return {"status": "ok", "compile_seconds": compile_seconds, "solve_seconds": solution.cpu_seconds,
            "generation_seconds": compile_seconds + solution.cpu_seconds, "lower": solution.lower,
            "upper": solution.upper, "stop": solution.stop, "agent_sizes": list(agent.sizes),
            "world_sizes": list(world.sizes),
            "idles": solution.policy.action_name(initial_beliefs(planning)[0][1]) == "none", **simulated}


def cells(experiments: Sequence[str], quick: bool, timeout: float, root: Path | None) -> list[Cell]:
    out = []
    for experiment in experiments:
        points: Sequence[float | None] = {"E1": E1_P1, "E2": (None,), "E3": E3_DISCOUNTS}[experiment]
        if quick:
            points = points[:1]
        for setting in SETTINGS[experiment]:
            for origin in ("authors", "project"):
                for point in points:
                    discount = DISCOUNT.get(experiment, point)
                    for policy in ("static", "adaptive"):
                        trials = 50 if quick else TRIALS[experiment]
                        label = ("" if point is None else f"-{point:g}") + ("-busy" if setting == "busy" else "")
                        out.append(Cell(STUDY, f"{experiment}-{origin}{label}-{policy}",
                                        {"experiment": experiment, "setting": setting, "origin": origin, "point": point,
                                         "policy": policy, "discount": discount, "trials": trials, "seed": 1,
                                         "timeout": timeout, "root": str(root) if root else None}))
    return out


# ---- outputs --------------------------------------------------------------------------------

def rows_of(results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for r in results:
        row = {k: r.get(k) for k in ("experiment", "setting", "origin", "point", "policy", "discount", "status",
                                     "trials")}
        if r.get("status") == "ok":
            row.update(total_reward=r["total_reward"]["mean"], total_reward_ci95=r["total_reward"]["ci95"],
                       qa_cost=r["qa_cost"]["mean"], qa_cost_ci95=r["qa_cost"]["ci95"],
                       correct=r["correct_deliveries"], undelivered=r["undelivered"],
                       deliveries=" ".join(f"{k}:{v}" for k, v in r["deliveries"].items()),
                       generation_seconds=round(r["generation_seconds"], 2), stop=r["stop"],
                       value_bounds=f"[{r['lower']:.2f}, {r['upper']:.2f}]", idles_at_b0=r["idles"],
                       foreign_actions=r["foreign_actions"])
        rows.append(row)
    return rows


def plot(rows: Sequence[dict[str, Any]], path: Path) -> None:
    plt = pyplot()
    swept = [("E1", "paper", "p1 (wrong-item penalty)"), ("E3", "paper", "discount"), ("E3", "busy", "discount")]
    figure, axes = plt.subplots(len(swept), 3, figsize=(14, 4 * len(swept)), squeeze=False)
    for line, (experiment, setting, xlabel) in enumerate(swept):
        for origin, style in (("authors", "-"), ("project", "--")):
            for policy, color in (("static", "tab:red"), ("adaptive", "tab:blue")):
                chosen = sorted((r for r in rows if r["experiment"] == experiment and r["setting"] == setting
                                 and r["origin"] == origin
                                 and r["policy"] == policy and r["status"] == "ok"), key=lambda r: r["point"])
                if not chosen:
                    continue
                xs = [r["point"] for r in chosen]
                label = f"{policy} ({origin})"
                for column, (key, title) in enumerate((("total_reward", "average total reward"),
                                                       ("qa_cost", "average QA cost"))):
                    axes[line][column].errorbar(xs, [r[key] for r in chosen], yerr=[r[f"{key}_ci95"] for r in chosen],
                                                linestyle=style, color=color, marker="o", capsize=3, label=label)
                    axes[line][column].set_title(f"{experiment} ({setting}): {title} (95% CI)")
                axes[line][2].plot(xs, [r["generation_seconds"] for r in chosen], linestyle=style, color=color,
                                   marker="o", label=label)
                axes[line][2].set_title(f"{experiment} ({setting}): generation (compile + solve, CPU s)")
        for axis in axes[line]:
            axis.set_xlabel(xlabel)
            axis.grid(True, alpha=0.3)
            if axis.get_legend_handles_labels()[0]:
                axis.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def summary(rows: Sequence[dict[str, Any]], command: str, timeout: float, quick: bool) -> str:
    notes = [f"policies: pbcp-dd's solver, precision 0.01, stopped after {timeout:g} s wall (the paper: APPL, 120 s); "
             "a cell computed by an earlier run keeps the limit it ran under (`timeout` in its JSON)",
             "generation = compile + solve CPU seconds of the policy's own model",
             "E3's discount sweep is ours (0.8-0.99): the paper's figure is an image missing from its text",
             "not run: the cell has no result yet (the study was stopped before it; rerun the command to compute it)"]
    if quick:
        notes.append("QUICK variant: one point per experiment, 50 trials, short solver runs; not the study's figures")
    doc = __doc__ or ""
    static = doc[doc.index("How the static policy acts"):].strip()
    columns = [("experiment", "exp."), ("setting", "setting"), ("origin", "models"), ("point", "p1 / γ"), ("policy", "policy"),
               ("total_reward", "total reward"), ("total_reward_ci95", "± 95%"), ("qa_cost", "QA cost"),
               ("qa_cost_ci95", "± 95%"), ("correct", "correct"), ("undelivered", "no delivery"),
               ("deliveries", "deliveries per item"), ("generation_seconds", "generation s"), ("stop", "solver stop"),
               ("value_bounds", "V*(b0) in"), ("idles_at_b0", "idles at b0"), ("status", "status")]
    return (header("The elaborations of Section 5.2: static against adaptive policies", command, notes)
            + "\n" + markdown_table(rows, columns) + "\n\n## " + static + "\n\n![elaborations](elaborations.png)\n")


def main(argv: Sequence[str] | None = None) -> int:
    def extra(parser: Any) -> None:
        parser.add_argument("--solve-timeout", type=float, default=None, help="seconds per policy (default 30, quick 2)")
        parser.add_argument("--experiments", nargs="+", choices=("E1", "E2", "E3"), default=["E1", "E2", "E3"])

    options = arguments(__doc__.splitlines()[0], argv, extra)
    timeout = options.solve_timeout or (2.0 if options.quick else 30.0)
    todo = cells(options.experiments, options.quick, timeout, prototype_root())
    results = run_cells(todo, worker, options.out, jobs=options.jobs, description=STUDY,
                        compute=not options.only_cached)
    rows = rows_of(results)
    plot(rows, options.out / "elaborations.png")
    text = summary(rows, command_line("elaborations.py", argv), timeout, options.quick)
    write_outputs(options.out, "elaborations", rows, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
