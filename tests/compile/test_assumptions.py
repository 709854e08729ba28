"""Violations of the paper's assumptions stop compilation with a concrete counterexample."""

from __future__ import annotations

import pytest

from pbcp_dd.compile import METHODS, compile_flat
from pbcp_dd.errors import AssumptionViolation, InputError
from pbcp_dd.lang.lpmln import parse_lpmln

BASE = """
step(0..m). astep(0..m-1). val(a; b).
:- fl_X(V1, I), fl_X(V2, I), V1 != V2.
:- not fl_X(a, I), not fl_X(b, I), step(I).
{fl_X(V, 0)} :- val(V).
{fl_X(V, I+1)} :- fl_X(V, I), astep(I).
{act_Go(I)} :- astep(I).
fl_X(b, I+1) :- act_Go(I), fl_X(a, I).
fl_X(a, I+1) :- act_Go(I), fl_X(b, I).
"""


def compile_text(text: str, method: str):
    return compile_flat(parse_lpmln(BASE + text, "t.lpmln"), 0.9, method)


@pytest.mark.parametrize("method", METHODS)
def test_base_program_is_fine(method: str) -> None:
    model = compile_text("", method)
    assert model.sizes == (2, 2, 1)
    assert model.actions == ("none", "Go")


CASES = [
    # (extra rules, assumption, first line of the message)
    ("{act_Stay(I)} :- astep(I).",
     1, "Assumption 1 violated: actions Go and Stay are executed together in a stable model of D1 (in state {X=a})"),
    ("{act_Spin(I)} :- astep(I). :- act_Go(I), act_Spin(I). 1 {fl_X(V, I+1) : val(V)} 1 :- act_Spin(I).",
     2, "Assumption 2 violated: state {X=a}, action Spin have two successor states: {X=a} and {X=b}"),
    (":- act_Go(I), fl_X(a, I).",
     2, "Assumption 2 violated: state {X=a}, action Go have no successor state"),
    ("@log(0.5) pf_C(h, I) :- astep(I). @log(0.5) pf_C(t, I) :- astep(I).\n"
     ":- pf_C(h, I), pf_C(t, I). :- not pf_C(h, I), not pf_C(t, I), astep(I).\n"
     ":- pf_C(h, I), act_Go(I).",
     2, "Assumption 2 violated: state {X=a}, action Go and pf assignment {C=h} have no successor state"),
    ("#program init. :- initpf_I(a, 0), initpf_I(b, 0). :- not initpf_I(a, 0), not initpf_I(b, 0).\n"
     "@log(0.5) initpf_I(a, 0). @log(0.5) initpf_I(b, 0).",
     3, "Assumption 3 violated: the initpf assignment {I=a} allows two initial states: {X=a} and {X=b}"),
    ("#program init. :- initpf_I(a, 0), initpf_I(b, 0). :- not initpf_I(a, 0), not initpf_I(b, 0).\n"
     "@log(0.5) initpf_I(a, 0). @log(0.5) initpf_I(b, 0). :- fl_X(V, 0), initpf_I(V, 0).\n"
     ":- fl_X(b, 0).",
     3, "Assumption 3 violated: the initpf assignment {I=a} allows no initial state"),
]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("extra", "assumption", "message"), CASES)
def test_violations(method: str, extra: str, assumption: int, message: str) -> None:
    with pytest.raises(AssumptionViolation) as info:
        compile_text(extra, method)
    assert info.value.assumption == assumption
    assert info.value.render().startswith("error: " + message)
    assert info.value.notes


UEC_CASES = [
    ("{fl_Y(p, I); fl_Y(q, I)} :- step(I). :- not fl_Y(p, I), not fl_Y(q, I), step(I).",
     "a stable model of D0 gives fluent Y two values at step 0: p and q"),
    ("{fl_Y(p, I); fl_Y(q, I)} :- step(I). :- fl_Y(p, I), fl_Y(q, I).",
     "a stable model of D0 gives fluent Y no value at step 0"),
    (":- fl_Z(V1, I), fl_Z(V2, I), V1 != V2. :- not fl_Z(p, I), not fl_Z(q, I), not fl_Z(c, I), step(I).\n"
     "{fl_Z(p, 0); fl_Z(q, 0)}. {fl_Z(V, I+1)} :- fl_Z(V, I), astep(I). fl_Z(c, I+1) :- act_Go(I).",
     "fluent Z has the value c at step 1 in D1, which it never has in D0"),
]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("extra", "message"), UEC_CASES)
def test_constants_need_exactly_one_value(method: str, extra: str, message: str) -> None:
    with pytest.raises(InputError) as info:
        compile_text(extra, method)
    first = info.value.render().splitlines()[0]
    assert first.endswith("error: " + message)
    assert info.value.location is not None and first.startswith(f"{info.value.location}: ")  # the constant's rules
    assert info.value.notes


def test_no_states() -> None:
    with pytest.raises(InputError, match="D0 has no stable model, so there are no states"):
        compile_text(":- fl_X(V, 0).", "enumerate")


@pytest.mark.parametrize("method", ["enumerate", "symbolic", "compositional"])
def test_nonexecutable_everywhere_means_the_action_is_not_in_A(method: str) -> None:
    # an action that no state allows is not an action of the POMDP, and we say so
    import warnings

    from pbcp_dd.errors import PbcpWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PbcpWarning)
        model = compile_text(":- act_Go(I).", method)
    assert model.actions == ("none",)
    assert any("1 action(s) can be executed in no state and are left out of A: Go" in str(w.message) for w in caught)
