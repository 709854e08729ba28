"""Cross-check with plingo, an independent LPMLN implementation (potassco).

plingo reads weights as body theory atoms (``&log("0.3")``, ``&weight("1.5")``), keeps
unweighted rules hard, and prints probabilities with five decimals after rounding weights
to five decimals; so the comparison allows 3e-5.
"""

from __future__ import annotations

import re
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import pytest
from clingo.symbol import parse_term
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from pbcp_dd.compile import compile_flat
from pbcp_dd.compile.inference import marginals
from pbcp_dd.errors import InputError
from pbcp_dd.lang.lpmln import load_lpmln, parse_lpmln
from tests.conftest import TIGER, examples

pytest.importorskip("plingo")

TOLERANCE = 3e-5

# (weight, head, body): weight None = hard, ("log", p) = @log(p), a float = a real weight
Rule = tuple[object, str, str]


def to_ours(rules: list[Rule]) -> str:
    lines = []
    for weight, head, body in rules:
        text = f"{head} :- {body}." if body else (f"{head}." if head else "")
        if weight is None:
            lines.append(text)
        elif isinstance(weight, tuple):
            lines.append(f"@log({weight[1]}) {text}")
        else:
            lines.append(f"{weight} {text}")
    return "\n".join(lines)


def to_plingo(rules: list[Rule]) -> str:
    lines = []
    for weight, head, body in rules:
        parts = [body] if body else []
        if isinstance(weight, tuple):
            parts.append(f'&log("{weight[1]}")')
        elif weight is not None:
            parts.append(f'&weight("{weight}")')
        lines.append(f"{head} :- {', '.join(parts)}." if parts else f"{head}.")
    return "\n".join(lines)


def plingo_output(program: str, queries: list[str], tmp_path: Path, arguments: tuple[str, ...] = ()) -> str:
    path = tmp_path / "plingo_input.lp"
    path.write_text(program)
    command = [sys.executable, "-c", "import plingo; plingo.main()", str(path), "-q1", *arguments]
    command += [f"--query={q}" for q in queries]
    return subprocess.run(command, capture_output=True, text=True, timeout=120).stdout


def plingo(program: str, queries: list[str], tmp_path: Path, arguments: tuple[str, ...] = ()) -> dict[str, float]:
    found = {}
    for line in plingo_output(program, queries, tmp_path, arguments).splitlines():
        match = re.fullmatch(r"(\S+): ([0-9.]+)", line.strip())
        if match and match.group(1) != "Optimization":
            found[match.group(1)] = float(match.group(2))
    return found


PROGRAMS: list[list[Rule]] = [
    # a probability fact and a soft rule with a body (not a probability fact)
    [(None, "{a; b}", ""), (1.5, "c", "a"), (-0.7, "", "a, b"), (("log", 0.3), "b", ""), (None, "d", "c, not b")],
    # the bird example of the LPMLN literature: soft rules with real weights
    [(None, "bird", "residentbird"), (None, "bird", "migratorybird"),
     (None, "", "residentbird, migratorybird"), (2.0, "residentbird", ""), (1.0, "migratorybird", "")],
    # a pf constant with three values and a soft constraint
    [(("log", 0.2), "coin(h)", ""), (("log", 0.5), "coin(t)", ""), (("log", 0.3), "coin(e)", ""),
     (None, "", "coin(X), coin(Y), X < Y"), (None, "", "not coin(h), not coin(t), not coin(e)"),
     (0.8, "", "coin(e)"), (None, "win", "coin(h)")],
    # a positive loop under a soft rule
    [(1.2, "p", "q"), (0.4, "q", "p"), (("log", 0.6), "p", ""), (None, "r", "not p")],
]
QUERIES = [["a", "b", "c", "d"], ["bird", "residentbird", "migratorybird"],
           ["coin(h)", "coin(t)", "coin(e)", "win"], ["p", "q", "r"]]


@pytest.mark.parametrize(("rules", "queries"), list(zip(PROGRAMS, QUERIES, strict=True)))
def test_marginals_agree_with_plingo(rules: list[Rule], queries: list[str], tmp_path: Path) -> None:
    ours = marginals(parse_lpmln(to_ours(rules), "t.lpmln"))
    theirs = plingo(to_plingo(rules), queries, tmp_path)
    assert set(theirs) == set(queries)
    for query in queries:
        assert ours[parse_term(query)] == pytest.approx(theirs[query], abs=TOLERANCE), query


