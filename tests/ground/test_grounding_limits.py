"""A program without a finite grounding stops with an error instead of growing forever."""

from __future__ import annotations

import pytest

from pbcp_dd.errors import GroundingError, UsageError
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
    with pytest.raises(GroundingError) as error:
        ground(parse_lpmln(UNBOUNDED, "loop.lpmln"), 1)
    message = error.value.render()
    assert "grounding stopped after" in message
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
