"""The pBC+ parser and printer: trees, spans, and parse -> print -> parse round trips."""

from __future__ import annotations

from fractions import Fraction

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pbcp_dd.lang.pbcp import format_program, parse_pbcp
from pbcp_dd.lang.pbcp.parser import load_pbcp_file
from pbcp_dd.lang.pbcp.printer import format_number
from pbcp_dd.lang.pbcp.syntax import (
    And,
    Arithmetic,
    Call,
    Choice,
    Comparison,
    Condition,
    ConstantGroup,
    ConstantSignature,
    Declaration,
    Distribution,
    Entry,
    Interval,
    KindWord,
    Law,
    Literal,
    Minus,
    Name,
    Not,
    NotApplicable,
    Number,
    ObjectGroup,
    ObjectItem,
    Or,
    Parameter,
    Program,
    Reference,
    SortName,
    Truth,
    VariableGroup,
)
from tests.conftest import PBCP_FILES, examples


def test_a_law_and_its_spans() -> None:
    program = parse_pbcp(":- sorts door.\n"
                         "observed Heard = d if TigerPosition = d after Listen & Pf_Listen.\n", "t.pbcp")
    law = program.statements[1]
    assert isinstance(law, Law) and law.kind == "observed"
    assert law.head == (Literal(Name("Heard"), Name("d")),)
    assert law.if_ == Literal(Name("TigerPosition"), Name("d"))
    assert law.after == And((Literal(Name("Listen")), Literal(Name("Pf_Listen"))))
    assert (law.span.path, law.span.line, law.span.column) == ("t.pbcp", 2, 1)
    assert (law.span.end_line, law.span.end_column) == (2, 66)
    assert law.after is not None and law.after.span.column == 47


def test_shorthands_and_precedence() -> None:
    (law,) = parse_pbcp("caused C if ~A | B & not D = true.").statements
    assert isinstance(law, Law)
    assert law.if_ == Or((Literal(Name("A"), tilde=True),
                          And((Literal(Name("B")), Not(Literal(Name("D"), Truth(True)))))))


def test_distribution_with_fractions_and_conditions() -> None:
    (law,) = parse_pbcp("caused P(i) = {i: 6/10, j: 4/30 where j != i & j != k} if Noise unless ab.").statements
    assert isinstance(law, Law)
    (head,) = law.head
    assert isinstance(head, Distribution)
    assert head.entries[0].probability == Arithmetic("/", Number(Fraction(6)), Number(Fraction(10)))
    assert len(head.entries[1].where) == 2
    assert law.unless == (Name("ab"),)


def test_numbers_are_exact() -> None:
    (law,) = parse_pbcp("caused P = {true: 0.85, false: 0.15}.").statements
    assert isinstance(law, Law) and isinstance(law.head[0], Distribution)
    assert law.head[0].entries[0].probability == Number(Fraction(17, 20))


def test_exactly_one_action_and_its_span() -> None:
    program = parse_pbcp("noconcurrency.\n  exactly  one\n  action .\nat least one action. % a comment\n", "t.pbcp")
    assert program.statements == (Law("noconcurrency"), Law("exactly_one_action"), Law("at_least_one_action"))
    span = program.statements[1].span
    assert (span.path, span.line, span.column, span.end_line, span.end_column) == ("t.pbcp", 2, 3, 3, 11)
    assert format_program(program) == "noconcurrency.\nexactly one action.\nat least one action.\n"


