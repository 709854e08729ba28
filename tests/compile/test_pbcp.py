"""pBC+ descriptions compile to the POMDPs of their LPMLN twins; the elaborations of
Section 4 change exactly what the paper says; rigid constants and `unless`."""

from __future__ import annotations

from pathlib import Path

import pytest

from pbcp_dd.compile import METHODS, compile_flat
from pbcp_dd.errors import AssumptionViolation, PbcpError
from pbcp_dd.frontend import load_program
from pbcp_dd.model.flat import FlatPomdp
from tests.conformance import assert_same_model
from tests.conftest import (
    BUSY_LPMLN,
    DIALOG,
    DIALOG_PBCP,
    ELABORATIONS,
    TIGER,
    TIGER_PBCP,
    TWO_TIGERS,
    TWO_TIGERS_PBCP,
)

PAPER = {"n_items": "4", "n_persons": "3", "n_rooms": "3"}



@pytest.mark.parametrize(("pbcp", "lpmln"), [(TIGER_PBCP, TIGER), (TWO_TIGERS_PBCP, TWO_TIGERS)], ids=["tiger", "two_tigers"])
@pytest.mark.parametrize("method", METHODS)
def test_twins_compile_to_the_same_model(pbcp: Path, lpmln: Path, method: str) -> None:
    assert_same_model(compile_flat(load_program([pbcp]), 0.95, method), compile_flat(load_program([lpmln]), 0.95, method), exact=True)


@pytest.mark.parametrize("size", [(2, 2, 2), (2, 3, 2), (3, 2, 3), (4, 3, 2)], ids=lambda s: f"{s[0]}i{s[1]}p{s[2]}r")
def test_dialog_twins(size: tuple[int, int, int]) -> None:
    constants = dict(zip(("n_items", "n_persons", "n_rooms"), map(str, size), strict=True))
    a = compile_flat(load_program([DIALOG_PBCP], constants), 0.9)
    b = compile_flat(load_program([DIALOG], constants), 0.9)
    assert_same_model(a, b, exact=True)


def test_dialog_parameters_from_the_command_line() -> None:
    constants = {"r": "50", "c1": "1", "item_odds": "3", "n_items": "3"}
    a = compile_flat(load_program([DIALOG_PBCP], constants), 0.9)
    b = compile_flat(load_program([DIALOG], constants), 0.9)
    assert_same_model(a, b, exact=True)
    which = a.actions.index("WhichItem")
    assert min(r for (x, _, _), r in a.reward_a_s_s2.as_dict().items() if x == which) == -1.0
    heard = [p for x, _, _, p in a.obs_a_s2_o.items() if x == which and 0.5 < p < 1]  # 1: NA after the end
    assert heard and all(p == pytest.approx(3 / 5, abs=1e-12) for p in heard)


def _item_answers(model: FlatPomdp, item: str) -> dict[str, float]:
    """O(WhichItem, s2, ·) for a non-terminated s2 with ItemReq = item, by heard item."""
    which = model.actions.index("WhichItem")
    s2 = next(i for i, s in enumerate(model.states) if dict(s)["ItemReq"] == item and dict(s)["Terminated"] == "f")
    return {dict(model.observations[o])["ItemObs"]: p for a, s, o, p in model.obs_a_s2_o.items() if a == which and s == s2}


def test_the_paper_s_distribution_of_item_answers() -> None:
    model = compile_flat(load_program([DIALOG_PBCP], PAPER), 0.9)
    answers = _item_answers(model, "coffee")
    assert answers == pytest.approx({"coffee": 0.7, "coke": 0.1, "cookies": 0.1, "burger": 0.1}, abs=1e-12)


def test_elaboration_1_unavailable_item() -> None:
    base = compile_flat(load_program([DIALOG_PBCP], PAPER), 0.9)
    model = compile_flat(load_program([DIALOG_PBCP, ELABORATIONS["unavailable"]], PAPER), 0.9)
    assert base.sizes == (72, 50, 13)
    assert model.sizes == (54, 40, 12)  # coke is gone from states, actions and observations
    assert not any("coke" in name for name in model.actions)
    # the paper's 0.78 / 0.11 / 0.11, exactly 7/9 and 1/9
    assert _item_answers(model, "coffee") == pytest.approx({"coffee": 7 / 9, "cookies": 1 / 9, "burger": 1 / 9}, abs=1e-12)
    assert model.initial.sum() == pytest.approx(1.0) and max(model.initial) == pytest.approx(1 / 27)


