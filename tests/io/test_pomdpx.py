"""POMDPX: golden file, round trips through the reader, the general constructs, SARSOP."""

from __future__ import annotations

import io
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from pbcp_dd import __version__
from pbcp_dd.compile.factor import factored_model
from pbcp_dd.compile.symbolic import SymbolicCompilation
from pbcp_dd.errors import FormatError, ModelError
from pbcp_dd.io.cassandra import save_cassandra
from pbcp_dd.io.pomdpx import read_pomdpx, save_pomdpx, write_pomdpx
from pbcp_dd.lang.lpmln import load_lpmln
from pbcp_dd.model.factored import flatten
from tests.conftest import DIALOG, TIGER, TWO_TIGERS

GOLDEN = Path(__file__).parent / "golden"
CORRIDOR = Path(__file__).resolve().parents[2] / "encodings" / "corridor" / "corridor.pbcp"


def compiled(path: Path, **constants: str):
    compilation = SymbolicCompilation(load_lpmln([path], constants))
    return compilation.flat(0.95), factored_model(compilation, 0.95)


def test_golden() -> None:
    _, factored = compiled(TIGER)
    out = io.StringIO()
    write_pomdpx(factored, out, source="encodings/tiger/tiger.lpmln")
    expected = (GOLDEN / "tiger.pomdpx").read_text().replace("pbcp-dd 0.1.0", f"pbcp-dd {__version__}")
    assert out.getvalue() == expected


@pytest.mark.parametrize("path", [TIGER, TWO_TIGERS, DIALOG])
def test_read_back_and_flatten(path: Path) -> None:
    flat, factored = compiled(path)
    out = io.StringIO()
    write_pomdpx(factored, out)
    back = read_pomdpx(out.getvalue(), "x.pomdpx")
    # the reader names values by their POMDPX tokens; compare numbers on the same state order
    flattened = flatten(back)
    assert len(flattened.actions) == len(flat.actions)
    reference = flatten(factored)
    for name in ("trans_a_s_s2", "obs_a_s2_o", "reward_a_s_s2"):
        assert getattr(flattened, name).max_abs_difference(getattr(reference, name)) <= 1e-12, name
    assert np.allclose(flattened.initial, reference.initial, atol=1e-12)


def test_large_action_sets_use_defaults_and_overrides() -> None:
    _, factored = compiled(DIALOG, n_items="6", n_persons="6", n_rooms="4")
    out = io.StringIO()
    write_pomdpx(factored, out)
    text = out.getvalue()
    # one default row block for every action (depending on no parent) ...
    assert "<Instance>* * * -</Instance>" in text
    # ... and the action that differs, over the parents it depends on (* for the others)
    assert "<Instance>WhichItem - - -</Instance>" in text
    assert "<Instance>WhichPerson * - -</Instance>" in text
    back = flatten(read_pomdpx(text))
    reference = flatten(factored)
    assert len(back.states) == len(reference.states)  # value names are POMDPX tokens: r(4) is r_4
    for name in ("trans_a_s_s2", "obs_a_s2_o", "reward_a_s_s2"):
        assert getattr(back, name).max_abs_difference(getattr(reference, name)) <= 1e-12, name


def test_large_sparse_tables_are_written_entry_by_entry() -> None:
    """A deterministic move over 300 cells: one entry per nonzero probability, 900 in all,
    not 270,000 numbers, and the reader gets the same model back."""
    from pbcp_dd.compile import compile_factored
    from pbcp_dd.frontend import load_program

    factored = compile_factored(load_program([CORRIDOR], {"n": "300"}), 0.95)
    out = io.StringIO()
    write_pomdpx(factored, out)
    text = out.getvalue()
    transition = text[text.index("<StateTransitionFunction>"):text.index("</StateTransitionFunction>")]
    assert transition.count("<Entry>") == 3 * 300
    assert "<Instance>Right v4 v5</Instance><ProbTable>1</ProbTable>" in transition
    back = read_pomdpx(text, "corridor.pomdpx")
    for mine, theirs in zip(back.transitions, factored.transitions, strict=True):
        assert np.array_equal(mine.values, theirs.values)