def test_the_words_of_exactly_one_action_remain_names() -> None:
    """`exactly`, `one`, `action`, `at` and `least` are keywords only where the law is
    written: `action` is still a kind of constant, and the words may name sorts, variables,
    constants and objects."""
    (sorts, constants, variables, law) = parse_pbcp(
        ":- sorts one; at.\n:- constants action, Exactly(one) :: action.\n"
        ":- variables least, exactly :: one.\nexactly one action.\n").statements
    assert sorts == Declaration("sorts", (SortName("one"), SortName("at")))
    assert constants == Declaration("constants", (ConstantGroup(
        (ConstantSignature("action"), ConstantSignature("Exactly", ("one",))), KindWord("action")),))
    assert variables == Declaration("variables", (VariableGroup(("least", "exactly"), "one"),))
    assert law == Law("exactly_one_action")
    (caused,) = parse_pbcp("caused action if one & exactly after at(least).").statements
    assert caused == Law("caused", (Literal(Name("action")),), And((Literal(Name("one")), Literal(Name("exactly")))),
                         Literal(Name("at", (Name("least"),))))


@pytest.mark.parametrize("value", [Fraction(0), Fraction(17, 20), Fraction(-5, 4), Fraction(1, 1024), Fraction(12345)])
def test_format_number_is_exact(value: Fraction) -> None:
    assert Fraction(format_number(value)) == value


@pytest.mark.parametrize("path", PBCP_FILES, ids=lambda p: p.name)
def test_bundled_descriptions_round_trip(path) -> None:
    program = load_pbcp_file(path)
    printed = format_program(program)
    again = parse_pbcp(printed, "printed.pbcp")
    assert again.statements == program.statements
    assert format_program(again) == printed


# --- generated trees ------------------------------------------------------------------------

NAMES = st.sampled_from(["a", "b1", "Pos", "Pf_L", "x'", "Coffee", "item", "ab"])
SORT_NAMES = st.sampled_from(["door", "item", "boolean"])
NUMBERS = st.builds(Fraction, st.integers(0, 10_000), st.sampled_from([1, 2, 4, 5, 10, 100]))
COMPARE = st.sampled_from(["!=", "<", "<=", ">", ">=", "=="])

terms = st.recursive(
    st.one_of(st.builds(Name, NAMES), st.builds(Number, NUMBERS),
              st.builds(Number, NUMBERS.map(lambda f: -f - 1)), st.just(NotApplicable())),
    lambda inner: st.builds(Name, NAMES, st.lists(inner, min_size=1, max_size=3).map(tuple)),
    max_leaves=6,
)
expressions = st.recursive(
    st.one_of(st.builds(Number, NUMBERS), st.builds(Reference, NAMES),
              st.builds(Call, st.just("size"), st.tuples(st.builds(Reference, SORT_NAMES)))),
    lambda inner: st.one_of(
        st.builds(Arithmetic, st.sampled_from(["+", "-", "*", "/", "**"]), inner, inner),
        st.builds(Minus, inner),
        st.builds(Call, st.sampled_from(["sqrt", "round", "rock_x"]), st.lists(inner, min_size=1, max_size=2).map(tuple)),
    ),
    max_leaves=6,
)
conditions = st.builds(Condition, st.sampled_from(["!=", "<", "<=", ">", ">=", "==", "="]), expressions, expressions)
constant_terms = st.builds(Name, NAMES, st.lists(terms, max_size=2).map(tuple))
literals = st.one_of(
    st.builds(Literal, constant_terms),
    st.builds(Literal, constant_terms, st.none(), st.just(True)),
    st.builds(Literal, constant_terms, st.one_of(terms, st.builds(Truth, st.booleans()))),
)
formulas = st.recursive(
    st.one_of(literals, st.builds(Truth, st.booleans()), st.builds(Comparison, COMPARE, terms, terms)),
    lambda inner: st.one_of(
        st.builds(Not, inner),
        st.builds(And, st.lists(inner, min_size=2, max_size=3).map(tuple)),
        st.builds(Or, st.lists(inner, min_size=2, max_size=3).map(tuple)),
    ),
    max_leaves=8,
)
wheres = st.lists(conditions, max_size=2).map(tuple)
optional_formula = st.one_of(st.none(), formulas)
entries = st.builds(Entry, terms, expressions, wheres)
head_items = st.one_of(
    literals,
    st.builds(Choice, literals),
    st.builds(Truth, st.booleans()),
    st.builds(Distribution, constant_terms, st.lists(entries, min_size=1, max_size=3).map(tuple)),
)
unless = st.lists(constant_terms, max_size=2).map(tuple)

