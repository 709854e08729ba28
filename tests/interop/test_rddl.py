"""The RDDL export, checked with pyRDDLGym: every bundled encoding loads and parses back, and
pyRDDLGym's simulator samples the compiled model's T, O, R and b0 (chi-square tests under a
seeded random policy; a deliberately wrong table fails the same test)."""

from __future__ import annotations

import dataclasses
import io
import itertools
import math
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pyRDDLGym import RDDLEnv  # the interop extra, part of the test extra
from pyRDDLGym.core.compiler.model import RDDLLiftedModel
from pyRDDLGym.core.debug.exception import (
    RDDLActionPreconditionNotSatisfiedError,
    RDDLInvalidActionError,
)
from pyRDDLGym.core.parser.parser import RDDLParser
from pyRDDLGym.core.parser.reader import RDDLReader
from scipy import stats

from pbcp_dd.cli import main
from pbcp_dd.compile import compile_factored
from pbcp_dd.frontend import load_program
from pbcp_dd.io.rddl import NO_ACTION, STARTED, RddlNames, rddl_files, write_rddl
from pbcp_dd.model.factored import FactoredPomdp, Slice, Table
from tests.conftest import DIALOG_PBCP, ELABORATIONS, ENCODINGS, TIGER_PBCP, TWO_TIGERS_PBCP

ALPHA = 1e-3
"""Family-wise level of each chi-square check (Bonferroni over the visited (s, a))."""

ENCODINGS_TO_LOAD = {
    "tiger.pbcp": ([TIGER_PBCP], {}),
    "tiger.lpmln": ([ENCODINGS / "tiger" / "tiger.lpmln"], {}),
    "two_tigers.pbcp": ([TWO_TIGERS_PBCP], {}),
    "two_tigers.lpmln": ([ENCODINGS / "two_tigers" / "two_tigers.lpmln"], {}),
    "dialog.pbcp": ([DIALOG_PBCP], {}),
    "dialog.lpmln": ([ENCODINGS / "dialog" / "dialog.lpmln"], {}),
    "busy.pbcp": ([DIALOG_PBCP, ELABORATIONS["busy"]], {}),
    "busy.lpmln": ([ENCODINGS / "dialog" / "dialog.lpmln", ENCODINGS / "dialog" / "busy.lpmln"], {}),
    "noise.pbcp": ([DIALOG_PBCP, ELABORATIONS["noise"]], {}),
    "unavailable.pbcp": ([DIALOG_PBCP, ELABORATIONS["unavailable"]], {"n_items": "3"}),
    "interchangeable.pbcp": ([DIALOG_PBCP, ELABORATIONS["interchangeable"]], {"n_items": "4"}),
}

_MODELS: dict[str, FactoredPomdp] = {}


def compiled(name: str) -> FactoredPomdp:
    if name not in _MODELS:
        files, constants = ENCODINGS_TO_LOAD[name]
        _MODELS[name] = compile_factored(load_program(files, constants), 0.95)
    return _MODELS[name]


_PARSER: list[RDDLParser] = []


def parse(domain: Path, instance: Path | None) -> Any:
    """pyRDDLGym's reader and parser on the files (one parser for the module: building its
    LALR tables takes a second)."""
    if not _PARSER:
        parser = RDDLParser(lexer=None, verbose=False)
        parser.build()
        _PARSER.append(parser)
    return _PARSER[0].parse(RDDLReader(str(domain), None if instance is None else str(instance)).rddltxt)


def environment(model: FactoredPomdp, tmp_path: Path, *, seed: int = 0) -> RDDLEnv:
    """pyRDDLGym's environment on the two files of `model` (horizon 1000), seeded."""
    files = rddl_files(model, name="test", horizon=1000)
    (tmp_path / "domain.rddl").write_text(files.domain)
    (tmp_path / "instance.rddl").write_text(files.instance)
    lifted = RDDLLiftedModel(parse(tmp_path / "domain.rddl", tmp_path / "instance.rddl"))
    env = RDDLEnv(lifted, None, enforce_action_constraints=True)
    env.seed(seed)
    return env


# ---------------------------------------------------------------------------------------
# What the compiled model says
# ---------------------------------------------------------------------------------------