GENERAL = """<?xml version="1.0" encoding="ISO-8859-1"?>
<pomdpx version="1.0">
<Discount>0.95</Discount>
<Variable>
<StateVar vnamePrev="tiger_0" vnameCurr="tiger_1" fullyObs="false"><NumValues>2</NumValues></StateVar>
<ObsVar vname="obs"><ValueEnum>hl hr</ValueEnum></ObsVar>
<ActionVar vname="act"><ValueEnum>listen ol or</ValueEnum></ActionVar>
<RewardVar vname="r"/>
</Variable>
<InitialStateBelief><CondProb><Var>tiger_0</Var><Parent>null</Parent>
<Parameter type="TBL"><Entry><Instance>-</Instance><ProbTable>uniform</ProbTable></Entry></Parameter></CondProb>
</InitialStateBelief>
<StateTransitionFunction><CondProb><Var>tiger_1</Var><Parent>act tiger_0</Parent><Parameter type="TBL">
<Entry><Instance>* - -</Instance><ProbTable>0.5 0.5 0.5 0.5</ProbTable></Entry>
<Entry><Instance>listen - -</Instance><ProbTable>identity</ProbTable></Entry>
</Parameter></CondProb></StateTransitionFunction>
<ObsFunction><CondProb><Var>obs</Var><Parent>act tiger_1</Parent><Parameter type="TBL">
<Entry><Instance>* * -</Instance><ProbTable>0.5 0.5</ProbTable></Entry>
<Entry><Instance>listen s0 -</Instance><ProbTable>0.85 0.15</ProbTable></Entry>
<Entry><Instance>listen s1 -</Instance><ProbTable>0.15 0.85</ProbTable></Entry>
</Parameter></CondProb></ObsFunction>
<RewardFunction><Func><Var>r</Var><Parent>act tiger_0</Parent><Parameter type="TBL">
<Entry><Instance>listen *</Instance><ValueTable>-1</ValueTable></Entry>
<Entry><Instance>ol s0</Instance><ValueTable>-100</ValueTable></Entry>
<Entry><Instance>ol s1</Instance><ValueTable>10</ValueTable></Entry>
<Entry><Instance>or - </Instance><ValueTable>10 -100</ValueTable></Entry>
</Parameter></Func></RewardFunction>
</pomdpx>
"""


def test_reader_accepts_the_general_constructs() -> None:
    model = flatten(read_pomdpx(GENERAL, "general.pomdpx"))
    np.testing.assert_allclose(model.trans_a_s_s2.matrix(0), np.eye(2))
    np.testing.assert_allclose(model.trans_a_s_s2.matrix(1), 0.5)
    np.testing.assert_allclose(model.obs_a_s2_o.matrix(0), [[0.85, 0.15], [0.15, 0.85]])
    np.testing.assert_allclose(model.expected_reward_a_s(), [[-1, -1], [-100, 10], [10, -100]])
    np.testing.assert_allclose(model.initial, [0.5, 0.5])


