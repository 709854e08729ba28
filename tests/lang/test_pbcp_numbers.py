"""Numbers clingo cannot hold: pBC+ input that would wrap around clingo's 32-bit integers
is an error at the number, a reward that large is written exactly, and a reward or a value
beyond what the model can carry is refused, never a wrong number or a traceback."""

from __future__ import annotations

from pathlib import Path

import pytest

from pbcp_dd.compile import compile_flat
from pbcp_dd.errors import InputError
from pbcp_dd.lang.pbcp import load_pbcp

HEAD = ":- constants M :: inertialFluent; T :: exogenousAction.\ncaused M after T.\n"


def compiled(text: str, directory: Path):
    path = directory / "big.pbcp"
    path.write_text(HEAD + text)
    return compile_flat(load_pbcp([path]), 0.9, "symbolic")


def rewards(text: str, directory: Path) -> set[float]:
    return set(compiled(text, directory).reward_a_s_s2.as_dict().values())


@pytest.mark.parametrize("value", [3_000_000_000, 2**31, -(2**31), 4_294_967_396, -(10**20)])
def test_rewards_beyond_clingos_integers_are_exact(value: int, tmp_path: Path) -> None:
    assert rewards(f"reward {value} if M after T.\n", tmp_path) == {float(value)}


def test_a_parameter_reward_beyond_clingos_integers_is_exact(tmp_path: Path) -> None:
    assert rewards(":- parameters a = 10 ** 20.\nreward a if M after T.\n", tmp_path) == {1e20}


@pytest.mark.parametrize(("text", "message"), [
    (":- parameters a = 10 ** 400.\nreward a if M after T.\n", "the reward is too large for a reward of the POMDP"),
    (":- parameters a = 10 ** 5000.\nreward a if M after T.\n", "has more than 3,000 digits"),
    (":- sorts big.\n:- objects 3000000000..3000000001 :: big.\n", "the bound 3000000000 is outside clingo's integers"),
    (":- sorts big.\n:- objects 1, 2147483648 :: big.\n", "the object 2147483648 is outside clingo's integers"),
])
def test_numbers_beyond_what_the_model_holds_are_located_errors(text: str, message: str, tmp_path: Path) -> None:
    with pytest.raises(InputError) as error:
        compiled(text, tmp_path)
    assert message in str(error.value)
    assert error.value.location is not None and error.value.location.line >= 3


def test_numbers_in_scientific_notation(tmp_path: Path) -> None:
    model = compiled(":- constants P :: pf; N :: inertialFluent.\ncaused P = {true: 1e-3, false: 1 - 1e-3}.\n"
                     "caused N after T & P.\nreward 2.5e1 if M after T.\n", tmp_path)
    assert set(model.reward_a_s_s2.as_dict().values()) == {25.0}
    assert any(abs(v - 1e-3) < 1e-12 for v in model.trans_a_s_s2.as_dict().values())
