"""The factored model flattened equals the flat model (encodings and generated programs)."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings

from pbcp_dd.compile.factor import factored_model
from pbcp_dd.compile.symbolic import SymbolicCompilation
from pbcp_dd.lang.lpmln import load_lpmln, parse_lpmln
from pbcp_dd.model.factored import ACTION_PARENT, Parent, check_factored
from tests.conformance import assert_flattens_to
from tests.conftest import DIALOG, TIGER, TWO_TIGERS, examples
from tests.generators import action_descriptions


def both(program):
    compilation = SymbolicCompilation(program)
    flat = compilation.flat(0.9)
    factored = factored_model(compilation, 0.9)
    check_factored(factored)
    return flat, factored



@pytest.mark.parametrize("path", [TIGER, TWO_TIGERS, DIALOG])
def test_encodings(path) -> None:
    flat, factored = both(load_lpmln([path]))
    assert_flattens_to(factored, flat)
    # the factored state space is S itself: the two tigers are never behind one door
    assert factored.state_space_size == len(flat.states)


def test_constrained_fluents_share_a_variable_unconstrained_ones_do_not() -> None:
    _, factored = both(load_lpmln([TWO_TIGERS]))
    assert [v.constants for v in factored.state_variables] == [("TigerPosition(t1)", "TigerPosition(t2)")]
    _, factored = both(load_lpmln([DIALOG]))
    assert all(not v.is_compound for v in factored.state_variables)


def test_dialog_structure() -> None:
    _, factored = both(load_lpmln([DIALOG], {"n_items": "3", "n_persons": "2"}))
    assert [v.name for v in factored.state_variables] == ["ItemReq", "PersonReq", "RoomReq", "Terminated"]
    parents = {t.child: [str(p) for p in t.parents] for t in factored.transitions}
    # the request never changes; delivering ends the dialog
    assert parents == {"ItemReq": ["ItemReq@0"], "PersonReq": ["PersonReq@0"], "RoomReq": ["RoomReq@0"],
                       "Terminated": ["action", "Terminated@0"]}
    observation_parents = {t.child: [str(p) for p in t.parents] for t in factored.observations}
    assert observation_parents["ItemObs"] == ["action", "ItemReq@1", "Terminated@1"]
    reward_parents = sorted(tuple(str(p) for p in t.parents) for t in factored.rewards)
    assert ("action",) in reward_parents
    assert ("action", "ItemReq@0", "Terminated@0") in reward_parents
    assert all(not t.parents for t in factored.initial)


def test_correlated_next_values_become_one_compound_variable() -> None:
    # one coin decides both fluents: their next values are correlated given (s, a)
    text = """
    step(0..m). astep(0..m-1). b(t; f).
    :- fl_X(V1, I), fl_X(V2, I), V1 != V2.  :- not fl_X(t, I), not fl_X(f, I), step(I).
    :- fl_Y(V1, I), fl_Y(V2, I), V1 != V2.  :- not fl_Y(t, I), not fl_Y(f, I), step(I).
    {fl_X(V, 0)} :- b(V). {fl_Y(V, 0)} :- b(V).
    {fl_X(V, I+1)} :- fl_X(V, I), astep(I). {fl_Y(V, I+1)} :- fl_Y(V, I), astep(I).
    :- pf_C(V1, I), pf_C(V2, I), V1 != V2. :- not pf_C(t, I), not pf_C(f, I), astep(I).
    @log(0.3) pf_C(t, I) :- astep(I). @log(0.7) pf_C(f, I) :- astep(I).
    {act_Flip(I)} :- astep(I).
    fl_X(V, I+1) :- act_Flip(I), pf_C(V, I). fl_Y(V, I+1) :- act_Flip(I), pf_C(V, I).
    utility(1, I+1, same) :- fl_X(V, I+1), fl_Y(V, I+1), act_Flip(I).
    """
    flat, factored = both(parse_lpmln(text, "t.lpmln"))
    assert [v.name for v in factored.state_variables] == ["X*Y"]
    assert factored.state_variables[0].values == ("f|f", "f|t", "t|f", "t|t")
    assert factored.transitions[0].parents == (ACTION_PARENT, Parent.state("X*Y"))
    assert_flattens_to(factored, flat)


@pytest.mark.slow
@settings(max_examples=examples(100), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(action_descriptions())
def test_generated_programs_flatten_to_the_flat_model(text: str) -> None:
    # the generator's programs all compile (test_generated holds it to 80% at least; an
    # error here is a failure of the factored path)
    flat, factored = both(parse_lpmln(text, "generated.lpmln"))
    assert_flattens_to(factored, flat)
    assert factored.state_space_size == len(flat.states)


COINS = """:- sorts k.
:- parameters n = 6.
:- objects 1..n :: k.
:- constants C(k) :: inertialFluent; Flip(k) :: exogenousAction; P(k) :: pf; Eye(k) :: observation; Q(k) :: pf.
:- variables x :: k.
noconcurrency.
caused P(x) = {true: 0.3, false: 0.7}.
caused Q(x) = {true: 0.9, false: 0.1}.
caused C(x) after Flip(x) & P(x).
caused ~C(x) after Flip(x) & ~P(x).
observed Eye(x) if C(x) after Q(x).
observed ~Eye(x) if C(x) after ~Q(x).
observed ~Eye(x) if ~C(x).
reward 1 if C(x).
"""


def test_independent_noisy_sensors_keep_the_observation_diagram_small(tmp_path) -> None:
    """Each coin's sensor is noisy through a pf constant of its own: O(o | a, s') is the
    product of the coins' factors.  The ratios of Definition 1 made one probability several
    floats a few ulps apart, which kept equal sub-diagrams apart: 2408 nodes for 6 coins,
    15,228 for 8 (the factoring took seconds per coin more).  Rounded, the diagram grows
    polynomially in the coins, and the model is exact."""
    from pbcp_dd.frontend import load_program

    path = tmp_path / "coins.pbcp"
    path.write_text(COINS)
    sizes = []
    for n in (4, 6, 8):
        compilation = SymbolicCompilation(load_program([path], {"n": str(n)}))
        diagrams = compilation.diagrams()
        sizes.append(diagrams.manager.size(diagrams.observation))
        assert diagrams.action not in diagrams.manager.support(diagrams.observation)  # no action in O
    # the partial products of the coins' factors take polynomially many values: the
    # growth from 6 to 8 coins is below that from 4 to 6 (it was 6.3 times, exponential)
    assert sizes[2] / sizes[1] < sizes[1] / sizes[0] and sizes[2] < 1000, sizes
    flat, factored = both(load_program([path], {"n": "4"}))
    assert_flattens_to(factored, flat)
    assert len(factored.observations) == 4 and all(len(t.parents) == 1 for t in factored.observations)