def test_elaboration_2_interchangeability_rewards() -> None:
    base = compile_flat(load_program([DIALOG_PBCP], PAPER), 0.9)
    model = compile_flat(load_program([DIALOG_PBCP, ELABORATIONS["interchangeable"]], PAPER), 0.9)
    assert model.sizes == base.sizes
    start = next(i for i, s in enumerate(model.states)
                 if s == (("ItemReq", "coffee"), ("PersonReq", "alice"), ("RoomReq", "r1"), ("Terminated", "f")))
    rewards, base_rewards = model.expected_reward_a_s(), base.expected_reward_a_s()
    extra = {name: rewards[i, start] - base_rewards[i, start] for i, name in enumerate(model.actions)}
    assert extra["Deliver(coke,alice,r1)"] == pytest.approx(5)
    assert extra["Deliver(cookies,alice,r1)"] == pytest.approx(1)
    assert extra["Deliver(burger,alice,r1)"] == pytest.approx(-3)
    assert extra["Deliver(coffee,alice,r1)"] == 0  # the right item: no interchangeability reward
    bob = next(i for i, s in enumerate(model.states)
               if s == (("ItemReq", "coffee"), ("PersonReq", "bob"), ("RoomReq", "r1"), ("Terminated", "f")))
    assert rewards[model.actions.index("Deliver(coke,bob,r1)"), bob] == base_rewards[base.actions.index("Deliver(coke,bob,r1)"), bob]
    assert model.trans_a_s_s2.max_abs_difference(base.trans_a_s_s2) == 0
    assert model.obs_a_s2_o.max_abs_difference(base.obs_a_s2_o) == 0


def test_elaboration_3_noise() -> None:
    noisy = compile_flat(load_program([DIALOG_PBCP, ELABORATIONS["noise"]], PAPER), 0.9)
    assert _item_answers(noisy, "coke") == pytest.approx(
        {"coke": 6 / 10, "coffee": 4 / 30, "cookies": 4 / 30, "burger": 4 / 30}, abs=1e-12)
    # without noise the defeasible distribution of dialog.pbcp is back: the same POMDP
    quiet = compile_flat(load_program([DIALOG_PBCP, ELABORATIONS["noise"]], {**PAPER, "noisy": "0"}), 0.9)
    assert_same_model(quiet, compile_flat(load_program([DIALOG_PBCP], PAPER), 0.9), exact=True)


@pytest.mark.parametrize("elaboration", sorted(ELABORATIONS))
def test_elaborations_agree_across_methods(elaboration: str) -> None:
    program = load_program([DIALOG_PBCP, ELABORATIONS[elaboration]], {"n_items": "4", "n_persons": "2", "n_rooms": "2"})
    assert_same_model(compile_flat(program, 0.9, "symbolic"), compile_flat(program, 0.9, "compositional"))


# --- an action at every step: `exactly one action.` and the busy dialog -------------------------

BUSY = ELABORATIONS["busy"]
SIZES_4I3P2R = {"n_items": "4", "n_persons": "3", "n_rooms": "2"}


def _action_rows(model: FlatPomdp, action: str) -> tuple[dict, dict, dict]:
    """T, O and R of one action by state indices (the action's own index dropped)."""
    a = model.actions.index(action)
    return tuple({key[1:]: value for key, value in getattr(model, name).as_dict().items() if key[0] == a}  # type: ignore[return-value]
                 for name in ("trans_a_s_s2", "obs_a_s2_o", "reward_a_s_s2"))


@pytest.mark.parametrize(("constants", "sizes"), [({}, (16, 17, 9)), (SIZES_4I3P2R, (48, 36, 12))],
                         ids=["2i2p2r", "4i3p2r"])
def test_busy_dialog_has_no_idle_action(constants: dict[str, str], sizes: tuple[int, int, int]) -> None:
    base = compile_flat(load_program([DIALOG_PBCP], constants), 0.9)
    busy = compile_flat(load_program([DIALOG_PBCP, BUSY], constants), 0.9)
    assert busy.sizes == sizes and base.sizes == (sizes[0], sizes[1] + 1, sizes[2])
    assert "none" in base.actions and busy.actions == tuple(a for a in base.actions if a != "none")
    assert (busy.states, busy.observations) == (base.states, base.observations)
    assert abs(busy.initial - base.initial).max() == 0
    for action in busy.actions:  # the other actions are untouched
        assert _action_rows(busy, action) == _action_rows(base, action), action


