"""POMDPX files written by hand or by other tools: `identity` between parents listed in any
order, a discount that is not a number."""

from __future__ import annotations

import numpy as np
import pytest

from pbcp_dd.errors import FormatError
from pbcp_dd.io.pomdpx import read_pomdpx
from pbcp_dd.model.factored import flatten

TEMPLATE = """<?xml version="1.0" encoding="ISO-8859-1"?>
<pomdpx version="0.1" id="hand">
<Discount>{discount}</Discount>
<Variable>
<StateVar vnamePrev="st_0" vnameCurr="st_1" fullyObs="false"><ValueEnum>a b c</ValueEnum></StateVar>
<ObsVar vname="obs"><ValueEnum>oa ob oc</ValueEnum></ObsVar>
<ActionVar vname="act"><ValueEnum>{actions}</ValueEnum></ActionVar>
<RewardVar vname="r"/>
</Variable>
<InitialStateBelief>
<CondProb><Var>st_0</Var><Parent>null</Parent>
<Parameter type="TBL"><Entry><Instance>-</Instance><ProbTable>1 0 0</ProbTable></Entry></Parameter></CondProb>
</InitialStateBelief>
<StateTransitionFunction>
<CondProb><Var>st_1</Var><Parent>{parents}</Parent>
<Parameter type="TBL"><Entry><Instance>{instance}</Instance><ProbTable>identity</ProbTable></Entry></Parameter></CondProb>
</StateTransitionFunction>
<ObsFunction>
<CondProb><Var>obs</Var><Parent>act st_1</Parent>
<Parameter type="TBL"><Entry><Instance>* - -</Instance><ProbTable>1 0 0 0 1 0 0 0 1</ProbTable></Entry></Parameter></CondProb>
</ObsFunction>
<RewardFunction>
<Func><Var>r</Var><Parent>act st_0</Parent>
<Parameter type="TBL"><Entry><Instance>* a</Instance><ValueTable>1</ValueTable></Entry></Parameter></Func>
</RewardFunction>
</pomdpx>
"""


@pytest.mark.parametrize(("parents", "instance"), [("st_0 act", "- * -"), ("act st_0", "* - -")])
@pytest.mark.parametrize("actions", ["x y", "x y z", "x y z w"])
def test_identity_keeps_the_state_whatever_the_order_of_the_parents(parents: str, instance: str, actions: str) -> None:
    model = flatten(read_pomdpx(TEMPLATE.format(discount="0.9", actions=actions, parents=parents, instance=instance)))
    trans = model.trans_a_s_s2.as_dict()
    n_actions = len(actions.split())
    assert trans == {(a, s, s): 1.0 for a in range(n_actions) for s in range(3)}
    assert np.isclose(model.discount, 0.9)


def test_a_discount_that_is_not_a_number_is_a_format_error() -> None:
    with pytest.raises(FormatError, match="<Discount> holds 'zero point nine', not a number"):
        read_pomdpx(TEMPLATE.format(discount="zero point nine", actions="x y", parents="st_0 act", instance="- * -"),
                    "hand.pomdpx")


BASE = TEMPLATE.format(discount="0.9", actions="x y", parents="st_0 act", instance="- * -")


