"""The prototype's input layouts on hand-made programs (no prototype checkout needed).

* the grouped layout (``--action-dir``): a program without actions, one complete program per
  action group, D_init in its own file (``--init``);
* ``--at-most-one-action`` (the paper's C(m)) for LPMLN files without it;
* an action without a value argument that only normal rules derive and no rule reads is
  ``none`` (the prototype's ``act_noact(I) :- astep(I).``);
* the group files read as one program: every method reports Assumption 1 (the symbolic
  compiler crashed with an IndexError in ``BlockWalker.endpoints``).
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest

from pbcp_dd.cli import main
from pbcp_dd.compile import METHODS, compile_flat
from pbcp_dd.compile.groups import compile_action_groups
from pbcp_dd.errors import AssumptionViolation, InputError, UsageError
from pbcp_dd.frontend import load_program
from pbcp_dd.lang.lpmln import load_lpmln, parse_lpmln
from pbcp_dd.model.flat import FlatPomdp

BASE = """\
astep(0..m-1). step(0..m). val(a; b). boolean(t; f).
:- fl_X(V1, I), fl_X(V2, I), V1 != V2.
:- not fl_X(a, I), not fl_X(b, I), step(I).
{fl_X(V, 0)} :- val(V).
{fl_X(V, I+1)} :- fl_X(V, I), astep(I).
:- obs_Seen(V1, I), obs_Seen(V2, I), V1 != V2.
:- not obs_Seen(a, I), not obs_Seen(b, I), not obs_Seen(na, I), step(I).
{obs_Seen(V, 0)} :- val(V).
{obs_Seen(na, I)} :- step(I).
"""

PUSH = """\
% group Push: its action is always true in this file, as in the prototype's action files
:- act_Push(X1, I), act_Push(X2, I), X1 != X2.
act_Push(t, I) :- astep(I).
fl_X(b, I+1) :- act_Push(t, I).
utility(-1, I+1, push) :- act_Push(t, I).
"""

LOOK = """\
% group Look: an action without a value argument, with a noisy answer
act_Look(I) :- astep(I).
:- pf_Hear(X1, I), pf_Hear(X2, I), X1 != X2.
:- not pf_Hear(t, I), not pf_Hear(f, I), astep(I).
@log(0.75) pf_Hear(t, I) :- astep(I).
@log(0.25) pf_Hear(f, I) :- astep(I).
obs_Seen(V, I+1) :- fl_X(V, I+1), act_Look(I), pf_Hear(t, I).
"""

ASK = """\
% group Ask, as in the prototype's confirmation files: exactly one value is asked about
:- act_Ask(V, X1, I), act_Ask(V, X2, I), X1 != X2.
:- not act_Ask(V, t, I), not act_Ask(V, f, I), val(V), astep(I).
{act_Ask(V, B, I)} :- val(V), boolean(B), astep(I).
:- not 1 {act_Ask(V, t, I) : val(V)} 1, astep(I).
utility(-2, I+1, ask) :- act_Ask(V, t, I).
"""

NOACT = "act_noact(I) :- astep(I).\n"

INIT = """\
step(0). val(a; b).
:- fl_X(V1, I), fl_X(V2, I), V1 != V2.
:- not fl_X(a, I), not fl_X(b, I), step(I).
{fl_X(V, 0)} :- val(V).
:- fl_X(b, 0).
"""

NAIVE_CHOICES = """\
{act_Push(B, I)} :- boolean(B), astep(I).
:- act_Push(X1, I), act_Push(X2, I), X1 != X2.
:- not act_Push(t, I), not act_Push(f, I), astep(I).
fl_X(b, I+1) :- act_Push(t, I).
utility(-1, I+1, push) :- act_Push(t, I).
{act_Look(I)} :- astep(I).
:- pf_Hear(X1, I), pf_Hear(X2, I), X1 != X2.
:- not pf_Hear(t, I), not pf_Hear(f, I), astep(I).
@log(0.75) pf_Hear(t, I) :- astep(I).
@log(0.25) pf_Hear(f, I) :- astep(I).
obs_Seen(V, I+1) :- fl_X(V, I+1), act_Look(I), pf_Hear(t, I).
"""


def _folder(tmp_path: Path, *, with_init: bool = True) -> tuple[Path, Path, Path | None]:
    (tmp_path / "actions").mkdir()
    noaction = tmp_path / "noaction.lpmln"
    noaction.write_text(BASE)
    (tmp_path / "actions" / "look.lpmln").write_text(BASE + LOOK)
    (tmp_path / "actions" / "noaction.lpmln").write_text(BASE + NOACT)
    (tmp_path / "actions" / "push.lpmln").write_text(BASE + PUSH)
    (tmp_path / "actions" / "out.txt").write_text("not a program: the prototype's log, ignored\n")
    init = None
    if with_init:
        init = tmp_path / "init.lpmln"
        init.write_text(INIT)
    return noaction, tmp_path / "actions", init


def _entries(model: FlatPomdp, tensor: str) -> dict[tuple[str, str, str], float]:
    table = getattr(model, tensor)
    second = model.observations if tensor == "obs_a_s2_o" else model.states
    return {(model.actions[a], model.state_name(x), str(second[y])): v
            for (a, x, y), v in zip(table.index.tolist(), table.values.tolist(), strict=True)}


def _same(a: FlatPomdp, b: FlatPomdp) -> None:
    assert (a.states, a.actions, a.observations) == (b.states, b.actions, b.observations)
    for tensor in ("trans_a_s_s2", "obs_a_s2_o", "reward_a_s_s2"):
        assert _entries(a, tensor) == pytest.approx(_entries(b, tensor), abs=1e-12)
    assert a.initial.tolist() == pytest.approx(b.initial.tolist(), abs=1e-12)


@pytest.mark.parametrize("method", METHODS)
def test_grouped_layout_joins_the_groups(tmp_path: Path, method: str) -> None:
    noaction, actions, init = _folder(tmp_path)
    model = compile_action_groups(noaction, actions, 0.9, init=init, method=method)
    # none (from noaction.lpmln: act_noact is doing nothing), then the groups by file name
    assert model.actions == ("none", "Look", "Push")
    assert model.sizes == (2, 3, 3)
    states = [model.state_name(i) for i in range(2)]
    assert states == ["X=a", "X=b"]
    assert model.initial.tolist() == [1.0, 0.0]  # D_init rules out X=b
    trans = _entries(model, "trans_a_s_s2")
    assert trans[("Push", "X=a", str(model.states[1]))] == 1.0
    assert trans[("none", "X=a", str(model.states[0]))] == 1.0
    reward = _entries(model, "reward_a_s_s2")
    assert reward == {("Push", "X=a", str(model.states[1])): -1.0, ("Push", "X=b", str(model.states[1])): -1.0}
    observations = _entries(model, "obs_a_s2_o")
    assert observations[("Look", "X=a", str((("Seen", "a"),)))] == float(Fraction(3, 4))
    assert observations[("Look", "X=a", str((("Seen", "na"),)))] == float(Fraction(1, 4))
    assert model.discount == 0.9


def test_grouped_layout_is_the_naive_program_with_at_most_one_action(tmp_path: Path) -> None:
    noaction, actions, init = _folder(tmp_path)
    grouped = compile_action_groups(noaction, actions, 0.9, init=init)
    naive_file = tmp_path / "naive.lpmln"
    naive_file.write_text(BASE + NAIVE_CHOICES)
    naive = compile_flat(load_program([naive_file], init=[init], at_most_one_action=True), 0.9)
    order = [naive.actions.index(a) for a in grouped.actions]
    assert sorted(order) == list(range(len(naive.actions)))
    for tensor in ("trans_a_s_s2", "obs_a_s2_o", "reward_a_s_s2"):
        assert _entries(grouped, tensor) == pytest.approx(_entries(naive, tensor), abs=1e-12)
    assert grouped.initial.tolist() == naive.initial.tolist()


def test_without_init_the_start_is_d0(tmp_path: Path) -> None:
    noaction, actions, _ = _folder(tmp_path, with_init=False)
    model = compile_action_groups(noaction, actions, 0.95)
    assert model.initial.tolist() == [0.5, 0.5]


@pytest.mark.parametrize("method", METHODS)
def test_group_files_read_as_one_program_violate_assumption_1(tmp_path: Path, method: str) -> None:
    """The crash of issue 12: every action candidate is ruled out by atoms fixed in the
    grounding (two action facts), and the symbolic compiler walked a block without a cube."""
    path = tmp_path / "all.lpmln"
    path.write_text(BASE + PUSH + LOOK + ASK + NOACT)
    with pytest.raises(AssumptionViolation) as caught:
        compile_flat(load_lpmln([path]), 0.95, method)
    assert caught.value.message == ("Assumption 1 violated: actions Ask(a) and Look are executed together in "
                                    "a stable model of D1 (in state {X=a})")


def test_at_most_one_action_is_opt_in(tmp_path: Path) -> None:
    path = tmp_path / "naive.lpmln"
    path.write_text(BASE + NAIVE_CHOICES)
    with pytest.raises(AssumptionViolation, match="actions Look and Push are executed together"):
        compile_flat(load_lpmln([path]), 0.95)
    model = compile_flat(load_lpmln([path], at_most_one_action=True), 0.95)
    assert model.actions == ("none", "Look", "Push")


def test_assumption_1_names_the_constraint_that_shares_a_variable(tmp_path: Path) -> None:
    path = tmp_path / "shared.lpmln"
    path.write_text(BASE + "{act_Ask(V, B, I)} :- val(V), boolean(B), astep(I).\n"
                    ":- act_Ask(V, X1, I), act_Ask(V, X2, I), X1 != X2.\n"
                    ":- not act_Ask(V, t, I), not act_Ask(V, f, I), val(V), astep(I).\n"
                    "{act_Tell(V, B, I)} :- val(V), boolean(B), astep(I).\n"
                    ":- act_Tell(V, X1, I), act_Tell(V, X2, I), X1 != X2.\n"
                    ":- not act_Tell(V, t, I), not act_Tell(V, f, I), val(V), astep(I).\n"
                    ":- act_Ask(V, t, I), act_Ask(W, t, I), V != W.\n"
                    ":- act_Tell(V, t, I), act_Tell(W, t, I), V != W.\n"
                    ":- act_Ask(V, t, I), act_Tell(V, t, I).\n")
    with pytest.raises(AssumptionViolation) as caught:
        compile_flat(load_lpmln([path]), 0.95)
    assert caught.value.message.startswith("Assumption 1 violated: actions Ask(a) and Tell(b) are executed together")
    assert (f"{path}:18:1: `#false :- act_Ask(V,t,I); act_Tell(V,t,I).` does not forbid Ask(a) and Tell(b) "
            "together: its atoms share the variable V, so it forbids only the instances where they agree"
            ) in caught.value.notes


def test_a_derived_unread_action_without_value_is_none() -> None:
    program = parse_lpmln(BASE + NOACT, "noact.lpmln")
    assert ("act_noact", 1) in program.idle_predicates
    model = compile_flat(program, 0.95)
    assert model.actions == ("none",)
    assert any("action noact is derived by rules, never chosen, and read by no rule" in n for n in model.notes)


@pytest.mark.parametrize("rule", [
    "{act_Stay(I)} :- astep(I).",                              # chosen: an action of the agent
    "act_Stay(I) :- astep(I). utility(-1, I+1, s) :- act_Stay(I).",  # read: it costs
    "0.5 act_Stay(I) :- astep(I).",                            # weighted: it changes the weights
])
def test_other_actions_without_value_stay_actions(rule: str) -> None:
    program = parse_lpmln(BASE + rule, "stay.lpmln")
    assert ("act_Stay", 1) not in program.idle_predicates


def test_init_file_is_the_init_part(tmp_path: Path) -> None:
    inline = tmp_path / "inline.lpmln"
    inline.write_text(BASE + NAIVE_CHOICES + "#program init.\n" + INIT)
    naive_file = tmp_path / "naive.lpmln"
    naive_file.write_text(BASE + NAIVE_CHOICES)
    init = tmp_path / "init.lpmln"
    init.write_text(INIT)
    with_file = load_lpmln([naive_file], init=[init], at_most_one_action=True)
    assert with_file.has_init
    a = compile_flat(with_file, 0.95)
    b = compile_flat(load_lpmln([inline], at_most_one_action=True), 0.95)
    _same(a, b)
    assert a.initial.tolist() == [1.0, 0.0]


def test_a_group_with_other_states_is_refused(tmp_path: Path) -> None:
    noaction, actions, _ = _folder(tmp_path, with_init=False)
    (actions / "push.lpmln").write_text(BASE + PUSH + ":- fl_X(a, 0).\n")
    with pytest.raises(InputError, match=r"the states of the action group .*push.lpmln differ from those of "
                                         r".*noaction.lpmln: state \{X=a\} is only in the program without actions"):
        compile_action_groups(noaction, actions, 0.95)


def test_an_action_two_groups_define_differently_is_refused(tmp_path: Path) -> None:
    noaction, actions, _ = _folder(tmp_path, with_init=False)
    (actions / "push2.lpmln").write_text(BASE + PUSH.replace("utility(-1", "utility(-3"))
    with pytest.raises(InputError, match=r"action Push is defined by two action groups"):
        compile_action_groups(noaction, actions, 0.95)


def test_an_action_dir_without_programs_is_refused(tmp_path: Path) -> None:
    (tmp_path / "actions").mkdir()
    (tmp_path / "actions" / "out.txt").write_text("")
    (tmp_path / "noaction.lpmln").write_text(BASE)
    with pytest.raises(UsageError, match=r"holds no \.lpmln file"):
        compile_action_groups(tmp_path / "noaction.lpmln", tmp_path / "actions", 0.95)
    with pytest.raises(UsageError, match="is not a directory"):
        compile_action_groups(tmp_path / "noaction.lpmln", tmp_path / "missing", 0.95)


def test_cli_grouped_layout(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    noaction, actions, init = _folder(tmp_path)
    out = tmp_path / "m.pomdp"
    assert main(["compile", str(noaction), "--action-dir", str(actions), "--init", str(init), "-o", str(out),
                 "--method", "enumerate"]) == 0
    assert "wrote" in capsys.readouterr().err
    text = out.read_text()
    assert "# |S| = 2, |A| = 3, |O| = 3" in text
    assert main(["compile", str(noaction), "--action-dir", str(actions), "-o", str(tmp_path / "m.pomdpx")]) == 1
    assert "the grouped layout (--action-dir) gives a flat model" in capsys.readouterr().err
    assert main(["compile", str(noaction), str(noaction), "--action-dir", str(actions), "-o", str(out)]) == 1
    assert "with --action-dir, INPUT is the one program without actions" in capsys.readouterr().err


def test_cli_at_most_one_action_and_init(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    naive_file = tmp_path / "naive.lpmln"
    naive_file.write_text(BASE + NAIVE_CHOICES)
    init = tmp_path / "init.lpmln"
    init.write_text(INIT)
    out = tmp_path / "m.json"
    assert main(["compile", str(naive_file), "-o", str(out), "-q"]) == 1
    assert "or compile with --at-most-one-action" in capsys.readouterr().err
    assert main(["compile", str(naive_file), "--at-most-one-action", "--init", str(init), "-o", str(out)]) == 0
    assert "3 actions" in capsys.readouterr().err


def test_init_file_needs_lpmln_input(tmp_path: Path) -> None:
    pbcp = tmp_path / "d.pbcp"
    pbcp.write_text(":- constants F :: inertialFluent.\n")
    with pytest.raises(UsageError, match="--init names an LPMLN file with D_init"):
        load_program([pbcp], init=[tmp_path / "init.lpmln"])


def test_at_most_one_action_with_two_action_facts_says_so(tmp_path: Path) -> None:
    path = tmp_path / "all.lpmln"
    path.write_text(BASE + PUSH + LOOK + NOACT)
    with pytest.raises(InputError) as caught:
        compile_flat(load_lpmln([path], at_most_one_action=True), 0.95)
    assert caught.value.message.startswith("D1 has no stable model")
    assert any(n.startswith("--at-most-one-action is in effect") for n in caught.value.notes)