def _lookup(table: Table, action: int, now: tuple[int, ...], nxt: tuple[int, ...] | None, position: dict[str, int]) -> np.ndarray:
    index = []
    for parent in table.parents:
        if parent.slice is Slice.ACTION:
            index.append(action)
        elif parent.slice is Slice.STATE:
            index.append(now[position[parent.variable]])
        else:
            assert nxt is not None
            index.append(nxt[position[parent.variable]])
    return table.values[tuple(index)]


def successors(model: FactoredPomdp, s: tuple[int, ...], a: int) -> dict[tuple[tuple[int, ...], tuple[int, ...]], float]:
    """P(s', o | s, a) from the CPTs (s, s', o as tuples of value indices)."""
    position = {v.name: i for i, v in enumerate(model.state_variables)}
    by_child = {t.child: t for t in model.transitions}
    rows = [_lookup(by_child[v.name], a, s, None, position) for v in model.state_variables]
    obs_tables = {t.child: t for t in model.observations}
    out: dict[tuple[tuple[int, ...], tuple[int, ...]], float] = {}
    for s2 in itertools.product(*(np.nonzero(r)[0] for r in rows)):
        p = math.prod(float(r[v]) for r, v in zip(rows, s2, strict=True))
        s2 = tuple(int(v) for v in s2)
        o_rows = [_lookup(obs_tables[v.name], a, s, s2, position) for v in model.observation_variables]
        for o in itertools.product(*(np.nonzero(r)[0] for r in o_rows)):
            q = math.prod(float(r[v]) for r, v in zip(o_rows, o, strict=True))
            out[s2, tuple(int(v) for v in o)] = out.get((s2, tuple(int(v) for v in o)), 0.0) + p * q
    return out


def reward(model: FactoredPomdp, s: tuple[int, ...], a: int, s2: tuple[int, ...]) -> float:
    position = {v.name: i for i, v in enumerate(model.state_variables)}
    return sum(float(_lookup(t, a, s, s2, position)) for t in model.rewards)


def initial(model: FactoredPomdp) -> dict[tuple[int, ...], float]:
    """b0 over value tuples (the initial tables may read other state variables)."""
    position = {v.name: i for i, v in enumerate(model.state_variables)}
    by_child = {t.child: t for t in model.initial}
    out = {}
    for s in itertools.product(*(range(v.size) for v in model.state_variables)):
        p = math.prod(float(_lookup(by_child[v.name], 0, s, None, position)[s[position[v.name]]])
                      for v in model.state_variables)
        if p:
            out[s] = p
    return out


# ---------------------------------------------------------------------------------------
# What pyRDDLGym does
# ---------------------------------------------------------------------------------------


@dataclasses.dataclass
class Samples:
    starts: Counter  # s drawn at the first step of an episode
    outcomes: dict[tuple[tuple[int, ...], int], Counter]  # (s, a) -> counts of (s', o)
    rewards: dict[tuple[tuple[int, ...], int], list[float]]
    reward_mismatches: list[tuple[tuple[int, ...], int, tuple[int, ...], float, float]]


def sample(model: FactoredPomdp, env: RDDLEnv, *, episodes: int, length: int, seed: int) -> Samples:
    """Run pyRDDLGym's simulator under a uniformly random action (seeded) and read (s, a, s', o, r)
    off its fluents: s from the `_now` fluents (the value drawn from b0 at the first step)."""
    names = RddlNames(model)
    rng = np.random.default_rng(seed)
    sim = env.sampler

    def index_of(fluent: str) -> int:
        return int(sim.subs[fluent])

    drawn = [names.now[v.name] in sim.subs for v in model.state_variables]
    result = Samples(Counter(), defaultdict(Counter), defaultdict(list), [])
    for _ in range(episodes):
        env.reset()
        for step in range(length):
            a = int(rng.integers(len(model.actions)))
            action = {} if model.actions[a] == NO_ACTION else {names.action[model.actions[a]]: True}
            was_started = bool(sim.subs.get(STARTED, True))
            before = [index_of(names.fluent[v.name]) for v in model.state_variables]
            _, r, _, _, _ = env.step(action)
            # the current state: the value drawn from b0 (or kept) where a `_now` fluent holds it
            s = tuple(index_of(names.now[v.name]) if d else b for v, d, b in zip(model.state_variables, drawn, before, strict=True))
            s2 = tuple(index_of(names.fluent[v.name]) for v in model.state_variables)
            o = tuple(index_of(names.fluent[v.name]) for v in model.observation_variables)
            if step == 0 and not was_started:
                result.starts[s] += 1
            result.outcomes[s, a][s2, o] += 1
            result.rewards[s, a].append(float(r))
            expected = reward(model, s, a, s2)
            if not math.isclose(float(r), expected, rel_tol=1e-9, abs_tol=1e-9):
                result.reward_mismatches.append((s, a, s2, float(r), expected))
    return result


