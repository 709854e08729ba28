"""SARSOP .policy files: golden format, round trips, the declaration order of the hidden
states, SARSOP's own policies, and every reader error pinned with its location."""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pbcp_dd.errors import FormatError
from pbcp_dd.io.cassandra import format_number, format_numbers
from pbcp_dd.io.policy import load_policy, read_policy_text, save_policy, write_policy
from pbcp_dd.io.pomdpx import load_pomdpx
from pbcp_dd.model.access import planning_model
from pbcp_dd.solve import AlphaVectorPolicy, Belief, initial_beliefs, read_policy, solve
from tests.solve.models import BUSY, TIGER_PBCP, factored, tiny_momdp, two_questions

GOLDEN = Path(__file__).parent / "golden"


def hand_made() -> AlphaVectorPolicy:
    """Four vectors for the coin of `tiny_momdp`: two per observed value."""
    planning = planning_model(tiny_momdp())
    vectors = {0: np.array([[10.0, -10.0], [-10.0, 10.0], [1 / 3, -0.1]]), 1: np.array([[0.0, 0.0], [-2.5e-7, 1e20]])}
    actions = {0: np.array([1, 2, 0]), 1: np.array([0, 2])}
    return AlphaVectorPolicy(planning, vectors, actions)


def text_of(policy: AlphaVectorPolicy, **options: str) -> str:
    out = io.StringIO()
    write_policy(policy, out, **options)
    return out.getvalue()


def test_golden() -> None:
    assert text_of(hand_made(), model_name='coin "tiny" & <done>') == (GOLDEN / "tiny.policy").read_text()


def test_round_trip_of_the_hand_made_policy(tmp_path: Path) -> None:
    policy = hand_made()
    save_policy(policy, tmp_path / "tiny.policy")
    back = read_policy(tmp_path / "tiny.policy", policy.model)
    assert sorted(back.vectors) == [0, 1]
    for x in (0, 1):
        assert np.array_equal(back.vectors[x], policy.vectors[x])  # shortest round-trip numbers: exact
        assert np.array_equal(back.actions[x], policy.actions[x])


def test_round_trip_of_a_solved_policy_with_blocks_out_of_declaration_order(tmp_path: Path) -> None:
    model = two_questions(joint_question=False, third=True)
    solution = solve(model, precision=0.2)
    planning = solution.model
    assert [[planning.hidden[v].name for v in b.variables] for b in planning.blocks] == [["A", "C"], ["B"]]
    assert solution.policy.canonical is None  # no symmetry: the vectors are written as they are
    solution.policy.write(tmp_path / "q.policy")
    back = read_policy(tmp_path / "q.policy", planning)
    assert np.array_equal(back.vectors[0], solution.policy.vectors[0])
    assert np.array_equal(back.actions[0], solution.policy.actions[0])
    for p, belief in initial_beliefs(planning):
        assert back.value(belief) == solution.policy.value(belief) and p == 1.0


def test_sarsop_order_is_the_declaration_order() -> None:
    """vectorLength counts the hidden states in declaration order, the last variable
    fastest: A, B, C here, though the belief blocks put C beside A."""
    planning = planning_model(two_questions(joint_question=False, third=True))
    assert [v.name for v in planning.hidden] == ["A", "C", "B"]
    # a vector that names its state: 100 a + 10 b + c
    vector = np.array([float(100 * a + 10 * b + c) for a, c, b in map(planning.hidden_values, range(planning.n_hidden))])
    text = text_of(AlphaVectorPolicy(planning, {0: vector[None, :]}, {0: np.array([3])}))
    numbers = [float(t) for t in re.search(r'<Vector action="3" obsValue="0">([^<]*)</Vector>', text).group(1).split()]
    assert numbers == [float(100 * a + 10 * b + c) for a, b, c in np.ndindex(2, 3, 2)]
    back = read_policy_text(text, planning)
    assert np.array_equal(back.vectors[0][0], vector)