@pytest.mark.parametrize("size", [(2, 2, 2), (4, 3, 2)], ids=lambda s: f"{s[0]}i{s[1]}p{s[2]}r")
def test_busy_dialog_twins(size: tuple[int, int, int]) -> None:
    """busy.pbcp after dialog.pbcp and busy.lpmln after dialog.lpmln: the same POMDP."""
    constants = dict(zip(("n_items", "n_persons", "n_rooms"), map(str, size), strict=True))
    pbcp = compile_flat(load_program([DIALOG_PBCP, BUSY], constants), 0.9)
    lpmln = compile_flat(load_program([DIALOG, BUSY_LPMLN], constants), 0.9)
    assert_same_model(pbcp, lpmln, exact=True)
    assert "none" not in lpmln.actions


@pytest.mark.slow
def test_busy_dialog_methods_agree() -> None:
    """All three methods give the busy 2i2p2r model entry by entry (the enumeration: ~20 s)."""
    program = load_program([DIALOG_PBCP, BUSY])
    enumerated = compile_flat(program, 0.9, "enumerate")
    assert enumerated.sizes == (16, 17, 9)
    assert_same_model(enumerated, compile_flat(program, 0.9, "compositional"), exact=True)
    assert_same_model(enumerated, compile_flat(program, 0.9, "symbolic"))
    assert_same_model(enumerated, compile_flat(load_program([DIALOG, BUSY_LPMLN]), 0.9, "compositional"), exact=True)


@pytest.mark.parametrize("constants", [{}, SIZES_4I3P2R], ids=["2i2p2r", "4i3p2r"])
def test_busy_dialog_factored(constants: dict[str, str]) -> None:
    from pbcp_dd.compile.factor import factored_model
    from pbcp_dd.compile.symbolic import SymbolicCompilation
    from pbcp_dd.model.factored import check_factored, flatten
    compilation = SymbolicCompilation(load_program([DIALOG_PBCP, BUSY], constants))
    flat = compilation.flat(0.9)
    factored = factored_model(compilation, 0.9)
    check_factored(factored)
    assert factored.state_space_size == len(flat.states)
    assert_same_model(flat, flatten(factored, flat.states, flat.observations, flat.filled_observation_rows))


def test_busy_dialog_pomdpx_from_the_command_line(tmp_path: Path) -> None:
    from pbcp_dd.cli import main

    out = tmp_path / "busy.pomdpx"
    assert main(["compile", str(DIALOG_PBCP), str(BUSY), "--factored", "-o", str(out), "-q"]) == 0
    text = out.read_text(encoding="utf-8")
    actions = text.split('<ActionVar vname="action"><ValueEnum>')[1].split("<")[0].split()
    assert len(actions) == 17 and "none" not in actions


TIGER_WITHOUT_IDLE = "nonexecutable ~Listen & ~Open(Left) & ~Open(Right).\n"


@pytest.mark.parametrize("replacement", ["exactly one action.\n", "at least one action.\n",
                                         "exactly one action.\nnoconcurrency.\n"],
                         ids=["exactly", "at-least", "exactly-and-noconcurrency"])
@pytest.mark.parametrize("method", METHODS)
def test_exactly_one_action_is_the_tiger_s_hand_written_constraint(tmp_path: Path, replacement: str, method: str) -> None:
    """tiger.pbcp rules out `none` by hand (a nonexecutable law over every action); the law
    says the same, with or without noconcurrency beside it."""
    text = TIGER_PBCP.read_text(encoding="utf-8")
    assert TIGER_WITHOUT_IDLE in text
    path = tmp_path / "tiger.pbcp"
    path.write_text(text.replace(TIGER_WITHOUT_IDLE, replacement), encoding="utf-8")
    reference = compile_flat(load_program([TIGER_PBCP]), 0.95, method)
    assert "none" not in reference.actions
    assert_same_model(compile_flat(load_program([path]), 0.95, method), reference, exact=True)


STUCK = """\
:- constants F :: inertialFluent; A, B :: exogenousAction.
exactly one action.
caused F after A.
nonexecutable A if F.
nonexecutable B if F.
"""


