"""Weighted counts beyond a float's range (issue 11, item 4): the model stays exact.

The tiger with 1,500 auxiliary atoms per step that no two neighbours may both hold while the
tiger is on the left: D_init ∪ D0 has F(1502) answer sets with the tiger on the left (the
independent sets of a path, a Fibonacci number, about 1e313) and 2^1500 (about 1e451) with it
on the right, so b0 is their ratio and the plain float count ended in NaN.
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest

from pbcp_dd.compile import compile_flat
from pbcp_dd.compile.factor import factored_model
from pbcp_dd.compile.symbolic import SymbolicCompilation
from pbcp_dd.diagrams.add import AddManager
from pbcp_dd.diagrams.counting import _Scaled
from pbcp_dd.errors import ModelError
from pbcp_dd.frontend import load_program
from pbcp_dd.lang.lpmln import parse_lpmln
from pbcp_dd.model.factored import flatten
from tests.conformance import assert_same_model
from tests.conftest import TIGER

N = 1500
AUXILIARY = f"""
{{aux(1..{N}, I)}} :- step(I).
:- aux(X, I), aux(X+1, I), fl_TigerPosition(left, I), X < {N}.
"""


def _fibonacci(n: int) -> int:
    a, b = 0, 1
    for _ in range(n):
        a, b = b, a + b
    return a


def test_counts_beyond_1e308_give_the_exact_model() -> None:
    text = TIGER.read_text()
    big = parse_lpmln(text + AUXILIARY, "big.lpmln")
    tiger = compile_flat(parse_lpmln(text, "tiger.lpmln"), 0.95, "symbolic")
    left, right = _fibonacci(N + 2), 2 ** N
    assert left > 10 ** 308 and right > 10 ** 308
    b0_left = float(Fraction(left, left + right))  # the initpf's 0.5 cancels
    compilation = SymbolicCompilation(big)
    assert compilation.init is not None and compilation.init.answer_sets.count() == 3 * (left + right)  # times Heard@0
    for model in (compile_flat(big, 0.95, "symbolic"), flatten(factored_model(SymbolicCompilation(big), 0.95))):
        assert model.states == tiger.states and model.actions == tiger.actions
        assert [s[0][1] for s in model.states] == ["left", "right"]
        assert model.initial[0] == pytest.approx(b0_left, rel=1e-12) and model.initial[0] > 0.0
        assert model.initial[1] == pytest.approx(1.0 - b0_left, rel=1e-12)
        for name in ("trans_a_s_s2", "obs_a_s2_o", "reward_a_s_s2"):
            assert getattr(model, name).max_abs_difference(getattr(tiger, name)) == 0.0, name


def test_a_shift_that_would_lose_a_weight_is_refused() -> None:
    manager = AddManager()
    x = manager.declare("x", 2)
    f = manager.projection(x, [2.0 ** -1000, 1.0])
    scaled = _Scaled(manager)
    assert manager.evaluate(scaled.shift(f, -20), {x: 0}) == 2.0 ** -1020  # exact
    with pytest.raises(ModelError, match="span more than double precision can hold"):
        scaled.shift(f, -30)


RARE_SUCCESSOR = """
:- parameters e = 10 ** -{exponent}.
:- constants X :: inertialFluent; Go :: exogenousAction; P1, P2, P3 :: pf; Ob :: observation.
noconcurrency.
caused P1 = {{true: e, false: 1 - e}}.
caused P2 = {{true: e, false: 1 - e}}.
caused P3 = {{true: 1/2, false: 1/2}}.
caused X after Go & P1 & P2.
caused ~X after Go & not P1.
caused ~X after Go & not P2.
observed Ob if X after Go & P3.
observed ~Ob if X after Go & ~P3.
reward 1 if X after Go.
"""


@pytest.mark.parametrize("exponent", [154, 160, 165, 170, 180, 200])
def test_a_product_of_tiny_probabilities_is_refused_not_dropped(tmp_path: Path, exponent: int) -> None:
    """e² below 2^-1022: the symbolic count cannot hold the successor X (its weight would be 0
    and its observation row 'undefined'), so it refuses (it used to drop the row silently at
    1e-165 … 1e-180 and raise OverflowError at 1e-155 … 1e-162); the enumeration, which
    counts exactly, keeps the 0.5 / 0.5 row that Definition 1 gives."""
    path = tmp_path / "rare.pbcp"
    path.write_text(RARE_SUCCESSOR.format(exponent=exponent))
    program = load_program([path])
    with pytest.raises(ModelError, match="span more than double precision can hold") as refused:
        compile_flat(program, 0.95, "symbolic")
    assert any("--method enumerate" in note for note in refused.value.notes)
    exact = compile_flat(program, 0.95, "enumerate")
    go, x_true = exact.actions.index("Go"), exact.states.index((("X", "t"),))
    row = {exact.observations[o]: p for a, s2, o, p in exact.obs_a_s2_o.items() if (a, s2) == (go, x_true)}
    assert row == {(("Ob", "f"),): 0.5, (("Ob", "t"),): 0.5}


def test_probabilities_of_1e_150_still_compile(tmp_path: Path) -> None:
    path = tmp_path / "rare.pbcp"
    path.write_text(RARE_SUCCESSOR.format(exponent=150))
    program = load_program([path])
    assert_same_model(compile_flat(program, 0.95, "symbolic"), compile_flat(program, 0.95, "enumerate"))
