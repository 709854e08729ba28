"""Violations of Assumptions 1-3 name the laws involved, with their file:line:col.

Each case is written by hand twice, in pBC+ and in the prototype's LPMLN style, and every
method (enumerate, compositional, symbolic) must give the same, full message: the states
and values of the canonical counterexample, then the laws (for pBC+ the laws of the .pbcp
file, not the lines of its translation) and what goes wrong among them.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from pbcp_dd.cli import main
from pbcp_dd.compile import METHODS, compile_flat
from pbcp_dd.errors import AssumptionViolation, InputError, PbcpError, PbcpWarning
from pbcp_dd.frontend import load_program
from tests.conftest import TIGER, TIGER_PBCP

# a precondition on a fluent: every action must be executable in every state
DOOR_PBCP = """\
% a door that must be open to enter
:- constants
    Open, Inside :: inertialFluent;
    Push, Enter :: exogenousAction.

noconcurrency.
caused Open after Push.
caused Inside after Enter.
nonexecutable Enter if ~Open.
reward 10 if Inside after ~Inside.
"""
DOOR_LPMLN = """\
% a door that must be open to enter
astep(0..m-1).
step(0..m).
boolean(t; f).

:- fl_Open(X1, I), fl_Open(X2, I), X1 != X2.
:- not fl_Open(t, I), not fl_Open(f, I), step(I).
:- fl_Inside(X1, I), fl_Inside(X2, I), X1 != X2.
:- not fl_Inside(t, I), not fl_Inside(f, I), step(I).

{fl_Open(B, 0)} :- boolean(B).
{fl_Inside(B, 0)} :- boolean(B).
{fl_Open(B, I+1)} :- fl_Open(B, I), astep(I).
{fl_Inside(B, I+1)} :- fl_Inside(B, I), astep(I).

{act_Push(I)} :- astep(I).
{act_Enter(I)} :- astep(I).
:- act_Push(I), act_Enter(I).

fl_Open(t, I+1) :- act_Push(I).
fl_Inside(t, I+1) :- act_Enter(I).
:- act_Enter(I), fl_Open(f, I).
utility(10, I+1, inside) :- fl_Inside(t, I+1), fl_Inside(f, I).
"""

# an observed law whose head variable no condition restricts
HEARD_PBCP = """\
% listening reports a door, but the law does not say which
:- sorts door.
:- objects Left, Right :: door.
:- constants
    Tiger :: inertialFluent(door);
    Listen :: exogenousAction;
    Heard :: observation(door).
:- variables d :: door.

observed Heard = d if Tiger = Left after Listen.
reward -1 after Listen.
"""
HEARD_LPMLN = """\
% listening reports a door, but the rule does not say which
astep(0..m-1).
step(0..m).
door(left; right).

:- fl_Tiger(X1, I), fl_Tiger(X2, I), X1 != X2.
:- not fl_Tiger(left, I), not fl_Tiger(right, I), step(I).
:- obs_Heard(X1, I), obs_Heard(X2, I), X1 != X2.
:- not obs_Heard(left, I), not obs_Heard(right, I), not obs_Heard(na, I), step(I).

{fl_Tiger(D, 0)} :- door(D).
{fl_Tiger(D, I+1)} :- fl_Tiger(D, I), astep(I).
{obs_Heard(D, 0)} :- door(D).
{obs_Heard(na, I)} :- step(I).
{act_Listen(I)} :- astep(I).

obs_Heard(D, I+1) :- act_Listen(I), fl_Tiger(left, I+1), door(D).
utility(-1, I+1, listen) :- act_Listen(I).
"""

# an sd fluent that nothing makes false
LAMP_PBCP = """\
% a lamp that is lit when the switch is on; nothing says when it is not lit
:- constants
    Switch :: inertialFluent;
    Lit :: sdFluent;
    Flip :: exogenousAction.

caused Lit if Switch.
caused Switch after Flip & ~Switch.
caused ~Switch after Flip & Switch.
initially ~Switch.
"""
LAMP_LPMLN = """\
% a lamp that is lit when the switch is on; nothing says when it is not lit
astep(0..m-1).
step(0..m).
boolean(t; f).

:- fl_Switch(X1, I), fl_Switch(X2, I), X1 != X2.
:- not fl_Switch(t, I), not fl_Switch(f, I), step(I).
:- fl_Lit(X1, I), fl_Lit(X2, I), X1 != X2.
:- not fl_Lit(t, I), not fl_Lit(f, I), step(I).

