"""The one conformance check behind every cross-check of the test suite.

Two compilations of one description (by two methods, from the two front ends, or through a
file format) must give the same POMDP, or fail in the same way.  Every test that compares
models uses these helpers, so each quantity has one tolerance:

- ``PROBABILITY_TOLERANCE`` for T, O and b0: sums of products of the same exact pf weights,
  added up in a different order by each method;
- ``REWARD_TOLERANCE`` for R: expectations of utilities of up to a few hundred, where the
  same rounding is relatively larger.

``exact=True`` asks for equality (the same method on twin inputs, a format round trip).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pbcp_dd.errors import AssumptionViolation, PbcpError
from pbcp_dd.model.factored import FactoredPomdp, flatten
from pbcp_dd.model.flat import FlatPomdp

PROBABILITY_TOLERANCE = 1e-12
REWARD_TOLERANCE = 1e-9

# the errors a generated description may legitimately end in: it breaks one of the
# paper's assumptions; anything else (an internal error, a parse error) fails the test
EXPECTED_FAILURES: tuple[type[PbcpError], ...] = (AssumptionViolation,)


@dataclass(frozen=True)
class Failure:
    """A compilation that stopped with a user error: its class and its rendered message."""

    kind: str
    message: str


Outcome = FlatPomdp | Failure


def outcome(compile_model: Callable[[], FlatPomdp]) -> Outcome:
    """The model ``compile_model`` returns, or the user error it raises."""
    try:
        return compile_model()
    except PbcpError as error:
        return Failure(type(error).__name__, error.render())


def assert_same_model(expected: FlatPomdp, actual: FlatPomdp, *, exact: bool = False) -> None:
    """The two flat models agree entry by entry (equal state, action and observation lists)."""
    assert expected.states == actual.states
    assert expected.actions == actual.actions
    assert expected.observations == actual.observations
    assert expected.filled_observation_rows == actual.filled_observation_rows
    probability = 0.0 if exact else PROBABILITY_TOLERANCE
    reward = 0.0 if exact else REWARD_TOLERANCE
    assert np.abs(expected.initial - actual.initial).max() <= probability, "initial"
    for name, tolerance in (("trans_a_s_s2", probability), ("obs_a_s2_o", probability), ("reward_a_s_s2", reward)):
        difference = getattr(expected, name).max_abs_difference(getattr(actual, name))
        assert difference <= tolerance, f"{name} differs by {difference}"


def assert_same_outcome(
    expected: Outcome,
    actual: Outcome,
    *,
    same_message: Callable[[str], str] = lambda message: message,
    context: str = "",
) -> None:
    """Both compiled to the same model, or both failed with the same expected error.

    ``same_message`` maps a message to the part both methods must agree on (for example
    without a part one method may leave out); ``context`` is shown when the check fails
    (the generated description, typically).
    """
    if isinstance(expected, Failure) or isinstance(actual, Failure):
        assert isinstance(expected, Failure) and isinstance(actual, Failure), (expected, actual, context)
        expected_kinds = {kind.__name__ for kind in EXPECTED_FAILURES}
        assert expected.kind in expected_kinds, (expected, context)
        assert (actual.kind, same_message(actual.message)) == (expected.kind, same_message(expected.message)), context
        return
    assert_same_model(expected, actual)


def without_pf_assignment(message: str) -> str:
    """An Assumption 2 message without its pf assignment (compositional leaves part of it out)."""
    return re.sub(r" and pf assignment \{[^}]*\}", "", message)


def assert_flattens_to(factored: FactoredPomdp, flat: FlatPomdp) -> None:
    """The factored model, flattened over the flat model's states, is the flat model."""
    back = flatten(factored, flat.states, flat.observations, flat.filled_observation_rows)
    assert_same_model(flat, back)


def compiled_share(outcomes: list[Outcome]) -> float:
    """The share of outcomes that are models (generators must keep it high)."""
    return sum(not isinstance(item, Failure) for item in outcomes) / len(outcomes)