ATOMS = ["a", "b", "c", "d"]


@st.composite
def programs(draw: st.DrawFn) -> list[Rule]:
    rules: list[Rule] = [(None, "{" + "; ".join(draw(st.lists(st.sampled_from(ATOMS), min_size=1, max_size=3, unique=True))) + "}", "")]
    for _ in range(draw(st.integers(1, 5))):
        head = draw(st.sampled_from([*ATOMS, ""]))
        body_atoms = draw(st.lists(st.sampled_from(ATOMS), max_size=2, unique=True))
        body = ", ".join(a if draw(st.booleans()) else f"not {a}" for a in body_atoms)
        if not head and not body:
            continue
        kind = draw(st.sampled_from(["hard", "log", "real"]))
        if kind == "hard":
            weight: object = None
        elif kind == "log":
            weight = ("log", draw(st.sampled_from([0.1, 0.25, 0.5, 0.9])))
        else:
            weight = draw(st.sampled_from([-1.5, -0.5, 0.5, 2.0]))
        rules.append((weight, head, body))
    return rules


@pytest.mark.slow
@settings(max_examples=examples(25), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rules=programs())
def test_generated_programs_agree_with_plingo(rules: list[Rule], tmp_path: Path) -> None:
    if all(w is None for w, _, _ in rules):
        rules = [*rules, (0.5, "a", "")]
    try:
        ours = marginals(parse_lpmln(to_ours(rules), "t.lpmln"))
    except InputError as error:
        # the hard rules have no stable model: plingo must find none either
        assert "has no stable model that satisfies its hard rules" in error.render()
        assert "UNSATISFIABLE" in plingo_output(to_plingo(rules), ATOMS, tmp_path), rules
        return
    theirs = plingo(to_plingo(rules), ATOMS, tmp_path)
    # plingo prints no probabilities when grounding simplified every weight away
    assume(theirs)
    for atom in ATOMS:
        assert ours[parse_term(atom)] == pytest.approx(theirs.get(atom, 0.0), abs=TOLERANCE), (atom, rules)


def _tiger_for_plingo() -> str:
    """The tiger encoding in plingo's syntax (D1: the base part with m = 1)."""
    lines = []
    for line in TIGER.read_text().split("#program init.")[0].splitlines():
        match = re.match(r"@log\(([^)]*)\)\s+(.*?)\s*:-\s*(.*)\.\s*$", line)
        if match:
            probability = float(Fraction(match.group(1)))
            lines.append(f'{match.group(2)} :- {match.group(3)}, &log("{probability}").')
        else:
            lines.append(line)
    return "\n".join(lines)


CONDITIONS = [
    # (evidence constraints, query, expected from our compiled model: (table, action, from, to))
    (":- not fl_TigerPosition(left, 0). :- not act_Listen(t, 0).", "obs_Heard(left,1)", ("O", "Listen", 0, 0)),
    (":- not fl_TigerPosition(right, 0). :- not act_Listen(t, 0).", "obs_Heard(left,1)", ("O", "Listen", 1, 0)),
    (":- not fl_TigerPosition(left, 0). :- not act_Open(left, t, 0).", "fl_TigerPosition(right,1)", ("T", "Open(left)", 0, 1)),
    (":- not fl_TigerPosition(left, 1). :- not act_Open(right, t, 0).", "obs_Heard(na,1)", ("O", "Open(right)", 0, 1)),
]


@pytest.mark.parametrize(("evidence", "query", "entry"), CONDITIONS)
def test_tiger_conditional_probabilities_agree_with_plingo(evidence: str, query: str, entry, tmp_path: Path) -> None:
    model = compile_flat(load_lpmln([TIGER]), 0.95, "enumerate")
    table, action, i, j = entry
    a = model.actions.index(action)
    ours = (model.obs_a_s2_o if table == "O" else model.trans_a_s_s2).as_dict().get((a, i, j), 0.0)
    theirs = plingo(_tiger_for_plingo() + "\n" + evidence, [query], tmp_path, ("-c", "m=1"))
    assert ours == pytest.approx(theirs[query], abs=TOLERANCE)