def chi_square_statistic(counts: Counter, expected: dict) -> tuple[float, int]:
    """Pearson's statistic of counts against the distribution `expected` and its degrees of
    freedom; cells expected below 5 are pooled; a count outside the support is infinite."""
    n = sum(counts.values())
    if any(k not in expected or expected[k] == 0 for k in counts):
        return math.inf, 1
    observed, wanted = [], []
    pooled_o, pooled_e = 0.0, 0.0
    for key in sorted(expected):
        e = expected[key] * n
        if e < 5:
            pooled_o += counts.get(key, 0)
            pooled_e += e
        else:
            observed.append(counts.get(key, 0))
            wanted.append(e)
    if pooled_e > 0:
        observed.append(pooled_o)
        wanted.append(pooled_e)
    if len(observed) < 2:
        return 0.0, 0
    o, e = np.array(observed, dtype=float), np.array(wanted) * (sum(observed) / sum(wanted))
    return float(((o - e) ** 2 / e).sum()), len(observed) - 1


def chi_square(counts: Counter, expected: dict, n_tests: int) -> tuple[float, bool]:
    """The p-value of `counts` against `expected`, and whether it passes at ALPHA / n_tests."""
    statistic, df = chi_square_statistic(counts, expected)
    p = 1.0 if df == 0 else float(stats.chi2.sf(statistic, df))
    return p, p >= ALPHA / n_tests


@dataclasses.dataclass
class Verdict:
    tested: int
    failures: list[str]
    smallest_p: float


def check(model: FactoredPomdp, samples: Samples, *, min_samples: int = 25) -> Verdict:
    """Chi-square of (s', o) per visited (s, a) with at least `min_samples` samples, of all
    visited (s, a) together (the sum of their statistics), of the start states against b0;
    the mean reward per (s, a) against R(s, a) within its 99.9% confidence interval."""
    pairs = [k for k, c in samples.outcomes.items() if sum(c.values()) >= min_samples]
    n_tests = len(pairs) + 2
    failures = []
    smallest = 1.0
    total, total_df = 0.0, 0
    for key in sorted(samples.outcomes):
        statistic, df = chi_square_statistic(samples.outcomes[key], successors(model, *key))
        total, total_df = total + statistic, total_df + df
    if total_df:
        p = float(stats.chi2.sf(total, total_df))
        smallest = min(smallest, p)
        if p < ALPHA / n_tests:
            failures.append(f"T/O over all {len(samples.outcomes)} visited (s, a): p = {p:.3g}")
    for s, a in sorted(pairs):
        expected = successors(model, s, a)
        p, ok = chi_square(samples.outcomes[s, a], expected, n_tests)
        smallest = min(smallest, p)
        if not ok:
            failures.append(f"T/O at s={s}, a={model.actions[a]}: p = {p:.3g}")
        rewards = np.array(samples.rewards[s, a])
        mean_r = sum(pr * reward(model, s, a, s2) for (s2, _), pr in expected.items())
        half = 3.29 * rewards.std(ddof=1) / math.sqrt(len(rewards)) + 1e-9
        if abs(rewards.mean() - mean_r) > half:
            failures.append(f"R at s={s}, a={model.actions[a]}: mean {rewards.mean()} vs {mean_r} ± {half}")
    if samples.starts:
        p, ok = chi_square(samples.starts, initial(model), n_tests)
        smallest = min(smallest, p)
        if not ok:
            failures.append(f"b0: p = {p:.3g}")
    failures.extend(f"reward {r} != R = {e} at s={s}, a={model.actions[a]}, s'={s2}"
                    for s, a, s2, r, e in samples.reward_mismatches[:5])
    return Verdict(len(pairs), failures, smallest)