@pytest.mark.parametrize("method", METHODS)
def test_a_state_that_allows_no_action_is_reported(tmp_path: Path, method: str) -> None:
    """With `exactly one action` a state where every action is nonexecutable has no
    transition at all (Definition 1 leaves T undefined there): the Assumption 2 violation of
    any action that some state does not allow, naming the state and the first action."""
    path = tmp_path / "stuck.pbcp"
    path.write_text(STUCK, encoding="utf-8")
    with pytest.raises(AssumptionViolation) as caught:
        compile_flat(load_program([path]), 0.9, method)
    message = ("error: Assumption 2 violated: state {F=t}, action A have no successor state\n"
               "  note: this law rules out every successor (whatever the other laws say):\n"
               f"  note: {path}:4:1: nonexecutable A if F.\n"
               f"  note: {path}:4:1 is a precondition on a fluent, but the paper's POMDPs need every action to be "
               "executable in every state (Assumption 2): let A have no effect where F holds, and a cost there: replace "
               "the law by `reward -c after A & F.` (c the cost of trying), and add `& ~F` to the `after` part of the "
               f"laws that give A an effect ({path}:3:1)")
    assert caught.value.render() == message
    # the same report as for one nonexecutable action, with or without `exactly one action`
    for text in (STUCK.replace("nonexecutable B if F.\n", ""),
                 STUCK.replace("exactly one action.", "noconcurrency.").replace("nonexecutable B if F.\n", "")):
        path.write_text(text, encoding="utf-8")
        with pytest.raises(AssumptionViolation) as caught:
            compile_flat(load_program([path]), 0.9, method)
        assert caught.value.render() == message
    path.write_text(STUCK.replace("nonexecutable A if F.\nnonexecutable B if F.\n", ""), encoding="utf-8")
    assert compile_flat(load_program([path]), 0.9, method).actions == ("A", "B")


# --- rigid constants and Assumption 4 --------------------------------------------------------

RIGID = """\
:- constants F :: inertialFluent; A :: exogenousAction; Noise :: rigid; P :: pf; O :: observation.
caused P = {true: 0.9, false: 0.1} unless ab.
caused P = {true: 0.6, false: 0.4} if Noise.
caused ab if Noise.
observed O if F after A & P.
observed ~O if F after A & ~P.
"""


def _observation_probability(text: str, tmp_path: Path, method: str) -> float:
    path = tmp_path / "rigid.pbcp"
    path.write_text(text, encoding="utf-8")
    model = compile_flat(load_program([path]), 0.9, method)
    action = model.actions.index("A")
    true_state = model.states.index((("F", "t"),))
    heard_true = model.observations.index((("O", "t"),))
    return model.obs_a_s2_o.as_dict().get((action, true_state, heard_true), 0.0)


@pytest.mark.parametrize("method", METHODS)
def test_a_rigid_constant_selects_the_distribution(tmp_path: Path, method: str) -> None:
    assert _observation_probability(RIGID, tmp_path, method) == pytest.approx(0.9, abs=1e-12)
    assert _observation_probability(RIGID + "caused Noise.\n", tmp_path, method) == pytest.approx(0.6, abs=1e-12)


@pytest.mark.parametrize("method", METHODS)
def test_an_undetermined_rigid_constant_violates_assumption_4(tmp_path: Path, method: str) -> None:
    path = tmp_path / "rigid.pbcp"
    path.write_text(RIGID + "default Noise.\n", encoding="utf-8")
    with pytest.raises(AssumptionViolation) as caught:
        compile_flat(load_program([path]), 0.9, method)
    assert caught.value.assumption == 4
    assert "the rigid constant Noise is not the same in every stable model of D0" in caught.value.message


@pytest.mark.parametrize("method", METHODS)
def test_rigid_atoms_in_lpmln_are_checked_too(tmp_file, method: str) -> None:
    path = tmp_file("""
        astep(0..m-1). step(0..m).
        {fl_F(t, 0); fl_F(f, 0)}. :- fl_F(t, I), fl_F(f, I). :- not fl_F(t, I), not fl_F(f, I), step(I).
        {fl_F(V, I+1)} :- fl_F(V, I), astep(I).
        {rigid_Mode(fast)}. rigid_Mode(slow) :- not rigid_Mode(fast).
    """)
    with pytest.raises(AssumptionViolation) as caught:
        compile_flat(load_program([path]), 0.9, method)
    assert caught.value.assumption == 4 and "Mode" in caught.value.message
    assert caught.value.location is not None and caught.value.location.line == 5


