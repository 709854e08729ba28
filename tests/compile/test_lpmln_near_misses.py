"""Hand-written LPMLN programs that Definition 1 reads differently from what their authors
probably meant: utility atoms at other steps, observations of the previous state, @log facts
that do not give the probabilities they name, rows without the all-NA observation.  Each
either follows the definition with a warning or a note, or stops with the flat model's error
on both paths; never a silent difference."""

from __future__ import annotations

import warnings

import pytest

from pbcp_dd.compile import compile_factored, compile_flat
from pbcp_dd.errors import InputError, ModelError, PbcpWarning
from pbcp_dd.lang.lpmln import parse_lpmln
from pbcp_dd.model.factored import flatten
from tests.conformance import assert_same_model

LAMP = """
astep(0..m-1).
step(0..m).
b(t; f).
:- fl_On(X, I), fl_On(Y, I), X != Y.
:- not fl_On(t, I), not fl_On(f, I), step(I).
{fl_On(B, 0)} :- b(B).
{act_Flip(I)} :- astep(I).
{fl_On(B, I+1)} :- fl_On(B, I), astep(I).
fl_On(f, I+1) :- fl_On(t, I), act_Flip(I).
fl_On(t, I+1) :- fl_On(f, I), act_Flip(I).
"""

METHODS = ("enumerate", "compositional", "symbolic")


def recorded(function, *args):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PbcpWarning)
        result = function(*args)
    return result, [str(w.message) for w in caught]


@pytest.mark.parametrize("method", METHODS)
def test_utility_atoms_of_every_step_count_as_definition_1_sums_them(method: str) -> None:
    program = parse_lpmln(LAMP + "utility(5, I, on) :- fl_On(t, I), step(I).\n", "lamp.lpmln")
    model = compile_flat(program, 0.9, method)
    values = {(a, model.state_name(s), model.state_name(s2)): v for (a, s, s2), v in model.reward_a_s_s2.as_dict().items()}
    flip = next(i for i, a in enumerate(model.actions) if "Flip" in str(a))
    none = 1 - flip
    on = next(i for i in range(2) if "t" in model.state_name(i))
    off = 1 - on
    # on at step 0 and at step 1: 5 + 5; on at one of the two steps: 5
    assert values[none, model.state_name(on), model.state_name(on)] == pytest.approx(10)
    assert values[flip, model.state_name(on), model.state_name(off)] == pytest.approx(5)
    assert values[flip, model.state_name(off), model.state_name(on)] == pytest.approx(5)
    assert (none, model.state_name(off), model.state_name(off)) not in values
    assert any("utility atoms at step 0 count toward the reward" in note for note in model.notes)


def test_utility_atoms_of_every_step_count_on_the_factored_path_too() -> None:
    text = LAMP + 'utility(5, 0, start) :- fl_On(t, 0).\nutility("1/2", I+1, now) :- fl_On(t, I+1), astep(I).\n'
    program = parse_lpmln(text, "lamp.lpmln")
    assert_same_model(flatten(compile_factored(program, 0.9)), compile_flat(program, 0.9, "enumerate"))


def test_an_observation_of_the_previous_state_is_warned_about() -> None:
    text = LAMP + """
    :- obs_S(X, I), obs_S(Y, I), X != Y.
    :- not obs_S(t, I), not obs_S(f, I), not obs_S(na, I), step(I).
    {obs_S(B, 0) : b(B); obs_S(na, 0)}.
    obs_S(na, I+1) :- not act_Flip(I), astep(I).
    obs_S(B, I+1) :- fl_On(B, I), act_Flip(I).
    """
    _, messages = recorded(compile_flat, parse_lpmln(text, "sensor.lpmln"), 0.9, "symbolic")
    assert any(m.startswith("sensor.lpmln:") and "obs_S(t,1) depends on a fluent of the previous step" in m
               for m in messages), messages
    # the same sensor reading the next state is what Definition 1 expects: no warning
    fine = text.replace("obs_S(B, I+1) :- fl_On(B, I), act_Flip(I).", "obs_S(B, I+1) :- fl_On(B, I+1), act_Flip(I).")
    _, messages = recorded(compile_flat, parse_lpmln(fine, "sensor.lpmln"), 0.9, "symbolic")
    assert not any("previous step" in m for m in messages)


PF_HEAD = LAMP.replace("fl_On(f, I+1) :- fl_On(t, I), act_Flip(I).", "fl_On(f, I+1) :- fl_On(t, I), act_Flip(I), pf_Works(I).")


@pytest.mark.parametrize(("rules", "expected"), [
    ("@log(0.9) pf_Works(I) :- astep(I).",
     "pf_Works at step 0 has no value argument, so only its presence has a weight: LPMLN gives @log(0.9) the "
     "probability 0.9 / (1 + 0.9) = 0.473684"),
])
def test_a_boolean_pf_with_one_fact_is_warned_about(rules: str, expected: str) -> None:
    model, messages = recorded(compile_flat, parse_lpmln(PF_HEAD + rules + "\n", "pf.lpmln"), 0.9, "enumerate")
    assert any(expected in m for m in messages), messages
    flip = next(i for i, a in enumerate(model.actions) if "Flip" in str(a))
    on = next(i for i in range(2) if "t" in model.state_name(i))
    assert model.trans_a_s_s2.as_dict()[flip, on, 1 - on] == pytest.approx(0.9 / 1.9)  # LPMLN's value, kept


