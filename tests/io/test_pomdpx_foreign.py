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