{fl_Switch(B, 0)} :- boolean(B).
{fl_Switch(B, I+1)} :- fl_Switch(B, I), astep(I).
{act_Flip(I)} :- astep(I).

fl_Lit(t, I) :- fl_Switch(t, I).
fl_Switch(t, I+1) :- act_Flip(I), fl_Switch(f, I).
fl_Switch(f, I+1) :- act_Flip(I), fl_Switch(t, I).

#program init.
:- fl_Switch(t, 0).
"""

# an even loop between sd fluents: two successors
LAMPS_PBCP = """\
:- constants
    Power :: inertialFluent;
    Lamp1, Lamp2 :: sdFluent;
    Flip :: exogenousAction.

noconcurrency.
default ~Lamp1.
default ~Lamp2.
caused Lamp1 if Power & ~Lamp2.
caused Lamp2 if Power & ~Lamp1.
caused Power after Flip & ~Power.
caused ~Power after Flip & Power.
"""
LAMPS_LPMLN = """\
% two lamps on one fuse: each is lit when the other is not
astep(0..m-1).
step(0..m).
boolean(t; f).

:- fl_Power(X1, I), fl_Power(X2, I), X1 != X2.
:- not fl_Power(t, I), not fl_Power(f, I), step(I).
:- fl_Lamp1(X1, I), fl_Lamp1(X2, I), X1 != X2.
:- not fl_Lamp1(t, I), not fl_Lamp1(f, I), step(I).
:- fl_Lamp2(X1, I), fl_Lamp2(X2, I), X1 != X2.
:- not fl_Lamp2(t, I), not fl_Lamp2(f, I), step(I).

{fl_Power(B, 0)} :- boolean(B).
{fl_Power(B, I+1)} :- fl_Power(B, I), astep(I).
{act_Flip(I)} :- astep(I).

fl_Lamp1(t, I) :- fl_Power(t, I), not fl_Lamp2(t, I).
fl_Lamp2(t, I) :- fl_Power(t, I), not fl_Lamp1(t, I).
fl_Lamp1(f, I) :- not fl_Lamp1(t, I), step(I).
fl_Lamp2(f, I) :- not fl_Lamp2(t, I), step(I).
fl_Power(t, I+1) :- act_Flip(I), fl_Power(f, I).
fl_Power(f, I+1) :- act_Flip(I), fl_Power(t, I).
"""

# two actions at once
LIGHT_PBCP = """\
% two actions without noconcurrency
:- constants
    Light :: inertialFluent;
    TurnOn, TurnOff :: exogenousAction.

caused Light after TurnOn.
caused ~Light after TurnOff & ~TurnOn.
"""
LIGHT_LPMLN = """\
% two actions without a constraint that excludes doing both
astep(0..m-1).
step(0..m).
boolean(t; f).

:- fl_Light(X1, I), fl_Light(X2, I), X1 != X2.
:- not fl_Light(t, I), not fl_Light(f, I), step(I).
{fl_Light(B, 0)} :- boolean(B).
{fl_Light(B, I+1)} :- fl_Light(B, I), astep(I).
{act_TurnOn(I)} :- astep(I).
{act_TurnOff(I)} :- astep(I).

fl_Light(t, I+1) :- act_TurnOn(I).
fl_Light(f, I+1) :- act_TurnOff(I), not act_TurnOn(I).
"""

# a choice without a pf constant: two successors
SHAKE_PBCP = """\
% shaking may or may not turn the light on, with no pf constant to say which
:- constants
    Light :: inertialFluent;
    Shake :: exogenousAction.

noconcurrency.
caused {Light} after Shake.
"""
SHAKE_LPMLN = """\
% shaking may or may not turn the light on, with no pf constant to say which
astep(0..m-1).
step(0..m).
boolean(t; f).

:- fl_Light(X1, I), fl_Light(X2, I), X1 != X2.
:- not fl_Light(t, I), not fl_Light(f, I), step(I).
{fl_Light(B, 0)} :- boolean(B).
{fl_Light(B, I+1)} :- fl_Light(B, I), astep(I).
{act_Shake(I)} :- astep(I).

