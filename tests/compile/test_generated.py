"""Every method agrees on random action descriptions (hypothesis).

The symbolic compiler is checked against the enumeration oracle on 300 generated programs
per run (``ci`` profile), entry by entry; compositional enumeration on 60.  A check that
both methods failed alike would pass without comparing models, so a second test holds the
generator to compiling at least 80% of its programs.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings

from pbcp_dd.compile import compile_flat
from pbcp_dd.lang.lpmln import parse_lpmln
from tests.conformance import Outcome, assert_same_outcome, compiled_share, outcome
from tests.conftest import examples
from tests.generators import action_descriptions


def compile_generated(text: str, method: str) -> Outcome:
    return outcome(lambda: compile_flat(parse_lpmln(text, "generated.lpmln"), 0.9, method))


@pytest.mark.slow
@settings(max_examples=examples(60), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(action_descriptions())
def test_enumerate_and_compositional_agree(text: str) -> None:
    assert_same_outcome(compile_generated(text, "enumerate"), compile_generated(text, "compositional"), context=text)


@pytest.mark.slow
@settings(max_examples=examples(300), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(action_descriptions())
def test_symbolic_matches_enumeration(text: str) -> None:
    assert_same_outcome(compile_generated(text, "enumerate"), compile_generated(text, "symbolic"), context=text)


def test_the_generator_keeps_its_programs_compilable() -> None:
    outcomes: list[Outcome] = []

    @settings(max_examples=100, derandomize=True, database=None, deadline=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(action_descriptions())
    def collect(text: str) -> None:
        outcomes.append(compile_generated(text, "symbolic"))

    collect()
    assert len(outcomes) == 100
    assert compiled_share(outcomes) >= 0.8
