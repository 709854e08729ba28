"""The LPMLN front end: weights, the soft-rule translation, and its error messages."""

from __future__ import annotations

import math
from fractions import Fraction

import pytest

from pbcp_dd.errors import InputError, UnsupportedError, UsageError
from pbcp_dd.lang.constants import clingo_constant_arguments, parse_constant_assignment
from pbcp_dd.lang.lpmln import load_lpmln, parse_lpmln


def rules(text: str, **constants: str) -> list[str]:
    program = parse_lpmln(text, "test.lpmln", constants)
    return [str(s) for s in program.statements if not str(s).startswith("#program")]


def test_log_weight_becomes_unsat_atom() -> None:
    program = parse_lpmln("@log(0.85) pf_Listen(t, I) :- astep(I).", "t.lpmln")
    assert [str(s) for s in program.statements[1:]] == [
        "pf_Listen(t,I) :- astep(I); not __pbcp_unsat(0,(I,)).",
        "__pbcp_unsat(0,(I,)) :- astep(I); not pf_Listen(t,I).",
    ]
    (soft,) = program.soft_rules
    assert soft.probability == Fraction(17, 20)
    assert soft.weight == pytest.approx(math.log(0.85))
    assert (soft.location.path, soft.location.line, soft.location.column) == ("t.lpmln", 1, 1)


def test_real_weights_and_soft_constraints() -> None:
    program = parse_lpmln("2.5 a :- b.\n-1 :- c, d.\n1e-3 e.\n", "t.lpmln")
    assert [r.weight for r in program.soft_rules] == [2.5, -1.0, 0.001]
    assert [r.probability for r in program.soft_rules] == [None, None, None]
    assert "__pbcp_unsat(1,()) :- c; d." in [str(s) for s in program.statements]


def test_integer_before_brace_is_a_choice_bound() -> None:
    assert rules("1 { a; b } 2.") == ["1 <= { a; b } <= 2."]
    assert parse_lpmln("1 { a; b } 2.").soft_rules == ()
    # a decimal number before a choice is a weight
    assert len(parse_lpmln("1.0 { a; b }.").soft_rules) == 1


def test_weight_expressions_use_constants() -> None:
    program = parse_lpmln('#const acc = "0.7". #const n = 4.\n@log((1 - acc)/(n - 1)) p(X) :- q(X).', "t.lpmln")
    assert program.soft_rules[0].probability == Fraction(1, 10)
    program = parse_lpmln("@log(acc) p.", "t.lpmln", {"acc": "0.25"})
    assert program.soft_rules[0].probability == Fraction(1, 4)


def test_command_line_constant_overrides_file() -> None:
    program = parse_lpmln('#const acc = "0.7".\n@log(acc) p.', "t.lpmln", {"acc": "1/3"})
    assert program.soft_rules[0].probability == Fraction(1, 3)


def test_each_ground_instance_is_a_soft_rule() -> None:
    # pools give separate rules, intervals and `_` become variables of the unsat atom
    program = parse_lpmln("@log(0.5) p(a;b).\n@log(0.5) q(1..3).\n@log(0.5) r(X) :- s(X, _).", "t.lpmln")
    assert len(program.soft_rules) == 4
    text = [str(s) for s in program.statements]
    assert "q(_PbcpInterval1) :- _PbcpInterval1 = (1..3); not __pbcp_unsat(2,(_PbcpInterval1,))." in text
    assert any("__pbcp_unsat(3,(X,_PbcpAnon1))" in line for line in text)


def test_disjunction_and_choice_heads() -> None:
    text = rules("2 a ; b :- c.\n3.0 {a; b} 1 :- c.")
    assert "__pbcp_unsat(0,()) :- c; not a; not b." in text
    assert "__pbcp_unsat(1,()) :- c; not 1 >= { a; b }." in text


def test_comments_strings_and_ranges_do_not_confuse_statement_boundaries() -> None:
    program = parse_lpmln('% @log(0.5) x.\n%* 2 y. *% p("a. @log(0.3) b").\n@log(0.5) q(1..2).', "t.lpmln")
    assert len(program.soft_rules) == 1
    assert program.soft_rules[0].location.line == 3


def test_columns_are_kept() -> None:
    with pytest.raises(InputError) as info:
        parse_lpmln("@log(0.5) a :- b c.\n", "t.lpmln")
    assert info.value.location.line == 1 and info.value.location.column == 18


