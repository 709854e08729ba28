"""Forms of Cassandra's `.pomdp` grammar that other tools write: `reset` rows, a sign apart
from its number; and the messages for names listed twice, unknown names in `start include`
and words that are no token."""

from __future__ import annotations

import pytest

from pbcp_dd.errors import FormatError
from pbcp_dd.io.cassandra import read_cassandra

HEAD = "discount: 0.9\nvalues: reward\nstates: a b\nactions: x\nobservations: o\nstart: 0.3 0.7\n"


def test_a_reset_row_is_the_start_distribution() -> None:
    model = read_cassandra(HEAD + "T: x : a reset\nT: x : b\n0 1\nO: * uniform\nR: x : b : * : * 1\n", "reset.pomdp")
    trans = model.trans_a_s_s2.as_dict()
    assert trans == pytest.approx({(0, 0, 0): 0.3, (0, 0, 1): 0.7, (0, 1, 1): 1.0})


def test_a_sign_apart_from_its_number() -> None:
    model = read_cassandra(HEAD + "T: * identity\nO: * uniform\nR: x : * : * : * - 5\nR: x : b : * : * + 2\n", "sign.pomdp")
    rewards = model.reward_a_s_s2.as_dict()
    assert rewards[0, 0, 0] == -5 and rewards[0, 1, 1] == 2


@pytest.mark.parametrize(("text", "message"), [
    (HEAD.replace("states: a b", "states: a a"), "sign.pomdp:3:11: error: the name 'a' is listed twice"),
    (HEAD.replace("start: 0.3 0.7", "start include: a q"), "sign.pomdp:6:18: error: unknown state 'q'"),
    (HEAD + "T: * identity\nO: * uniform\nR: x : * : * : * 3.5abc\n",
     "sign.pomdp:9:18: error: unexpected '3.5abc': not a number, a name, `:` or `*`"),
    (HEAD + "T: * identity\nO: * uniform\nR: x : * : * : * - o\n", "expected a number after '-' but found 'o'"),
    # a count far beyond a flat model: refused at once (10^8 took the reader past 11 GB)
    (HEAD.replace("states: a b", "states: 100000000"),
     "sign.pomdp:3:9: error: 100000000 is more than a flat model can hold"),
    # a second number after the discount: said where, not "missing `states:`" at 1:1
    (HEAD.replace("discount: 0.9", "discount: 0.9 0.8"), "error: unexpected '0.8' in the preamble"),
    # a row one number too long: the number that is left over is named as such
    (HEAD + "T: x\n1 0\n0 1 0.5\nO: * uniform\n",
     "sign.pomdp:9:5: error: unexpected number '0.5': expected start:, T:, O: or R:"),
    # two discounts: the last one won, silently (SARSOP asserts)
    (HEAD.replace("discount: 0.9", "discount: 0.9\ndiscount: 0.8"),
     "sign.pomdp:2:1: error: discount: is given twice in the preamble"),
])
def test_messages(text: str, message: str) -> None:
    with pytest.raises(FormatError) as error:
        read_cassandra(text + ("" if "T:" in text else "T: * identity\nO: * uniform\n"), "sign.pomdp")
    assert message in str(error.value)