def test_observed_values_are_the_obs_value_index() -> None:
    text = text_of(hand_made())
    assert re.findall(r'obsValue="(\d)"', text) == ["0", "0", "0", "1", "1"]
    assert 'vectorLength="2" numObsValue="2" numVectors="5"' in text


def test_sparse_vectors_are_read() -> None:
    planning = planning_model(tiny_momdp())
    text = ('<?xml version="1.0"?>\n<Policy><AlphaVector vectorLength="2" numObsValue="2" numVectors="1">\n'
            '<SparseVector action="2" obsValue="1"><Entry>1 4.5</Entry></SparseVector>\n</AlphaVector></Policy>\n')
    policy = read_policy_text(text, planning)
    assert np.array_equal(policy.vectors[1], [[0.0, 4.5]]) and list(policy.actions[1]) == [2]


# --- errors ----------------------------------------------------------------------------------


def tiger_policy_text() -> str:
    planning = planning_model(factored(TIGER_PBCP))
    return text_of(AlphaVectorPolicy(planning, {0: np.array([[1.0, 2.0], [3.0, 4.0]])}, {0: np.array([0, 2])}))


ERRORS = [
    ("other model", lambda t: t, "two_questions",
     "x.policy:3:1: the policy is for a model with 2 hidden state(s) and 1 observed value(s), this model has 12 and 1"),
    ("other observed", lambda t: t.replace('numObsValue="1"', 'numObsValue="2"'), "tiger",
     "x.policy:3:1: the policy is for a model with 2 hidden state(s) and 2 observed value(s), this model has 2 and 1"),
    ("truncated", lambda t: t[:t.index("3 4") + 2], "tiger",
     "x.policy:5:35: not a well-formed policy file (is it truncated?)"),
    ("short vector", lambda t: t.replace(">1 2 <", ">1 <"), "tiger", "x.policy:4:1: a <Vector> has 1 numbers, expected 2"),
    ("long vector", lambda t: t.replace(">3 4 <", ">3 4 5<"), "tiger", "x.policy:5:1: a <Vector> has 3 numbers, expected 2"),
    ("action", lambda t: t.replace('action="2"', 'action="3"'), "tiger",
     "x.policy:5:1: a vector has action 3, the model has 3 actions"),
    ("negative action", lambda t: t.replace('action="2"', 'action="-1"'), "tiger",
     "x.policy:5:1: a vector has action -1, the model has 3 actions"),
    ("obs value", lambda t: t.replace('action="2" obsValue="0"', 'action="2" obsValue="1"'), "tiger",
     "x.policy:5:1: a vector has obsValue 1, the model has 1 observed values"),
    ("not a number", lambda t: t.replace(">1 2 <", ">1 two <"), "tiger",
     "x.policy:4:1: a <Vector> holds something that is not a number"),
    ("not finite", lambda t: t.replace(">1 2 <", ">1 nan <"), "tiger", "x.policy:4:1: a vector has a value that is not finite"),
    ("attribute", lambda t: t.replace('action="2"', 'action="two"'), "tiger",
     "x.policy:5:1: the attribute action of <Vector> is 'two', not an integer"),
    ("missing attribute", lambda t: t.replace(' obsValue="0">3', '>3'), "tiger",
     "x.policy:5:1: <Vector> has no attribute obsValue"),
    ("length attribute", lambda t: t.replace('vectorLength="2"', 'vectorLength="2.0"'), "tiger",
     "x.policy:3:1: the attribute vectorLength of <AlphaVector> is '2.0', not an integer"),
    ("root", lambda t: t.replace("<Policy ", "<Strategy ").replace("</Policy>", "</Strategy>"), "tiger",
     "x.policy:2:1: the root element is <Strategy>, not <Policy>"),
    ("no block", lambda t: re.sub(r"<AlphaVector.*</AlphaVector>", "", t, flags=re.S), "tiger",
     "x.policy:2:1: no <AlphaVector> element in <Policy>"),
    ("no vectors", lambda t: re.sub(r"<Vector.*</Vector>\n", "", t, flags=re.S), "tiger",
     "x.policy:3:1: the policy has no vectors"),
    ("element", lambda t: t.replace("<Vector action=\"0\"", "<Row action=\"0\"").replace("</Vector>\n<Vector", "</Row>\n<Vector", 1),
     "tiger", "x.policy:4:1: unexpected <Row> in <AlphaVector>"),
    ("entry", lambda t: t.replace('<Vector action="2" obsValue="0">3 4 </Vector>',
                                  '<SparseVector action="2" obsValue="0">\n  <Entry>1</Entry></SparseVector>'), "tiger",
     "x.policy:6:3: an <Entry> is not 'index value'"),
    ("entry index", lambda t: t.replace('<Vector action="2" obsValue="0">3 4 </Vector>',
                                        '<SparseVector action="2" obsValue="0"><Entry>2 1.5</Entry></SparseVector>'), "tiger",
     "x.policy:5:39: an <Entry> index 2 is out of range (0 to 1)"),
    ("empty", lambda t: "", "tiger", "x.policy:1:1: not a well-formed policy file (is it truncated?)"),
]


