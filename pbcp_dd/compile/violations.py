"""The messages of Assumptions 1-3 and of programs without stable models, for every method.

Each method finds the same canonical counterexample (the first in the canonical order of
states, actions and values, see :mod:`.canonical`) and hands it here; the message and its
notes are built once, from the program itself, so that they read the same whatever the
method.  Besides the states and values, the notes name the laws involved with their
`file:line:col` (:mod:`pbcp_dd.ground.explain` grounds the program with a guard on each
law):

* no successor (Assumption 2), no initial state (Assumption 3), no stable model at all: a
  minimal set of laws that rule out every model under the counterexample, and what fails
  among them (a precondition on a fluent, a constant given two values or none);
* two successors (Assumption 2), two initial states (Assumption 3): the laws that give
  the differing fluents their values in each of the two models, and the loop, if they
  depend on each other;
* two actions at once (Assumption 1): the laws that make them true.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING

import networkx as nx
from clingo import ast
from clingo.symbol import Symbol

from ..errors import AssumptionViolation, InputError, PbcpError
from ..ground.explain import Explainer, describe_laws
from ..ground.program import GroundRule
from ..ground.signature import TRUE, Constant, ConstantAtom, Kind
from ..lang.program import LpmlnProgram
from .laws import (
    constraint_shape,
    existence_predicate,
    free_head_variable,
    is_constraint,
    is_pbcp,
    is_pbcp_path,
    join_and,
    kind_of,
    lpmln_atom,
    pbcp_declaration,
    precondition_note,
    prefix_of,
)
from .vocabulary import Action, ValueTuple, action_name

if TYPE_CHECKING:
    from .decoder import ConstantSlots

EVERY_STATE = ("every action must be executable in every state, for every value of the pf constants "
               "(a `nonexecutable` law or a constraint across steps breaks this)")
FROM_PF = ("nondeterminism must come from pf constants; make the successor a function of the state, "
           "the action and the pf constants")
INITIALLY_OPEN = ("each initpf assignment must determine the initial value of every fluent "
                  "(add `initially` laws for the fluents left open)")


# ---------------------------------------------------------------------------------------
# The messages
# ---------------------------------------------------------------------------------------


def concurrency(program: LpmlnProgram, first: Constant, second: Constant, state: ValueTuple | None,
                fluents: ConstantSlots) -> AssumptionViolation:
    """Assumption 1: two actions true in a stable model of D1 (in `state`, if known)."""
    where = f" (in state {{{fluents.describe(state)}}})" if state is not None else ""
    notes: list[str] = []
    explainer = _explainer(program, 1)
    if explainer is not None:
        context = _literals(explainer, [*_action_true(explainer, first), *_action_true(explainer, second),
                                        *([] if state is None else _assignment(explainer, fluents, state, 0))])
        model = explainer.model(context) if context is not None else None
        if model is not None:
            statements: set[int] = set()
            for action in (first, second):
                for atom in _true_atoms(explainer, action, 0):
                    statements |= explainer.supports(atom, model)
            if statements:
                notes.append(f"{_these(statements, explainer, 'law makes', 'laws make')} {first} and {second} "
                             "true together:")
                notes.extend(describe_laws(explainer.locations(statements)))
    if is_pbcp(program):
        notes.append("at most one action may be true at a time: write `noconcurrency.` (or `exactly one action.`)")
    else:
        notes.extend(_partial_constraints(program, first, second))
        notes.append("at most one action may be true at a time: add a constraint such as "
                     f"`:- {lpmln_atom(first)}, {lpmln_atom(second)}.` (or compile with --at-most-one-action, "
                     "the paper's C(m))")
    return AssumptionViolation(
        1, f"actions {first} and {second} are executed together in a stable model of D1{where}", notes=notes)


def _partial_constraints(program: LpmlnProgram, first: Constant, second: Constant) -> list[str]:
    """Notes on the constraints over both actions' predicates that miss this pair: their
    atoms share a variable besides the time step, so they forbid only equal instances."""
    names = {(c.kind.prefix + c.name, len(c.arguments) + (1 if c.by_presence else 2)) for c in (first, second)}
    notes = []
    for statement in program.statements:
        if statement.ast_type != ast.ASTType.Rule or not _is_false_head(statement.head):
            continue
        atoms: dict[tuple[str, int], list[set[str]]] = {}
        for literal in statement.body:
            if literal.ast_type != ast.ASTType.Literal or literal.sign != ast.Sign.NoSign:
                continue
            atom = literal.atom
            if atom.ast_type != ast.ASTType.SymbolicAtom or atom.symbol.ast_type != ast.ASTType.Function:
                continue
            key = (atom.symbol.name, len(atom.symbol.arguments))
            if key in names:
                arguments = atom.symbol.arguments[:-1]  # the time step is shared on purpose
                atoms.setdefault(key, []).append({str(a) for a in arguments if a.ast_type == ast.ASTType.Variable})
        if len(atoms) != len(names) or len(names) < 2:
            continue
        left, right = (atoms[k] for k in sorted(names))
        shared = sorted(set().union(*left) & set().union(*right))
        if shared:
            begin = statement.location.begin
            notes.append(f"{begin.filename}:{begin.line}:{begin.column}: `{statement}` does not forbid {first} "
                         f"and {second} together: its atoms share the variable{'s' if len(shared) > 1 else ''} "
                         f"{', '.join(shared)}, so it forbids only the instances where they agree")
    return notes


def _is_false_head(head: ast.AST) -> bool:
    return (head.ast_type == ast.ASTType.Literal and head.atom.ast_type == ast.ASTType.BooleanConstant
            and not head.atom.value)


def two_successors(program: LpmlnProgram, state: ValueTuple, action: Action, pf: ValueTuple,
                   first: ValueTuple, second: ValueTuple, fluents: ConstantSlots,
                   pfs: ConstantSlots) -> AssumptionViolation:
    """Assumption 2: (state, action, pf assignment) with two successor states."""
    message = (f"state {{{fluents.describe(state)}}}, action {action_name(action)}{pf_part(pfs, pf)} "
               f"have two successor states: {{{fluents.describe(first)}}} and {{{fluents.describe(second)}}}")
    notes: list[str] = []
    explainer = _explainer(program, 1)
    if explainer is not None:
        context = _literals(explainer, [*_assignment(explainer, fluents, state, 0), *_action(explainer, action),
                                        *_assignment(explainer, pfs, pf, 0)])
        if context is not None:
            notes = _differences(explainer, context, 1, fluents, first, second, "successors")
    return AssumptionViolation(2, message, notes=[*notes, FROM_PF])


def no_successor(program: LpmlnProgram, state: ValueTuple, action: Action, pf: ValueTuple,
                 fluents: ConstantSlots, pfs: ConstantSlots) -> AssumptionViolation:
    """Assumption 2: (state, action, pf assignment) without a successor state."""
    message = (f"state {{{fluents.describe(state)}}}, action {action_name(action)}{pf_part(pfs, pf)} "
               "have no successor state")
    notes: list[str] = []
    explainer = _explainer(program, 1)
    if explainer is not None:
        context = _literals(explainer, [*_assignment(explainer, fluents, state, 0), *_action(explainer, action),
                                        *_assignment(explainer, pfs, pf, 0)])
        if context is not None:
            notes, explained = _core_notes(explainer, context, ("this law rules out every successor",
                                                                "these laws rule out every successor together"))
    return AssumptionViolation(2, message, notes=notes if explained else [*notes, EVERY_STATE])


def two_initial_states(program: LpmlnProgram, initpf: ValueTuple, first: ValueTuple, second: ValueTuple,
                       fluents: ConstantSlots, initpfs: ConstantSlots) -> AssumptionViolation:
    """Assumption 3: an initpf assignment with two initial states."""
    notes: list[str] = []
    explainer = _explainer(program, 0, with_init=True)
    if explainer is not None:
        context = _literals(explainer, _assignment(explainer, initpfs, initpf, 0))
        if context is not None:
            notes = _differences(explainer, context, 0, fluents, first, second, "initial states")
    return AssumptionViolation(
        3, f"the initpf assignment {{{initpfs.describe(initpf)}}} allows two initial states: "
           f"{{{fluents.describe(first)}}} and {{{fluents.describe(second)}}}", notes=[*notes, INITIALLY_OPEN])


def no_initial_state(program: LpmlnProgram, initpf: ValueTuple, initpfs: ConstantSlots) -> AssumptionViolation:
    """Assumption 3: an initpf assignment without an initial state."""
    notes: list[str] = []
    explainer = _explainer(program, 0, with_init=True)
    if explainer is not None:
        context = _literals(explainer, _assignment(explainer, initpfs, initpf, 0))
        if context is not None:
            notes = _core_notes(explainer, context, ("this law rules out every initial state",
                                                     "these laws rule out every initial state together"))[0]
    return AssumptionViolation(3, f"the initpf assignment {{{initpfs.describe(initpf)}}} allows no initial state",
                               notes=[*notes, "the initial static laws must be consistent with every initpf outcome"])


def no_initial_states(program: LpmlnProgram) -> AssumptionViolation:
    """Assumption 3: D_init ∪ D0 without any stable model."""
    return AssumptionViolation(3, "D_init ∪ D0 has no stable model: there is no initial state",
                               notes=[*conflict_notes(program, 0, with_init=True),
                                      "the initial static laws exclude every state"])


def without_models(message: str, hint: str, program: LpmlnProgram, horizon: int, *,
                   with_init: bool = False) -> InputError:
    """The error for a program without stable models, naming the laws that cannot hold together."""
    notes = conflict_notes(program, horizon, with_init=with_init)
    if program.at_most_one_action and horizon >= 1:
        notes.append("--at-most-one-action is in effect (the paper's C(m)), and it is no law of the file: a "
                     "program that makes two actions true in every model (two action facts) has no model with it")
    return InputError(message, notes=[*notes, hint])


def conflict_notes(program: LpmlnProgram, horizon: int, *, with_init: bool = False) -> list[str]:
    """Notes naming a minimal set of laws without a stable model together (none if not found),
    and what fails among them."""
    explainer = _explainer(program, horizon, with_init=with_init)
    if explainer is None:
        return []
    return _core_notes(explainer, [], ("this law cannot hold", "these laws cannot hold together"))[0]


def pf_part(pfs: ConstantSlots, pf: ValueTuple) -> str:
    """`` and pf assignment {...}`` when some pf constant has a value."""
    return f" and pf assignment {{{pfs.describe(pf)}}}" if any(v >= 0 for v in pf) else ""


# ---------------------------------------------------------------------------------------
# Contexts: the counterexample as solver literals of the guarded grounding
# ---------------------------------------------------------------------------------------

_Item = tuple[int | None, bool]
"""A literal to assume: an atom (None: the grounding has none) and its truth."""


def _explainer(program: LpmlnProgram, horizon: int, *, with_init: bool = False) -> Explainer | None:
    try:
        return Explainer(program, horizon, with_init=with_init)
    except PbcpError:  # the explanation is a courtesy: a grounding refused here is refused elsewhere
        return None


def _literals(explainer: Explainer, items: Iterable[_Item]) -> list[int] | None:
    literals = []
    for atom, value in items:
        if atom is None:
            if value:
                return None
            continue
        literals.append(atom if value else -atom)
    return literals


def _value(explainer: Explainer, constant: Constant, step: int, value: Symbol) -> list[_Item]:
    atoms = explainer.signature.constant_atoms(constant, step)
    if constant.by_presence:
        return [(atoms.get(TRUE), value == TRUE)]
    return [(atoms.get(value), True), *((a, False) for v, a in sorted(atoms.items()) if v != value)]


def _assignment(explainer: Explainer, slots: ConstantSlots, values: ValueTuple, step: int) -> list[_Item]:
    items: list[_Item] = []
    for constant, domain, value in zip(slots.constants, slots.domains, values, strict=True):
        if value >= 0:
            items.extend(_value(explainer, constant, step, domain[value]))
    return items


def _action_true(explainer: Explainer, constant: Constant) -> list[_Item]:
    atoms = explainer.signature.constant_atoms(constant, 0)
    if constant.by_presence:
        return [(atoms.get(TRUE), True)]
    return [(_by_name(atoms, "t"), True)]


def _action(explainer: Explainer, action: Action) -> list[_Item]:
    """The action assignment: `action` true (None: no action), every other action false."""
    items: list[_Item] = []
    for constant in explainer.signature.of_kind(Kind.ACTION):
        atoms = explainer.signature.constant_atoms(constant, 0)
        chosen = constant == action
        if constant.by_presence:
            items.append((atoms.get(TRUE), chosen))
        else:
            items.extend([(_by_name(atoms, "t"), chosen), (_by_name(atoms, "f"), not chosen)])
    if action is not None and action not in explainer.signature.of_kind(Kind.ACTION):
        items.append((None, True))
    return items


def _by_name(atoms: Mapping[Symbol, int], name: str) -> int | None:
    return next((a for v, a in atoms.items() if str(v) == name), None)


def _true_atoms(explainer: Explainer, constant: Constant, step: int) -> list[int]:
    atoms = explainer.signature.constant_atoms(constant, step)
    if constant.by_presence or constant.kind != Kind.ACTION:
        found = atoms.get(TRUE)
        return [found] if found is not None else []
    found = _by_name(atoms, "t")
    return [found] if found is not None else []


# ---------------------------------------------------------------------------------------
# Two models that differ: the laws behind each value
# ---------------------------------------------------------------------------------------


def _differences(explainer: Explainer, context: list[int], step: int, fluents: ConstantSlots,
                 first: ValueTuple, second: ValueTuple, noun: str) -> list[str]:
    models = []
    for values in (first, second):
        literals = _literals(explainer, _assignment(explainer, fluents, values, step))
        model = explainer.model([*context, *literals]) if literals is not None else None
        if model is None:
            return []
        models.append(model)
    differing = [p for p, (a, b) in enumerate(zip(first, second, strict=True)) if a != b]
    atom_of: dict[int, int] = {}  # atom at `step` of a differing fluent -> its position
    for position in differing:
        for atom in explainer.signature.constant_atoms(fluents.constants[position], step).values():
            atom_of[atom] = position
    statements: set[int] = set()
    graph: nx.DiGraph = nx.DiGraph()
    graph.add_nodes_from(differing)
    for model, values in zip(models, (first, second), strict=True):
        for position in differing:
            constant = fluents.constants[position]
            for candidate, truth in _value(explainer, constant, step, fluents.domains[position][values[position]]):
                if candidate is None or not truth or candidate not in model:
                    continue
                for statement, rule_atoms, _ in explainer.supporting_rules(candidate, model):
                    statements.add(statement)
                    for other in rule_atoms:
                        target = atom_of.get(other)
                        if target is not None and target != position:
                            graph.add_edge(position, target)
                            graph.edges[position, target].setdefault("statements", set()).add(statement)
    if not statements:
        return []
    names = [str(fluents.constants[p]) for p in differing]
    notes = [f"the {noun} differ in {join_and(names)}; {_these(statements, explainer, 'law allows', 'laws allow')} "
             "both:", *describe_laws(explainer.locations(statements))]
    for component in nx.strongly_connected_components(graph):
        if len(component) < 2:
            continue
        looped = {s for u, v, data in graph.edges(data=True) if u in component and v in component
                  for s in data["statements"]}
        members = join_and(sorted(str(fluents.constants[p]) for p in component))
        where = join_and([str(location) for location in explainer.locations(looped)])
        notes.append(f"{members} depend on each other at step {step} through {where}: such a loop can hold in "
                     "more than one way, and each way is a stable model")
    return notes


# ---------------------------------------------------------------------------------------
# A minimal set of laws without a model, and what fails among them
# ---------------------------------------------------------------------------------------

def _core_notes(explainer: Explainer, context: list[int], heads: tuple[str, str]) -> tuple[list[str], bool]:
    """Notes naming a minimal set of laws without a model under the context, then what fails
    among them; and whether something was found to fail."""
    found = explainer.minimal_core(context)
    if found is None or not found[0]:
        return [], False
    laws, statements = found
    head = heads[0] if len(laws) == 1 else heads[1]
    notes = [f"{head} (whatever the other laws say):",
             *describe_laws(sorted(explainer.laws[law] for law in laws))]
    seen: set[str] = set()
    free = [s for law in laws for s in explainer.statements_of.get(law, []) if s not in statements]
    header = len(notes)
    for statement in sorted(statements, key=lambda s: explainer.laws[explainer.law_of[s]]):
        for note in _failure(explainer, context, laws, free, statement):
            if note not in seen:
                seen.add(note)
                notes.append(note)
    if len(notes) == header:
        notes.extend(_contradiction(explainer, context, laws, free))
    return notes, len(notes) > header


def _contradiction(explainer: Explainer, context: list[int], laws: list[int], free: list[int]) -> list[str]:
    """Laws of the core that give a constant two values, when the uniqueness constraint they
    break is not itself in the core (the context needs its declaration: the state has a value)."""
    unique = [j for j, statement in enumerate(explainer.statements)
              if j in explainer.guard and is_constraint(statement) and constraint_shape(statement) == "uniqueness"]
    if not unique:
        return []
    model = explainer.model(context, laws, [*free, *unique])
    if model is None:
        return []
    within = set(laws)
    for statement in unique:
        for instance in explainer.violated(statement, model):
            found = _two_values(explainer, model, explainer.expanded(instance.body, model), within)
            if found:
                return found
    return []


def _failure(explainer: Explainer, context: list[int], laws: list[int], free: list[int],
             statement: int) -> list[str]:
    """What a statement of a minimal core says went wrong."""
    rule = explainer.statements[statement]
    if not is_constraint(rule):
        return []
    precondition = precondition_note(explainer, statement)
    if precondition is not None:
        return [precondition]
    shape = constraint_shape(rule)
    if shape is None:
        return []
    model = explainer.model(context, laws, [*free, statement])
    instance = explainer.violated(statement, model) if model is not None else []
    if shape == "existence":
        note = _missing_value(explainer, statement, instance[0] if instance else None, model)
        return [note] if note is not None else []
    if model is None or not instance:
        return []
    return _two_values(explainer, model, explainer.expanded(instance[0].body, model))


def _two_values(explainer: Explainer, model: set[int], body: Sequence[int],
                within: set[int] | None = None) -> list[str]:
    """The note for a uniqueness constraint whose ground instance `body` holds in the model:
    the two values and the laws that give them (both among the laws `within`, if given)."""
    roles = explainer.signature.roles
    values = sorted(((atom, role) for atom in body if atom > 0 and isinstance(role := roles.get(atom), ConstantAtom)),
                    key=lambda item: item[1].value)
    for (a, ra), (b, rb) in itertools.combinations(values, 2):
        assert isinstance(ra, ConstantAtom) and isinstance(rb, ConstantAtom)
        if ra.constant != rb.constant or ra.value == rb.value or ra.step != rb.step:
            continue
        first, second = explainer.supports(a, model, choices=False), explainer.supports(b, model, choices=False)
        if not first or not second:
            continue  # a value a choice rule only allows is no contradiction
        if within is not None and not all(explainer.law_of[x] in within for x in first | second):
            continue
        what = f"{ra.constant.kind.description} {ra.constant}"
        if first == second:
            laws = explainer.locations(first)
            text = (f"{what} would have two values at step {ra.step}, {ra.value} and {rb.value}, both by "
                    f"{join_and([str(x) for x in laws])}")
            variable = next((v for s in sorted(first) if (v := free_head_variable(explainer.statements[s]))), None)
            if variable is not None:
                text += (f"; the variable {variable} in its head is restricted by no condition, so the law gives "
                         f"{ra.constant} every value at once: restrict {variable} in the law's condition")
            return [text]
        by_first = join_and([str(x) for x in explainer.locations(first)])
        by_second = join_and([str(x) for x in explainer.locations(second)])
        return [f"{what} would have two values at step {ra.step}, {ra.value} by {by_first} and {rb.value} by "
                f"{by_second}: give the laws conditions that exclude each other"]
    return []


def _missing_value(explainer: Explainer, statement: int, instance: GroundRule | None,
                   model: set[int] | None) -> str | None:
    """The note for an existence constraint that fails because no law can give the constant a
    value (None if some law could, and other laws prevent it)."""
    roles = explainer.signature.roles
    constant: Constant | None = None
    step: int | None = 0 if explainer.grounding.horizon == 0 else None
    body = explainer.expanded(instance.body, model) if instance is not None and model is not None else []
    for literal in body:
        role = roles.get(abs(literal))
        if literal < 0 and isinstance(role, ConstantAtom):
            constant, step = role.constant, role.step
            break
    if model is not None and any(explainer.derivable(-literal, model) for literal in body if literal < 0):
        return None
    predicate = existence_predicate(explainer.statements[statement])
    kind = constant.kind if constant is not None else kind_of(predicate)
    if constant is not None:
        name = str(constant)
    elif predicate is not None:
        name = predicate[len(prefix_of(predicate) or ""):]
    else:
        return None
    what = f"{kind.description} {name}" if kind is not None else name
    text = f"nothing gives {what} a value{f' at step {step}' if step is not None else ''} here"
    boolean, missing = _missing_values(explainer, predicate, constant, step)
    location = explainer.laws[explainer.law_of[statement]]
    if is_pbcp_path(location.path):
        declared = pbcp_declaration(location)
        if declared is None:
            return text
        kind_name, sort = declared
        boolean = sort is None
        if kind_name == "sdFluent":
            text += ": a statically determined fluent has a value only where a law gives it one"
            if boolean and "f" in missing:
                text += f", and no law makes {name} false; add `default ~{name}.` (false wherever no law makes it true)"
            elif boolean and "t" in missing:
                text += f", and no law makes {name} true; add `default {name}.` (true wherever no law makes it false)"
            else:
                text += f"; add a default, e.g. `default {name} = v.` with v a value of {sort}, or laws for the other cases"
        elif kind_name == "simpleFluent" and step:
            text += (": a simple fluent keeps no value from one step to the next; give it a law for every case, "
                     "or declare it an inertialFluent")
        return text
    text += "; every constant needs a value in each stable model"
    if boolean and "f" in missing and predicate is not None:
        arguments = "".join(f"{a}, " for a in (constant.arguments if constant is not None else ()))
        text += (f", and no rule makes it false: add one, e.g. "
                 f"`{predicate}({arguments}f, I) :- not {predicate}({arguments}t, I), step(I).`")
    else:
        text += ": add rules for the other cases"
    return text


def _missing_values(explainer: Explainer, predicate: str | None, constant: Constant | None,
                    step: int | None) -> tuple[bool, list[str]]:
    """Whether the constant is Boolean (values t, f), and its values no rule derives."""
    if predicate is None:
        return False, []
    derived: set[str] = set()
    values: set[str] = set()
    heads = explainer.head_atoms()
    for atom, symbol in explainer.program.symbols.items():
        if symbol.name != predicate or len(symbol.arguments) < 2:
            continue
        if constant is not None and (tuple(symbol.arguments[:-2]) != constant.arguments
                                     or (step is not None and symbol.arguments[-1].number != step)):
            continue
        value = str(symbol.arguments[-2])
        values.add(value)
        if atom in heads:
            derived.add(value)
    boolean = values <= {"t", "f"}
    if boolean:
        values = {"t", "f"}
    return boolean, sorted(values - derived)


def _these(statements: Iterable[int], explainer: Explainer, one: str, several: str) -> str:
    count = len(explainer.locations(statements))
    return f"this {one}" if count == 1 else f"these {several}"
