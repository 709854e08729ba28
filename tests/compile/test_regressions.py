"""Programs written by hand that once broke a method: every method must give the same model."""

from __future__ import annotations

import math
import warnings

import pytest

from pbcp_dd.compile import compile_flat
from pbcp_dd.compile.factor import factored_model
from pbcp_dd.compile.symbolic import SymbolicCompilation
from pbcp_dd.errors import InputError, PbcpWarning, UnsupportedError
from pbcp_dd.lang.lpmln import parse_lpmln
from pbcp_dd.model.factored import flatten
from tests.conformance import assert_same_model

# a fluent and an observation constant with the same name
SHARED_NAME = """
step(0..m). astep(0..m-1).
1 {fl_Q(t,0); fl_Q(f,0)} 1.
{fl_Q(V,I+1)} :- fl_Q(V,I), astep(I).
:- not 1 {fl_Q(t,I); fl_Q(f,I)} 1, step(I).
1 {obs_Q(t,0); obs_Q(na,0)} 1.
obs_Q(t,I+1) :- fl_Q(t,I+1), astep(I).
obs_Q(na,I+1) :- fl_Q(f,I+1), astep(I).
"""

# an observation defined by #count: obs_N(2,1) is ground but never true, and sits
# between the atoms of N's values
COUNTED_OBSERVATION = """
astep(0..m-1). step(0..m).
:- fl_X(V1,I), fl_X(V2,I), V1!=V2.
:- not fl_X(V,I) : V=0..2; step(I).
{fl_X(V,0)} :- V=0..2.
{fl_X(V,I+1)} :- fl_X(V,I), astep(I).
:- obs_N(V1,I), obs_N(V2,I), V1!=V2.
:- not obs_N(V,I) : V=(0;1;na); step(I).
{obs_N(V,0)} :- V=0..1.
{obs_N(na,I)} :- step(I).
obs_N(C,I+1) :- C = #count{V : fl_X(V,I+1), V > 0}, astep(I).
"""


@pytest.mark.parametrize("text", [SHARED_NAME, COUNTED_OBSERVATION], ids=["shared-name", "counted-observation"])
def test_all_methods_agree(text: str) -> None:
    program = parse_lpmln(text, "case.lpmln")
    reference = compile_flat(program, 0.9, "enumerate")
    for method in ("symbolic", "compositional"):
        assert_same_model(reference, compile_flat(program, 0.9, method))
    compilation = SymbolicCompilation(program)
    assert_same_model(reference, flatten(factored_model(compilation, 0.9)))


def test_acyclicity_directives_are_refused() -> None:
    text = COUNTED_OBSERVATION + "{e(a,b,I); e(b,a,I)} :- step(I).\n#edge (a,b) : e(a,b,I).\n#edge (b,a) : e(b,a,I).\n"
    for method in ("symbolic", "enumerate"):
        with pytest.raises(UnsupportedError, match="an #edge directive"):
            compile_flat(parse_lpmln(text, "case.lpmln"), 0.9, method)


def test_a_program_without_constants_is_compiled_with_a_warning() -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PbcpWarning)
        model = compile_flat(parse_lpmln("a.\n", "empty.lpmln"), 0.9, "symbolic")
    assert model.sizes == (1, 1, 1)
    assert any("no atom names a constant" in str(w.message) for w in caught)


def test_weights_that_underflow_are_an_error_or_scaled_not_a_broken_row() -> None:
    """Eight pf constants with conflicting weights 100 and 99: every model weighs about e^-800."""
    text = """
    astep(0..m-1). step(0..m).
    :- fl_X(V1,I), fl_X(V2,I), V1!=V2.
    :- not fl_X(0,I), not fl_X(1,I), step(I).
    {fl_X(0,0); fl_X(1,0)}.
    {fl_X(V,I+1)} :- fl_X(V,I), astep(I).
    k(1..8).
    :- pf_P(K,V1,I), pf_P(K,V2,I), V1!=V2.
    :- not pf_P(K,0,I), not pf_P(K,1,I), k(K), astep(I).
    fl_X(V,I+1) :- pf_P(1,V,I), astep(I).
    100 pf_P(K,0,I) :- k(K), astep(I).
    99 pf_P(K,1,I) :- k(K), astep(I).
    """
    program = parse_lpmln(text, "heavy.lpmln")
    with pytest.raises(InputError, match="underflow to 0 in double precision"):
        compile_flat(program, 0.9, "enumerate")
    # leaving out the pf constants that do not matter, the compositional method can divide;
    # the symbolic one keeps its counts scaled by powers of two (issue 11, item 4), so it can too
    compositional = compile_flat(program, 0.9, "compositional")
    symbolic = compile_flat(program, 0.9, "symbolic")
    for model in (compositional, symbolic):
        assert model.trans_a_s_s2.as_dict()[(0, 0, 0)] == pytest.approx(1 / (1 + math.exp(-1)), abs=1e-12)
    assert_same_model(compositional, symbolic)
