"""`pbcp-dd query`: P(formula | history), checked against a flat Bayes filter and by hand."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from pbcp_dd.cli import main
from pbcp_dd.errors import UsageError
from pbcp_dd.model.access import planning_model
from pbcp_dd.solve.query import (
    And,
    Atom,
    Not,
    Or,
    marginals,
    parse_formula,
    parse_step,
    posterior,
    probability,
)
from tests.solve.models import DIALOG_PBCP, TIGER_PBCP, TWO_TIGERS_PBCP, factored, flat


def _query(model, steps: list[str], formula: str) -> tuple[float, float]:
    planning = planning_model(model)
    belief = posterior(planning, [parse_step(s) for s in steps])
    return probability(planning, belief, parse_formula(formula)), belief.evidence


def _holds(formula, state: dict[str, str]) -> bool:
    """The formula at one flat state, values compared without case (the reference)."""
    if isinstance(formula, Atom):
        value = state[next(c for c in state if c.casefold() == formula.constant.casefold())]
        return value == "t" if formula.value is None else value.casefold() == formula.value.casefold()
    if isinstance(formula, Not):
        return not _holds(formula.operand, state)
    parts = [_holds(f, state) for f in formula.operands]
    return all(parts) if isinstance(formula, And) else any(parts)


def _bayes_filter(model, steps: list[str], formula: str) -> tuple[float, float]:
    """The flat reference: b' ∝ (b T[a]) ∘ O[a, :, o] summed over the matching o."""
    trans, obs = model.trans_a_s_s2.to_dense(), model.obs_a_s2_o.to_dense()
    belief, evidence = np.array(model.initial), 1.0
    for text in steps:
        step = parse_step(text)
        a = model.actions.index(step.action)
        matching = [o for o, assignment in enumerate(model.observations)
                    if all(dict(assignment)[c] == v for c, v in step.observations)]
        predicted = belief @ trans[a]
        weighted = predicted * obs[a][:, matching].sum(axis=1)
        evidence *= weighted.sum()
        belief = weighted / weighted.sum()
    truth = np.array([_holds(parse_formula(formula), dict(state)) for state in model.states])
    return float(belief @ truth), evidence


def test_two_left_hearings_of_the_tiger() -> None:
    p, evidence = _query(factored(TIGER_PBCP), ["Listen: Heard=left", "Listen: Heard=left"], "TigerPosition = left")
    left = Fraction(1, 2) * Fraction(85, 100) ** 2
    right = Fraction(1, 2) * Fraction(15, 100) ** 2
    assert p == pytest.approx(float(left / (left + right)), abs=1e-12)
    assert evidence == pytest.approx(float(left + right), abs=1e-12)


def test_observations_left_out_are_summed_over() -> None:
    model = factored(TIGER_PBCP)
    p, evidence = _query(model, ["Listen", "Listen"], "TigerPosition = left")
    assert (p, evidence) == (pytest.approx(0.5, abs=1e-12), pytest.approx(1.0, abs=1e-12))
    planning = planning_model(model)
    belief = posterior(planning, [parse_step("Listen: Heard=right")])
    assert marginals(planning, belief)["TigerPosition"] == {"left": pytest.approx(0.15), "right": pytest.approx(0.85)}


def test_a_dialog_by_hand() -> None:
    steps = ["WhichItem: ItemObs=coffee", "ConfirmItem(coffee): Confirmed=yes"]
    p, _ = _query(factored(DIALOG_PBCP), steps, "ItemReq = coffee & ~Terminated")
    heard = Fraction(7, 8)  # odds 7 : 1 with two items, from a uniform start
    confirmed = heard * Fraction(8, 10) / (heard * Fraction(8, 10) + (1 - heard) * Fraction(2, 10))
    assert p == pytest.approx(float(confirmed), abs=1e-12)


