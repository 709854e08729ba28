"""Near misses: "did you mean", the habits of other languages (`//`, `0,85`, `≠`), division by
zero, parameters defined from each other, the objects limit; every message pinned whole."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from pbcp_dd.cli import main
from pbcp_dd.compile import compile_flat
from pbcp_dd.errors import PbcpError, PbcpWarning
from pbcp_dd.frontend import load_program
from pbcp_dd.lang.pbcp import translate_files

BASE = """\
:- sorts door.
:- objects Left, Right :: door.
:- constants Tiger :: inertialFluent(door); Listen :: exogenousAction; Pf :: pf.
:- variables d :: door.
caused Pf = {true: 0.85, false: 0.15}.
"""

PBCP_CASES = [
    ('constant-in-formula', 'caused Tiger = Left if Tigr.',
     "{path}:6:24: error: undeclared constant 'Tigr'\n  note: did you mean Tiger?\n  note: declare it in `:- constants` (declared: Listen, Pf, Tiger)"),
    ('constant-in-head', 'caused Tigr = Left after Listen.',
     "{path}:6:8: error: undeclared name 'Tigr'\n  note: did you mean Tiger?\n  note: declare it as an object, constant, variable or parameter"),
    ('object', 'caused Tiger = Lefft after Listen.',
     "{path}:6:16: error: undeclared name 'Lefft'\n  note: did you mean Left?\n  note: declare it as an object, constant, variable or parameter\n  note: the objects of door are Left, Right"),
    ('kind-case', ':- constants Q :: inertialfluent.',
     "{path}:6:19: error: unknown kind of constant 'inertialfluent'\n  note: did you mean inertialFluent?\n  note: the kinds are inertialFluent, simpleFluent, sdFluent, rigid, action, exogenousAction, pf, initpf, observation"),
    ('sort', ':- constants Q :: inertialFluent(dor).',
     "{path}:6:19: error: unknown sort 'dor' for the values of Q\n  note: did you mean door?\n  note: declare it with `:- sorts NAME.` (declared: door)"),
    ('keyword-law', 'cuased Tiger = Left after Listen.',
     "{path}:6:1: error: unexpected name 'cuased'\n  note: expected one of `:-`, `at`, `caused`, `default`, `exactly`, `exogenous`, `inertial`, `initially`, `noconcurrency`, `nonexecutable`, `observed`, `reward`, the end of the file\n  note: did you mean `caused`?"),
    ('keyword-if', 'caused Tiger = Left iff Listen.',
     "{path}:6:21: error: unexpected name 'iff'\n  note: expected one of `&`, `(`, `.` (the end of the statement), `after`, `if`, `unless`, `where`\n  note: did you mean `if`?"),
    ('keyword-declaration', ':- sort item.',
     "{path}:6:4: error: unexpected name 'sort'\n  note: expected one of `constants`, `objects`, `parameters`, `remove`, `sorts`, `variables`\n  note: did you mean `sorts`?"),
    ('slash-comment-line', '// listening costs 1',
     "{path}:6:1: error: unexpected '/'\n  note: expected one of `:-`, `at`, `caused`, `default`, `exactly`, `exogenous`, `inertial`, `initially`, `noconcurrency`, `nonexecutable`, `observed`, `reward`, the end of the file\n  note: comments start with % (to the end of the line) or %* ... *% (a block), not //"),
    ('slash-comment-after-law', 'reward -1 after Listen. // listening costs 1',
     "{path}:6:25: error: unexpected '/'\n  note: expected one of `:-`, `at`, `caused`, `default`, `exactly`, `exogenous`, `inertial`, `initially`, `noconcurrency`, `nonexecutable`, `observed`, `reward`, the end of the file\n  note: comments start with % (to the end of the line) or %* ... *% (a block), not //"),
    # the laws after an unclosed block comment were compiled: `%*` fell back to a line comment
    ('unclosed-block-comment', 'reward -1 after Listen.\n%* left out for now:\ncaused Tiger = Left after Listen.',
     "{path}:7:1: error: this `%*` block comment is not closed: no `*%` follows\n  note: close it with `*%`, or write `%` for a comment up to the end of the line"),
    ('comments-of-both-kinds', 'reward -1 after Listen. %* a block\n*% %% a line %* not a block\n%%* a line too',
     None),
    # a RecursionError said "nested too deeply" with no place
    ('deep-parentheses', 'caused Tiger = Left if ' + '(' * 101 + 'Tiger = Left' + ')' * 101 + '.',
     "{path}:6:124: error: more than 100 parentheses are open here\n  note: split the formula or the expression: name a part with an sdFluent or a parameter"),
    ('parentheses-in-comments', '%\n%* ' + '(' * 150 + ' *% % ' + '(' * 150 + '\ncaused Tiger = Left if ((Tiger = Left)).', None),
    ('decimal-comma-distribution', 'caused Pf = {true: 0,85, false: 0,15}.',
     "{path}:6:24: error: unexpected ','\n  note: expected `:`\n  note: decimals are written with a point: 0.85, not 0,85"),
    ('decimal-comma-parameter', ':- parameters acc = 0,85.',
     '{path}:6:23: error: unexpected number 85\n  note: expected a name\n  note: decimals are written with a point: 0.85, not 0,85'),
    ('not-equal-sign', 'caused Tiger = Left after Listen & Tiger ≠ Left.',
     "{path}:6:42: error: unexpected character '≠'\n  note: ≠ is written !="),
    ('division-by-zero-parameter', ':- parameters n = 1, acc = 1 / (n - 1).',
     '{path}:6:28: error: division by zero\n  note: the divisor `n - 1` is 0\n  note: with n = 1: change the parameters (`:- parameters` or -c NAME=VALUE)'),
    ('parameter-cycle', ':- parameters a = b / 2, b = a + 1.',
     '{path}:6:15: error: the parameters a and b are defined from each other (a = b / 2, b = a + 1)\n  note: give one of them a number'),
    ('parameter-from-itself', ':- parameters a = a / 2.',
     '{path}:6:15: error: the parameter a is defined from itself\n  note: give it a number, or define it from other parameters'),
    ('parameter-from-a-later-statement', ':- parameters a = b / 2.\n:- parameters b = 0.5.',
     '{path}:6:15: error: the parameter b is used before its declaration at {path}:7:15\n  note: declare it in an earlier `:- parameters` statement, or in this one (the parameters of one statement may use each other in any order)'),
    ('objects-limit', ':- sorts cell.\n:- objects 1..1000000 :: cell.',
     '{path}:7:12: error: the interval 1..1000000 has 1,000,000 objects, more than the limit of 100,000\n  note: the limit is fixed, and mostly catches a mistyped bound: every object is an instance of each constant and law over its sort, so a sort this large makes groundings and diagrams of that size for each of them\n  note: write a smaller interval, or measure the quantity in coarser units'),
]


@pytest.mark.parametrize(("name", "law", "expected"), PBCP_CASES, ids=[c[0] for c in PBCP_CASES])
def test_pbcp_message(tmp_path: Path, name: str, law: str, expected: str) -> None:
    path = tmp_path / "case.pbcp"
    path.write_text(BASE + law + "\n", encoding="utf-8")
    if expected is None:  # valid: the comments hide nothing that would compile
        load_program([path])
        return
    with pytest.raises(PbcpError) as info:
        load_program([path])
    assert info.value.render() == expected.format(path=path)


LPMLN_CASES = [
    # clingo aborted the whole process on this one (a UTF-8 byte in its message callback)
    ("not-equal-sign", "a :- b, c ≠ d.\nb. c. d.\n",
     "{path}:1:11: error: unexpected character '≠'\n  note: ≠ is written !="),
    ("slash-comment", "a. // a comment\n",
     "{path}:1:4: error: syntax error, unexpected /\n  note: the input is clingo syntax; a rule may be preceded by a "
     "weight, @log(p) or a number\n  note: comments start with % (to the end of the line) or %* ... *% (a block), "
     "not //"),
    ("decimal-comma-constant", "#const acc = 0,85.\na.\n",
     '{path}:1:15: error: syntax error, unexpected ","\n  note: the input is clingo syntax; a rule may be preceded by '
     "a weight, @log(p) or a number\n  note: decimals are written with a point: 0.85, not 0,85"),
    ("decimal-comma-weight", "@log(0,85) a.\n",
     "{path}:1:1: error: unexpected ',' in the weight expression\n  note: decimals are written with a point: 0.85, "
     "not 0,85\n  note: a weight is @log(p) with p built from numbers, #const constants, + - * / and parentheses"),
    # clingo read 3000000000 as -1294967296: a reward changed sign without a word
    ("integer-beyond-32-bits", "a.\nutility(3000000000, 1, big) :- a.\nb(x3000000000).\n",
     "{path}:2:9: error: the integer 3000000000 is beyond clingo's integers (at most 2,147,483,647)\n"
     "  note: clingo's integers are 32-bit and it reads larger ones wrapped around, silently\n"
     '  note: a reward may be a string, e.g. utility("3000000000", I+1, id); or measure it in larger units'),
    ("division-by-zero-weight", "#const n = 1.\n@log(1 / (n - 1)) a.\n",
     "{path}:2:1: error: division by zero in the weight expression\n  note: the divisor `(n - 1)` is 0\n"
     "  note: with n = 1: change the constants (#const or -c NAME=VALUE)\n  note: a weight is @log(p) with p built "
     "from numbers, #const constants, + - * / and parentheses"),
]


@pytest.mark.parametrize(("name", "text", "expected"), LPMLN_CASES, ids=[c[0] for c in LPMLN_CASES])
def test_lpmln_message(tmp_path: Path, capsys, name: str, text: str, expected: str) -> None:
    path = tmp_path / "case.lpmln"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(PbcpError) as info:
        load_program([path])
    assert info.value.render() == expected.format(path=path)
    assert main(["compile", str(path), "-o", str(tmp_path / "out.pomdp")]) == 1
    assert capsys.readouterr().err.strip() == expected.format(path=path)


def test_lpmln_atom_without_rule_suggests_a_derived_predicate(tmp_path: Path) -> None:
    path = tmp_path / "tiger.lpmln"
    path.write_text("step(0..m). astep(0..m-1).\n{fl_Tiger(D, 0)} :- D = (left; right).\n"
                    ":- not 1 { fl_Tiger(D, I) : D = (left; right) } 1, step(I).\n"
                    "{fl_Tiger(D, I+1)} :- fl_Tiger(D, I), astep(I).\n{act_Listen(I)} :- astep(I).\n"
                    "utility(-1, I+1, listen) :- act_Listen(I), fl_Tigr(left, I).\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PbcpWarning)
        compile_flat(load_program([path]), 0.9)
    assert {str(w.message) for w in caught} == {
        f"{path}:6:44: atom does not occur in any rule head: fl_Tigr(left,I)\n  note: did you mean fl_Tiger?"}


def test_parameters_of_one_statement_are_resolved_in_any_order(tmp_path: Path) -> None:
    path = tmp_path / "order.pbcp"
    path.write_text(":- constants F :: inertialFluent; A :: exogenousAction; P :: pf.\ncaused F after A & P.\n"
                    ":- parameters a = b / 2, b = c + 1/4, c = 1/4.\ncaused P = {true: a, false: 1 - a}.\n")
    translation = translate_files([path])
    assert "@log(1/4) pf_P(t,X_I)" in translation.text and "@log(3/4) pf_P(f,X_I)" in translation.text


def test_an_elaboration_may_define_a_parameter_from_its_earlier_value(tmp_path: Path) -> None:
    description = tmp_path / "d.pbcp"
    description.write_text(":- constants F :: inertialFluent; A :: exogenousAction; P :: pf.\ncaused F after A & P.\n"
                           ":- parameters a = 0.5.\ncaused P = {true: a, false: 1 - a}.\n")
    elaboration = tmp_path / "e.pbcp"
    elaboration.write_text(":- parameters a = a / 2.\n")
    assert "@log(1/4) pf_P(t,X_I)" in translate_files([description, elaboration]).text


def test_an_object_may_belong_to_several_sorts(tmp_path: Path) -> None:
    # sorts may overlap (as in BC+): Coke is one object, a drink and an item
    path = tmp_path / "overlap.pbcp"
    path.write_text(":- sorts drink; item.\n:- objects Coke, Water :: drink; Coke, Burger :: item.\n"
                    ":- constants Wanted :: inertialFluent(item); Poured :: inertialFluent(drink); "
                    "Serve :: exogenousAction.\n:- variables i :: item; k :: drink.\n"
                    "caused Poured = k after Serve & Wanted = i where i = k.\n")
    model = compile_flat(load_program([path]), 0.9)
    assert model.sizes == (4, 2, 1)
    state = {dict(s)["Poured"] + "/" + dict(s)["Wanted"]: i for i, s in enumerate(model.states)}
    trans = model.trans_a_s_s2.as_dict()
    serve = model.actions.index("Serve")
    assert trans[serve, state["water/coke"], state["coke/coke"]] == 1.0  # the item Coke is the drink Coke
    assert trans[serve, state["water/burger"], state["water/burger"]] == 1.0


def test_a_reward_at_the_end_of_clingos_integers_is_reported(tmp_path: Path) -> None:
    """Arithmetic wraps silently in clingo (2147483647 + 1 = -2147483648); a string does not."""
    path = tmp_path / "wrap.lpmln"
    steps = ("astep(0..m-1). step(0..m). boolean(t;f).\n{act_Go(B, I)} :- boolean(B), astep(I).\n"
             ":- act_Go(t, I), act_Go(f, I).\n:- not act_Go(t, I), not act_Go(f, I), astep(I).\n"
             "{fl_X(B, 0)} :- boolean(B).\n{fl_X(B, I+1)} :- fl_X(B, I), astep(I).\n"
             ":- not 1 { fl_X(B, I) } 1, step(I).\n")
    path.write_text(steps + "utility(2147483647 + 1, I+1, big) :- act_Go(t, I).\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PbcpWarning)
        compile_flat(load_program([path]), 0.9)
    assert [str(w.message) for w in caught] == [
        f"{path}:8:1: the reward -2147483648 of utility(-2147483648,1,big) is near the end of clingo's 32-bit "
        "integers: arithmetic beyond ±2147483647 wraps around silently, so it may not be the number meant; a large "
        'reward can be written as a string, e.g. utility("3000000000", I+1, id)']
    path.write_text(steps + 'utility("3000000000", I+1, big) :- act_Go(t, I).\n')
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PbcpWarning)
        model = compile_flat(load_program([path]), 0.9)
    assert not caught
    assert model.reward_a_s_s2.to_dense().max() == 3e9


def test_a_sum_off_by_rounding_is_warned_with_its_value(tmp_path: Path) -> None:
    """A distribution within 1e-9 of 1 is taken as rounding, and the warning gives the sum
    itself (printed to 12 digits it read `sum to 1, not exactly 1`)."""
    path = tmp_path / "coin.pbcp"
    path.write_text(":- constants F :: inertialFluent; A :: exogenousAction; P :: pf.\ncaused F after A & P.\n"
                    "caused P = {true: 0.9, false: 0.1 + 1/1000000000000}.\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PbcpWarning)
        compile_flat(load_program([path]), 0.9)
    messages = [str(w.message) for w in caught if "sum to" in str(w.message)]
    assert len(messages) == 1 and f"{path}:3:8:" in messages[0]
    assert "sum to 1.000000000001, not exactly 1" in messages[0]
    path.write_text(path.read_text().replace("1/1000000000000", "1/100000000"))
    with pytest.raises(PbcpError, match=r"sum to .* not 1"):  # beyond 1e-9: an error
        compile_flat(load_program([path]), 0.9)
