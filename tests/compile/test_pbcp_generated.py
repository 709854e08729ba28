"""Generated pBC+ descriptions: the symbolic compiler agrees with the enumeration.

Each description draws a domain (a sort of two or three objects, a multi-valued and a
Boolean inertial fluent, optionally a statically determined fluent and a rigid constant),
pf constants with random exact distributions, and a random set of laws from every
family: effects, observations, rewards, nonexecutable laws, static constraints,
initial laws, defeasible pf declarations, and sometimes `exactly one action`.  Both methods
must give the same POMDP or fail with the same message; the compositional enumeration is
held to the enumeration on fewer descriptions.
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pbcp_dd.compile import compile_flat
from pbcp_dd.frontend import load_program
from tests.conformance import (
    Outcome,
    assert_same_outcome,
    compiled_share,
    outcome,
    without_pf_assignment,
)
from tests.conftest import examples


@st.composite
def descriptions(draw: st.DrawFn) -> str:
    objects = ["A", "B", "C"][: draw(st.integers(2, 3))]
    value = st.sampled_from(objects)
    with_sd = draw(st.booleans())
    with_rigid = draw(st.booleans())
    lines = [
        ":- sorts v.",
        f":- objects {', '.join(objects)} :: v.",
        ":- constants F :: inertialFluent(v); G :: inertialFluent; X, Y :: exogenousAction;"
        " P :: pf; Q :: pf(v); O :: observation(v)"
        + ("; S :: sdFluent" if with_sd else "") + ("; R :: rigid" if with_rigid else "")
        + ("; I :: initpf(v)" if draw(st.booleans()) else "") + ".",
        ":- variables d, e :: v.",
        "noconcurrency.",
    ]
    if draw(st.booleans()):
        lines.append("exactly one action.")  # no `none`; with nonexecutable Y, states without actions
    probability = draw(st.sampled_from([Fraction(1, 10), Fraction(1, 4), Fraction(1, 2), Fraction(17, 20)]))
    if with_rigid:
        noisy = draw(st.sampled_from([Fraction(1, 3), Fraction(3, 5)]))
        lines += [f"caused P = {{true: {probability}, false: {1 - probability}}} unless ab.",
                  f"caused P = {{true: {noisy}, false: {1 - noisy}}} if R.", "caused ab if R."]
        if draw(st.booleans()):
            lines.append("caused R.")
    else:
        lines.append(f"caused P = {{true: {probability}, false: {1 - probability}}}.")
    weights = draw(st.lists(st.integers(1, 5), min_size=len(objects), max_size=len(objects)))
    lines.append("caused Q = {" + ", ".join(f"{o}: {w}/{sum(weights)}" for o, w in zip(objects, weights, strict=True)) + "}.")
    if with_sd:
        lines += ["caused S if G & F = A.", "default ~S."]
    if ":: initpf(v)" in lines[2]:
        lines += ["caused I = {" + ", ".join(f"{o}: 1/{len(objects)}" for o in objects) + "}.",
                  "initially F = d if I = d.", "initially ~G."]
    # one value for every effect of X on F (two would fight over the successor)
    effect = draw(value)
    # with three values, the wrong answer is drawn from Q (O = e for every e != d would
    # give O two values at once)
    noise = "" if len(objects) == 2 else " & Q = e"
    laws = [
        lambda: f"caused F = {effect} after X & P.",
        lambda: "caused F = d after Y & Q = d.",
        lambda: f"caused G after X & F = {draw(value)}.",
        lambda: "caused ~G after Y & ~P.",
        lambda: "observed O = d if F = d after X & P.",
        lambda: f"observed O = e if F = d after X & ~P{noise} where d != e.",
        lambda: "observed O = d after Y & Q = d.",
        lambda: f"reward {draw(st.integers(-20, 20))} if F = {draw(value)} after X.",
        lambda: f"reward {draw(st.integers(-5, 5))} after Y & G.",
        lambda: f"reward {draw(st.integers(-5, 5))} if G after X" + (" & S." if with_sd else "."),
    ]
    if with_sd:
        laws.append(lambda: f"caused G if F = {draw(value)} & S.")
    # laws that often break Assumption 2 or 3 (a precondition on a fluent, a static law
    # that fights an effect, constraints): at most one per description, so that most
    # descriptions compile and the failures, which every method must report alike, stay
    # a minority that is still there (test_the_generator_keeps_its_descriptions_compilable)
    breaking = [
        lambda: f"nonexecutable Y if F = {draw(value)}.",
        lambda: f"caused false if F = {draw(value)} & ~G.",
        lambda: f"caused G if F = {draw(value)}.",
        lambda: "caused false if O = A & F = B.",
    ]
    for index in draw(st.lists(st.integers(0, len(laws) - 1), min_size=2, max_size=7)):
        lines.append(laws[index]())
    # (hypothesis favours the ends of a range, so the choice is spread over a list)
    if draw(st.sampled_from([False, True, False, True, False, False])):
        lines.append(breaking[draw(st.integers(0, len(breaking) - 1))]())
    return "\n".join(lines) + "\n"


def _outcome(tmp_path: Path, text: str, method: str) -> Outcome:
    path = tmp_path / "generated.pbcp"
    path.write_text(text, encoding="utf-8")
    return outcome(lambda: compile_flat(load_program([path]), 0.9, method))


@pytest.mark.slow
@settings(max_examples=examples(100), deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(descriptions())
def test_symbolic_agrees_with_enumeration(tmp_path: Path, text: str) -> None:
    assert_same_outcome(_outcome(tmp_path, text, "enumerate"), _outcome(tmp_path, text, "symbolic"), context=text)


@pytest.mark.slow
@settings(max_examples=examples(30), deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(descriptions())
def test_compositional_agrees_with_enumeration(tmp_path: Path, text: str) -> None:
    # compositional enumeration leaves the pf constants an action cannot affect out of its
    # Assumption 2 counterexample; the rest of the message is the same
    assert_same_outcome(
        _outcome(tmp_path, text, "enumerate"),
        _outcome(tmp_path, text, "compositional"),
        same_message=without_pf_assignment,
        context=text,
    )


def test_the_generator_keeps_its_descriptions_compilable(tmp_path: Path) -> None:
    outcomes: list[Outcome] = []

    @settings(max_examples=100, derandomize=True, database=None, deadline=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(descriptions())
    def collect(text: str) -> None:
        outcomes.append(_outcome(tmp_path, text, "symbolic"))

    collect()
    assert len(outcomes) == 100
    assert compiled_share(outcomes) >= 0.8
    # and the failures that every method must report alike are still generated
    assert compiled_share(outcomes) < 1
