"""The --quick variant of every study runs end to end from scratch, as CI runs it: a fresh
output directory, without the prototype's repository and without ``pomdpsol`` (their rows
are marked skipped), and writes well-formed results."""

from __future__ import annotations

import csv
import json
import math
import os
import re
import shutil
from pathlib import Path

import pytest

from experiments import elaborations, scaling, study, table1
from experiments.prototype import same_model


@pytest.fixture
def bare(monkeypatch: pytest.MonkeyPatch) -> None:
    """No prototype checkout, no pomdpsol on PATH."""
    monkeypatch.delenv("PBCPLUS2POMDP_DIR", raising=False)
    kept = [d for d in os.environ.get("PATH", "").split(os.pathsep) if d and not (Path(d) / "pomdpsol").exists()]
    monkeypatch.setenv("PATH", os.pathsep.join(kept))
    assert shutil.which("pomdpsol") is None


def _outputs(out: Path, name: str) -> list[dict]:
    for suffix in ("md", "json", "csv", "png"):
        assert (out / f"{name}.{suffix}").is_file(), f"{name}.{suffix} missing"
    assert (out / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = json.loads((out / f"{name}.json").read_text())
    with (out / f"{name}.csv").open() as handle:
        assert len(list(csv.DictReader(handle))) == len(rows)
    text = (out / f"{name}.md").read_text()
    assert "CPU seconds" in text and "QUICK variant" in text and "machine:" in text
    return rows


def test_table1_quick(tmp_path: Path, bare: None) -> None:
    assert table1.main(["--quick", "--out", str(tmp_path)]) == 0
    rows = {(r["model"], r["size"]): r for r in _outputs(tmp_path, "table1")}
    project = rows["project", "2i2p2r"]
    assert (project["states"], project["actions"], project["observations"]) == (16, 18, 9)
    assert project["generate_symbolic"] not in ("", "skipped") and float(project["generate_symbolic"]) > 0
    assert float(project["generate_compositional"]) > 0
    for discount in table1.DISCOUNTS:
        assert project[f"solve_SARSOP_{discount}"] == "skipped"
        assert project[f"solve_pbcp-dd_{discount}"] not in ("", "skipped")
    authors = rows["authors", "2i2p2r"]
    assert authors["generate_symbolic"] == "skipped" and authors["paper_compo"] == "0m13.611s"
    # every cell is cached: a second run computes nothing and gives the same rows
    cells = sorted((tmp_path / "cells" / "table1").glob("*.json"))
    assert len(cells) == 3 + 6 + 6  # the authors' generation, both rows' solver runs
    compiled = sorted((tmp_path / "cells" / "generation").glob("*.json"))
    assert [c.name for c in compiled] == [f"dialog-2i2p2r-{m}.json" for m in sorted(table1.GENERATION)]
    cells += compiled
    stamps = [c.stat().st_mtime_ns for c in cells if "skipped" not in c.read_text()]
    assert table1.main(["--quick", "--out", str(tmp_path)]) == 0
    assert [c.stat().st_mtime_ns for c in cells if "skipped" not in c.read_text()] == stamps


def test_scaling_quick(tmp_path: Path, bare: None) -> None:
    assert scaling.main(["--quick", "--out", str(tmp_path)]) == 0
    rows = {(r["family"], r["size"]): r for r in _outputs(tmp_path, "scaling")}
    dialog = rows["dialog", "2i2p2r"]
    assert (dialog["states"], dialog["actions"]) == (16, 18)
    assert dialog["d1_answer_sets"] == "663552"  # the models that the enumeration lists (README)
    assert dialog["symbolic_status"] == "ok"
    corridor = rows["corridor", "20"]
    assert (corridor["states"], corridor["actions"]) == (20, 3)
    assert all(corridor[f"{m}_status"] == "ok" for m in scaling.METHODS)
    exponents = json.loads((tmp_path / "scaling_exponents.json").read_text())
    assert set(exponents) == set(scaling.FAMILIES)


def test_elaborations_quick(tmp_path: Path, bare: None) -> None:
    assert elaborations.main(["--quick", "--out", str(tmp_path)]) == 0
    rows = _outputs(tmp_path, "elaborations")
    assert {r["experiment"] for r in rows} == {"E1", "E2", "E3"}
    for row in rows:
        if row["origin"] == "authors":
            assert row["status"].startswith(study.SKIPPED)
            continue
        assert row["status"] == "ok", row
        assert math.isfinite(row["total_reward"]) and row["qa_cost"] >= 0
        assert row["correct"] + row["undelivered"] <= row["trials"] == 50
    assert "How the static policy acts" in (tmp_path / "elaborations.md").read_text()


def test_the_static_policy_in_a_smaller_world() -> None:
    """E1's static agent asks about items the world lacks: those steps come from its own model."""
    from pbcp_dd.compile import compile_flat
    from pbcp_dd.frontend import load_program
    from pbcp_dd.model.access import planning_model
    from pbcp_dd.solve import solve

    files = [elaborations.DIALOG / "dialog.pbcp", elaborations.DIALOG / "busy.pbcp"]
    agent = compile_flat(load_program(files, {"n_items": "3", "c1": "1", "c2": "0.5"}), 0.9)
    world = compile_flat(load_program([*files, elaborations.DIALOG / "unavailable.pbcp"],
                                      {"n_items": "3", "c1": "1", "c2": "0.5"}), 0.9)
    assert "ConfirmItem(coke)" in agent.actions and "ConfirmItem(coke)" not in world.actions
    planning = planning_model(agent)
    policy = solve(planning, precision=0.5, timeout=5).policy
    result = elaborations.run_trials(world, agent, policy, planning, trials=200, seed=3)
    assert result["trials"] == 200
    assert result["correct_deliveries"] + result["undelivered"] <= 200
    # every delivery of coke is an action the world lacks, drawn from the agent's model
    assert result["foreign_actions"] >= result["deliveries"].get("coke", 0)
    assert elaborations.without_idle(agent) is agent  # busy: no idle action to take out


def test_without_idle_keeps_every_other_action() -> None:
    from pbcp_dd.compile import compile_flat
    from pbcp_dd.frontend import load_program

    files = [elaborations.DIALOG / "dialog.pbcp"]
    model = compile_flat(load_program(files), 0.9)
    busy = compile_flat(load_program([*files, elaborations.DIALOG / "busy.pbcp"]), 0.9)
    assert model.actions[0] == "none"
    assert same_model(elaborations.without_idle(model), busy)
    assert not same_model(model, busy)


def test_the_gap_anatomy_splits_the_gap_over_the_greedy_graph(capsys) -> None:
    """A short run on the busy 2i2p2r dialog: the report names b0's bounds, the unexpanded
    beliefs by depth and the faces of b0."""
    from experiments import gap_anatomy

    assert gap_anatomy.main(["dialog:2i2p2r", "--discount", "0.9", "--seconds", "0.3"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^b0: lower -?\d+\.\d+, upper -?\d+\.\d+, gap \d+\.\d+;", out, re.M)
    assert "unexpanded beliefs of the greedy graph" in out and "faces of b0" in out and "ItemReq known" in out
