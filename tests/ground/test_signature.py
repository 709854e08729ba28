"""Classification of ground atoms by the prototype's naming convention."""

from __future__ import annotations

from fractions import Fraction

import pytest
from clingo.symbol import Function

from pbcp_dd.errors import GroundingError, InputError
from pbcp_dd.ground.grounder import Grounding, ground
from pbcp_dd.ground.signature import (
    FALSE,
    TRUE,
    ConstantAtom,
    Kind,
    SoftAtom,
    UtilityAtom,
    classify,
)
from pbcp_dd.lang.lpmln import parse_lpmln


def signature(text: str, horizon: int = 1):
    program = parse_lpmln(text, "t.lpmln")
    return classify(ground(program, horizon, with_init=program.has_init), program)


def test_constants_values_and_steps() -> None:
    sig = signature("""
        step(0..m). astep(0..m-1).
        {fl_TigerPosition(T, D, I)} :- step(I), T = (t1; t2), D = (left; right).
        {act_Listen(I)} :- astep(I).
        {act_Open(D, B, I)} :- astep(I), D = (left; right), B = (t; f).
        @log(0.5) pf_Coin(V, I) :- astep(I), V = (heads; tails).
        {obs_Heard(V, I)} :- step(I), V = (left; na).
        utility(-1, I+1, listen) :- act_Listen(I).
        utility("2.5", I+1, bonus) :- act_Listen(I).
    """)
    kinds = {c.kind for c in sig.constants}
    assert kinds == {Kind.FLUENT, Kind.ACTION, Kind.OBSERVATION, Kind.PF}
    tiger = [c for c in sig.of_kind(Kind.FLUENT)]
    assert [str(c) for c in tiger] == ["TigerPosition(t1)", "TigerPosition(t2)"]
    assert sig.domains[tiger[0]] == (Function("left"), Function("right"))
    listen = next(c for c in sig.of_kind(Kind.ACTION) if c.name == "Listen")
    assert listen.by_presence and sig.domains[listen] == (FALSE, TRUE)
    assert [str(c) for c in sig.of_kind(Kind.ACTION)] == ["Listen", "Open(left)", "Open(right)"]
    roles = sig.roles.values()
    assert {r.value for r in roles if isinstance(r, UtilityAtom)} == {Fraction(-1), Fraction(5, 2)}
    assert any(isinstance(r, SoftAtom) for r in roles)
    assert all(r.step in (0, 1) for r in roles if isinstance(r, ConstantAtom))
    assert sig.utility_atoms(1) and not sig.utility_atoms(0)


def test_actions_at_the_last_step_are_auxiliary() -> None:
    sig = signature("step(0..m). {act_A(t, I); act_A(f, I)} :- step(I). fl_X(v, I) :- step(I).")
    assert sig.warnings and "outside D1's signature" in sig.warnings[0]
    assert all(r.step == 0 for r in sig.roles.values() if isinstance(r, ConstantAtom) and r.constant.kind == Kind.ACTION)


ERRORS = [
    ("fl_X(a) :- #true.", "t.lpmln:1:1: error: atom fl_X(a) has no time step: the last argument of a fl_ atom must be an integer"),
    ("fl_X.", "t.lpmln:1:1: error: atom fl_X has no time step: the last argument of a fl_ atom must be an integer"),
    ("fl_X(a, 5).", "t.lpmln:1:1: error: atom fl_X(a,5) is at step 5, outside 0..m (m = 1)"),
    ("act_Go(yes, 0).", "t.lpmln:1:1: error: action Go has the value yes in act_Go(yes,0); actions are Boolean"),
    ("fl_X(0). fl_X(v, 0).", "t.lpmln:1:10: error: fluent X is written both as fl_X(0) and as fl_X(v,0)"),
    ("utility(1).", "t.lpmln:1:1: error: utility atom utility(1) needs a value and a time step"),
    ("utility(high, 1).", "t.lpmln:1:1: error: the reward high of utility(high,1) is not a number"),
    ('utility("x", 1).', 't.lpmln:1:1: error: the reward "x" of utility("x",1) is not a number'),
    ("utility(1, a).", "t.lpmln:1:1: error: the time step a of utility(1,a) is not an integer"),
    ("#program init. initpf_I(v, 1).", "t.lpmln:1:16: error: initpf atom initpf_I(v,1) is not at step 0"),
]


@pytest.mark.parametrize(("text", "message"), ERRORS)
def test_error_messages(text: str, message: str) -> None:
    with pytest.raises(InputError) as info:
        signature(text)
    assert info.value.render().splitlines()[0] == message
    assert info.value.notes


def test_grounding_errors_carry_locations() -> None:
    program = parse_lpmln("p(X) :- not q(X).", "t.lpmln")
    with pytest.raises(GroundingError) as info:
        Grounding(program, 1)
    assert info.value.render().startswith("t.lpmln:1:1: error: unsafe variables in:")
    assert any("positive body literal" in note for note in info.value.notes)


def test_weight_rules_and_aux_atoms_are_read() -> None:
    program = parse_lpmln("{a; b; c}. d :- 2 {a; b; c}. :- #count{X: p(X)} > 1. p(1..2) :- a.", "t.lpmln")
    ground_program = ground(program, 0)
    assert ground_program.weight_rules
    assert any(atom not in ground_program.symbols for atom in ground_program.atoms())


def test_a_pf_value_with_a_choice_rule_beside_weighted_ones_is_reported() -> None:
    """An unweighted choice weighs 1: `@log(0.5) pf_P(t)` beside `{pf_P(f)}` gives t 1/3."""
    import warnings

    from pbcp_dd.errors import PbcpWarning

    text = """
    astep(0..m-1).
    :- pf_P(t,I), pf_P(f,I).
    :- not pf_P(t,I), not pf_P(f,I), astep(I).
    @log(0.5) pf_P(t,I) :- astep(I).
    {pf_P(f,I)} :- astep(I).
    @log(0.5) pf_Q(t,I) :- astep(I).
    @log(0.5) pf_Q(f,I) :- astep(I).
    {pf_Q(f,I)} :- astep(I).
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PbcpWarning)
        signature(text)
    messages = [str(w.message) for w in caught]
    # pf_Q's choice rule changes nothing (its value has its @log fact): no warning
    assert messages == ["t.lpmln:5:15: the value(s) f of pf_P at step 0 have no @log weight, only a choice rule, "
                        "so each weighs 1 beside the @log facts of the others: the distribution is f: 0.666667, "
                        "t: 0.333333; give every value its @log(p)"]


def test_pf_probabilities_that_do_not_sum_to_one_are_reported() -> None:
    import warnings

    from pbcp_dd.errors import PbcpWarning

    text = """
    astep(0..m-1).
    :- pf_P(V1,I), pf_P(V2,I), V1 != V2.
    :- not pf_P(0,I), not pf_P(1,I), astep(I).
    @log(0.5) pf_P(0,I) :- astep(I).
    @log(0.3) pf_P(1,I) :- astep(I).
    @log(0.25) pf_Q(0,I) :- astep(I).
    @log(0.75) pf_Q(1,I) :- astep(I).
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PbcpWarning)
        signature(text)
    messages = [str(w.message) for w in caught]
    assert messages == ["t.lpmln:5:15: the @log probabilities of pf_P at step 0 sum to 0.8, not 1; "
                        "LPMLN normalizes them, so they act as 0: 0.625, 1: 0.375"]