@pytest.mark.parametrize(("old", "new", "message"), [
    ("<Discount>0.9</Discount>", "<Discount>0.9</Discount>\n<Discount>x</Discount>", None),
    ("<Parent>act st_1</Parent>", "<Parent>act st_9</Parent>", "hand.pomdpx:19:25: error: unknown parent variable 'st_9'"),
    ("<Instance>* a</Instance>", "<Instance>* q</Instance>", "hand.pomdpx:24:23: error: 'q' is not a value of st_0, the parent 2 of r"),
    ("1 0 0 0 1 0 0 0 1", "1 0 0 0 1 0 0 0", "hand.pomdpx:20:23: error: a table of obs has 8 entries, expected 9"),
    ("1 0 0 0 1 0 0 0 1", "1 0 0 0 0.5 0 0 0 1", "hand.pomdpx:19:1: error: the observation row of obs"),
    ('<ActionVar vname="act"><ValueEnum>x y</ValueEnum></ActionVar>', "", "hand.pomdpx:4:1: error: pbcp-dd reads models with exactly one action variable, not 0"),
    ("</pomdpx>", "</pomdp>", "hand.pomdpx:26:3: error: not well-formed XML (mismatched tag)"),
    # SARSOP refuses DD parameters; they used to be read as if they were tables
    ('<CondProb><Var>obs</Var><Parent>act st_1</Parent>\n<Parameter type="TBL">',
     '<CondProb><Var>obs</Var><Parent>act st_1</Parent>\n<Parameter type="DD">',
     'hand.pomdpx:20:1: error: <Parameter type="DD"> is not read'),
    # a transition that reads an observation variable: said so (it was "unknown parent variable")
    ("<Parent>st_0 act</Parent>", "<Parent>obs act</Parent>",
     "hand.pomdpx:15:26: error: the observation variable 'obs' is a parent here: only rewards may depend on"),
    # a parent in the slice of its child: the message is placed at the transition table, not
    # at the variable's first table (the initial belief)
    ("<Parent>st_0 act</Parent>", "<Parent>st_1 act</Parent>",
     "hand.pomdpx:15:1: error: the transition table of st has a parent st@1 in a slice it may not use"),
])
def test_errors_name_the_element(old: str, new: str, message: str | None) -> None:
    from pbcp_dd.errors import PbcpError

    text = BASE.replace(old, new)
    assert text != BASE
    if message is None:  # a second Discount: the first one counts, as in ElementTree's find
        read_pomdpx(text, "hand.pomdpx")
        return
    with pytest.raises(PbcpError) as error:
        read_pomdpx(text, "hand.pomdpx")
    assert error.value.render().splitlines()[0].startswith(message), error.value.render()


def test_a_terminal_reward_function_is_noted() -> None:
    text = BASE.replace("</pomdpx>", "<TerminalStateRewardFunction></TerminalStateRewardFunction>\n</pomdpx>")
    model = read_pomdpx(text, "hand.pomdpx")
    assert model.notes == ("hand.pomdpx:26:1: <TerminalStateRewardFunction> is ignored (SARSOP ignores it too: "
                           "the model has an infinite horizon)",)


def test_a_reward_on_an_observation_is_its_expectation() -> None:
    """R(a, o) (SARSOP reads rewards with observation parents) becomes
    Σ_o O(o | a, s') R(a, o): here the observation shows the next state, which the identity
    keeps, so action x pays −2 more in state b and −0.5·2 under a noisy observation row."""
    text = BASE.replace('<RewardVar vname="r"/>', '<RewardVar vname="r"/><RewardVar vname="r2"/>').replace(
        "</RewardFunction>",
        '<Func><Var>r2</Var><Parent>act obs</Parent>\n<Parameter type="TBL"><Entry><Instance>x ob</Instance>'
        "<ValueTable>-2</ValueTable></Entry></Parameter></Func>\n</RewardFunction>")
    text = text.replace("1 0 0 0 1 0 0 0 1", "1 0 0 0 1 0 0.5 0.5 0")
    model = flatten(read_pomdpx(text, "hand.pomdpx"))
    np.testing.assert_allclose(model.expected_reward_a_s(), [[1, -2, -1], [1, 0, 0]])


def test_a_fully_observable_flag_that_is_neither_true_nor_false_is_noted() -> None:
    model = read_pomdpx(BASE.replace('fullyObs="false"', 'fullyObs="maybe"'), "hand.pomdpx")
    assert model.notes == ('hand.pomdpx:5:1: fullyObs="maybe" is read as false (as SARSOP does); write true or false',)
    assert not model.state_variables[0].fully_observable