READER_ERRORS = [
    ("<pomdpx>", FormatError, "not well-formed XML"),
    ("<model/>", FormatError, "the root element is <model>, not <pomdpx>"),
    (GENERAL.replace("<Discount>0.95</Discount>", ""), FormatError, "missing <Discount>"),
    (GENERAL.replace("listen ol or", "listen ol listen"), FormatError, "the value 'listen' is given twice for act"),
    (GENERAL.replace('vnameCurr="tiger_1"', 'vnameCurr="tiger_0"'), FormatError,
     "a state variable has vnamePrev and vnameCurr both 'tiger_0'"),
    (GENERAL.replace('<ObsVar vname="obs">', '<ObsVar vname="tiger_1">'), FormatError,
     "the name 'tiger_1' is declared twice: as the vnameCurr of a state variable and as an observation variable"),
    (GENERAL.replace("</Func></RewardFunction>", "</Func><Func><Var>r</Var><Parent>act</Parent><Parameter "
                     'type="TBL"><Entry><Instance>-</Instance><ValueTable>1 1 1</ValueTable></Entry></Parameter>'
                     "</Func></RewardFunction>"), FormatError, "a second <Func> for the reward variable 'r'"),
    (GENERAL.replace("<NumValues>2</NumValues>", "<NumValues>100000000</NumValues>"), FormatError,
     "<NumValues> of tiger_0 is 100,000,000, more than the 1,000,000 values a variable may have"),
    (GENERAL.replace("<Discount>0.95</Discount>", "<Discount>-0.1</Discount>"), FormatError,
     r"general.pomdpx:3:1: error: the discount -0.1 is not in \[0, 1\]"),
    (GENERAL.replace("<Discount>0.95</Discount>", "<Discount>nan</Discount>"), FormatError,
     r"the discount nan is not in \[0, 1\]"),
    (GENERAL.replace("listen s0 -", "listen s7 -"), FormatError, "'s7' is not a value of tiger_1, the parent 2 of obs"),
    (GENERAL.replace("0.85 0.15", "0.85"), FormatError, "a table of obs has 1 entries, expected 2"),
    (GENERAL.replace("<Parent>act tiger_1</Parent>", "<Parent>act weather_1</Parent>"), FormatError,
     "unknown parent variable 'weather_1'"),
    (GENERAL.replace("0.5 0.5 0.5 0.5", "0.5 0.5 0.5 0.25"), ModelError, "sums to 0.75"),
    # sections and tables left out: located, naming what is missing (SARSOP refuses them too)
    (re.sub(r"<StateTransitionFunction>.*</StateTransitionFunction>", "", GENERAL, flags=re.S), FormatError,
     r"general.pomdpx:2:1: error: missing <StateTransitionFunction> in <pomdpx>"),
    (re.sub(r"<ObsFunction>.*</ObsFunction>", "<ObsFunction></ObsFunction>", GENERAL, flags=re.S), FormatError,
     r"general.pomdpx:6:1: error: the observation variable 'obs' has no <CondProb> in <ObsFunction>"),
    (re.sub(r"<InitialStateBelief>.*</InitialStateBelief>", "<InitialStateBelief/>", GENERAL, flags=re.S),
     FormatError, r"general.pomdpx:5:1: error: the state variable 'tiger' has no <CondProb> in <InitialStateBelief>"),
    (GENERAL.replace("</CondProb></StateTransitionFunction>", "</CondProb><CondProb><Var>tiger_1</Var><Parent>act"
                     "</Parent><Parameter type=\"TBL\"><Entry><Instance>* -</Instance><ProbTable>uniform</ProbTable>"
                     "</Entry></Parameter></CondProb></StateTransitionFunction>"), FormatError,
     r"general.pomdpx:16:24: error: a second <CondProb> for 'tiger_1' in <StateTransitionFunction>"),
    (re.sub(r"<RewardFunction>.*</RewardFunction>", "", GENERAL, flags=re.S), FormatError,
     r"general.pomdpx:2:1: error: missing <RewardFunction> in <pomdpx>: every reward would be 0"),
    (re.sub(r"<RewardFunction>.*</RewardFunction>", "<RewardFunction></RewardFunction>", GENERAL, flags=re.S),
     FormatError, r"general.pomdpx:8:1: error: the reward variable 'r' has no <Func> in <RewardFunction>"),
]


@pytest.mark.parametrize(("text", "error", "message"), READER_ERRORS)
def test_reader_errors(text: str, error: type, message: str) -> None:
    with pytest.raises(error, match=message):
        read_pomdpx(text, "general.pomdpx")


@pytest.mark.skipif(shutil.which("pomdpsol") is None, reason="SARSOP's pomdpsol is not on PATH")
def test_sarsop_gives_the_same_value_for_flat_and_factored_files(tmp_path: Path) -> None:
    flat, factored = compiled(TIGER)
    save_cassandra(flat, tmp_path / "tiger.pomdp")
    save_pomdpx(factored, tmp_path / "tiger.pomdpx")
    bounds = []
    for name in ("tiger.pomdp", "tiger.pomdpx"):
        output = subprocess.run(["pomdpsol", "--precision", "0.001", name, "-o", name + ".policy"],
                                cwd=tmp_path, capture_output=True, text=True, timeout=120).stdout
        rows = [line.split() for line in output.splitlines() if line.strip() and line.split()[0].replace(".", "").isdigit()]
        bounds.append((float(rows[-1][3]), float(rows[-1][4])))
    assert bounds[0] == pytest.approx(bounds[1], abs=1e-3)
    assert 19.3 < bounds[0][0] <= 19.38 <= bounds[0][1] + 0.01


