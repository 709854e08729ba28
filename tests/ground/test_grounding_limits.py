"""A program without a finite grounding stops with an error instead of growing forever."""

from __future__ import annotations

import pytest

from pbcp_dd.errors import MemoryLimitError, UsageError
from pbcp_dd.ground.grounder import MEMORY_LIMIT_VARIABLE, ground, grounding_memory_limit
from pbcp_dd.lang.lpmln import parse_lpmln

UNBOUNDED = """
{fl_X(t,0); fl_X(f,0)} = 1.
fl_X(V,I) :- fl_X(V,I-1), I > 0.
"""


def test_unbounded_step_argument_stops_at_the_memory_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    from pbcp_dd.ground import grounder

    used = grounder._resident_bytes()
    monkeypatch.setenv(MEMORY_LIMIT_VARIABLE, str((used + 150 * 2**20) / 2**30))
    with pytest.raises(MemoryLimitError) as error:
        ground(parse_lpmln(UNBOUNDED, "loop.lpmln"), 1)
    message = error.value.render()
    assert message.startswith("loop.lpmln:3:1: error: grounding D1 (m = 1) stopped at the memory limit (")
    assert "this rule has unboundedly many ground instances by the estimate" in message
    assert "fl_X/2 has unboundedly many atoms: its argument 2 grows without a bound" in message
    assert "no finite grounding" in message
    assert MEMORY_LIMIT_VARIABLE in message


def test_memory_limit_setting(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(MEMORY_LIMIT_VARIABLE, "2.5")
    assert grounding_memory_limit() == int(2.5 * 2**30)
    for bad in ("nonsense", "0", "-1", "inf"):
        monkeypatch.setenv(MEMORY_LIMIT_VARIABLE, bad)
        with pytest.raises(UsageError, match="must be a positive number of GiB"):
            grounding_memory_limit()
    monkeypatch.delenv(MEMORY_LIMIT_VARIABLE)
    assert 0 < grounding_memory_limit() <= 8 * 2**30


@pytest.mark.parametrize(("text", "suspects"), [
    ("p(0). p(X+1) :- p(X).", [(1, "X", "p/1")]),
    ("{fl_X(V,0)} :- V = 1..2.\nfl_X(V,I+1) :- fl_X(V,I).", [(2, "I", "fl_X/2")]),
    ("q(1). q(2*X) :- q(X).", [(1, "X", "q/1")]),
    ("a(0). a(X+1) :- b(X). b(X) :- a(X).", [(1, "X", "a/1")]),
    ("c(0). -c(X-1) :- -c(X). -c(0).", [(1, "X", "-c/1")]),
    ("p(0). p(X+1) :- p(X), X < 10.", []),
    ("astep(0..m-1). {fl_X(V,0)} :- V = 1..2.\nfl_X(V,I+1) :- fl_X(V,I), astep(I).", []),
    ("p(0). p((X+1)\\4) :- p(X).", []),
    ("p(0). p(1-X) :- p(X).", []),
    ("q(1..3). p(X+1) :- q(X).", []),
])
def test_rules_that_may_not_terminate(text: str, suspects: list[tuple[int, str, str]]) -> None:
    from pbcp_dd.ground.termination import suspect_rules

    found = suspect_rules(parse_lpmln(text, "t.lpmln").statements)
    assert [(s.location.line, s.variable, s.predicate) for s in found] == suspects


def test_a_suspect_rule_fails_fast_and_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    import warnings

    from pbcp_dd.errors import PbcpWarning
    from pbcp_dd.ground import grounder

    monkeypatch.setattr(grounder, "_SUSPECT_GROWTH", 100 * 2**20)
    with warnings.catch_warnings(record=True) as caught, pytest.raises(MemoryLimitError) as error:
        warnings.simplefilter("always", PbcpWarning)
        ground(parse_lpmln("{fl_X(t,0); fl_X(f,0)} = 1.\nfl_X(V,I+1) :- fl_X(V,I).\n", "loop.lpmln"), 1)
    assert any("loop.lpmln:2:1: this rule may have no finite grounding: I grows" in str(w.message) for w in caught)
    assert "loop.lpmln:2:1: I grows without a bound" in error.value.render()
