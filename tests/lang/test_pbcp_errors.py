"""Bad pBC+ inputs: every message pinned (location, text and notes).

Each case is a law appended to BASE (a small valid description, laws from line 12 on)
or, starting with `!`, a whole file.  The messages name the file, line and column, say
what is wrong and what to do; the check runs the whole pipeline (parse, translate,
ground, compile), so errors found after the translation must point at the `.pbcp` law.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from pbcp_dd.cli import main
from pbcp_dd.compile import compile_flat
from pbcp_dd.errors import PbcpError
from pbcp_dd.frontend import load_program

BASE = """\
:- sorts door.
:- objects Left, Right :: door.
:- constants Pos :: inertialFluent(door); Listen, Open(door) :: exogenousAction; Pf_L :: pf;
    Heard :: observation(door); Init :: initpf(door); Loud :: rigid; Level :: rigid(door); Sd :: sdFluent.
:- variables d, d1 :: door.
caused Level = Left.
caused Sd if Pos = Left. caused ~Sd if Pos = Right.
caused Pf_L = {true: 0.5, false: 0.5}.
caused Init = {Left: 0.5, Right: 0.5}.
initially Pos = d if Init = d.
noconcurrency.
"""

CASES = [
    ('reward-without-value', 'reward after Open(d).', {},
     "{path}:12:14: error: unexpected name 'Open'\n"
     "  note: expected one of * or /, **, + or -, `(`, `.` (the end of the statement), `after`, `if`, `where`\n"
     "  note: `reward` needs a value before `after` (here `after` is read as the value), e.g. `reward 1 after ...`"),
    ('constant-not-equal', 'observed Heard = Left if Pos != Right.', {},
     "{path}:12:26: error: `Pos != Right` compares the constant Pos: the value of a constant is tested with `=`\n"
     "  note: write `not Pos = Right`"),
    ('constant-less-than', 'observed Heard = Left if Left < Pos.', {},
     "{path}:12:26: error: `Left < Pos` compares the constant Pos: the value of a constant is tested with `=`\n"
     "  note: compare its value through a variable: `Pos = X & Left < X` (X a variable of its sort)"),
    ('empty-value-sort', '!:- parameters n = 0.\n:- sorts c.\n:- objects 1..n :: c.\n'
     ':- constants F :: inertialFluent(c); Go :: exogenousAction.\nnoconcurrency.', {},
     "{path}:4:14: error: the sort c of the values of F has no objects, so F can have no value\n"
     "  note: declare objects of c with `:- objects ... :: c.` (the sort is declared at {path}:2:10); an interval "
     "such as 1..n is empty where n < 1"),
    ('interval-arithmetic', '!:- parameters n = 3.\n:- sorts cell.\n:- objects c(0..n-1) :: cell.', {},
     "{path}:3:18: error: unexpected '-'\n  note: expected one of `)`, `,`\n  note: an interval bound with arithmetic goes in parentheses, e.g. `..(n - 1)`"),
    ('pf-two-declarations', 'caused Pf_L = {true: 0.9, false: 0.1} if Level = Left.', {},
     "{path}:12:1: error: two pf declarations give Pf_L a distribution; the declaration at {path}:8:1 applies too\n  note: make them exclusive: `... unless ab` on the default declaration and `caused ab if CONDITION` (as in the paper's Elaboration 3)\n  note: pbcp-dd does not multiply two distributions"),
    ('pf-no-declaration-applies', '!:- constants F :: inertialFluent; A :: exogenousAction; Noise :: rigid; P :: pf; O :: observation.\ncaused P = {true: 0.6, false: 0.4} if Noise.\nobserved O if F after A & P.', {},
     '{path}:2:1: error: no pf declaration applies to P: the conditions of its declarations are false\n  note: every instance of a pf constant needs one distribution; add a declaration for the remaining case (for instance a default one, `... unless ab`)'),
    ('pf-applies-twice', '!:- sorts s.\n:- objects X, Y :: s.\n:- variables k :: s.\n:- constants F :: inertialFluent; L(s) :: rigid; P :: pf; O :: observation; A :: exogenousAction.\ncaused L(k).\ncaused P = {true: 0.6, false: 0.4} if L(k).\nobserved O if F after A & P.', {},
     "{path}:6:1: error: the pf declaration gives P a distribution more than once: it applies with several values of the variables of its condition\n  note: make them exclusive: `... unless ab` on the default declaration and `caused ab if CONDITION` (as in the paper's Elaboration 3)\n  note: pbcp-dd does not multiply two distributions"),
    ('nothing-executable', 'nonexecutable true.', {},
     'error: D1 has no stable model, so there is no transition from any state, not even without an action\n'
     '  note: this law cannot hold (whatever the other laws say):\n'
     '  note: {path}:12:1: nonexecutable true.\n'
     '  note: check the dynamic laws, the nonexecutable laws and that every pf constant has a distribution; the fluents at step 1 need a value (inertia or a law)'),
    ('action-in-static-if', 'caused Pos = Left if Listen.', {},
     '{path}:12:22: error: the action Listen cannot occur in the `if` part of a static law\n  note: actions occur only in `after` parts (and in nonexecutable laws)\n  note: a law that mentions an action is a dynamic law: `caused F after A`'),
    ('undeclared-object', 'caused Pos = Middle.', {},
     "{path}:12:14: error: undeclared name 'Middle'\n  note: declare it as an object, constant, variable or parameter\n  note: the objects of door are Left, Right"),
    ('undeclared-constant', 'caused Foo.', {},
     "{path}:12:8: error: undeclared constant 'Foo'\n  note: declare it in `:- constants` (declared: Heard, Init, Level, Listen, Loud, Open, Pf_L, Pos, Sd)"),
    ('undeclared-variable', 'caused Pos = d2.', {},
     "{path}:12:14: error: undeclared name 'd2'\n  note: declare it as an object, constant, variable or parameter\n  note: the objects of door are Left, Right"),
    ('sum-not-one', 'caused Pf_L = {true: 0.85, false: 0.25}.', {},
     '{path}:12:8: error: the probabilities of Pf_L sum to 11/10 (1.1), not 1\n  note: pbcp-dd never renormalizes a distribution'),
    ('probability-one', 'caused Pf_L = {true: 1, false: 0}.', {},
     '{path}:12:16: error: the probability 1 of Pf_L = true is not in (0, 1)\n  note: a value with probability 0 or 1 does not need a pf constant'),
    ('missing-value', 'caused Pf_L = {true: 0.85}.', {},
     '{path}:12:8: error: the distribution of Pf_L gives no probability to false\n  note: the values of a pf declaration are exactly the values of its constant'),
    ('duplicate-value', 'caused Pf_L = {true: 0.5, true: 0.5}.', {},
     '{path}:12:27: error: the distribution of Pf_L gives true two probabilities\n  note: each value appears once in c = {v1: p1, ..., vn: pn}'),
    ('pf-condition-fluent', 'caused Pf_L = {true: 0.5, false: 0.5} if Pos = Left.', {},
     '{path}:12:42: error: Assumption 4 violated: the regular fluent Pos cannot occur in the `if` part of a pf declaration\n  note: the condition of a pf declaration mentions only rigid constants, so that it is true in all states or in none'),
    ('pf-in-static', 'caused Pos = Left if Pf_L.', {},
     '{path}:12:22: error: the pf constant Pf_L cannot occur in the `if` part of a static law\n  note: pf constants occur in the `after` part of dynamic laws and observation laws'),
    ('observation-in-static-head', 'caused Heard = Left if Pos = Left.', {},
     '{path}:12:8: error: the observation constant Heard cannot occur in the head of a static law\n  note: observation constants occur in the head of `observed` laws and in static constraints (`caused false if ...`)'),
    ('observation-in-static-if', 'caused Pos = Left if Heard = Left.', {},
     '{path}:12:22: error: the observation constant Heard cannot occur in the `if` part of a static law\n  note: observation constants occur in the head of `observed` laws and in static constraints (`caused false if ...`)'),
    ('observation-in-after', 'caused Pos = Left after Heard = Left.', {},
     '{path}:12:25: error: the observation constant Heard cannot occur in the `after` part of a fluent dynamic law\n  note: observation constants occur in the head of `observed` laws and in static constraints (`caused false if ...`)'),
    ('action-in-static-head', 'caused Listen if Pos = Left.', {},
     '{path}:12:8: error: the action Listen cannot occur in the head of a static law\n  note: actions occur only in `after` parts (and in nonexecutable laws)\n  note: a law that mentions an action is a dynamic law: `caused F after A`'),
    ('missing-dot-at-end', 'caused Pos = Left', {},
     '{path}:12:18: error: unexpected end of the file\n  note: expected one of `&`, `(`, `.` (the end of the statement), `after`, `if`, `unless`, `where`\n  note: every declaration and law ends with `.`'),
    ('missing-dot-between', 'caused Pos = Left after Listen\nreward 3.', {},
     "{path}:13:1: error: unexpected 'reward'\n  note: expected one of `&`, `(`, `.` (the end of the statement), `=`, `unless`, `where`, `|`, a comparison (!=, <, <=, >, >=)\n  note: is a `.` missing at the end of the previous law?"),
    ('double-equals', 'caused Pos == Left.', {},
     "{path}:12:12: error: unexpected '=='\n  note: expected one of `&`, `.` (the end of the statement), `=`, `after`, `if`, `unless`, `where`"),
    ('and-keyword', 'caused Pos = Left if Listen and Open(Left).', {},
     "{path}:12:29: error: unexpected name 'and'\n  note: expected one of `&`, `(`, `.` (the end of the statement), `=`, `after`, `unless`, `where`, `|`, a comparison (!=, <, <=, >, >=)\n  note: write conjunction as & and disjunction as |"),
    ('too-few-arguments', 'caused Open = Left.', {},
     '{path}:12:8: error: Open takes 1 argument(s), not 0\n  note: declared at {path}:3:51'),
    ('too-many-arguments', 'caused Pos(Left) = Left.', {},
     '{path}:12:8: error: Pos takes 0 argument(s), not 1\n  note: declared at {path}:3:14'),
    ('action-in-reward-if', 'reward -1 if Listen.', {},
     '{path}:12:14: error: the action Listen cannot occur in the `if` part of a utility law\n  note: actions occur only in `after` parts (and in nonexecutable laws)\n  note: the `if` part of a utility law is about the next state: write the action in the `after` part'),
    ('unknown-parameter', 'reward x after Listen.', {},
     "{path}:12:8: error: unknown parameter 'x'\n  note: declare it with `:- parameters NAME = VALUE.` or define it with -c NAME=VALUE"),
    ('observation-initially', 'initially Heard = Left.', {},
     '{path}:12:11: error: the observation constant Heard cannot occur in the head of an initial static law\n  note: observation constants occur in the head of `observed` laws and in static constraints (`caused false if ...`)'),
    ('action-initially', 'initially Pos = Left if Listen.', {},
     '{path}:12:25: error: the action Listen cannot occur in the `if` part of an initial static law\n  note: actions occur only in `after` parts (and in nonexecutable laws)'),
    ('initpf-condition', 'caused Init = {Left: 0.5, Right: 0.5} if Pos = Left.', {},
     '{path}:12:42: error: Assumption 4 violated: the regular fluent Pos cannot occur in the `if` part of a pf declaration\n  note: the condition of a pf declaration mentions only rigid constants, so that it is true in all states or in none'),
    ('distribution-of-fluent', 'caused Pos = {Left: 0.5, Right: 0.5}.', {},
     '{path}:12:8: error: only pf and initpf constants have distributions; Pos is a regular fluent\n  note: declare it as pf(SORT) or initpf(SORT)'),
    ('inertial-action', 'inertial Listen.', {},
     '{path}:12:10: error: the action Listen cannot occur in the head of a fluent dynamic law\n  note: actions occur only in `after` parts (and in nonexecutable laws)'),
    ('exogenous-pf', 'exogenous Pf_L.', {},
     '{path}:12:1: error: `exogenous` takes actions or fluents, not the pf constant Pf_L'),
    ('na-for-fluent', 'caused Pos = NA.', {},
     '{path}:12:14: error: NA is only a value of observation constants, not of Pos'),
    ('not-a-truth-value', 'observed Heard = Right if Pos = Left after Listen & Pf_L = maybe.', {},
     '{path}:12:60: error: maybe is not a truth value (Pf_L)\n  note: Boolean values are true and false'),
    ('sd-in-dynamic-head', 'caused Sd after Listen.', {},
     '{path}:12:8: error: the statically determined fluent Sd cannot occur in the head of a fluent dynamic law\n  note: statically determined fluents are defined by static laws on the same step'),
    ('rigid-from-fluent', 'caused Loud if Pos = Left.', {},
     '{path}:12:16: error: Assumption 4 violated: the regular fluent Pos cannot occur in the `if` part of a rigid static law\n  note: a law that causes a rigid constant mentions only rigid constants, so that its value is the same at every step and in every state'),
    ('declared-twice', '!:- sorts door.\n:- constants Pos :: inertialFluent(door).\n:- constants Pos :: sdFluent.', {},
     '{path}:3:14: error: the constant Pos is declared twice\n  note: first declared at {path}:2:14'),
    ('sort-twice', '!:- sorts door.\n:- sorts door.', {},
     '{path}:2:10: error: the sort door is declared twice'),
    ('unknown-sort-objects', '!:- objects Left :: door.', {},
     "{path}:1:12: error: unknown sort 'door'\n  note: declare it with `:- sorts NAME.`"),
    ('object-twice', '!:- sorts door.\n:- objects Left, Left :: door.', {},
     '{path}:2:18: error: left is declared twice as an object of door'),
    ('unknown-kind', '!:- sorts door.\n:- constants P :: weirdFluent(door).', {},
     "{path}:2:19: error: unknown kind of constant 'weirdFluent'\n  note: the kinds are inertialFluent, simpleFluent, sdFluent, rigid, action, exogenousAction, pf, initpf, observation"),
    ('unknown-value-sort', '!:- sorts door.\n:- constants P :: inertialFluent(color).', {},
     "{path}:2:19: error: unknown sort 'color' for the values of P\n  note: declare it with `:- sorts NAME.` (declared: door)"),
    ('action-with-sort', '!:- sorts door.\n:- constants A :: action(door).', {},
     '{path}:2:19: error: actions are Boolean\n  note: write `action` without a sort'),
    ('unknown-variable-sort', '!:- sorts door.\n:- variables d :: colour.', {},
     "{path}:2:14: error: unknown sort 'colour' for variables d\n  note: declare it with `:- sorts NAME.` (declared: door)"),
    ('object-name-clash', '!:- sorts door.\n:- objects left, Left :: door.', {},
     '{path}:2:18: error: the objects left and Left would have the same name left\n  note: object names are translated with a lowercase first letter'),
    ('parameter-and-variable', '!:- parameters n = 2.\n:- sorts s.\n:- variables n :: s.', {},
     "{path}:3:14: error: n is declared both as a parameter and as a variable\n  note: rename the variable (names may end in ', as in p')"),
    ('interval-unknown-bound', '!:- sorts s.\n:- objects i(1..m2) :: s.', {},
     "{path}:2:17: error: unknown parameter 'm2'\n  note: declare it with `:- parameters NAME = VALUE.` or define it with -c NAME=VALUE"),
    ('interval-fraction', '!:- sorts s.\n:- objects i(1..2.5) :: s.', {},
     '{path}:2:14: error: the bounds of an interval must be integers, not 1 and 5/2'),
    ('division-by-zero', 'caused Pf_L = {true: 1/0, false: 0.5}.', {},
     '{path}:12:22: error: division by zero\n  note: the denominator of a fraction must not be 0'),
    ('unexpected-character', 'caused Pos = Left # bad.', {},
     "{path}:12:19: error: unexpected character '#'\n  note: names are letters, digits, _ and '; comments start with %"),
    ('unless-constant', 'caused Pos = Left unless Pos.', {},
     '{path}:12:26: error: Pos is a constant; `unless` takes an abnormality atom\n  note: abnormality atoms are false unless a static law makes them true, e.g. `caused ab if Noise.`'),
    ('abnormality-arity', 'caused ab(d) if Loud.\ncaused Pos = Left unless ab.', {},
     '{path}:12:8: error: the abnormality ab has 0 argument(s) in `unless`, 1 here\n  note: use an abnormality atom with the same arguments everywhere'),
    ('pf-unless-not-rigid', 'caused ab if Pos = Left.\ncaused Pf_L = {true: 0.5, false: 0.5} unless ab.', {},
     '{path}:13:1: error: Assumption 4 violated: the pf declaration depends on the abnormality ab, which is not rigid\n  note: ab is caused at {path}:12:1 by a law that mentions a regular fluent\n  note: a pf declaration may depend only on rigid constants, so that its distribution is the same in every state'),
    ('pf-after', 'caused Pf_L = {true: 0.5, false: 0.5} after Listen.', {},
     '{path}:12:1: error: a pf declaration has no `after` part'),
    ('caused-true', 'caused true.', {},
     '{path}:12:8: error: `caused true` says nothing\n  note: write the atom the law causes'),
    ('distribution-conjunction', 'caused Pf_L = {true: 0.85, false: 0.15} & Pos = Left.', {},
     '{path}:12:1: error: a pf declaration has a single head c = {v1: p1, ...}'),
    ('observation-nonexecutable', 'nonexecutable Listen if Heard = Left.', {},
     '{path}:12:25: error: the observation constant Heard cannot occur in the `if` part of a nonexecutable law\n  note: observation constants occur in the head of `observed` laws and in static constraints (`caused false if ...`)'),
    ('end-of-file-in-formula', 'caused Pos = Left if', {},
     '{path}:12:21: error: unexpected end of the file\n  note: expected one of `(`, `-`, `NA`, `false`, `not`, `true`, `~`, a name, a number\n  note: every declaration and law ends with `.`'),
    ('pf-value-outside-domain', 'caused Pf_L = {true: 0.5, Left: 0.5}.', {},
     '{path}:12:27: error: Left is not a value of Pf_L\n  note: the values of a Boolean constant are true and false'),
    ('probability-with-variable', 'caused Pf_L = {true: d, false: 0.5}.', {},
     '{path}:12:22: error: the probability depends on the variable d, which neither the constant\'s arguments nor a where condition bind\n  note: use d in the arguments of Pf_L or in a where condition'),
    ('boolean-constant-with-object', 'caused Loud = Left.', {},
     '{path}:12:15: error: Left is not a truth value (Loud)\n  note: Boolean values are true and false'),
    ('observation-value-outside', 'observed Heard = true after Listen.', {},
     '{path}:12:10: error: Heard takes values in door, not true'),
    ('not-boolean-shorthand', 'caused Pos after Listen.', {},
     '{path}:12:8: error: regular fluent Pos is not Boolean: write Pos = VALUE\n  note: the objects of door are Left, Right'),
    ('rigid-undetermined', 'default Loud.', {},
     '{path}:4:55: error: Assumption 4 violated: the rigid constant Loud is not the same in every stable model of D0: it has the values f and t in different models\n  note: a rigid constant must be determined by the description: state its value with a law (`caused Noise.`, `caused Weight = 3.`) or a default (`default Weight = 0.`)'),
    ('rigid-without-law', '!:- sorts door.\n:- objects Left :: door.\n:- constants Level :: rigid(door).', {},
     '{path}:3:14: error: the rigid constant Level has no law that gives it a value\n  note: add a law such as `caused Level = v if ...` or `default Level = v`'),
    ('pf-without-declaration', '!:- constants P :: pf.', {},
     '{path}:1:14: error: the pf constant P has no declaration\n  note: give its distribution: `caused P = {v1: p1, ..., vn: pn}.`'),
    ('sd-without-law', '!:- constants S :: sdFluent.', {},
     '{path}:1:14: error: the statically determined fluent S has no law that gives it a value\n  note: add a law such as `caused S = v if ...` or `default S = v`'),
    ('unknown-cli-parameter', 'reward 1 after Listen.', {'n_doors': '3'},
     'error: -c n_doors=...: the description has no parameter n_doors\n  note: its parameters are none; declare new ones with `:- parameters NAME = VALUE.`'),
    ('parameter-twice', '!:- parameters n = 2, n = 3.', {},
     '{path}:1:22: error: the parameter n is declared twice\n  note: first declared at {path}:1:15; a later file (an elaboration) may change it'),
    ('remove-unknown', '!:- sorts s.\n:- objects A :: s.\n:- remove B.', {},
     '{path}:3:11: error: b is not an object\n  note: `:- remove` takes objects declared with `:- objects`'),
    ('concurrency', '!:- constants A, B :: exogenousAction; F :: inertialFluent.\ncaused F after A.', {},
     'error: Assumption 1 violated: actions A and B are executed together in a stable model of D1 (in state {F=f})\n'
     '  note: these laws make A and B true together:\n'
     '  note: {path}:1:14: A, B :: exogenousAction; F :: inertialFluent.\n'
     '  note: {path}:1:17: B :: exogenousAction; F :: inertialFluent.\n'
     '  note: at most one action may be true at a time: write `noconcurrency.` (or `exactly one action.`)'),
    ('constant-as-argument', 'caused Pos = Left after Open(Pos).', {},
     '{path}:12:30: error: the constant Pos cannot be an argument or a value\n  note: compare constants through variables: `A = X & B = X`'),
    ('interval-in-law', 'caused Pos = Left after Open(1..2).', {},
     '{path}:12:30: error: intervals are only allowed in object declarations'),
    ('variable-division', 'reward 1 / (d - d) after Listen & Pos = d.', {},
     '{path}:12:8: error: a division whose operands depend on variables would be rounded to an integer\n  note: divide constants only (numbers, parameters, size(SORT)), or use a variable that ranges over the exact values'),
    ('uncaught-value-conflict', 'caused Level = Right.', {},
     'error: D0 has no stable model, so there are no states\n'
     '  note: these laws cannot hold together (whatever the other laws say):\n'
     '  note: {path}:4:70: Level :: rigid(door); Sd :: sdFluent.\n'
     '  note: {path}:6:1: caused Level = Left.\n'
     '  note: {path}:12:1: caused Level = Right.\n'
     '  note: check the static laws and constraints at step 0'),
    ('boolean-number', 'caused Loud = 1.', {},
     '{path}:12:15: error: 1 is not a truth value (Loud)\n  note: Boolean values are true and false'),
    ('undeclared-in-comparison', 'caused Pos = Left after Listen & Pos = d & d = Lefft.', {},
     "{path}:12:48: error: undeclared name 'Lefft'\n  note: did you mean Left?\n  note: declare it as an object, constant, variable or parameter"),
    ('variable-two-sorts', ':- variables d :: boolean.', {},
     "{path}:12:14: error: the variable d is declared again, now over boolean (before: door)\n  note: give each variable one sort; declare another name, e.g. d'"),
    ('object-na', '!:- sorts element.\n:- objects Na, K :: element.', {},
     '{path}:2:12: error: the object Na would be the clingo name na, the value NA of observation constants\n  note: rename the object (for instance Na1)'),
    ('object-m', '!:- sorts size.\n:- objects S, M, L :: size.', {},
     '{path}:2:15: error: the object M would be the clingo name m, the maximum step of D0 and D1\n  note: rename the object (for instance M1)'),
    ('object-not', '!:- sorts s.\n:- objects Not :: s.', {},
     '{path}:2:12: error: the object Not would be the clingo name not, a clingo keyword\n  note: rename the object (for instance Not1)'),
    ('object-underscore', '!:- sorts s.\n:- objects _Hidden :: s.', {},
     '{path}:2:12: error: the object _Hidden would be the clingo name _Hidden, which clingo reads as a variable\n  note: rename the object (for instance Hidden1)'),
    ('reward-over-objects', 'reward d after Open(d).', {},
     '{path}:12:8: error: the reward depends on the variable d, which ranges over door, a sort that is not all numbers\n  note: a reward is a number: use a variable over a numeric sort, or a parameter'),
    ('dnf-too-large', 'caused Pos = Left after Listen & (Pos = Left | Pos = Right) & (Pos = Left | Pos = Right) & (Pos = Left | Pos = Right) & (Pos = Left | Pos = Right) & (Pos = Left | Pos = Right) & (Pos = Left | Pos = Right) & (Pos = Left | Pos = Right) & (Pos = Left | Pos = Right) & (Pos = Left | Pos = Right) & (Pos = Left | Pos = Right) & (Pos = Left | Pos = Right).', {},
     '{path}:12:25: error: this condition has more than 1,024 alternatives when multiplied out (each becomes a rule)\n  note: split the law, or name a sub-condition with a statically determined fluent (caused Helper if ...) and use it here'),
    ('removed-object-still-named', ':- remove Right.', {},
     '{path}:7:46: error: Right was removed by `:- remove` at {path}:12:11\n  note: an elaboration that removes an object must also drop or change the laws that name it\n  note: the objects of door are Left'),
    ('exactly-one-action-without-actions', '!:- constants F :: inertialFluent.\nexactly one action.', {},
     '{path}:2:1: error: `exactly one action` needs actions\n  note: declare them in `:- constants`, e.g. `Listen, Open(door) :: exogenousAction`'),
    ('at-least-one-action-without-actions', '!:- constants F :: inertialFluent.\ncaused F after F.\nat least one action.', {},
     '{path}:3:1: error: `at least one action` needs actions\n  note: declare them in `:- constants`, e.g. `Listen, Open(door) :: exogenousAction`'),
    ('exactly-one-actions', 'exactly one actions.', {},
     "{path}:12:13: error: unexpected name 'actions'\n  note: expected `action`"),
    ('exactly-two-actions', 'exactly two actions.', {},
     "{path}:12:9: error: unexpected name 'two'\n  note: expected `one`"),
    ('exactly-misspelled', 'exactlyy one action.', {},
     "{path}:12:1: error: unexpected name 'exactlyy'\n  note: expected one of `:-`, `at`, `caused`, `default`, `exactly`, `exogenous`, `inertial`, `initially`, `noconcurrency`, `nonexecutable`, `observed`, `reward`, the end of the file\n  note: did you mean `exactly`?"),
    ('at-most-one-action', 'at most one action.', {},
     "{path}:12:4: error: unexpected name 'most'\n  note: expected `least`\n  note: at most one action at a time is written `noconcurrency.`"),
    ('exactly-one-action-with-condition', 'exactly one action if Pos = Left.', {},
     "{path}:12:20: error: unexpected 'if'\n  note: expected `.` (the end of the statement)"),
    # a state where every action is nonexecutable has no transition at all: Assumption 2, as
    # for a single action that some state does not allow (the canonical first action named)
    ('exactly-one-action-none-executable-in-a-state',
     'exactly one action.\nnonexecutable Listen if Pos = Left.\nnonexecutable Open(d) if Pos = Left.', {},
     'error: Assumption 2 violated: state {Pos=left, Sd=t}, action Listen and pf assignment {Pf_L=f} have no successor state\n'
     '  note: this law rules out every successor (whatever the other laws say):\n'
     '  note: {path}:13:1: nonexecutable Listen if Pos = Left.\n'
     "  note: {path}:13:1 is a precondition on a fluent, but the paper's POMDPs need every action to be executable in every "
     'state (Assumption 2): let Listen have no effect where Pos = Left holds, and a cost there: replace the law by '
     '`reward -c after Listen & Pos = Left.` (c the cost of trying; no law gives Listen an effect, so nothing else changes)'),
    ('exactly-one-action-none-executable', 'exactly one action.\nnonexecutable Listen.\nnonexecutable Open(d).', {},
     'error: D1 has no stable model, so there is no transition from any state, not even without an action\n'
     '  note: these laws cannot hold together (whatever the other laws say):\n'
     '  note: {path}:12:1: exactly one action.\n'
     '  note: {path}:13:1: nonexecutable Listen.\n'
     '  note: {path}:14:1: nonexecutable Open(d).\n'
     '  note: check the dynamic laws, the nonexecutable laws and that every pf constant has a distribution; the fluents at step 1 need a value (inertia or a law)'),
    ('at-least-one-action-concurrency', '!:- constants A, B :: exogenousAction; F :: inertialFluent.\nat least one action.\ncaused F after A.', {},
     'error: Assumption 1 violated: actions A and B are executed together in a stable model of D1 (in state {F=f})\n'
     '  note: these laws make A and B true together:\n'
     '  note: {path}:1:14: A, B :: exogenousAction; F :: inertialFluent.\n'
     '  note: {path}:1:17: B :: exogenousAction; F :: inertialFluent.\n'
     '  note: at most one action may be true at a time: write `noconcurrency.` (or `exactly one action.`)'),
    ('initpf-two-declarations', 'caused Init = {Left: 0.3, Right: 0.7}.', {},
     "{path}:12:1: error: two initpf declarations give Init a distribution; the declaration at {path}:9:1 applies too\n  note: make them exclusive: `... unless ab` on the default declaration and `caused ab if CONDITION` (as in the paper's Elaboration 3)\n  note: pbcp-dd does not multiply two distributions"),
]


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "case.pbcp"
    path.write_text(text[1:] if text.startswith("!") else BASE + text + "\n", encoding="utf-8")
    return path


def test_the_base_description_is_valid(tmp_path: Path) -> None:
    path = _write(tmp_path, "")
    for method in ("symbolic", "enumerate", "compositional"):
        assert compile_flat(load_program([path]), 0.9, method).sizes == (2, 4, 3)


def test_there_are_at_least_forty_cases() -> None:
    assert len(CASES) >= 40 and len({name for name, *_ in CASES}) == len(CASES)


@pytest.mark.parametrize(("name", "text", "constants", "expected"), CASES, ids=[c[0] for c in CASES])
def test_message(tmp_path: Path, name: str, text: str, constants: dict[str, str], expected: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(PbcpError) as caught:
        compile_flat(load_program([path], constants), 0.9)
    assert caught.value.render() == expected.replace("{path}", str(path))


@pytest.mark.parametrize("name", ["missing-dot-between", "pf-condition-fluent", "rigid-undetermined", "concurrency",
                                  "exactly-one-actions", "exactly-one-action-without-actions"])
def test_command_line_prints_the_message_and_no_traceback(tmp_path: Path, capsys, name: str) -> None:
    _, text, constants, expected = next(c for c in CASES if c[0] == name)
    path = _write(tmp_path, text)
    arguments = ["compile", str(path), "-o", str(tmp_path / "out.pomdp"), "-q"]
    for key, value in constants.items():
        arguments += ["-c", f"{key}={value}"]
    assert main(arguments) == 1
    err = capsys.readouterr().err
    assert err.strip() == expected.replace("{path}", str(path))
    assert "Traceback" not in err and not (tmp_path / "out.pomdp").exists()