def test_translation_errors_found_after_translation_point_at_the_law(tmp_path: Path) -> None:
    path = tmp_path / "bad.pbcp"
    path.write_text(":- constants F :: inertialFluent; A, B :: exogenousAction.\n"
                    "caused F after A.\n"
                    "reward 1 after A.\n", encoding="utf-8")
    program = load_program([path])
    heads = {name: str(location) for (name, _), location in program.head_locations.items()}
    assert heads["fl_F"].startswith(f"{path}:1:")  # the declaration (its choice rules come first)
    assert heads["utility"].startswith(f"{path}:3:1")
    assert all(location.startswith(str(path)) for name, location in heads.items() if not name.startswith("pbcp_"))
    ground_problem = tmp_path / "undefined.pbcp"
    ground_problem.write_text(":- sorts n.\n:- objects Z, 1 :: n.\n:- variables k :: n.\n"
                              ":- constants A :: exogenousAction; F :: inertialFluent.\n"
                              "caused F after A where k + 1 > 1.\n")  # z + 1 is undefined
    with pytest.raises(PbcpError) as caught:
        compile_flat(load_program([ground_problem]), 0.9)
    assert str(caught.value.location).startswith(f"{ground_problem}:5:1")
    assert "operation undefined" in caught.value.message


def _model_of(tmp_path, text: str, name: str = "case.pbcp"):
    from pbcp_dd.compile import compile_flat
    from pbcp_dd.frontend import load_program

    path = tmp_path / name
    path.write_text(text)
    return compile_flat(load_program([str(path)]), 0.9, "symbolic")


CORRIDOR = """\
:- sorts cell.
:- objects 1..3 :: cell.
:- constants Pos :: inertialFluent(cell); Right :: exogenousAction; Pf :: pf.
:- variables {a}, {b} :: cell.
caused Pf = {{true: 1/2, false: 1/2}}.
caused Pos = {b} after Right & Pos = {a} & Pf where {b} = {a} + 1.
"""


def test_variables_named_like_the_translations_own_do_not_clash(tmp_path) -> None:
    reference = _model_of(tmp_path, CORRIDOR.format(a="c", b="d"), "ref.pbcp")
    for a, b in (("I", "J"), ("V", "W"), ("X_I", "X_V")):
        assert_same_model(reference, _model_of(tmp_path, CORRIDOR.format(a=a, b=b)))


def test_fractional_parameters_in_comparisons_are_exact(tmp_path) -> None:
    model = _model_of(tmp_path, """\
:- parameters thr = 3/2.
:- sorts level.
:- objects 0..3 :: level.
:- constants Level :: inertialFluent(level); Alarm :: sdFluent; Fill :: exogenousAction.
:- variables n, n1 :: level.
noconcurrency.
caused Level = n1 after Fill & Level = n where n1 = n + 1.
caused Alarm if Level = n where n > thr.
caused ~Alarm if Level = n where thr > n.
""")
    assert [(s["Level"], s["Alarm"]) for s in map(dict, model.states)] == [("0", "f"), ("1", "f"), ("2", "t"), ("3", "t")]


def test_a_deterministic_corridor_of_40_cells(tmp_path) -> None:
    """Without a pf constant the conjunction once remembered every subset of cells (minutes,
    gigabytes); each step's own subprogram (exactly one cell) now keeps it small."""
    text = """\
:- sorts cell.
:- objects 1..40 :: cell.
:- constants Pos :: inertialFluent(cell); Left, Right :: exogenousAction.
:- variables c, c1 :: cell.
noconcurrency.
caused Pos = c1 after Right & Pos = c where c1 = c + 1.
caused Pos = c1 after Left & Pos = c where c1 = c - 1.
"""
    from pbcp_dd.compile import compile_flat
    from pbcp_dd.frontend import load_program

    path = tmp_path / "corridor.pbcp"
    path.write_text(text)
    program = load_program([str(path)])
    reference = compile_flat(program, 0.9, "enumerate")
    assert reference.sizes == (40, 3, 1)
    assert_same_model(reference, compile_flat(program, 0.9, "symbolic"))
