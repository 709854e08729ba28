"""The logarithmic encoding of value blocks: read off the program's own constraints, never
assumed, and the same answer sets, counts and models as the one-hot atoms."""

from __future__ import annotations

import gc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pbcp_dd.compile.factor import factored_model
from pbcp_dd.compile.symbolic import SymbolicCompilation
from pbcp_dd.diagrams.answer_sets import build_answer_sets
from pbcp_dd.diagrams.encoding import ValueCode, exactly_one_blocks
from pbcp_dd.diagrams.order import BlockKind, choose_order
from pbcp_dd.errors import PbcpError
from pbcp_dd.frontend import load_program
from pbcp_dd.ground.grounder import Grounding
from pbcp_dd.ground.signature import classify
from pbcp_dd.lang.lpmln import parse_lpmln
from pbcp_dd.model.factored import FactoredPomdp
from tests.conformance import PROBABILITY_TOLERANCE
from tests.conftest import examples
from tests.diagrams.test_answer_sets import answer_sets_both_ways

ENCODINGS = Path(__file__).resolve().parents[2] / "encodings"


def assert_identical(a: FactoredPomdp, b: FactoredPomdp) -> None:
    """The same variables and tables, the same numbers up to rounding (the BDDs differ, so
    the weighted sums add the same terms in another order)."""
    assert (a.actions, a.state_variables, a.observation_variables) == (b.actions, b.state_variables, b.observation_variables)
    for mine, theirs in ((a.initial, b.initial), (a.transitions, b.transitions), (a.observations, b.observations),
                         (a.rewards, b.rewards)):
        assert [(t.parents, t.child) for t in mine] == [(t.parents, t.child) for t in theirs]
        for x, y in zip(mine, theirs, strict=True):
            np.testing.assert_allclose(x.values, y.values, rtol=0, atol=PROBABILITY_TOLERANCE)

VALUES = "v(a; b; c; d; e)."
PAIRWISE = ":- fl_X(V1, I), fl_X(V2, I), V1 != V2, step(I)."
EXISTENCE = ":- not fl_X(V, I) : v(V); step(I)."
CHOICE = "step(0). {fl_X(V, 0)} :- v(V)."


def encoded_blocks(text: str) -> list[ValueCode]:
    program = parse_lpmln(text, "t.lp")
    ground = Grounding(program, 0).program
    signature = classify(ground, program)
    bdd = build_answer_sets(ground, choose_order(ground, signature, ground.atoms()))
    blocks = [b.atoms for b in bdd.order.blocks if b.kind is BlockKind.CONSTANT]
    return exactly_one_blocks(ground, blocks, bdd.fixed)


@pytest.mark.parametrize("uniqueness", [
    PAIRWISE,
    ":- 2 { fl_X(V, I) : v(V) }, step(I).",
    ":- #count { V : fl_X(V, I) } >= 2, step(I).",
])
@pytest.mark.parametrize("existence", [
    EXISTENCE,
    ":- not 1 { fl_X(V, I) : v(V) }, step(I).",
    ":- #count { V : fl_X(V, I) } = 0, step(I).",
    # a literal beside a conditional literal: clingo grounds the condition into an auxiliary atom
    ":- not fl_X(a, I), not fl_X(V, I) : v(V), V != a; step(I).",
])
def test_exactly_one_is_read_off_the_constraints_clingo_grounds(uniqueness: str, existence: str) -> None:
    text = "\n".join([VALUES, CHOICE, uniqueness, existence])
    blocks = encoded_blocks(text)
    assert [len(b.atoms) for b in blocks] == [5] and blocks[0].width == 3
    from_bdd, from_clingo = answer_sets_both_ways(text)
    assert from_bdd == from_clingo and len(from_bdd) == 5


@pytest.mark.parametrize("text", [
    "\n".join([VALUES, CHOICE, PAIRWISE]),                        # no value is allowed
    "\n".join([VALUES, CHOICE, EXISTENCE]),                       # two values at once are allowed
    "\n".join([VALUES, CHOICE, EXISTENCE, ":- fl_X(a, I), fl_X(b, I), step(I)."]),  # one pair only
    "\n".join([VALUES, CHOICE, EXISTENCE, ":- 3 { fl_X(V, I) : v(V) }, step(I)."]),  # at most two
    "\n".join([VALUES, CHOICE, PAIRWISE, ":- not fl_X(a, I), not fl_X(b, I), not q, step(I). {q}."]),
])
def test_blocks_the_program_does_not_make_exactly_one_stay_one_hot(text: str) -> None:
    assert encoded_blocks(text) == []
    from_bdd, from_clingo = answer_sets_both_ways(text)
    assert from_bdd == from_clingo