# ---------------------------------------------------------------------------------------
# Tests
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(ENCODINGS_TO_LOAD))
def test_every_bundled_encoding_loads_and_parses_back(name: str, tmp_path: Path) -> None:
    model = compiled(name)
    files = rddl_files(model, name=name.replace(".", "_"))
    # pyRDDLGym's own parser reads the text back: the types, fluents and expressions it names
    (tmp_path / "d.rddl").write_text(files.domain)
    (tmp_path / "i.rddl").write_text(files.instance)
    rddl = parse(tmp_path / "d.rddl", tmp_path / "i.rddl")
    names = RddlNames(model)
    domain = rddl.domain
    types = dict(domain.types)
    for variable in (*model.state_variables, *model.observation_variables):
        assert [v.lstrip("@") for v in types[names.type[variable.name]]] == names.literals[variable.name]
    fluents = {p.name: p.fluent_type for p in domain.pvariables}
    assert {names.fluent[v.name] for v in model.state_variables} <= {n for n, k in fluents.items() if k == "state-fluent"}
    assert {names.fluent[v.name] for v in model.observation_variables} == {n for n, k in fluents.items() if k == "observ-fluent"}
    assert sorted(n for n, k in fluents.items() if k == "action-fluent") == sorted(names.action.values())
    assert len(names.action) == len(model.actions) - (NO_ACTION in model.actions)
    cpf_names = {c.pvar[1][0] for c in domain.cpfs[1]}
    assert {names.fluent[v.name] + "'" for v in model.state_variables} <= cpf_names
    assert rddl.instance.max_nondef_actions == 1
    assert math.isclose(float(rddl.instance.discount), model.discount)
    # and the environment builds and steps
    env = environment(model, tmp_path)
    env.reset()
    _, r, *_ = env.step({})  if NO_ACTION in model.actions else env.step({next(iter(names.action.values())): True})
    assert math.isfinite(r)


SAMPLED = {"tiger.pbcp": (600, 5), "two_tigers.pbcp": (300, 10), "dialog.pbcp": (2500, 2), "busy.pbcp": (2500, 2)}
"""Episodes and steps per episode: the dialogs end at the first delivery, so short episodes
from b0 visit the states where something happens."""


@pytest.mark.parametrize("name", sorted(SAMPLED))
def test_pyrddlgym_samples_the_compiled_t_o_r_and_b0(name: str, tmp_path: Path) -> None:
    model = compiled(name)
    episodes, length = SAMPLED[name]
    samples = sample(model, environment(model, tmp_path, seed=1), episodes=episodes, length=length, seed=2)
    verdict = check(model, samples)
    print(name, f"{verdict.tested} (s, a) tested of {len(samples.outcomes)} visited, smallest p {verdict.smallest_p:.3g}")
    assert verdict.tested >= min(len(samples.outcomes), 40) // 2, verdict
    assert not verdict.failures, verdict.failures


def _perturbed_tiger() -> FactoredPomdp:
    """The tiger with a listening accuracy of 0.75 instead of 0.85."""
    model = compiled("tiger.pbcp")
    table = model.observations[0]
    values = table.values.copy()
    listen = model.actions.index("Listen")
    heard = model.observation_variable(table.child).values  # type: ignore[arg-type]
    assert table.parents[0].slice is Slice.ACTION
    for position in range(2):
        row = values[listen, position]
        right = int(np.argmax(row))
        wrong = next(i for i in range(len(heard)) if row[i] > 0 and i != right)
        assert math.isclose(row[right], 0.85)
        row[right], row[wrong] = 0.75, 0.25
    return dataclasses.replace(model, observations=(Table(table.parents, values, table.child),))


