"""The translation of each kind of law (the paper's Figure 1, the table in pbcp_dd/lang/pbcp/laws.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from pbcp_dd.errors import UsageError
from pbcp_dd.lang.lpmln import parse_lpmln
from pbcp_dd.lang.pbcp import parse_pbcp, program_of, translate_files
from pbcp_dd.lang.pbcp.translate import translate_programs
from tests.conftest import DIALOG_PBCP, ELABORATIONS, ENCODINGS, TIGER_PBCP, TWO_TIGERS_PBCP

ROCKSAMPLE = ENCODINGS / "rocksample" / "rocksample.pbcp"

DECLARATIONS = """\
:- sorts door.
:- objects Left, Right :: door.
:- constants Pos :: inertialFluent(door); Open(door), Listen :: exogenousAction; Pf_L :: pf;
    Heard :: observation(door); Init :: initpf(door); Noise :: rigid; Lit :: sdFluent; Simple :: simpleFluent;
    Level :: rigid(door).
:- variables d, d1 :: door.
caused Lit if Pos = Left. caused ~Lit if Pos = Right. caused Simple after Listen. caused ~Simple after Open(d).
caused Init = {Left: 1/2, Right: 1/2}. caused Pf_L = {true: 0.85, false: 0.15}. caused Level = Left.
"""


def law_rules(law: str, constants: dict[str, str] | None = None) -> list[str]:
    """The rules generated for `law` (the lines after its comment)."""
    program = parse_pbcp(DECLARATIONS + law + "\n", "t.pbcp")
    translation = translate_programs([program], constants or {})
    lines = translation.text.splitlines()
    line = DECLARATIONS.count("\n") + 1
    start = next(i for i, text in enumerate(lines) if text.startswith(f"% t.pbcp:{line}:"))
    rules = []
    for text in lines[start + 1:]:
        if text.startswith("%") or not text:
            break
        rules.append(text)
    return rules


@pytest.mark.parametrize(("law", "expected"), [
    # static law: i:F <- i:G for every step
    ("caused Pos = Left if Noise & Lit.",
     ["fl_Pos(left,X_I) :- pbcp_step(X_I), rigid_Noise(t), fl_Lit(t,X_I)."]),
    # fluent dynamic law: i+1:F <- i+1:G & i:H
    ("caused Pos = d if ~Lit after Open(d) & Pf_L.",
     ["fl_Pos(X_u_d,X_I+1) :- pbcp_astep(X_I), pbcp_sort_door(X_u_d), fl_Lit(f,X_I+1), act_Open(X_u_d,t,X_I), pf_Pf_L(t,X_I)."]),
    # observation law
    ("observed Heard = d1 if Pos = d after Listen & ~Pf_L where d != d1.",
     ["obs_Heard(X_u_d1,X_I+1) :- pbcp_astep(X_I), pbcp_sort_door(X_u_d1), pbcp_sort_door(X_u_d), fl_Pos(X_u_d,X_I+1), "
      "act_Listen(t,X_I), pf_Pf_L(f,X_I), X_u_d != X_u_d1."]),
    # pf declaration with a rigid condition: ln(p): i:c=v <- F, through one atom that says the
    # declaration applies (so that a disjunctive condition does not repeat the weights)
    ("caused Pf_L = {true: 6/10, false: 4/10} if Noise | Level = Right unless ab.",
     ["pbcp_applies(2, pf_Pf_L, (), (), X_I) :- pbcp_astep(X_I), rigid_Noise(t), not pbcp_ab_ab(X_I).",
      "pbcp_applies(2, pf_Pf_L, (), (), X_I) :- pbcp_astep(X_I), rigid_Level(right), not pbcp_ab_ab(X_I).",
      "@log(3/5) pf_Pf_L(t,X_I) :- pbcp_applies(2, pf_Pf_L, (), (), X_I).",
      "@log(2/5) pf_Pf_L(f,X_I) :- pbcp_applies(2, pf_Pf_L, (), (), X_I)."]),
    ("caused Pf_L = {true: 0.5, false: 0.5} if Level = d where d != Right.",
     ["pbcp_applies(2, pf_Pf_L, (), (X_u_d,), X_I) :- pbcp_astep(X_I), pbcp_sort_door(X_u_d), rigid_Level(X_u_d), X_u_d != right.",
      "@log(1/2) pf_Pf_L(t,X_I) :- pbcp_applies(2, pf_Pf_L, (), (X_u_d,), X_I).",
      "@log(1/2) pf_Pf_L(f,X_I) :- pbcp_applies(2, pf_Pf_L, (), (X_u_d,), X_I)."]),
    # utility law: utility(v, i+1, id, variables) <- i+1:F & i:G
    ("reward -100 if Pos = d after Open(d).",
     ["utility(-100, X_I+1, 0, (X_u_d,)) :- pbcp_astep(X_I), pbcp_sort_door(X_u_d), fl_Pos(X_u_d,X_I+1), act_Open(X_u_d,t,X_I)."]),
    ("reward 1/4 after Listen.", ['utility("1/4", X_I+1, 0, ()) :- pbcp_astep(X_I), act_Listen(t,X_I).']),
    # abbreviations
    ("default Pos = Left.", ["{fl_Pos(left,X_I)} :- pbcp_step(X_I)."]),
    ("nonexecutable Open(d) if Pos = d.",
     [":- pbcp_astep(X_I), pbcp_sort_door(X_u_d), act_Open(X_u_d,t,X_I), fl_Pos(X_u_d,X_I)."]),
    ("caused Pos = Left after Listen unless ab.",
     ["fl_Pos(left,X_I+1) :- pbcp_astep(X_I), act_Listen(t,X_I), not pbcp_ab_ab(X_I+1)."]),
    ("exogenous Pos.", ["{fl_Pos(X_V,X_I)} :- pbcp_step(X_I), pbcp_sort_door(X_V)."]),
    ("inertial Simple.", ["{fl_Simple(X_V,X_I+1)} :- fl_Simple(X_V,X_I), pbcp_sort_boolean(X_V), pbcp_astep(X_I)."]),
    # disjunction in the body: one rule per disjunct; negation by De Morgan
    ("caused Pos = Left after Listen | not (Lit & Noise).",
     ["fl_Pos(left,X_I+1) :- pbcp_astep(X_I), act_Listen(t,X_I).",
      "fl_Pos(left,X_I+1) :- pbcp_astep(X_I), not fl_Lit(t,X_I).",
      "fl_Pos(left,X_I+1) :- pbcp_astep(X_I), not rigid_Noise(t)."]),
    ("caused false if Heard = d & Pos = d.",
     [":- pbcp_step(X_I), pbcp_sort_door(X_u_d), obs_Heard(X_u_d,X_I), fl_Pos(X_u_d,X_I)."]),
    ("noconcurrency.", [":- pbcp_astep(X_I), 2 { act_Open(Y0,t,X_I) : pbcp_sort_door(Y0); act_Listen(t,X_I) }."]),
    # an action at every step i < m: some action is true (an auxiliary atom per step, which
    # must hold), and at most one (the rule of noconcurrency)
    ("exactly one action.",
     ["pbcp_some_action(X_I) :- pbcp_astep(X_I), pbcp_sort_door(Y0), act_Open(Y0,t,X_I).",
      "pbcp_some_action(X_I) :- pbcp_astep(X_I), act_Listen(t,X_I).",
      ":- pbcp_astep(X_I), not pbcp_some_action(X_I).",
      ":- pbcp_astep(X_I), 2 { act_Open(Y0,t,X_I) : pbcp_sort_door(Y0); act_Listen(t,X_I) }."]),
    ("at least one action.",
     ["pbcp_some_action(X_I) :- pbcp_astep(X_I), pbcp_sort_door(Y0), act_Open(Y0,t,X_I).",
      "pbcp_some_action(X_I) :- pbcp_astep(X_I), act_Listen(t,X_I).",
      ":- pbcp_astep(X_I), not pbcp_some_action(X_I)."]),
])
def test_law_translation(law: str, expected: list[str]) -> None:
    assert law_rules(law) == expected


def test_initial_laws_go_to_d_init() -> None:
    program = parse_pbcp(DECLARATIONS + "initially Pos = d if Init = d.\n", "t.pbcp")
    text = translate_programs([program], {}).text
    init = text.split("#program init.")[1]
    assert "@log(1/2) initpf_Init(left,0) :- pbcp_applies(0, initpf_Init, (), (), 0)." in init
    assert ":- not fl_Pos(X_u_d,0), pbcp_sort_door(X_u_d), initpf_Init(X_u_d,0)." in init
    assert "initpf_Init" not in text.split("#program init.")[0]


def test_implicit_rules_of_each_kind() -> None:
    text = translate_programs([parse_pbcp(DECLARATIONS, "t.pbcp")], {}).text
    for rule in [
        "{fl_Pos(V,0)} :- pbcp_sort_door(V).",                       # regular fluents start anywhere
        "{fl_Pos(V,I+1)} :- fl_Pos(V,I), pbcp_astep(I).",            # inertialFluent
        ":- fl_Pos(V1,I), fl_Pos(V2,I), V1 != V2.",                   # uniqueness
        ":- pbcp_step(I), not fl_Pos(V,I) : pbcp_sort_door(V).",      # existence
        "{act_Listen(t,I); act_Listen(f,I)} :- pbcp_astep(I).",       # actions are exogenous
        "{obs_Heard(na,I)} :- pbcp_step(I).",                        # NA by default
        "rigid_Noise(f) :- not rigid_Noise(t).",                     # Boolean rigid: false unless caused
    ]:
        assert rule in text, rule
    assert "{fl_Lit(V,0)}" not in text and "{fl_Simple(V,I+1)}" not in text  # sd, simple: no choice


def test_parameters_objects_and_sizes() -> None:
    program = parse_pbcp(":- parameters n = 3, acc = 0.7.\n:- sorts item.\n"
                         ":- objects Coffee, Coke if n >= 2, Tea if n >= 4, i(4..(n+1)) :: item.\n"
                         ":- constants P :: pf(item).\n:- variables i, j :: item.\n"
                         "caused P = {i: 1 / size(item)}.\n", "t.pbcp")
    text = translate_programs([program], {}).text
    assert "pbcp_sort_item(coffee; coke; i(4))." in text
    assert "pbcp_applies(0, pf_P, (), (), X_I) :- pbcp_astep(X_I)." in text
    assert "@log(1/3) pf_P(X_u_i,X_I) :- pbcp_applies(0, pf_P, (), (), X_I), pbcp_sort_item(X_u_i)." in text
    assert "pbcp_sort_item(coffee; coke; tea; i(4); i(5))." in translate_programs([program], {"n": "4"}).text
    with pytest.raises(UsageError, match="no parameter m_items"):
        translate_programs([program], {"m_items": "2"})


def test_an_elaboration_file_may_change_a_parameter() -> None:
    base = parse_pbcp(":- parameters n = 2.\n:- sorts s.\n:- objects i(1..n) :: s.\n"
                      ":- constants F :: inertialFluent(s).\n", "base.pbcp")
    elaboration = parse_pbcp(":- parameters n = 3.\n", "more.pbcp")
    assert "pbcp_sort_s(i(1); i(2); i(3))." in translate_programs([base, elaboration], {}).text
    assert "pbcp_sort_s(i(1); i(2))." in translate_programs([base, elaboration], {"n": "2"}).text


def test_comments_name_the_law() -> None:
    program = parse_pbcp(DECLARATIONS + "reward -1 after Listen.\n", "t.pbcp")
    assert "% t.pbcp:9: reward -1 after Listen." in translate_programs([program], {}).text


def test_exactly_one_action_beside_noconcurrency() -> None:
    """Both laws: each emits its own copy of the at-most-one constraint (a hard rule twice is
    the same hard rule), each located at its law; nothing else is repeated."""
    program = parse_pbcp(DECLARATIONS + "noconcurrency.\nexactly one action.\n", "t.pbcp")
    translation = translate_programs([program], {})
    lines = translation.text.splitlines()
    at_most = ":- pbcp_astep(X_I), 2 { act_Open(Y0,t,X_I) : pbcp_sort_door(Y0); act_Listen(t,X_I) }."
    numbers = [number for number, line in enumerate(lines, start=1) if line == at_most]
    assert [translation.span_of(n).line for n in numbers] == [9, 10]  # type: ignore[union-attr]
    assert lines.count(":- pbcp_astep(X_I), not pbcp_some_action(X_I).") == 1


def test_exactly_one_action_is_schematic_over_every_argument_sort() -> None:
    program = parse_pbcp(":- sorts item; room.\n:- objects Coffee :: item; R1, R2 :: room.\n"
                         ":- constants Deliver(item, room), Wait :: exogenousAction; F :: inertialFluent.\n"
                         "exactly one action.\n", "t.pbcp")
    text = translate_programs([program], {}).text
    assert ("pbcp_some_action(X_I) :- pbcp_astep(X_I), pbcp_sort_item(Y0), pbcp_sort_room(Y1), "
            "act_Deliver(Y0,Y1,t,X_I).") in text
    assert "pbcp_some_action(X_I) :- pbcp_astep(X_I), act_Wait(t,X_I)." in text


def test_uniqueness_of_a_large_domain_is_one_count() -> None:
    """Past 32 values, "one value at a time" is one #count (linear when grounded), not a rule
    per pair of values; up to 32 the pairwise rule stays (the explanations read it)."""
    def uniqueness(cells: int) -> list[str]:
        text = translate_programs([parse_pbcp(f":- sorts cell.\n:- objects 1..{cells} :: cell.\n"
                                              ":- constants Pos :: inertialFluent(cell); Go :: exogenousAction.\n",
                                              "t.pbcp")], {}).text
        return [line for line in text.splitlines() if "V1 != V2" in line or "#count" in line]
    assert uniqueness(32) == [":- fl_Pos(V1,I), fl_Pos(V2,I), V1 != V2."]
    assert uniqueness(33) == [":- pbcp_step(I), #count { V : fl_Pos(V,I) } >= 2."]


@pytest.mark.parametrize("paths", [[TIGER_PBCP], [TWO_TIGERS_PBCP], [DIALOG_PBCP], [ROCKSAMPLE, ROCKSAMPLE.with_name("map_3_2.pbcp")],
                                   *([DIALOG_PBCP, path] for path in ELABORATIONS.values())],
                         ids=lambda paths: "+".join(Path(p).stem for p in paths))
def test_the_text_is_the_program_the_grounder_gets(paths: list[Path]) -> None:
    """`pbcp-dd translate` writes the rules as text, the grounder gets their AST: read back by
    the LPMLN front end, the text gives the same statements and weights."""
    translation = translate_files(paths, {"n_items": "4"} if DIALOG_PBCP in paths else {})
    program = program_of(translation)
    read = parse_lpmln(translation.text, translation.label)
    assert [str(s) for s in read.statements] == [str(s) for s in program.statements]
    assert [(r.index, r.weight, r.text, r.probability) for r in read.soft_rules] == \
        [(r.index, r.weight, r.text, r.probability) for r in program.soft_rules]
    assert len(program.statements) > 10 and program.soft_rules


REWARD_TABLES = """\
:- parameters price = 0.5, cost(1) = 2, cost(2) = 5, cost(3) = 1/4.
:- sorts level.
:- objects 1..3 :: level.
:- constants L :: inertialFluent(level); Go(level) :: exogenousAction.
:- variables n, n' :: level.
noconcurrency.
caused L = n after Go(n).
reward -cost(n) after Go(n).
reward price * n if L = n.
reward 1 / n after L = n & Go(n') where n != n'.
"""


@pytest.mark.parametrize("method", ["symbolic", "enumerate"])
def test_rewards_with_tables_and_fractions_of_variables(tmp_path: Path, method: str) -> None:
    """Rewards that clingo's integer arithmetic cannot compute (a table, a fraction, a
    division) are computed exactly by the translator for every binding of their variables."""
    from fractions import Fraction

    from pbcp_dd.compile import compile_flat
    from pbcp_dd.frontend import load_program

    path = tmp_path / "levels.pbcp"
    path.write_text(REWARD_TABLES)
    model = compile_flat(load_program([path]), 0.9, method=method)
    reward = model.expected_reward_a_s()
    cost = {1: Fraction(2), 2: Fraction(5), 3: Fraction(1, 4)}
    for a, action in enumerate(model.actions):
        for s, state in enumerate(model.states):
            level = int(dict(state)["L"])
            expected = Fraction(0)
            if action.startswith("Go"):
                target = int(action.split("(")[1].rstrip(")"))
                expected = -cost[target] + Fraction(1, 2) * target + (Fraction(1, level) if target != level else 0)
            else:
                expected = Fraction(1, 2) * level
            assert reward[a, s] == pytest.approx(float(expected), abs=1e-12), (action, state)