{fl_Light(t, I+1)} :- act_Shake(I).
"""

# an initpf assignment with two initial states
DRAW_PBCP = """\
% the initial position is drawn, but nothing ties the lamp to the draw
:- sorts door.
:- objects Left, Right :: door.
:- constants
    Pos :: inertialFluent(door);
    Lamp :: inertialFluent;
    Start :: initpf(door);
    Wait :: exogenousAction.
:- variables d :: door.

caused Start = {Left: 0.5, Right: 0.5}.
initially Pos = d if Start = d.
"""
DRAW_LPMLN = """\
% the initial position is drawn, but nothing ties the lamp to the draw
astep(0..m-1).
step(0..m).
boolean(t; f).
door(left; right).

:- fl_Pos(X1, I), fl_Pos(X2, I), X1 != X2.
:- not fl_Pos(left, I), not fl_Pos(right, I), step(I).
:- fl_Lamp(X1, I), fl_Lamp(X2, I), X1 != X2.
:- not fl_Lamp(t, I), not fl_Lamp(f, I), step(I).
{fl_Pos(D, 0)} :- door(D).
{fl_Lamp(B, 0)} :- boolean(B).
{fl_Pos(D, I+1)} :- fl_Pos(D, I), astep(I).
{fl_Lamp(B, I+1)} :- fl_Lamp(B, I), astep(I).
{act_Wait(I)} :- astep(I).

#program init.
:- initpf_Start(X1, 0), initpf_Start(X2, 0), X1 != X2.
:- not initpf_Start(left, 0), not initpf_Start(right, 0).
@log(0.5) initpf_Start(D, 0) :- door(D).
:- not fl_Pos(D, 0), initpf_Start(D, 0).
"""

# an initpf assignment without an initial state
EXCLUDED_DRAW_PBCP = """\
% the draw may give a position that the initial laws exclude
:- sorts door.
:- objects Left, Right :: door.
:- constants
    Pos :: inertialFluent(door);
    Start :: initpf(door);
    Wait :: exogenousAction.
:- variables d :: door.

caused Start = {Left: 0.5, Right: 0.5}.
initially Pos = d if Start = d.
initially Pos = Right.
"""
EXCLUDED_DRAW_LPMLN = """\
% the draw may give a position that the initial laws exclude
astep(0..m-1).
step(0..m).
door(left; right).

:- fl_Pos(X1, I), fl_Pos(X2, I), X1 != X2.
:- not fl_Pos(left, I), not fl_Pos(right, I), step(I).
{fl_Pos(D, 0)} :- door(D).
{fl_Pos(D, I+1)} :- fl_Pos(D, I), astep(I).
{act_Wait(I)} :- astep(I).

#program init.
:- initpf_Start(X1, 0), initpf_Start(X2, 0), X1 != X2.
:- not initpf_Start(left, 0), not initpf_Start(right, 0).
@log(0.5) initpf_Start(D, 0) :- door(D).
:- not fl_Pos(D, 0), initpf_Start(D, 0).
:- not fl_Pos(right, 0).
"""

# effects that contradict each other in some states
PUSH_PBCP = """\
% two effects of Push that contradict each other when the door is locked
:- constants
    Open, Locked :: inertialFluent;
    Push :: exogenousAction.

noconcurrency.
caused Open after Push.
caused ~Open after Push & Locked.
"""
PUSH_LPMLN = """\
% two effects of Push that contradict each other when the door is locked
astep(0..m-1).
step(0..m).
boolean(t; f).

:- fl_Open(X1, I), fl_Open(X2, I), X1 != X2.
:- not fl_Open(t, I), not fl_Open(f, I), step(I).
:- fl_Locked(X1, I), fl_Locked(X2, I), X1 != X2.
:- not fl_Locked(t, I), not fl_Locked(f, I), step(I).
{fl_Open(B, 0)} :- boolean(B).
{fl_Locked(B, 0)} :- boolean(B).
{fl_Open(B, I+1)} :- fl_Open(B, I), astep(I).
{fl_Locked(B, I+1)} :- fl_Locked(B, I), astep(I).
{act_Push(I)} :- astep(I).

