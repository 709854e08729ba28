"""Writers and readers: golden files for the formats, round trips, the general .pomdp grammar."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

from pbcp_dd import __version__
from pbcp_dd.compile import compile_flat
from pbcp_dd.errors import FormatError
from pbcp_dd.io.cassandra import read_cassandra, write_cassandra
from pbcp_dd.io.json_model import KEYS, load_json, model_from_json, model_to_json, write_json
from pbcp_dd.lang.lpmln import load_lpmln
from tests.conformance import assert_same_model as assert_exactly_the_same_model
from tests.conftest import DIALOG, TIGER, TWO_TIGERS

GOLDEN = Path(__file__).parent / "golden"


@pytest.fixture(scope="module")
def tiger():
    return compile_flat(load_lpmln([TIGER]), 0.95, "enumerate")


def test_cassandra_golden(tiger) -> None:
    out = io.StringIO()
    write_cassandra(tiger, out, source="encodings/tiger/tiger.lpmln")
    expected = (GOLDEN / "tiger.pomdp").read_text().replace("pbcp-dd 0.1.0", f"pbcp-dd {__version__}")
    assert out.getvalue() == expected


def test_json_golden(tiger) -> None:
    out = io.StringIO()
    write_json(tiger, out)
    assert out.getvalue() == (GOLDEN / "tiger.json").read_text()
    assert list(json.loads(out.getvalue())) == list(KEYS)


def assert_same_model(a, b) -> None:
    """A format round trip keeps every entry exactly, and the discount."""
    assert a.discount == b.discount
    assert_exactly_the_same_model(a, b, exact=True)


@pytest.mark.parametrize("path", [TIGER, TWO_TIGERS, DIALOG])
def test_round_trips(path: Path) -> None:
    model = compile_flat(load_lpmln([path]), 0.9, "compositional")
    out = io.StringIO()
    write_cassandra(model, out)
    assert_same_model(read_cassandra(out.getvalue(), "x.pomdp"), model)
    assert_same_model(model_from_json(model_to_json(model)), model)


def test_json_has_exactly_the_keys(tiger) -> None:
    data = model_to_json(tiger)
    assert tuple(data) == KEYS
    assert data["T"][0] == ["Listen", 0, 0, 1.0]
    assert all(entry[3] != 0 for key in ("T", "O", "R") for entry in data[key])
    assert data["states"][0] == {"TigerPosition": "left"}


GENERAL = """
# the classic tiger in the general syntax: counts, wildcards, rows, uniform, identity
discount: 0.95
values: reward
states: tiger-left tiger-right
actions: listen open-left open-right
observations: 2
start: uniform
T: listen identity
T: open-left uniform
T: open-right
0.5 0.5
0.5 0.5
O: listen : tiger-left 0.85 0.15
O: listen : tiger-right : 0 0.15
O: listen : 1 : 1 0.85
O: open-left uniform
O: open-right : * uniform
R: * : * : * : * -1
R: open-left : tiger-left : * : * -100
R: open-left : tiger-right : * : * 10
R: open-right : tiger-left : * : * 10
R: open-right : tiger-right : * : * -100
"""


def test_reader_accepts_the_general_grammar() -> None:
    model = read_cassandra(GENERAL, "general.pomdp")
    assert model.actions == ("listen", "open-left", "open-right")
    assert model.states == ((("state", "tiger-left"),), (("state", "tiger-right"),))
    assert model.observations == ((("observation", "0"),), (("observation", "1"),))
    np.testing.assert_allclose(model.trans_a_s_s2.matrix(0), np.eye(2))
    np.testing.assert_allclose(model.obs_a_s2_o.matrix(0), [[0.85, 0.15], [0.15, 0.85]])
    np.testing.assert_allclose(model.expected_reward_a_s(), [[-1, -1], [-100, 10], [10, -100]])


def test_reader_turns_costs_into_rewards() -> None:
    text = GENERAL.replace("values: reward", "values: cost")
    np.testing.assert_allclose(read_cassandra(text).expected_reward_a_s(), [[1, 1], [100, -10], [-10, 100]])


def test_observation_dependent_rewards_become_expectations() -> None:
    text = GENERAL + "R: listen : * : * : 0 5\n"
    # listening in tiger-left hears 0 with 0.85: 0.85 * 5 + 0.15 * (-1)
    assert read_cassandra(text).expected_reward_a_s()[0, 0] == pytest.approx(0.85 * 5 - 0.15)


def test_start_variants() -> None:
    base = GENERAL.replace("start: uniform\n", "")
    np.testing.assert_allclose(read_cassandra(base).initial, [0.5, 0.5])
    np.testing.assert_allclose(read_cassandra(base.replace("observations: 2", "observations: 2\nstart: tiger-right")).initial, [0, 1])
    np.testing.assert_allclose(read_cassandra(base.replace("observations: 2", "observations: 2\nstart include: tiger-left")).initial, [1, 0])
    np.testing.assert_allclose(read_cassandra(base.replace("observations: 2", "observations: 2\nstart exclude: 0")).initial, [0, 1])
    np.testing.assert_allclose(read_cassandra(base.replace("observations: 2", "observations: 2\nstart: 0.25 0.75")).initial, [0.25, 0.75])


READER_ERRORS = [
    (GENERAL.replace("states: tiger-left tiger-right\n", ""), "missing `states:` in the preamble"),
    (GENERAL.replace("T: listen identity", "T: listen identity\nT: jump identity"), "general.pomdp:10:4: error: unknown action 'jump'"),
    (GENERAL.replace("O: listen : 1 : 1 0.85", "O: listen : 1 : 7 0.85"), "general.pomdp:16:17: error: observation index 7 is out of range"),
    (GENERAL.replace("0.5 0.5\n0.5 0.5", "0.5 0.5\n0.5"), "expected a number but found 'O'"),
    (GENERAL + "?", "general.pomdp:24:1: error: unexpected '?': not a number, a name, `:` or `*`"),
    (GENERAL.replace("values: reward", "values: money"), "values must be reward or cost, not 'money'"),
]


@pytest.mark.parametrize(("text", "message"), READER_ERRORS)
def test_reader_errors(text: str, message: str) -> None:
    with pytest.raises(FormatError) as info:
        read_cassandra(text, "general.pomdp")
    assert message in info.value.render()


def test_reader_checks_rows() -> None:
    # a file's rows are checked where they are read, and the message points at the statement
    with pytest.raises(FormatError, match=r"<input>:\d+:1: error: the T row of action listen in state"):
        read_cassandra(GENERAL.replace("T: listen identity", "T: listen uniform\nT: listen : 0 : 0 0.9"))


def test_json_reader_errors(tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    path.write_text("{")
    with pytest.raises(FormatError, match="invalid JSON"):
        load_json(path)
    path.write_text('{"discount": 0.9}')
    with pytest.raises(FormatError, match="not a pbcp-dd model dump"):
        load_json(path)