ERRORS = [
    ("@log(0.5) #show a/1.", "t.lpmln:1:1: error: a weight can only precede a rule"),
    ("@log(0.5).", "t.lpmln:1:1: error: a weight must be followed by a rule"),
    ("@log 0.5 a.", "t.lpmln:1:6: error: expected `(` after @log"),
    ("@log(0.5 a.", "t.lpmln:1:1: error: unbalanced parentheses in @log(...)"),
    ("@log(0) a.", "t.lpmln:1:1: error: @log needs a positive argument, got 0 = 0"),
    ("@log(-1/2) a.", "t.lpmln:1:1: error: @log needs a positive argument, got -1/2 = -1/2"),
    ("@log() a.", "t.lpmln:1:1: error: empty @log()"),
    ("@log(p) a.", "t.lpmln:1:1: error: unknown constant 'p' in a weight"),
    ("@log(X) a(X) :- b(X).", "t.lpmln:1:1: error: unknown constant 'X' in a weight"),
    ("@log(1/0) a.", "t.lpmln:1:1: error: division by zero in the weight expression"),
    ("@log(0.5 +) a.", "t.lpmln:1:1: error: unexpected end of the weight expression"),
    ("@log(0.5 0.2) a.", "t.lpmln:1:1: error: unexpected '0.2' in the weight expression"),
    ("a :- b,, c.", 't.lpmln:1:8: error: syntax error, unexpected ","'),
    (":~ a. [1@1]", "t.lpmln:1:1: error: weak constraints and #minimize are not LPMLN rules"),
    ("#program step(t).", "t.lpmln:1:1: error: unknown program part `#program step(...).`"),
    ("#program other.", "t.lpmln:1:1: error: unknown program part `#program other.`"),
    ("%* never closed", "t.lpmln:1:1: error: unterminated block comment %* ... *%"),
    ('#include <incmode>.', "t.lpmln:1:1: error: only `#include \"file\".` is supported"),
    ('2.0 #sum{ 1: a } :- b.', "t.lpmln:1:5: error: a weighted rule with a #sum/#count head is not supported"),
    ("@log(1e-400) a.", "t.lpmln:1:1: error: the weight @log(1e-400) is out of range"),
    ("@log(1e400) a.", "t.lpmln:1:1: error: the weight @log(1e400) is out of range"),
    ("1e400 a.", "t.lpmln:1:1: error: the weight 1e400 is out of range"),
    ("800 a.", "t.lpmln:1:1: error: the weight 800 is out of range"),
    ("a.\n#const m = 3.", "t.lpmln:2:1: error: the constant m is the maximum time step and is set by pbcp-dd itself"),
]


@pytest.mark.parametrize(("text", "message"), ERRORS)
def test_error_messages(text: str, message: str) -> None:
    with pytest.raises((InputError, UnsupportedError)) as info:
        parse_lpmln(text, "t.lpmln")
    assert info.value.render().splitlines()[0] == message
    assert info.value.notes, "every error says what to do"


def test_missing_file(tmp_path) -> None:
    with pytest.raises(InputError, match=r"cannot open .*nothing\.lpmln.*: no such file"):
        load_lpmln([tmp_path / "nothing.lpmln"])


def test_include_relative_to_including_file(tmp_file) -> None:
    tmp_file("@log(0.5) b.\n", "part.lpmln")
    main = tmp_file('#include "part.lpmln".\na :- b.\n', "main.lpmln")
    program = load_lpmln([main])
    assert len(program.soft_rules) == 1
    assert program.soft_rules[0].location.path.endswith("part.lpmln")


def test_include_of_missing_file_names_the_include(tmp_file) -> None:
    main = tmp_file('a.\n#include "gone.lpmln".\n', "main.lpmln")
    with pytest.raises(InputError) as info:
        load_lpmln([main])
    assert info.value.location.line == 2


def test_constant_assignments() -> None:
    assert parse_constant_assignment("n_items=3") == ("n_items", "3")
    with pytest.raises(UsageError, match="cannot read constant definition"):
        parse_constant_assignment("3=n")
    with pytest.raises(UsageError, match="maximum time step"):
        parse_constant_assignment("m=2")
    assert clingo_constant_arguments({"acc": "0.7", "n": "3", "who": "alice"}) == [
        "-c", 'acc="0.7"', "-c", "n=3", "-c", "who=alice"]


def test_head_locations_for_messages() -> None:
    program = parse_lpmln("x.\nfl_A(v, 0) :- x.", "t.lpmln")
    location = program.location_of("fl_A", 2)
    assert location is not None and location.line == 2


def test_files_that_are_not_utf8_get_a_location(tmp_path) -> None:
    path = tmp_path / "latin1.lpmln"
    path.write_bytes(b"a.\nb :- caf\xe9.\n")
    with pytest.raises(InputError) as info:
        load_lpmln([path])
    assert info.value.render().splitlines()[0] == f"{path}:2:9: error: cannot read '{path}': byte 0xe9 is not UTF-8"


def test_unsafe_variables_read_cleanly() -> None:
    from pbcp_dd.errors import GroundingError
    from pbcp_dd.ground.grounder import ground

    with pytest.raises(GroundingError) as info:
        ground(parse_lpmln("p(X,Y) :- q(X).\nq(1).\n", "t.lpmln"), 0)
    assert info.value.render().splitlines()[:2] == [
        "t.lpmln:1:1: error: unsafe variables in: p(X,Y):-q(X).", "  note: t.lpmln:1:5: 'Y' is unsafe"]


def test_an_unsafe_soft_rule_is_shown_as_written() -> None:
    """Not with the `not __pbcp_unsat(...)` literal its translation adds."""
    from pbcp_dd.errors import GroundingError
    from pbcp_dd.ground.grounder import ground

    with pytest.raises(GroundingError) as info:
        ground(parse_lpmln("q(1).\n@log(0.5) p(X) :- q(Y).\n@log(0.5) r(Z).\n", "t.lpmln"), 0)
    first = info.value.render().splitlines()[0]
    assert first in ("t.lpmln:2:11: error: unsafe variables in: p(X):-q(Y).", "t.lpmln:3:11: error: unsafe variables in: r(Z)."), first


def test_two_weights_on_one_rule() -> None:
    with pytest.raises(InputError) as info:
        parse_lpmln("q.\n@log(0.5) @log(0.5) p :- q.\n", "t.lpmln")
    assert info.value.render().splitlines()[1] == \
        "  note: a rule takes one weight: multiply them into one (@log(0.5) @log(0.5) is @log(0.25))"