VALUED = """
:- pf_A(X, I), pf_A(Y, I), X != Y.
:- not pf_A(t, I), not pf_A(f, I), astep(I).
"""


def test_two_facts_for_one_value_are_warned_about() -> None:
    text = LAMP + VALUED + "@log(0.6) pf_A(t, I) :- astep(I).\n@log(0.5) pf_A(t, I) :- astep(I).\n@log(0.4) pf_A(f, I) :- astep(I).\n"
    _, messages = recorded(compile_flat, parse_lpmln(text, "twice.lpmln"), 0.9, "enumerate")
    assert any("the value(s) t have several @log facts, whose weights multiply" in m and "t: 0.428571" in m
               for m in messages), messages


def test_a_weight_on_a_choice_rule_is_warned_about() -> None:
    text = LAMP + VALUED + "@log(9/10) {pf_A(t, I)} :- astep(I).\n@log(1/10) {pf_A(f, I)} :- astep(I).\n"
    _, messages = recorded(parse_lpmln, text, "choice.lpmln")
    assert sum("has no effect: a choice rule without bounds" in m for m in messages) == 2
    assert all(m.startswith("choice.lpmln:") for m in messages)


def test_a_plain_distribution_is_not_warned_about() -> None:
    text = LAMP + VALUED + "@log(0.9) pf_A(t, I) :- astep(I).\n@log(0.1) pf_A(f, I) :- astep(I).\n"
    _, messages = recorded(compile_flat, parse_lpmln(text, "plain.lpmln"), 0.9, "enumerate")
    assert messages == []


def test_a_constant_that_is_not_a_number_is_named_in_a_weight() -> None:
    text = "#const slip = 2/10.\n" + LAMP + VALUED + "@log(slip) pf_A(t, I) :- astep(I).\n@log(1 - slip) pf_A(f, I) :- astep(I).\n"
    with pytest.raises(InputError) as error:
        parse_lpmln(text, "slip.lpmln")
    assert "the constant 'slip' of a weight is (2/10), not a number" in str(error.value)
    assert any('#const slip = "0.2"' in note for note in error.value.notes)
    assert parse_lpmln(text, "slip.lpmln", {"slip": "0.2"}).soft_rules  # -c gives it a number


def test_a_decimal_in_clingo_syntax_gets_a_hint_and_columns_count_characters() -> None:
    with pytest.raises(InputError) as error:
        parse_lpmln(LAMP + "utility(-0.5, I+1, sense) :- act_Flip(I).\n", "decimal.lpmln")
    assert any('utility("-0.5", I+1, ...)' in note for note in error.value.notes)
    with pytest.raises(InputError) as error:
        parse_lpmln('foo("é") :- bar(X.\n', "utf8.lpmln")
    assert (error.value.location.line, error.value.location.column) == (1, 18)  # the `.`, counted in characters


NO_NA = """
astep(0..m-1).
step(0..m).
cell(1..3).
:- fl_At(X, I), fl_At(Y, I), X != Y.
:- not 1 { fl_At(X, I) : cell(X) }, step(I).
:- obs_Pos(X, I), obs_Pos(Y, I), X != Y.
:- not 1 { obs_Pos(X, I) : cell(X) }, step(I).
{fl_At(X, 0)} :- cell(X).
{obs_Pos(X, 0)} :- cell(X).
{act_Right(I)} :- astep(I).
{fl_At(X, I+1)} :- fl_At(X, I), astep(I), not act_Right(I).
fl_At(X+1, I+1) :- fl_At(X, I), cell(X+1), act_Right(I).
fl_At(3, I+1) :- fl_At(3, I), act_Right(I).
obs_Pos(X, I+1) :- fl_At(X, I+1), astep(I).
"""


def test_an_undefined_observation_row_without_na_stops_both_paths() -> None:
    program = parse_lpmln(NO_NA, "line.lpmln")  # At = 1 is never reached by Right, and Pos has no NA
    messages = []
    for compile_ in (lambda: compile_flat(program, 0.9, "symbolic"), lambda: compile_factored(program, 0.9)):
        with pytest.raises(ModelError) as error:
            compile_()
        messages.append(str(error.value))
    assert messages[0] == messages[1]
    assert "the observation of next state {At=1} under action Right is undefined" in messages[0]


def test_the_factored_path_counts_the_rows_it_gives_the_all_na_observation() -> None:
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    program = parse_lpmln((root / "encodings/dialog/dialog.lpmln").read_text(), str(root / "encodings/dialog/dialog.lpmln"))
    flat = compile_flat(program, 0.9, "symbolic")
    factored = compile_factored(program, 0.9)
    assert factored.filled_observation_rows == len(flat.filled_observation_rows) > 0