NO_OBSERVATION_NO_REWARD = """
{fl_X(t,0); fl_X(f,0)} = 1.
fl_X(V,I+1) :- fl_X(V,I), not -fl_X(V,I+1), I < m.
-fl_X(V,I+1) :- act_Flip(I), fl_X(V,I), I < m.
fl_X(t,I+1) :- act_Flip(I), fl_X(f,I), I < m.
fl_X(f,I+1) :- act_Flip(I), fl_X(t,I), I < m.
{act_Flip(I)} :- I = 0..m-1.
:- not 1 {fl_X(t,I); fl_X(f,I)} 1, I = 0..m.
"""


def _factored_text(text: str, tmp_path: Path) -> str:
    source = tmp_path / "bare.lpmln"
    source.write_text(text)
    _, factored = compiled(source)
    assert not factored.observation_variables and not factored.rewards
    out = io.StringIO()
    write_pomdpx(factored, out)
    return out.getvalue()


def test_a_model_without_observations_or_rewards_still_has_both_functions(tmp_path: Path) -> None:
    text = _factored_text(NO_OBSERVATION_NO_REWARD, tmp_path)
    assert "<ObsFunction>" in text and "<RewardFunction>" in text  # SARSOP requires both
    back = flatten(read_pomdpx(text, "bare.pomdpx"))
    assert back.sizes == (2, 2, 1)
    assert all(r == 0.0 for _, _, _, r in back.reward_a_s_s2.items())
    assert all(p == 1.0 for _, _, _, p in back.obs_a_s2_o.items())


@pytest.mark.skipif(shutil.which("pomdpsol") is None, reason="SARSOP's pomdpsol is not on PATH")
def test_sarsop_reads_a_model_without_observations_or_rewards(tmp_path: Path) -> None:
    (tmp_path / "bare.pomdpx").write_text(_factored_text(NO_OBSERVATION_NO_REWARD, tmp_path))
    run = subprocess.run(["pomdpsol", "--timeout", "5", "bare.pomdpx", "-o", "bare.policy"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    assert (tmp_path / "bare.policy").exists()


PARENTLESS = """
% an observation whose law never fires (its table depends on nothing) and a constant reward
:- constants X :: inertialFluent; Go :: exogenousAction; Ob :: observation.
noconcurrency.
caused X after Go.
observed Ob if ~X after Go.
reward 2 if true.
reward -1 after Go.
"""


def _parentless(tmp_path: Path) -> tuple[str, object]:
    from pbcp_dd.compile import compile_factored
    from pbcp_dd.frontend import load_program
    source = tmp_path / "parentless.pbcp"
    source.write_text(PARENTLESS)
    factored = compile_factored(load_program([source]), 0.95)
    assert any(not t.parents for t in (*factored.observations, *factored.rewards))
    out = io.StringIO()
    write_pomdpx(factored, out)
    return out.getvalue(), factored


def test_tables_without_parents_are_written_under_the_action(tmp_path: Path) -> None:
    """SARSOP accepts <Parent>null</Parent> in the initial belief only ("In Parents, null has
    not been declared" elsewhere): a parentless observation or reward table is replicated
    along the action, and reads back as the same model."""
    text, factored = _parentless(tmp_path)
    functions = text[text.index("<StateTransitionFunction>"):]
    assert "<Parent>null</Parent>" not in functions
    back = flatten(read_pomdpx(text, "parentless.pomdpx"))
    original = flatten(factored)  # type: ignore[arg-type]
    for name in ("trans_a_s_s2", "obs_a_s2_o", "reward_a_s_s2"):
        assert getattr(back, name).max_abs_difference(getattr(original, name)) == 0.0, name


@pytest.mark.skipif(shutil.which("pomdpsol") is None, reason="SARSOP's pomdpsol is not on PATH")
def test_sarsop_reads_tables_without_parents(tmp_path: Path) -> None:
    (tmp_path / "parentless.pomdpx").write_text(_parentless(tmp_path)[0])
    run = subprocess.run(["pomdpsol", "--timeout", "5", "parentless.pomdpx", "-o", "p.policy"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