def test_a_wrong_table_fails_the_same_check(tmp_path: Path) -> None:
    """The RDDL of a tiger that hears right 75% of the time, checked against the compiled
    tiger (85%) with the sample size of the test above: rejected, and accepted against
    the table it was written from."""
    model, wrong = compiled("tiger.pbcp"), _perturbed_tiger()
    episodes, length = SAMPLED["tiger.pbcp"]
    samples = sample(wrong, environment(wrong, tmp_path, seed=1), episodes=episodes, length=length, seed=2)
    against_compiled = check(model, samples)
    assert any("Listen" in f for f in against_compiled.failures), against_compiled
    assert against_compiled.smallest_p < 1e-8
    assert not check(wrong, samples).failures


def test_the_first_step_draws_b0_and_later_steps_keep_the_state(tmp_path: Path) -> None:
    """b0 is uncertain in the tiger: the first step draws it (pbcp_started, TigerPosition_now),
    then the state fluent carries it."""
    model = compiled("tiger.pbcp")
    text = rddl_files(model).text()
    assert "TigerPosition_now = if (pbcp_started) then TigerPosition" in text
    assert "Discrete(TigerPosition_value, @left : 0.5, @right : 0.5)" in text
    env = environment(model, tmp_path, seed=3)
    env.reset()
    env.step({"Listen": True})
    first = int(env.sampler.subs["TigerPosition"])
    for _ in range(20):
        env.step({"Listen": True})
        assert int(env.sampler.subs["TigerPosition"]) == first


def test_pyrddlgym_enforces_one_action_and_some_action_where_a_has_no_none(tmp_path: Path) -> None:
    model = compiled("busy.pbcp")
    assert NO_ACTION not in model.actions
    env = environment(model, tmp_path)
    env.reset()
    with pytest.raises(RDDLActionPreconditionNotSatisfiedError):
        env.step({})
    env.reset()
    with pytest.raises(RDDLInvalidActionError, match="at most 1"):
        env.step({"WhichItem": True, "WhichRoom": True})


def test_compile_writes_one_file_or_the_two_file_layout(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compile", str(TIGER_PBCP), "-o", str(tmp_path / "tiger.rddl"), "-q"]) == 0
    text = (tmp_path / "tiger.rddl").read_text()
    assert text.startswith("// POMDP of Definition 1") and "domain tiger {" in text and "instance tiger_inst {" in text
    single = RDDLLiftedModel(parse(tmp_path / "tiger.rddl", None))  # the one file holds all three blocks
    assert single.horizon == 100 and single.discount == 0.95
    assert main(["compile", str(TIGER_PBCP), "-o", str(tmp_path / "out"), "--format", "rddl", "--horizon", "40"]) == 0
    err = capsys.readouterr().err
    assert f"wrote {tmp_path / 'out' / 'domain.rddl'} and {tmp_path / 'out' / 'instance.rddl'}" in err
    instance = (tmp_path / "out" / "instance.rddl").read_text()
    assert "horizon = 40;" in instance and "discount = 0.95;" in instance and "domain tiger {" not in instance
    out = io.StringIO()
    write_rddl(compiled("tiger.pbcp"), out, name="tiger", horizon=100)
    assert out.getvalue().split("domain tiger")[1] == text.split("domain tiger")[1].replace(
        " from " + str(TIGER_PBCP), "")


def test_compile_rejects_a_bad_horizon_and_a_file_in_place_of_the_directory(tmp_path: Path, capsys) -> None:
    assert main(["compile", str(TIGER_PBCP), "-o", str(tmp_path / "t.rddl"), "--horizon", "0"]) == 1
    assert "error: --horizon 0 is not a positive number of steps" in capsys.readouterr().err
    (tmp_path / "file").write_text("")
    assert main(["compile", str(TIGER_PBCP), "-o", str(tmp_path / "file"), "--format", "rddl", "-q"]) == 1
    assert "it is not a directory" in capsys.readouterr().err
    assert main(["compile", str(TIGER_PBCP), "-o", str(tmp_path / "t.pomdp"), "--format", "rddl", "-q"]) == 1
    assert "names a .pomdp file, but --format rddl writes RDDL" in capsys.readouterr().err
    assert not (tmp_path / "t.pomdp").exists()
