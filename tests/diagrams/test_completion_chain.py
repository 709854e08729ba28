"""Completions of atoms that many care-group atoms cause: the ITE chain gives the same BDD as
conjoining the care into every body, and is used only where the care makes the causes
mutually exclusive."""

from __future__ import annotations

import pytest

from pbcp_dd.diagrams import answer_sets
from pbcp_dd.diagrams.answer_sets import build_answer_sets
from pbcp_dd.diagrams.order import choose_order
from pbcp_dd.ground.grounder import Grounding
from pbcp_dd.ground.signature import classify
from pbcp_dd.lang.lpmln import parse_lpmln

N = 12

EXCLUSIVE = f"""
{{a(1..{N})}}.
:- a(X), a(Y), X < Y.
{{f(1..{N})}}.
e :- a(X), f(X).
g :- a(X), not f(X).
{{h}} :- a(X), f(X+1).
"""

CONCURRENT = f"""
{{a(1..{N})}}.
:- a(X), a(Y), a(Z), X < Y, Y < Z.
{{f(1..4)}}.
e :- a(X), f(X \\ 4 + 1).
"""


def _build(text: str) -> tuple[answer_sets.AnswerSetBdd, int]:
    program = parse_lpmln(text, "t.lp")
    grounding = Grounding(program, 0)
    ground = grounding.program
    signature = classify(ground, program)
    actions = [atom for atom, symbol in ground.symbols.items() if symbol.name == "a"]
    result = build_answer_sets(ground, choose_order(ground, signature, ground.atoms()), care=[actions])
    control = grounding.control
    control.configuration.solve.models = 0
    with control.solve(yield_=True) as handle:
        clingo_count = sum(1 for _ in handle)
    return result, clingo_count


def _exclusivity_checks(monkeypatch: pytest.MonkeyPatch) -> list[bool]:
    seen: list[bool] = []
    original = answer_sets._Builder._mutually_exclusive

    def recording(self: answer_sets._Builder, care, bottom_up):  # type: ignore[no-untyped-def]
        verdict = original(self, care, bottom_up)
        seen.append(verdict)
        return verdict

    monkeypatch.setattr(answer_sets._Builder, "_mutually_exclusive", recording)
    return seen


@pytest.mark.parametrize("text", [EXCLUSIVE, CONCURRENT], ids=["exclusive", "concurrent"])
def test_the_chain_gives_clingo_s_answer_sets_and_the_same_diagram(text: str, monkeypatch: pytest.MonkeyPatch) -> None:
    chained, clingo_count = _build(text)
    assert chained.count() == clingo_count
    with monkeypatch.context() as patch:
        patch.setattr(answer_sets, "CHAIN_MINIMUM", 10**9)
        plain, _ = _build(text)
    assert plain.count() == clingo_count
    assert len(chained.root) == len(plain.root), "the same function in the same order: the same node count"


def test_the_chain_is_used_only_where_the_care_excludes_two_causes(monkeypatch: pytest.MonkeyPatch) -> None:
    seen = _exclusivity_checks(monkeypatch)
    _build(EXCLUSIVE)
    assert seen and all(seen)
    seen.clear()
    _build(CONCURRENT)
    assert seen and not any(seen), "three actions may be true at once here: the check must refuse the chain"