@pytest.mark.parametrize(("change", "model", "message"), [e[1:] for e in ERRORS], ids=[e[0] for e in ERRORS])
def test_reader_errors(change, model: str, message: str, tmp_path: Path) -> None:
    planning = planning_model(factored(TIGER_PBCP) if model == "tiger" else two_questions(joint_question=False, third=True))
    path = tmp_path / "x.policy"
    path.write_text(change(tiger_policy_text()), encoding="ISO-8859-1")
    with pytest.raises(FormatError) as caught:
        load_policy(path, planning)
    assert caught.value.message == message.replace("x.policy", str(path))


def test_the_unchanged_text_reads() -> None:
    policy = read_policy_text(tiger_policy_text(), planning_model(factored(TIGER_PBCP)))
    assert policy.size == 2


def test_file_errors(tmp_path: Path) -> None:
    planning = planning_model(factored(TIGER_PBCP))
    with pytest.raises(FormatError) as caught:
        load_policy(tmp_path / "none.policy", planning)
    assert caught.value.message == f"cannot read {str(tmp_path / 'none.policy')!r}: No such file or directory"
    with pytest.raises(FormatError) as caught:
        save_policy(hand_made(), tmp_path / "no" / "x.policy")
    assert caught.value.message == f"cannot write {str(tmp_path / 'no' / 'x.policy')!r}: No such file or directory"


# --- SARSOP's own policies -------------------------------------------------------------------

POMDPSOL = shutil.which("pomdpsol")
SARSOP_DIR = os.environ.get("SARSOP_DIR")


