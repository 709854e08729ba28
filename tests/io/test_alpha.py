"""pomdp-solve's ``.alpha`` vectors: written and read back, read by hand-written text,
and refused with located messages (pomdp-solve itself checks almost nothing)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pbcp_dd.errors import FormatError
from pbcp_dd.model.access import planning_model
from pbcp_dd.solve import read_policy, solve
from pbcp_dd.solve.belief import Belief
from tests.solve.models import TIGER_PBCP, flat, flat_pomdp, tiny_momdp


def machine():
    """Two states, the second made known by `peek`; `stay` earns 1 in s0."""
    return flat_pomdp([[[1, 0], [0, 1]], [[1, 0], [0, 1]]], [[[1, 0], [1, 0]], [[1, 0], [0, 1]]],
                      [[1, 0], [0, -1]], [0.5, 0.5], 0.9)


def test_a_solved_policy_round_trips(tmp_path: Path) -> None:
    solution = solve(flat(TIGER_PBCP), precision=0.01)
    path = tmp_path / "tiger.alpha"
    solution.policy.write(path)
    text = path.read_text()
    first = text.split("\n")
    assert first[0].isdigit() and first[2] == "" and len(first[1].split()) == solution.model.n_hidden
    back = read_policy(path, solution.model)
    rng = np.random.default_rng(1)
    for _ in range(50):
        b = rng.dirichlet(np.ones(solution.model.n_hidden))
        belief = Belief(0, (b,))
        assert back.value(belief) == pytest.approx(solution.policy.value(belief), abs=1e-9)
        assert back.action(belief) == solution.policy.action(belief)


def test_hand_written_vectors() -> None:
    model = planning_model(machine())
    # pomdp-solve's layout, with its trailing spaces and blank lines; any whitespace will do
    text = "0\n10.0 -9.0 \n\n1\n8.5 7.25\n\n\n   1 -1e1   3\n"
    policy = read_policy_text(text, model)
    assert policy.size == 3
    assert policy.action(Belief(0, (np.array([1.0, 0.0]),))) == 0
    assert policy.action(Belief(0, (np.array([0.5, 0.5]),))) == 1
    assert policy.value(Belief(0, (np.array([0.0, 1.0]),))) == pytest.approx(7.25)


def read_policy_text(text: str, model):
    from pbcp_dd.io.alpha import read_alpha_text

    return read_alpha_text(text, model, "p.alpha")


@pytest.mark.parametrize(("text", "message"), [
    ("", "p.alpha:1:1: the .alpha file holds no vectors"),
    ("0\n1.0 2.0\n\n1\n3.0\n", "p.alpha:5:1: vector 2 has 1 number; the model has 2 states"),
    ("0\n1.0 2.0 3.0\n\n1\n3.0 4.0 5.0\n", "p.alpha:2:1: vector 1 has 3 numbers; the model has 2 states"),
    ("0 1.0\n2.0 1\n3.0\n", "p.alpha:4:1: vector 2 ends after 1 of its 2 numbers"),
    ("0\n1.0 2.0\n\nx\n3.0 4.0\n", "p.alpha:4:1: expected the action of vector 2 (an integer), found 'x'"),
    ("0\n1.0 2.0\n\n1.5 3.0 4.0\n", "p.alpha:4:1: expected the action of vector 2 (an integer), found '1.5'"),
    ("2\n1.0 2.0\n", "p.alpha:1:1: vector 1 has action 2; the model has 2 actions (0 to 1)"),
    ("0\n1.0 abc\n", "p.alpha:2:5: expected a number, found 'abc'"),
    ("0\n1.0 nan\n", "p.alpha:1:1: vector 1 has a value that is not finite"),
])
def test_bad_vectors_are_located(text: str, message: str) -> None:
    with pytest.raises(FormatError) as caught:
        read_policy_text(text, planning_model(machine()))
    assert str(caught.value).startswith("error: " + message)


def test_models_with_fully_observable_variables_are_refused(tmp_path: Path) -> None:
    model = planning_model(tiny_momdp())
    assert model.n_observed > 1
    with pytest.raises(FormatError) as caught:
        read_policy_text("0\n1 2\n", model)
    assert "has fully observable variables" in str(caught.value)
    assert "-o model.pomdp" in str(caught.value)


def test_vectors_of_the_written_pomdp_file_fit_the_description(tmp_path: Path) -> None:
    """States are in the model's declaration order, which is the order of the .pomdp file
    pbcp-dd writes for a description: vectors computed on that file (as pomdp-solve would)
    are a policy for the description too."""
    from pbcp_dd.io.cassandra import load_cassandra, save_cassandra
    from tests.solve.models import TWO_TIGERS_PBCP, factored

    path = tmp_path / "two_tigers.pomdp"
    save_cassandra(flat(TWO_TIGERS_PBCP), path)
    on_file = solve(load_cassandra(path), precision=0.05)
    on_file.policy.write(tmp_path / "p.alpha")
    description = planning_model(factored(TWO_TIGERS_PBCP))
    assert description.n_observed == 1
    policy = read_policy(tmp_path / "p.alpha", description)
    rng = np.random.default_rng(2)
    flat_model = on_file.model
    # the file's vectors themselves (the solver's policy is over canonical beliefs: the
    # flat file's tigers are symmetric, so the file holds its vectors expanded)
    written = read_policy(tmp_path / "p.alpha", flat_model)
    for _ in range(20):
        b = rng.dirichlet(np.ones(flat_model.n_hidden))
        # the same belief in both frames: the file's states are the description's in declaration order
        in_description = np.empty_like(b)
        in_description[description.declaration_order()] = b[flat_model.declaration_order()]
        assert len(description.blocks) == 1  # the two positions form one block (never equal)
        blocks = (in_description,)
        assert policy.value(Belief(0, blocks)) == pytest.approx(written.value(Belief(0, (b,))), abs=1e-9)