fl_Open(t, I+1) :- act_Push(I).
fl_Open(f, I+1) :- act_Push(I), fl_Locked(t, I).
"""


DOOR_PBCP_MESSAGE = (
    "error: Assumption 2 violated: state {Inside=f, Open=f}, action Enter have no "
    "successor state\n"
    "  note: this law rules out every successor (whatever the other laws say):\n"
    "  note: {path}:9:1: nonexecutable Enter if ~Open.\n"
    "  note: {path}:9:1 is a precondition on a fluent, but the paper's POMDPs need every "
    "action to be executable in every state (Assumption 2): let Enter have no effect where "
    "~Open holds, and a cost there: replace the law by `reward -c after Enter & ~Open.` (c "
    "the cost of trying), and add `& Open` to the `after` part of the laws that give Enter "
    "an effect ({path}:8:1)")
DOOR_LPMLN_MESSAGE = (
    "error: Assumption 2 violated: state {Inside=f, Open=f}, action Enter have no "
    "successor state\n"
    "  note: this law rules out every successor (whatever the other laws say):\n"
    "  note: {path}:22:1: :- act_Enter(I), fl_Open(f, I).\n"
    "  note: {path}:22:1 is a precondition on a fluent, but the paper's POMDPs need every "
    "action to be executable in every state (Assumption 2): let Enter have no effect where "
    "fl_Open(f, I) holds, and a cost there: replace the constraint by `utility(-c, I+1, "
    "precondition) :- act_Enter(I), fl_Open(f, I).` (c the cost of trying), and let the "
    "rules that give Enter an effect ({path}:21:1) not apply there")

HEARD_PBCP_MESSAGE = (
    "error: Assumption 2 violated: state {Tiger=left}, action Listen have no successor "
    "state\n"
    "  note: these laws rule out every successor together (whatever the other laws say):\n"
    "  note: {path}:7:5: Heard :: observation(door).\n"
    "  note: {path}:10:1: observed Heard = d if Tiger = Left after Listen.\n"
    "  note: observation constant Heard would have two values at step 1, left and right, "
    "both by {path}:10:1; the variable d in its head is restricted by no condition, so the "
    "law gives Heard every value at once: restrict d in the law's condition")
HEARD_LPMLN_MESSAGE = (
    "error: Assumption 2 violated: state {Tiger=left}, action Listen have no successor "
    "state\n"
    "  note: these laws rule out every successor together (whatever the other laws say):\n"
    "  note: {path}:7:1: :- not fl_Tiger(left, I), not fl_Tiger(right, I), step(I).\n"
    "  note: {path}:8:1: :- obs_Heard(X1, I), obs_Heard(X2, I), X1 != X2.\n"
    "  note: {path}:17:1: obs_Heard(D, I+1) :- act_Listen(I), fl_Tiger(left, I+1), "
    "door(D).\n"
    "  note: observation constant Heard would have two values at step 1, left and right, "
    "both by {path}:17:1; the variable D in its head is restricted by no condition, so the "
    "law gives Heard every value at once: restrict D in the law's condition")

LAMP_PBCP_MESSAGE = (
    "error: Assumption 3 violated: D_init ∪ D0 has no stable model: there is no initial "
    "state\n"
    "  note: these laws cannot hold together (whatever the other laws say):\n"
    "  note: {path}:4:5: Lit :: sdFluent;\n"
    "  note: {path}:10:1: initially ~Switch.\n"
    "  note: nothing gives fluent Lit a value at step 0 here: a statically determined "
    "fluent has a value only where a law gives it one, and no law makes Lit false; add "
    "`default ~Lit.` (false wherever no law makes it true)\n"
    "  note: the initial static laws exclude every state")
LAMP_LPMLN_MESSAGE = (
    "error: Assumption 3 violated: D_init ∪ D0 has no stable model: there is no initial "
    "state\n"
    "  note: these laws cannot hold together (whatever the other laws say):\n"
    "  note: {path}:9:1: :- not fl_Lit(t, I), not fl_Lit(f, I), step(I).\n"
    "  note: {path}:20:1: :- fl_Switch(t, 0).\n"
    "  note: nothing gives fluent Lit a value at step 0 here; every constant needs a value "
    "in each stable model, and no rule makes it false: add one, e.g. `fl_Lit(f, I) :- not "
    "fl_Lit(t, I), step(I).`\n"
    "  note: the initial static laws exclude every state")

LAMPS_PBCP_MESSAGE = (
    "error: Assumption 2 violated: state {Lamp1=f, Lamp2=f, Power=f}, action Flip have two "
    "successor states: {Lamp1=f, Lamp2=t, Power=t} and {Lamp1=t, Lamp2=f, Power=t}\n"
    "  note: the successors differ in Lamp1 and Lamp2; these laws allow both:\n"
    "  note: {path}:7:1: default ~Lamp1.\n"
    "  note: {path}:8:1: default ~Lamp2.\n"
    "  note: {path}:9:1: caused Lamp1 if Power & ~Lamp2.\n"
    "  note: {path}:10:1: caused Lamp2 if Power & ~Lamp1.\n"
    "  note: Lamp1 and Lamp2 depend on each other at step 1 through {path}:9:1 and "
    "{path}:10:1: such a loop can hold in more than one way, and each way is a stable "
    "model\n"
    "  note: nondeterminism must come from pf constants; make the successor a function of "
    "the state, the action and the pf constants")
LAMPS_LPMLN_MESSAGE = (
    "error: Assumption 2 violated: state {Lamp1=f, Lamp2=f, Power=f}, action Flip have two "
    "successor states: {Lamp1=f, Lamp2=t, Power=t} and {Lamp1=t, Lamp2=f, Power=t}\n"
    "  note: the successors differ in Lamp1 and Lamp2; these laws allow both:\n"
    "  note: {path}:17:1: fl_Lamp1(t, I) :- fl_Power(t, I), not fl_Lamp2(t, I).\n"
    "  note: {path}:18:1: fl_Lamp2(t, I) :- fl_Power(t, I), not fl_Lamp1(t, I).\n"
    "  note: {path}:19:1: fl_Lamp1(f, I) :- not fl_Lamp1(t, I), step(I).\n"
    "  note: {path}:20:1: fl_Lamp2(f, I) :- not fl_Lamp2(t, I), step(I).\n"
    "  note: Lamp1 and Lamp2 depend on each other at step 1 through {path}:17:1 and "
    "{path}:18:1: such a loop can hold in more than one way, and each way is a stable "
    "model\n"
    "  note: nondeterminism must come from pf constants; make the successor a function of "
    "the state, the action and the pf constants")

LIGHT_PBCP_MESSAGE = (
    "error: Assumption 1 violated: actions TurnOff and TurnOn are executed together in a "
    "stable model of D1 (in state {Light=f})\n"
    "  note: these laws make TurnOff and TurnOn true together:\n"
    "  note: {path}:4:5: TurnOn, TurnOff :: exogenousAction.\n"
    "  note: {path}:4:13: TurnOff :: exogenousAction.\n"
    "  note: at most one action may be true at a time: write `noconcurrency.` (or `exactly "
    "one action.`)")
LIGHT_LPMLN_MESSAGE = (
    "error: Assumption 1 violated: actions TurnOff and TurnOn are executed together in a "
    "stable model of D1 (in state {Light=f})\n"
    "  note: these laws make TurnOff and TurnOn true together:\n"
    "  note: {path}:10:1: {act_TurnOn(I)} :- astep(I).\n"
    "  note: {path}:11:1: {act_TurnOff(I)} :- astep(I).\n"
    "  note: at most one action may be true at a time: add a constraint such as `:- "
    "act_TurnOff(I), act_TurnOn(I).` (or compile with --at-most-one-action, the paper's C(m))")

SHAKE_PBCP_MESSAGE = (
    "error: Assumption 2 violated: state {Light=f}, action Shake have two successor "
    "states: {Light=f} and {Light=t}\n"
    "  note: the successors differ in Light; these laws allow both:\n"
    "  note: {path}:3:5: Light :: inertialFluent;\n"
    "  note: {path}:7:1: caused {Light} after Shake.\n"
    "  note: nondeterminism must come from pf constants; make the successor a function of "
    "the state, the action and the pf constants")
SHAKE_LPMLN_MESSAGE = (
    "error: Assumption 2 violated: state {Light=f}, action Shake have two successor "
    "states: {Light=f} and {Light=t}\n"
    "  note: the successors differ in Light; these laws allow both:\n"
    "  note: {path}:9:1: {fl_Light(B, I+1)} :- fl_Light(B, I), astep(I).\n"
    "  note: {path}:12:1: {fl_Light(t, I+1)} :- act_Shake(I).\n"
    "  note: nondeterminism must come from pf constants; make the successor a function of "
    "the state, the action and the pf constants")

DRAW_PBCP_MESSAGE = (
    "error: Assumption 3 violated: the initpf assignment {Start=left} allows two initial "
    "states: {Lamp=f, Pos=left} and {Lamp=t, Pos=left}\n"
    "  note: the initial states differ in Lamp; this law allows both:\n"
    "  note: {path}:6:5: Lamp :: inertialFluent;\n"
    "  note: each initpf assignment must determine the initial value of every fluent (add "
    "`initially` laws for the fluents left open)")
DRAW_LPMLN_MESSAGE = (
    "error: Assumption 3 violated: the initpf assignment {Start=left} allows two initial "
    "states: {Lamp=f, Pos=left} and {Lamp=t, Pos=left}\n"
    "  note: the initial states differ in Lamp; this law allows both:\n"
    "  note: {path}:12:1: {fl_Lamp(B, 0)} :- boolean(B).\n"
    "  note: each initpf assignment must determine the initial value of every fluent (add "
    "`initially` laws for the fluents left open)")

EXCLUDED_DRAW_PBCP_MESSAGE = (
    "error: Assumption 3 violated: the initpf assignment {Start=left} allows no initial "
    "state\n"
    "  note: these laws rule out every initial state together (whatever the other laws "
    "say):\n"
    "  note: {path}:11:1: initially Pos = d if Start = d.\n"
    "  note: {path}:12:1: initially Pos = Right.\n"
    "  note: the initial static laws must be consistent with every initpf outcome")
EXCLUDED_DRAW_LPMLN_MESSAGE = (
    "error: Assumption 3 violated: the initpf assignment {Start=left} allows no initial "
    "state\n"
    "  note: these laws rule out every initial state together (whatever the other laws "
    "say):\n"
    "  note: {path}:6:1: :- fl_Pos(X1, I), fl_Pos(X2, I), X1 != X2.\n"
    "  note: {path}:16:1: :- not fl_Pos(D, 0), initpf_Start(D, 0).\n"
    "  note: {path}:17:1: :- not fl_Pos(right, 0).\n"
    "  note: the initial static laws must be consistent with every initpf outcome")

PUSH_PBCP_MESSAGE = (
    "error: Assumption 2 violated: state {Locked=t, Open=f}, action Push have no successor "
    "state\n"
    "  note: these laws rule out every successor together (whatever the other laws say):\n"
    "  note: {path}:7:1: caused Open after Push.\n"
    "  note: {path}:8:1: caused ~Open after Push & Locked.\n"
    "  note: fluent Open would have two values at step 1, f by {path}:8:1 and t by "
    "{path}:7:1: give the laws conditions that exclude each other")
PUSH_LPMLN_MESSAGE = (
    "error: Assumption 2 violated: state {Locked=t, Open=f}, action Push have no successor "
    "state\n"
    "  note: these laws rule out every successor together (whatever the other laws say):\n"
    "  note: {path}:6:1: :- fl_Open(X1, I), fl_Open(X2, I), X1 != X2.\n"
    "  note: {path}:16:1: fl_Open(t, I+1) :- act_Push(I).\n"
    "  note: {path}:17:1: fl_Open(f, I+1) :- act_Push(I), fl_Locked(t, I).\n"
    "  note: fluent Open would have two values at step 1, f by {path}:17:1 and t by "
    "{path}:16:1: give the laws conditions that exclude each other")

TIGER_PBCP_MESSAGE = (
    "error: Assumption 2 violated: state {TigerPosition=left}, action Listen and pf "
    "assignment {Pf_Listen=f, Pf_Reset=left} have no successor state\n"
    "  note: this law rules out every successor (whatever the other laws say):\n"
    "  note: {path}:42:1: nonexecutable Listen if TigerPosition = Left.\n"
    "  note: {path}:42:1 is a precondition on a fluent, but the paper's POMDPs need every "
    "action to be executable in every state (Assumption 2): let Listen have no effect "
    "where TigerPosition = Left holds, and a cost there: replace the law by `reward -c "
    "after Listen & TigerPosition = Left.` (c the cost of trying; no law gives Listen an "
    "effect, so nothing else changes)")
TIGER_LPMLN_MESSAGE = (
    "error: Assumption 2 violated: state {TigerPosition=left}, action Listen and pf "
    "assignment {Listen=f, Reset=left} have no successor state\n"
    "  note: this law rules out every successor (whatever the other laws say):\n"
    "  note: {path}:62:1: :- act_Listen(t, I), fl_TigerPosition(left, I).\n"
    "  note: {path}:62:1 is a precondition on a fluent, but the paper's POMDPs need every "
    "action to be executable in every state (Assumption 2): let Listen have no effect "
    "where fl_TigerPosition(left, I) holds, and a cost there: replace the constraint by "
    "`utility(-c, I+1, precondition) :- act_Listen(t, I), fl_TigerPosition(left, I).` (c "
    "the cost of trying; no rule gives Listen an effect, so nothing else changes)")


def _message(tmp_path: Path, name: str, text: str, method: str) -> PbcpError:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PbcpWarning)
        with pytest.raises(PbcpError) as caught:
            compile_flat(load_program([path]), 0.95, method)
    error = caught.value
    error.__traceback__ = None  # no reference cycle through the frames (and their diagrams)
    return error


def _check(tmp_path: Path, language: str, method: str, texts: tuple[str, str], messages: tuple[str, str],
           kind: type[PbcpError] = AssumptionViolation) -> None:
    text, expected = (texts[0], messages[0]) if language == "pbcp" else (texts[1], messages[1])
    error = _message(tmp_path, f"case.{language}", text, method)
    assert isinstance(error, kind)
    assert error.render() == expected.replace("{path}", str(tmp_path / f"case.{language}"))


LANGUAGES = ["pbcp", "lpmln"]
parametrized = pytest.mark.parametrize(("language", "method"), [(x, m) for x in LANGUAGES for m in METHODS])


@parametrized
def test_a_precondition_on_a_fluent_is_named_with_how_to_write_it_instead(tmp_path: Path, language: str,
                                                                          method: str) -> None:
    _check(tmp_path, language, method, (DOOR_PBCP, DOOR_LPMLN), (DOOR_PBCP_MESSAGE, DOOR_LPMLN_MESSAGE))


@pytest.mark.parametrize("method", METHODS)
def test_the_tiger_with_a_precondition_gets_the_same_pf_assignment_from_every_method(
        tmp_path: Path, method: str) -> None:
    """The compositional method leaves Pf_Reset out under Listen; the message still names it
    (its first value), as the other methods do."""
    pbcp = TIGER_PBCP.read_text() + "nonexecutable Listen if TigerPosition = Left.\n"
    error = _message(tmp_path, "tiger.pbcp", pbcp, method)
    assert error.render() == TIGER_PBCP_MESSAGE.replace("{path}", str(tmp_path / "tiger.pbcp"))
    lpmln = TIGER.read_text().replace(
        "#program init.", ":- act_Listen(t, I), fl_TigerPosition(left, I).\n#program init.")
    error = _message(tmp_path, "tiger.lpmln", lpmln, method)
    assert error.render() == TIGER_LPMLN_MESSAGE.replace("{path}", str(tmp_path / "tiger.lpmln"))


@pytest.mark.parametrize("language", LANGUAGES)
def test_the_precondition_written_as_advised_compiles(tmp_path: Path, language: str) -> None:
    """The advice of the message, followed: a cost where the precondition fails, and the
    effect only where it holds; both languages give the same POMDP."""
    pbcp = DOOR_PBCP.replace("nonexecutable Enter if ~Open.", "reward -1 after Enter & ~Open.").replace(
        "caused Inside after Enter.", "caused Inside after Enter & Open.")
    lpmln = DOOR_LPMLN.replace(
        ":- act_Enter(I), fl_Open(f, I).", "utility(-1, I+1, precondition) :- act_Enter(I), fl_Open(f, I).").replace(
        "fl_Inside(t, I+1) :- act_Enter(I).", "fl_Inside(t, I+1) :- act_Enter(I), fl_Open(t, I).")
    (tmp_path / "door.pbcp").write_text(pbcp)
    (tmp_path / "door.lpmln").write_text(lpmln)
    models = [compile_flat(load_program([tmp_path / f"door.{x}"]), 0.95) for x in ("pbcp", "lpmln")]
    assert models[0].actions == models[1].actions == ("none", "Enter", "Push")
    assert models[0].sizes == models[1].sizes == (4, 3, 1)
    assert (models[0].reward_a_s_s2.to_dense() == models[1].reward_a_s_s2.to_dense()).all()


@parametrized
def test_an_unrestricted_variable_in_the_head_of_an_observed_law_is_named(tmp_path: Path, language: str,
                                                                           method: str) -> None:
    _check(tmp_path, language, method, (HEARD_PBCP, HEARD_LPMLN), (HEARD_PBCP_MESSAGE, HEARD_LPMLN_MESSAGE))


@parametrized
def test_an_sd_fluent_that_nothing_makes_false_is_named_with_the_default_it_needs(
        tmp_path: Path, language: str, method: str) -> None:
    _check(tmp_path, language, method, (LAMP_PBCP, LAMP_LPMLN), (LAMP_PBCP_MESSAGE, LAMP_LPMLN_MESSAGE))


@pytest.mark.parametrize("method", METHODS)
def test_an_sd_fluent_without_any_law_that_can_hold_is_named(tmp_path: Path, method: str) -> None:
    """The unsatisfiable core is the declaration alone: the note says what is missing."""
    error = _message(tmp_path, "case.pbcp", ":- constants Lit :: sdFluent.\ncaused Lit if Lit.\n", method)
    assert isinstance(error, InputError)
    path = tmp_path / "case.pbcp"
    assert error.render() == (
        "error: D0 has no stable model, so there are no states\n"
        "  note: this law cannot hold (whatever the other laws say):\n"
        f"  note: {path}:1:14: Lit :: sdFluent.\n"
        "  note: nothing gives fluent Lit a value at step 0 here: a statically determined fluent has a value "
        "only where a law gives it one, and no law makes Lit false; add `default ~Lit.` (false wherever no "
        "law makes it true)\n"
        "  note: check the static laws and constraints at step 0")


@parametrized
def test_an_even_loop_between_sd_fluents_names_the_laws_of_the_loop(tmp_path: Path, language: str,
                                                                     method: str) -> None:
    _check(tmp_path, language, method, (LAMPS_PBCP, LAMPS_LPMLN), (LAMPS_PBCP_MESSAGE, LAMPS_LPMLN_MESSAGE))


@parametrized
def test_concurrent_actions_name_the_laws_that_make_both_true(tmp_path: Path, language: str,
                                                              method: str) -> None:
    _check(tmp_path, language, method, (LIGHT_PBCP, LIGHT_LPMLN), (LIGHT_PBCP_MESSAGE, LIGHT_LPMLN_MESSAGE))


@parametrized
def test_two_successors_name_the_laws_that_allow_both(tmp_path: Path, language: str, method: str) -> None:
    _check(tmp_path, language, method, (SHAKE_PBCP, SHAKE_LPMLN), (SHAKE_PBCP_MESSAGE, SHAKE_LPMLN_MESSAGE))


@parametrized
def test_two_initial_states_name_the_laws_that_allow_both(tmp_path: Path, language: str, method: str) -> None:
    _check(tmp_path, language, method, (DRAW_PBCP, DRAW_LPMLN), (DRAW_PBCP_MESSAGE, DRAW_LPMLN_MESSAGE))


@parametrized
def test_an_initpf_assignment_without_an_initial_state_names_the_laws_that_exclude_it(
        tmp_path: Path, language: str, method: str) -> None:
    _check(tmp_path, language, method, (EXCLUDED_DRAW_PBCP, EXCLUDED_DRAW_LPMLN),
           (EXCLUDED_DRAW_PBCP_MESSAGE, EXCLUDED_DRAW_LPMLN_MESSAGE))


@parametrized
def test_effects_that_contradict_each_other_in_some_states_are_named(tmp_path: Path, language: str,
                                                                      method: str) -> None:
    _check(tmp_path, language, method, (PUSH_PBCP, PUSH_LPMLN), (PUSH_PBCP_MESSAGE, PUSH_LPMLN_MESSAGE))


@pytest.mark.parametrize("language", LANGUAGES)
def test_the_command_line_prints_the_laws_and_no_traceback(tmp_path: Path, capsys, language: str) -> None:
    path = tmp_path / f"case.{language}"
    path.write_text(DOOR_PBCP if language == "pbcp" else DOOR_LPMLN)
    assert main(["compile", str(path), "-o", str(tmp_path / "out.pomdp"), "-q"]) == 1
    err = capsys.readouterr().err
    expected = DOOR_PBCP_MESSAGE if language == "pbcp" else DOOR_LPMLN_MESSAGE
    assert err.strip() == expected.replace("{path}", str(path))
    assert "Traceback" not in err and not (tmp_path / "out.pomdp").exists()
