"""Why an action can be executed in no state: the laws that rule it out.

An action that no state allows is not in A (Definition 1 takes A from the answer sets of
D1), which is rarely what the author meant: two effects that contradict each other
(``caused Tiger = left after Listen.`` and ``caused Tiger = right after Listen.``), or a
nonexecutable law whose condition always holds.  D1 with the action true at step 0 has no
stable model; an unsatisfiable core over the laws of that program
(:func:`.explain.conflicting_laws`) names a minimal set of laws that together rule the
action out in every state.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from clingo import ast
from clingo.symbol import Function, Number, Symbol

from ..errors import SourceLocation
from ..lang.program import LpmlnProgram
from .signature import Constant

EXPLAINED_ACTIONS = 3
"""How many never executable actions get their laws named (each takes a grounding of D1)."""


def action_atom(action: Constant, step: int = 0) -> Symbol:
    """The atom `step:action=t` (``act_Name(args..., t, step)``, or ``act_Name(args..., step)``
    for an action written by presence)."""
    value = [] if action.by_presence else [Function("t")]
    return Function(action.kind.prefix + action.name, [*action.arguments, *value, Number(step)])


def laws_ruling_out(program: LpmlnProgram, action: Constant) -> tuple[SourceLocation, ...] | None:
    """A minimal set of laws of D1 that cannot hold together when `action` is executed at
    step 0, in any state; None if there is none (the action is executable somewhere) or the
    search ran out of its budget."""
    from .explain import conflicting_laws

    atom = action_atom(action)
    statements: list[ast.AST] = []
    # a rule of no input file is never switched off: the action is executed (parse_string
    # starts with `#program base.`, so the rule is not in D_init)
    ast.parse_string(f":- not {atom}.", statements.append)
    executed = dataclasses.replace(program, statements=(*program.statements, *statements))
    return conflicting_laws(executed, 1)


def never_executable_notes(
    program: LpmlnProgram, actions: Sequence[Constant], names: Sequence[str],
) -> tuple[SourceLocation | None, list[str]]:
    """Where the first explained action is ruled out (the last of its laws, usually the one
    that completes the contradiction: declarations come first), and notes naming the laws
    that rule out each of the first :data:`EXPLAINED_ACTIONS` actions (`names` are the actions
    as shown)."""
    from .explain import describe_laws

    location: SourceLocation | None = None
    notes: list[str] = []
    for action, name in list(zip(actions, names, strict=True))[:EXPLAINED_ACTIONS]:
        laws = laws_ruling_out(program, action)
        if not laws:
            continue
        location = location or laws[-1]
        head = (f"these laws cannot hold together when {name} is executed, in any state"
                if len(laws) > 1 else f"this law cannot hold when {name} is executed, in any state")
        notes += [f"{head} (whatever the other laws say):", *describe_laws(laws)]
    if notes:
        notes.append("if the action should be possible, change these laws: effects that contradict each other "
                     "need conditions that exclude each other, and a nonexecutable law a condition that "
                     "some state makes false")
        if len(actions) > EXPLAINED_ACTIONS:
            notes.append(f"the laws of the first {EXPLAINED_ACTIONS} actions are named")
    return location, notes
