"""Arithmetic of pBC+ expressions: powers, functions, tables of numbers, and where
conditions and probabilities that use them with variables (what RockSample needs)."""

from __future__ import annotations

import gc
from fractions import Fraction
from pathlib import Path

import pytest

from pbcp_dd.compile import compile_flat
from pbcp_dd.errors import PbcpError
from pbcp_dd.frontend import load_program
from pbcp_dd.lang.pbcp.parser import parse_pbcp
from pbcp_dd.lang.pbcp.signature import collect_symbols


def _parameters(text: str) -> dict[str, Fraction]:
    return collect_symbols([parse_pbcp(text, "p.pbcp")], {}).parameters


@pytest.mark.parametrize(("expression", "value"), [
    ("2 ** 10", Fraction(1024)),
    ("-2 ** 2", Fraction(-4)),              # ** binds tighter than unary minus, as in Python
    ("2 ** 3 ** 2", Fraction(512)),         # and to the right
    ("2 ** -2", Fraction(1, 4)),
    ("(2/3) ** 2", Fraction(4, 9)),
    ("pow(3, 3)", Fraction(27)),
    ("sqrt(9/4)", Fraction(3, 2)),          # exact where the root is rational
    ("abs(3 - 5)", Fraction(2)),
    ("min(4, 1/2, 3)", Fraction(1, 2)),
    ("max(4, 1/2, 3)", Fraction(4)),
    ("round(sqrt(2), 6)", Fraction(1414214, 1000000)),
    ("round((1 + 2 ** (-sqrt(4) / 20)) / 2, 6)", Fraction(966516, 1000000)),  # RockSample's check at d = 2
    ("round(2/3, 0)", Fraction(1)),
    ("round(5/2, 0)", Fraction(2)),         # half to even, as Python's round
])
def test_values(expression: str, value: Fraction) -> None:
    assert _parameters(f":- parameters p = {expression}.")["p"] == value


def test_tables_of_numbers() -> None:
    symbols = collect_symbols([parse_pbcp(":- parameters n = 2, x(0) = n + 1, x(1) = 5; y(0, 1) = x(0) * 2.", "p.pbcp")], {})
    assert symbols.tables == {"x": {(Fraction(0),): Fraction(3), (Fraction(1),): Fraction(5)},
                              "y": {(Fraction(0), Fraction(1)): Fraction(6)}}


def test_a_later_file_changes_a_table_entry(tmp_path: Path) -> None:
    first, second = tmp_path / "a.pbcp", tmp_path / "b.pbcp"
    first.write_text(":- parameters x(0) = 1, x(1) = 2.\n", encoding="utf-8")
    second.write_text(":- parameters x(1) = 7.\n", encoding="utf-8")
    from pbcp_dd.lang.pbcp.parser import load_pbcp_file
    symbols = collect_symbols([load_pbcp_file(first), load_pbcp_file(second)], {})
    assert symbols.tables["x"] == {(Fraction(0),): Fraction(1), (Fraction(1),): Fraction(7)}


@pytest.mark.parametrize(("text", "message"), [
    (":- parameters p = sqrt(2).",
     "p.pbcp:1:19: error: this expression is not exact (it is 1.4142135623730951: sqrt or a fractional power)\n"
     "  note: round it to a decimal, e.g. round(EXPRESSION, 6): probabilities, object intervals and the values clingo sees are exact numbers"),
    (":- parameters p = sqrt(-1).", "p.pbcp:1:19: error: the square root of a negative number (-1.0)"),
    (":- parameters p = 0 ** -1.", "p.pbcp:1:19: error: 0 to a negative power (a division by zero)"),
    (":- parameters p = (-8) ** (1/3).",
     "p.pbcp:1:19: error: a negative number (-8.0) to the fractional power 0.3333333333333333\n"
     "  note: fractional powers are defined for non-negative bases only"),
    (":- parameters p = 2 ** 20000.",
     "p.pbcp:1:19: error: the exponent 20000 is larger than 10,000\n"
     "  note: exact powers are computed digit by digit; use a smaller exponent"),
    (":- parameters p = round(1/3, 1/2).",
     "p.pbcp:1:30: error: round(x, d) rounds to d decimals, a whole number from 0 to 30, not 1/2"),
    (":- parameters p = round(1/3).", "p.pbcp:1:19: error: round takes 2 arguments, not 1"),
    (":- parameters p = sqroot(4).",
     "p.pbcp:1:19: error: unknown function sqroot\n  note: did you mean sqrt?\n"
     "  note: expressions may use abs(...), max(...), min(...), pow(...), round(...), size(...), sqrt(...), x ** y"),
    (":- parameters x(0) = 1. :- parameters p = x(2).",
     "p.pbcp:1:43: error: x(2) is not defined\n  note: the table x has 1 entries: x(0)\n"
     "  note: define it with `:- parameters x(...) = VALUE.`"),
    (":- parameters x(0) = 1. :- parameters p = x.",
     "p.pbcp:1:43: error: x is a table of numbers, not a number\n  note: write one of its entries, e.g. x(0)"),
    (":- parameters x(0) = 1, x(0) = 2.",
     "p.pbcp:1:25: error: x(0) is defined twice\n"
     "  note: first defined at p.pbcp:1:15; a later file (an elaboration) may change it"),
    (":- parameters x(0) = 1, x(0, 1) = 2.",
     "p.pbcp:1:25: error: the table x has entries with 1 and with 2 indices\n"
     "  note: give every entry of a table the same number of indices"),
    (":- parameters x = 1. :- parameters x(0) = 2.",
     "p.pbcp:1:36: error: x is a parameter and cannot also be a table\n  note: give the table another name"),
    (":- parameters sqrt(0) = 2.",
     "p.pbcp:1:15: error: sqrt is a function of arithmetic expressions and cannot be a table"),
])
def test_errors(text: str, message: str) -> None:
    with pytest.raises(PbcpError) as caught:
        _parameters(text)
    assert caught.value.render() == message