laws = st.one_of(
    st.builds(lambda h, i, a, u, w: Law("caused", tuple(h), i, a, u, w),
              st.lists(head_items, min_size=1, max_size=2), optional_formula, optional_formula, unless, wheres),
    st.builds(lambda c, w: Law("inertial", constants=tuple(c), where=w), st.lists(constant_terms, min_size=1, max_size=2), wheres),
    st.builds(lambda c, w: Law("exogenous", constants=tuple(c), where=w), st.lists(constant_terms, min_size=1, max_size=2), wheres),
    st.builds(lambda h, i, a, u, w: Law("default", (h,), i, a, u, w), literals, optional_formula, optional_formula, unless, wheres),
    st.builds(lambda f, i, u, w: Law("nonexecutable", if_=i, unless=u, where=w, formula=f), formulas, optional_formula, unless, wheres),
    st.builds(lambda h, i, w: Law("initially", (h,), i, where=w), literals, optional_formula, wheres),
    st.builds(lambda h, i, a, w: Law("observed", (h,), i, a, where=w), literals, optional_formula, optional_formula, wheres),
    st.builds(lambda v, i, a, w: Law("reward", if_=i, after=a, where=w, value=v), expressions, optional_formula, optional_formula, wheres),
    st.just(Law("noconcurrency")),
    st.just(Law("exactly_one_action")),
    st.just(Law("at_least_one_action")),
)
object_items = st.builds(ObjectItem, st.one_of(terms, st.builds(Interval, expressions, expressions)),
                         st.one_of(st.none(), conditions))
declarations = st.one_of(
    st.builds(lambda names: Declaration("sorts", tuple(SortName(n) for n in names)), st.lists(SORT_NAMES, min_size=1, max_size=3)),
    st.builds(lambda groups: Declaration("objects", tuple(groups)),
              st.lists(st.builds(ObjectGroup, st.lists(object_items, min_size=1, max_size=3).map(tuple), SORT_NAMES),
                       min_size=1, max_size=2)),
    st.builds(lambda groups: Declaration("constants", tuple(groups)),
              st.lists(st.builds(ConstantGroup,
                                 st.lists(st.builds(ConstantSignature, NAMES, st.lists(SORT_NAMES, max_size=2).map(tuple)),
                                          min_size=1, max_size=2).map(tuple),
                                 st.builds(KindWord, st.sampled_from(["inertialFluent", "pf", "rigid"]), st.one_of(st.none(), SORT_NAMES))),
                       min_size=1, max_size=2)),
    st.builds(lambda groups: Declaration("variables", tuple(groups)),
              st.lists(st.builds(VariableGroup, st.lists(NAMES, min_size=1, max_size=2).map(tuple), SORT_NAMES), min_size=1, max_size=2)),
    st.builds(lambda ps: Declaration("parameters", tuple(ps)), st.lists(st.builds(
        Parameter, NAMES, expressions, indices=st.lists(expressions, max_size=2).map(tuple)), min_size=1, max_size=2)),
    st.builds(lambda ts: Declaration("remove", tuple(ts)), st.lists(terms, min_size=1, max_size=2)),
)
programs = st.lists(st.one_of(declarations, laws), max_size=6).map(lambda statements: Program(tuple(statements)))


@settings(max_examples=examples(400), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(programs)
def test_print_then_parse_gives_the_same_tree(program: Program) -> None:
    text = format_program(program)
    assert parse_pbcp(text).statements == program.statements, text


@settings(max_examples=examples(100), deadline=None)
@given(programs)
def test_printing_is_stable(program: Program) -> None:
    text = format_program(program)
    assert format_program(parse_pbcp(text)) == text