@pytest.mark.parametrize(("files", "steps", "formula"), [
    ((TIGER_PBCP,), ["Listen: Heard=left", "Listen: Heard=right", "Listen: Heard=left"], "TigerPosition = left"),
    ((TIGER_PBCP,), ["Listen: Heard=left", "Open(left)", "Listen: Heard=right"], "TigerPosition != right"),
    ((TWO_TIGERS_PBCP,), ["Listen: TigerPositionObserved(t1)=left"],
     "TigerPosition(t1) = left | TigerPosition(t2) = right"),
    ((TWO_TIGERS_PBCP,), ["Listen: TigerPositionObserved(t1)=middle, TigerPositionObserved(t2)=left", "Listen"],
     "~(TigerPosition(t1) = middle & TigerPosition(t2) = left)"),
    ((DIALOG_PBCP,), ["WhichPerson: PersonObs=bob", "ConfirmRoom(r1): Confirmed=no", "WhichItem: ItemObs=coke"],
     "PersonReq = bob & RoomReq = r2 | ItemReq = coffee"),
    ((DIALOG_PBCP,), ["Deliver(coffee,alice,r1)"], "Terminated"),
])
def test_factored_beliefs_agree_with_a_flat_bayes_filter(files, steps: list[str], formula: str) -> None:
    reference = _bayes_filter(flat(*files), steps, formula)
    for model in (factored(*files), flat(*files)):
        p, evidence = _query(model, steps, formula)
        assert p == pytest.approx(reference[0], abs=1e-12)
        assert evidence == pytest.approx(reference[1], abs=1e-12)


def test_formula_precedence() -> None:
    formula = parse_formula("~A = x & B | C != y")
    assert isinstance(formula, Or)
    first, second = formula.operands
    assert isinstance(first, And) and isinstance(first.operands[0], Not)
    assert isinstance(second, Not) and second.operand == Atom("C", "y", 13)
    assert parse_formula("(A | B) & C") == And((Or((Atom("A", None, 1), Atom("B", None, 5))), Atom("C", None, 10)))


@pytest.mark.parametrize(("text", "message"), [
    ("TigerPosition = left &", "column 23: expected a constant"),
    ("(TigerPosition = left", "column 22: expected '\\)'"),
    ("TigerPosition = ", "expected a value"),
    ("TigerPosition left", "unexpected 'left'"),
    ("TigerPosition = left $", "column 22: expected a constant, a value"),
])
def test_formula_errors_point_at_the_column(text: str, message: str) -> None:
    with pytest.raises(UsageError, match=message):
        parse_formula(text)


@pytest.mark.parametrize(("steps", "formula", "message"), [
    (["Listen: Heard=lft"], "TigerPosition = left", "'lft' is not a value of the observation constant Heard"),
    (["Lisen"], "TigerPosition = left", "'Lisen' is not an action of the model"),
    (["Listen: Hear=left"], "TigerPosition = left", "'Hear' is not an observation constant"),
    ([], "TigerPos = left", "'TigerPos' is not a state constant"),
    ([], "TigerPosition", "TigerPosition is not Boolean"),
    (["Open(left): Heard=left"], "TigerPosition = left", "the history is impossible at step 1"),
])
def test_bad_queries_are_named(steps: list[str], formula: str, message: str) -> None:
    with pytest.raises(UsageError, match=message):
        _query(factored(TIGER_PBCP), steps, formula)


def test_history_steps_are_parsed() -> None:
    assert parse_step(" Listen : Heard = left ") .observations == (("Heard", "left"),)
    assert parse_step("Open(left)").action == "Open(left)"
    with pytest.raises(UsageError, match="is not OBSERVATION=VALUE"):
        parse_step("Listen: left")
    with pytest.raises(UsageError, match="names no action"):
        parse_step(": Heard=left")


def test_the_command(capsys) -> None:
    code = main(["query", str(TIGER_PBCP), "-q", "--step", "Listen: Heard=left", "--step", "Listen: Heard=left",
                 "-f", "TigerPosition = Left", "-f", "TigerPosition = right"])
    out = capsys.readouterr().out.splitlines()
    assert code == 0
    assert out[0] == "P(history observations | actions) = 0.3725 after 2 steps"
    assert out[1] == "P(TigerPosition = Left | history) = 0.9697986577"
    assert out[2] == "P(TigerPosition = right | history) = 0.03020134228"
    assert main(["query", str(TIGER_PBCP), "-q", "--step", "Listen: Heard=right"]) == 0
    assert capsys.readouterr().out.splitlines()[1] == "TigerPosition: {left: 0.15, right: 0.85}"
    assert main(["query", str(TIGER_PBCP), "-q", "-f", "TigerPosition = up"]) == 1
    assert "'up' is not a value of the state constant TigerPosition" in capsys.readouterr().err