GRID = """\
:- parameters n = 3, goal(0) = 2, goal(1) = 1.
:- sorts cell; coord.
:- objects 0..(n - 1) :: coord; c(0..(n - 1)) :: cell.
:- constants Pos :: inertialFluent(cell); Go :: exogenousAction; Slip(coord) :: pf; Seen :: observation.
:- variables x, x1, i :: coord.
noconcurrency.
% the slip probability depends on the distance to the goal (a variable in a probability)
caused Slip(x) = {true: round(1 - 2 ** (-abs(x - goal(0)) - 1), 6), false: 1 - round(1 - 2 ** (-abs(x - goal(0)) - 1), 6)}.
caused Pos = c(x1) after Pos = c(x) & Go & ~Slip(x) where x1 == min(x + 1, n - 1).
% a where condition with a table: the translator evaluates it where the conditions before it hold
observed Seen if Pos = c(x) after Go where i < 1, x == goal(i).
"""


def test_variables_in_probabilities_and_tabulated_conditions(tmp_path: Path) -> None:
    path = tmp_path / "grid.pbcp"
    path.write_text(GRID, encoding="utf-8")
    program = load_program([path])
    flat = compile_flat(program, 0.9, "symbolic")
    states = [dict(s)["Pos"] for s in flat.states]
    go = flat.actions.index("Go")
    trans = flat.trans_a_s_s2.to_dense()[go]
    c0, c1, c2 = (states.index(f"c({i})") for i in range(3))
    # from c(0) the goal is 2 away: slip with 1 - 2^-3, move with 2^-3
    assert trans[c0, c1] == pytest.approx(0.125, abs=1e-12) and trans[c0, c0] == pytest.approx(0.875, abs=1e-12)
    assert trans[c1, c2] == pytest.approx(0.25, abs=1e-12)
    assert trans[c2, c2] == pytest.approx(1.0, abs=1e-12)
    seen = [dict(o)["Seen"] for o in flat.observations].index("t")
    obs = flat.obs_a_s2_o.to_dense()[go]
    assert obs[c2, seen] == 1.0 and obs[c1, seen] == 0.0
    enumerated = compile_flat(program, 0.9, "enumerate")
    assert enumerated.trans_a_s_s2.max_abs_difference(flat.trans_a_s_s2) <= 1e-12
    assert enumerated.obs_a_s2_o.max_abs_difference(flat.obs_a_s2_o) <= 1e-12
    # free the compiler's BDD managers here: collected later, in the middle of a test that
    # reads stderr, CUDD's "Still N nodes referenced upon shutdown" would land in its output
    gc.collect()


def test_an_inexact_probability_is_an_error_located_at_it(tmp_path: Path) -> None:
    path = tmp_path / "p.pbcp"
    path.write_text(":- constants F :: inertialFluent; A :: exogenousAction; P :: pf; O :: observation.\n"
                    "caused P = {true: sqrt(1/2), false: 1 - sqrt(1/2)}.\nobserved O if F after A & P.\n", encoding="utf-8")
    with pytest.raises(PbcpError) as caught:
        load_program([path])
    assert caught.value.render().startswith(f"{path}:2:19: error: this expression is not exact (it is 0.7071067811865476")
