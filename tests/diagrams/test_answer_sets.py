"""The answer-set BDD has exactly clingo's answer sets (loops, aggregates, choices, disjunction)."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pbcp_dd.diagrams.answer_sets import build_answer_sets
from pbcp_dd.diagrams.order import choose_order
from pbcp_dd.errors import UnsupportedError
from pbcp_dd.ground.grounder import Grounding
from pbcp_dd.ground.signature import classify
from pbcp_dd.lang.lpmln import parse_lpmln
from tests.conftest import examples


def answer_sets_both_ways(text: str, *, encode: bool = True) -> tuple[set[frozenset[str]], set[frozenset[str]]]:
    program = parse_lpmln(text, "t.lp")
    grounding = Grounding(program, 0)
    ground = grounding.program
    signature = classify(ground, program)
    bdd = build_answer_sets(ground, choose_order(ground, signature, ground.atoms()), encode=encode)
    named = {a: str(s) for a, s in ground.symbols.items()}
    # the BDD's models, projected on the named atoms
    from_bdd: set[frozenset[str]] = set()
    for model in bdd.bdd.pick_iter(bdd.root, care_vars=list(bdd.bdd.vars)):
        from_bdd.add(frozenset(named[a] for a in bdd.true_atoms(model) if a in named))
    from_clingo: set[frozenset[str]] = set()
    control = grounding.control
    control.configuration.solve.models = 0
    with control.solve(yield_=True) as handle:
        for m in handle:
            from_clingo.add(frozenset(str(s) for s in m.symbols(atoms=True)))
    count_clingo = 0
    with control.solve(yield_=True) as handle:
        for _ in handle:
            count_clingo += 1
    assert bdd.count() == count_clingo, "the BDD counts every answer set once"
    return from_bdd, from_clingo


CASES = [
    "a :- b. b :- a.",                                   # a positive loop without support: only {}
    "{c}. a :- b. b :- a. a :- c.",                      # a loop with external support
    "{c}. a :- b, c. b :- a. a :- not c. b :- d. d :- a.",
    "p(1..3). q(X) :- p(X), not r(X). r(X) :- p(X), not q(X).",
    "{a; b; c}. d :- 2 {a; b; c}. :- d, not a.",          # weight rules from an aggregate
    "{a; b}. c :- #count { 1 : a; 2 : b } >= 2.",
    "a ; b :- not c. {c}.",                              # head-cycle-free disjunction
    "{x(1..3)}. y :- x(X) : X = 1..3.",                  # conditional literal
    "1 { p(1..3) } 2. q :- p(1), not p(2).",
    "a :- b. b :- c. c :- a. {c}. d :- not a.",
    "#external e. a :- e. b :- not a.",
    "#external e. [free] a :- e. b :- not a.",
]


@pytest.mark.parametrize("text", CASES)
def test_hand_written_programs(text: str) -> None:
    from_bdd, from_clingo = answer_sets_both_ways(text)
    assert from_bdd == from_clingo


def test_non_head_cycle_free_disjunction_is_refused() -> None:
    with pytest.raises(UnsupportedError, match="not head-cycle-free"):
        answer_sets_both_ways("a ; b. a :- b. b :- a.")


ATOMS = ["a", "b", "c", "d", "e"]


@st.composite
def normal_programs(draw: st.DrawFn) -> str:
    rules = ["{" + "; ".join(draw(st.lists(st.sampled_from(ATOMS), min_size=1, max_size=3, unique=True))) + "}."]
    for _ in range(draw(st.integers(1, 7))):
        kind = draw(st.sampled_from(["normal", "normal", "constraint", "aggregate", "choice"]))
        body_atoms = draw(st.lists(st.sampled_from(ATOMS), min_size=1, max_size=3, unique=True))
        body = ", ".join(a if draw(st.booleans()) else f"not {a}" for a in body_atoms)
        head = draw(st.sampled_from(ATOMS))
        if kind == "normal":
            rules.append(f"{head} :- {body}.")
        elif kind == "constraint":
            rules.append(f":- {body}.")
        elif kind == "choice":
            rules.append(f"{{{head}}} :- {body}.")
        else:
            bound = draw(st.integers(1, 3))
            elements = "; ".join(f"{a}" for a in body_atoms)
            rules.append(f"{head} :- {bound} {{ {elements} }}.")
    return "\n".join(rules)


@settings(max_examples=examples(200), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(normal_programs())
def test_random_programs(text: str) -> None:
    from_bdd, from_clingo = answer_sets_both_ways(text)
    assert from_bdd == from_clingo, text


def test_symbolic_unfounded_sets_need_no_loop_enumeration() -> None:
    # a complete graph of positive dependencies has exponentially many loops
    atoms = [f"p{i}" for i in range(10)]
    rules = [f"{a} :- {b}." for a, b in itertools.permutations(atoms, 2)] + ["{q}.", "p0 :- q."]
    from_bdd, from_clingo = answer_sets_both_ways("\n".join(rules))
    assert from_bdd == from_clingo and len(from_bdd) == 2