def test_encoded_atoms_in_loops_and_aggregates_keep_clingo_s_answer_sets() -> None:
    text = "\n".join([VALUES, CHOICE, PAIRWISE, EXISTENCE,
                      "p :- q. q :- p. p :- fl_X(c, 0). r :- 2 { fl_X(a, 0); p; q }. :- r, fl_X(e, 0)."])
    assert encoded_blocks(text)
    from_bdd, from_clingo = answer_sets_both_ways(text)
    assert from_bdd == from_clingo and len(from_bdd) == 5


@st.composite
def value_programs(draw: st.DrawFn) -> str:
    """A constant with 3-6 values, its uniqueness and existence constraints each present or
    not, and random rules over its atoms and a few Boolean atoms."""
    values = [f"v{k}" for k in range(draw(st.integers(3, 6)))]
    lines = [f"v({'; '.join(values)}).", "step(0).", "{fl_X(V, 0)} :- v(V).", "{p; q}."]
    if draw(st.booleans()):
        lines.append(PAIRWISE if draw(st.booleans()) else ":- 2 { fl_X(V, I) : v(V) }, step(I).")
    if draw(st.booleans()):
        lines.append(EXISTENCE)
    atoms = [f"fl_X({v}, 0)" for v in values] + ["p", "q", "r"]
    for _ in range(draw(st.integers(0, 5))):
        body = draw(st.lists(st.sampled_from(atoms), min_size=1, max_size=3, unique=True))
        literals = ", ".join(a if draw(st.booleans()) else f"not {a}" for a in body)
        head = draw(st.sampled_from(["", "r", "p", f"fl_X({draw(st.sampled_from(values))}, 0)"]))
        lines.append(f"{head} :- {literals}.")
    return "\n".join(lines)


@settings(max_examples=examples(150), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(value_programs())
def test_random_value_programs_have_clingo_s_answer_sets_either_way(text: str) -> None:
    encoded, clingo = answer_sets_both_ways(text)
    one_hot, _ = answer_sets_both_ways(text, encode=False)
    assert encoded == clingo == one_hot, text


def test_a_move_over_many_cells_is_a_bdd_linear_in_the_cells() -> None:
    """One-hot, the corridor's D1 had n² nodes (104,651 at 320 cells); encoded, each cell
    costs a few nodes per bit."""
    sizes = {}
    for n in (64, 256):
        compilation = SymbolicCompilation(load_program([ENCODINGS / "corridor" / "corridor.pbcp"], {"n": str(n)}))
        sizes[n] = compilation.d1.answer_sets.node_count
        assert compilation.d1.answer_sets.variable_count < 40
    assert sizes[256] < 12 * 256 and sizes[256] < 6 * sizes[64]


@pytest.mark.parametrize(("files", "constants"), [
    (["dialog/dialog.pbcp"], {"n_items": "3", "n_persons": "3", "n_rooms": "2"}),
    (["dialog/dialog.lpmln"], {"n_items": "3", "n_persons": "2", "n_rooms": "3"}),
    (["dialog/dialog.pbcp", "dialog/noise.pbcp"], {}),
    (["tiger/tiger.pbcp"], {}),
    (["two_tigers/two_tigers.lpmln"], {}),
    (["rocksample/rocksample.pbcp", "rocksample/map_3_2.pbcp"], {}),
])
def test_the_bundled_encodings_compile_to_the_same_model_either_way(files: list[str],
                                                                  constants: dict[str, str]) -> None:
    program = load_program([ENCODINGS / f for f in files], constants)
    encoded = SymbolicCompilation(program)
    one_hot = SymbolicCompilation(program, encode_values=False)
    for mine, theirs in ((encoded.d0, one_hot.d0), (encoded.d1, one_hot.d1)):
        assert mine.answer_sets.count() == theirs.answer_sets.count()
    assert_identical(factored_model(encoded, 0.95), factored_model(one_hot, 0.95))


def test_a_constant_without_a_value_keeps_its_error() -> None:
    text = "\n".join([
        "astep(0..m-1). step(0..m). v(a; b; c).",
        "{fl_X(V, 0)} :- v(V).", PAIRWISE, ":- not fl_X(a, 0), not fl_X(b, 0), not fl_X(c, 0).",
        "{fl_X(V, I+1)} :- fl_X(V, I), astep(I).",
        "{act_A(B, I)} :- B = (t; f), astep(I).",
        ":- act_A(t, I), act_A(f, I). :- not act_A(t, I), not act_A(f, I), astep(I).",
    ])
    program = parse_lpmln(text, "x.lpmln")

    def message(encode_values: bool) -> str:
        try:
            factored_model(SymbolicCompilation(program, encode_values=encode_values), 0.9)
        except PbcpError as error:
            return str(error)
        raise AssertionError("the program gives X no value at step 1 and must be refused")

    encoded, one_hot = message(True), message(False)
    gc.collect()  # the tracebacks' frames hold BDDs: free them before CUDD's managers go
    assert encoded == one_hot
    assert "gives fluent X no value at step 1" in encoded