@pytest.mark.skipif(POMDPSOL is None or not SARSOP_DIR, reason="needs pomdpsol on PATH and $SARSOP_DIR")
def test_reading_sarsops_policy_for_its_tiger(tmp_path: Path) -> None:
    assert POMDPSOL is not None and SARSOP_DIR is not None
    source = Path(SARSOP_DIR) / "examples" / "POMDPX" / "Tiger.pomdpx"
    result = subprocess.run([POMDPSOL, str(source), "--precision", "0.001", "-o", str(tmp_path / "out.policy")],
                            capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    rows = re.findall(r"^\s*[\d.]+\s+\d+\s+\d+\s+(-?[\d.]+)\s+(-?[\d.]+)", result.stdout, re.M)
    low, high = (float(v) for v in rows[-1])
    planning = planning_model(load_pomdpx(source))
    policy = read_policy(tmp_path / "out.policy", planning)
    announced = int(re.search(r'numVectors="(\d+)"', (tmp_path / "out.policy").read_text()).group(1))
    assert policy.size == announced
    (_, b0), = initial_beliefs(planning)
    # SARSOP's lower bound is the value of its best vector at b0 (printed to 4 decimals)
    assert abs(policy.value(b0) - low) <= 1e-4 and policy.value(b0) <= high
    assert planning.actions[policy.action(b0)] == "listen"


# --- policies over canonical beliefs ---------------------------------------------------------

def busy_solution():
    solution = solve(factored(*BUSY, discount=0.9), precision=0.5)
    assert solution.policy.canonical is not None
    return solution


def test_a_canonical_policy_is_written_with_its_expansion_and_read_back_canonical(tmp_path: Path) -> None:
    solution = busy_solution()
    policy = solution.policy
    # too few vectors for every frame: the vectors of the beliefs from b0, up to the limit
    expansion = policy.expansion(limit=policy.size + 100)
    assert not expansion.complete and expansion.beliefs > 0
    save_policy(expansion.policy, tmp_path / "busy.policy", canonical=policy)
    text = (tmp_path / "busy.policy").read_text(encoding="ISO-8859-1")
    assert text.count('form="canonical"') == policy.size
    assert f'symmetries="{policy.canonical.signature()}"' in text
    assert int(re.search(r'numVectors="(\d+)"', text).group(1)) == text.count("<Vector ")
    back = read_policy(tmp_path / "busy.policy", solution.model)
    assert back.canonical is not None and back.notes == ()
    for x in policy.vectors:
        assert np.array_equal(back.vectors[x], policy.vectors[x]) and np.array_equal(back.actions[x], policy.actions[x])
    # the same file without the marks is the expansion plus the canonical vectors as they are,
    # which is what SARSOP's tools read
    flat = read_policy_text(text.replace(' form="canonical"', ""), solution.model)
    assert flat.canonical is None and flat.size == text.count("<Vector ")
    as_they_are = AlphaVectorPolicy(solution.model, policy.vectors, policy.actions)
    rng = np.random.default_rng(1)
    for _ in range(30):
        belief = Belief(0, tuple(rng.dirichlet(np.ones(b.size)) for b in solution.model.blocks))
        assert back.action(belief) == policy.action(belief)
        assert back.value(belief) == pytest.approx(policy.value(belief), abs=1e-12)
        assert flat.value(belief) == pytest.approx(max(expansion.policy.value(belief), as_they_are.value(belief)),
                                                   abs=1e-12)


def test_canonical_vectors_for_other_symmetries_are_not_used(tmp_path: Path) -> None:
    solution = busy_solution()
    path = tmp_path / "busy.policy"
    solution.policy.write(path)
    text = path.read_text(encoding="ISO-8859-1")
    signature = solution.policy.canonical.signature()
    path.write_text(text.replace(f'symmetries="{signature}"', 'symmetries="0,1;0,1;"'), encoding="ISO-8859-1")
    back = read_policy(path, solution.model)
    assert back.canonical is None
    assert back.notes == (f"{path}: the policy's canonical vectors are for other interchangeable values than this "
                          "model has; all of its vectors are used as they are, which may act worse than the policy "
                          "as solved",)
    assert back.size == text.count("<Vector ")


def test_an_unknown_vector_form_is_an_error(tmp_path: Path) -> None:
    text = tiger_policy_text().replace('action="2" obsValue="0"', 'action="2" obsValue="0" form="sorted"')
    with pytest.raises(FormatError) as caught:
        read_policy_text(text, planning_model(factored(TIGER_PBCP)), "x.policy")
    assert caught.value.message == "x.policy:5:1: a vector has form='sorted'; pbcp-dd writes only form=\"canonical\""


@settings(max_examples=200, deadline=None)
@given(st.lists(st.one_of(st.floats(allow_nan=False, allow_infinity=False), st.integers(-10**16, 10**16).map(float),
                          st.sampled_from([0.0, -0.0, 1e15, -1e15, 999999999999999.0, 0.1, 1 / 3])), max_size=40))
def test_numbers_are_written_as_format_number_writes_each(values: list[float]) -> None:
    array = np.array(values, dtype=np.float64)
    assert format_numbers(array) == " ".join(format_number(v) for v in values)
    with np.errstate(over="ignore"):
        single = array.astype(np.float32)
    single = single[np.isfinite(single)]
    assert format_numbers(single) == " ".join(format_number(float(v)) for v in single)
