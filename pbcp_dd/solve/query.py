"""Reasoning about a history: the probability of a formula about the state after a sequence
of actions and observations, P(F | b0, a1, o1, ..., ak, ok).

This is the other half of the paper's use of pBC+ besides planning: prediction and
diagnosis over the same compiled model.  The belief is tracked exactly with the solver's
belief updater (:mod:`pbcp_dd.solve.belief`), as a mixture over the observed state values
and over the observations left unspecified, and the formula is evaluated on the joint of
only the belief blocks it mentions.

Formulas are written as in pBC+ bodies: ``C = v``, ``C != v``, a Boolean constant ``C``
(``C = true``), ``~F``, ``F & G``, ``F | G``, parentheses.  Names are those of the model
(constants ``TigerPosition(t1)``, values ``left``); the case of letters does not matter
where it is not needed to tell two names apart, so the description's ``TigerPosition(T1)
= Left`` works as well.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import UsageError
from ..model.access import PlanningModel
from ..model.factored import Variable
from .belief import Belief, initial_beliefs, state_value_mask, successors

MIXTURE_LIMIT = 100_000
"""Beliefs the mixture may hold (observed values x observations left open) before the query
is refused: give more of the observations."""

JOINT_LIMIT = 10_000_000
"""Entries of the joint of the blocks one formula mentions."""

_TRUE = ("true", "t")
_FALSE = ("false", "f")


# --- formulas ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Atom:
    """``constant = value`` (``value`` None: a Boolean constant is true)."""

    constant: str
    value: str | None
    column: int


@dataclass(frozen=True)
class Not:
    operand: Formula


@dataclass(frozen=True)
class And:
    operands: tuple[Formula, ...]


@dataclass(frozen=True)
class Or:
    operands: tuple[Formula, ...]


Formula = Atom | Not | And | Or

_TOKEN = re.compile(r"\s*(?:(?P<op>!=|[=~&|()])|(?P<name>[A-Za-z_][A-Za-z0-9_']*(?:\([^()]*\))?|-?\d+))")


def parse_formula(text: str) -> Formula:
    """The formula of ``text`` (a UsageError pointing at the column where it goes wrong)."""
    tokens: list[tuple[str, str, int]] = []
    position = 0
    while position < len(text):
        if text[position:].strip() == "":
            break
        match = _TOKEN.match(text, position)
        if match is None:
            raise _formula_error(text, position + len(text[position:]) - len(text[position:].lstrip()),
                                 "expected a constant, a value, or one of = != ~ & | ( )")
        kind = "op" if match.group("op") else "name"
        tokens.append((kind, match.group(kind), match.start(kind)))
        position = match.end()
    parser = _FormulaParser(text, tokens)
    formula = parser.disjunction()
    if parser.index < len(tokens):
        raise _formula_error(text, tokens[parser.index][2], f"unexpected {tokens[parser.index][1]!r}")
    return formula


class _FormulaParser:
    def __init__(self, text: str, tokens: list[tuple[str, str, int]]) -> None:
        self.text, self.tokens, self.index = text, tokens, 0

    def peek(self) -> tuple[str, str, int] | None:
        return self.tokens[self.index] if self.index < len(self.tokens) else None

    def take(self, symbol: str) -> bool:
        token = self.peek()
        if token is not None and token[0] == "op" and token[1] == symbol:
            self.index += 1
            return True
        return False

    def disjunction(self) -> Formula:
        parts = [self.conjunction()]
        while self.take("|"):
            parts.append(self.conjunction())
        return parts[0] if len(parts) == 1 else Or(tuple(parts))

    def conjunction(self) -> Formula:
        parts = [self.negation()]
        while self.take("&"):
            parts.append(self.negation())
        return parts[0] if len(parts) == 1 else And(tuple(parts))

    def negation(self) -> Formula:
        if self.take("~"):
            return Not(self.negation())
        if self.take("("):
            inner = self.disjunction()
            if not self.take(")"):
                raise _formula_error(self.text, self._column(), "expected ')'")
            return inner
        token = self.peek()
        if token is None or token[0] != "name":
            raise _formula_error(self.text, self._column(), "expected a constant")
        self.index += 1
        if self.take("="):
            return Atom(token[1], self._value(), token[2])
        if self.take("!="):
            return Not(Atom(token[1], self._value(), token[2]))
        return Atom(token[1], None, token[2])

    def _value(self) -> str:
        token = self.peek()
        if token is None or token[0] != "name":
            raise _formula_error(self.text, self._column(), "expected a value after '=' or '!='")
        self.index += 1
        return token[1]

    def _column(self) -> int:
        token = self.peek()
        return token[2] if token is not None else len(self.text)


def _formula_error(text: str, column: int, message: str) -> UsageError:
    return UsageError(f"formula {text!r}, column {column + 1}: {message}",
                      notes=["for example 'ItemReq = coffee & ~Terminated' or 'TigerPosition = left | Heard = left'"])


# --- history -----------------------------------------------------------------------------


@dataclass(frozen=True)
class HistoryStep:
    """One action, and the values of the observation constants seen after it (those not
    given are summed over)."""

    action: str
    observations: tuple[tuple[str, str], ...] = ()


def parse_step(text: str) -> HistoryStep:
    """``ACTION`` or ``ACTION: OBS=VALUE, OBS=VALUE`` (``none`` for doing nothing)."""
    action, _, seen = text.partition(":")
    if not action.strip():
        raise UsageError(f"history step {text!r} names no action",
                         notes=["write ACTION or ACTION: OBSERVATION=VALUE, ... (for example 'Listen: Heard=left')"])
    observations = []
    for part in (p.strip() for p in seen.split(",")) if seen.strip() else ():
        constant, equals, value = part.partition("=")
        if not equals or not constant.strip() or not value.strip():
            raise UsageError(f"history step {text!r}: {part!r} is not OBSERVATION=VALUE",
                             notes=["for example 'Listen: Heard=left'"])
        observations.append((constant.strip(), value.strip()))
    return HistoryStep(action.strip(), tuple(observations))


# --- the posterior -----------------------------------------------------------------------


@dataclass(frozen=True)
class Posterior:
    """The belief after a history: a mixture of beliefs with normalized weights, and the
    probability of the history's observations given its actions."""

    components: tuple[tuple[float, Belief], ...]
    evidence: float


def posterior(model: PlanningModel, history: Sequence[HistoryStep]) -> Posterior:
    """The exact belief after ``history``, starting from b0 (a UsageError when the history
    is impossible, naming the step)."""
    mixture = list(initial_beliefs(model))
    evidence = 1.0
    for number, step in enumerate(history, start=1):
        action = _action_index(model, step.action)
        wanted: list[tuple[int, int, str]] = []
        for constant, value in step.observations:
            j, position = _observation_position(model, constant)
            wanted.append((j, position, _value_of(model.observation_variables[j], position, value, "observation")))
        grouped: dict[tuple[int, bytes], list[tuple[float, Belief]]] = {}
        total = 0.0
        for weight, belief in mixture:
            for outcome in successors(model, belief, action):
                values = model.observation_values(outcome.observation)
                variables = model.observation_variables
                if any(variables[j].assignments[values[j]][position] != value for j, position, value in wanted):
                    continue
                p = weight * outcome.probability
                total += p
                grouped.setdefault((outcome.x, outcome.belief.key), []).append((p, outcome.belief))
        if total <= 0.0:
            seen = ", ".join(f"{c}={v}" for c, v in step.observations) or "any observation"
            raise UsageError(f"the history is impossible at step {number}: {seen} after {model.actions[action]} "
                             "has probability 0", notes=["check the order of the steps and the observed values"])
        if len(grouped) > MIXTURE_LIMIT:
            raise UsageError(f"the belief after step {number} is a mixture of {len(grouped)} beliefs",
                             notes=[f"at most {MIXTURE_LIMIT}: give the values of more observation constants"])
        mixture = [(sum(p for p, _ in members) / total, members[0][1]) for members in grouped.values()]
        evidence *= total
    return Posterior(tuple(mixture), evidence)


def probability(model: PlanningModel, belief: Posterior, formula: Formula) -> float:
    """P(formula) under the posterior."""
    atoms = _atoms(formula)
    resolved = {atom: _resolve(model, atom) for atom in atoms}
    blocks = sorted({where for where, _ in resolved.values() if where >= 0})
    sizes = [model.blocks[b].size for b in blocks]
    if int(np.prod(sizes, dtype=np.int64)) > JOINT_LIMIT:
        raise UsageError("the formula mentions too many correlated state variables at once",
                         notes=[f"the joint of their belief blocks has {int(np.prod(sizes))} entries (at most {JOINT_LIMIT})"])
    total = 0.0
    for weight, component in belief.components:
        joint = np.ones(())
        for b in blocks:
            joint = np.multiply.outer(joint, component.blocks[b])
        truth = _evaluate(formula, resolved, blocks, component.x, len(blocks))
        total += weight * float(np.sum(joint * truth))
    return total


def marginals(model: PlanningModel, belief: Posterior) -> dict[str, dict[str, float]]:
    """The posterior distribution of every state constant (observed ones included)."""
    result: dict[str, dict[str, float]] = {}
    for weight, component in belief.components:
        observed = model.observed_values(component.x)
        for variable, value in zip(model.observed, observed, strict=True):
            for position, constant in enumerate(variable.constants):
                row = result.setdefault(constant, {})
                name = variable.assignments[value][position]
                row[name] = row.get(name, 0.0) + weight
        for name_index, variable in enumerate(model.hidden):
            distribution = component.marginal(model, variable.name)
            for position, constant in enumerate(variable.constants):
                row = result.setdefault(constant, {})
                for value, p in enumerate(distribution):
                    name = variable.assignments[value][position]
                    row[name] = row.get(name, 0.0) + weight * float(p)
            del name_index
    return result


# --- names -------------------------------------------------------------------------------


def _match(name: str, choices: Sequence[str], what: str) -> str:
    if name in choices:
        return name
    folded = [c for c in choices if c.casefold() == name.casefold()]
    if len(folded) == 1:
        return folded[0]
    close = difflib.get_close_matches(name, list(choices), n=3)
    notes = [f"did you mean {' or '.join(close)}?"] if close else []
    notes.append(f"{what}s: " + ", ".join(list(choices)[:20]) + (" ..." if len(choices) > 20 else ""))
    raise UsageError(f"{name!r} is not {'an' if what[0] in 'aeiou' else 'a'} {what} of the model", notes=notes)


def _action_index(model: PlanningModel, name: str) -> int:
    return model.actions.index(_match(name, model.actions, "action"))


def _observation_position(model: PlanningModel, constant: str) -> tuple[int, int]:
    names = [c for v in model.observation_variables for c in v.constants]
    found = _match(constant, names, "observation constant")
    for j, variable in enumerate(model.observation_variables):
        if found in variable.constants:
            return j, variable.constants.index(found)
    raise AssertionError("unreachable")


def _value_of(variable: Variable, position: int, value: str | None, what: str) -> str:
    values = sorted({combo[position] for combo in variable.assignments})
    constant = variable.constants[position]
    if value is None:
        boolean = [v for v in values if v.casefold() in _TRUE]
        if not boolean:
            raise UsageError(f"{constant} is not Boolean: write {constant} = VALUE",
                             notes=["values: " + ", ".join(values)])
        return boolean[0]
    if value.casefold() in _TRUE + _FALSE and value not in values:
        wanted = _TRUE if value.casefold() in _TRUE else _FALSE
        boolean = [v for v in values if v.casefold() in wanted]
        if boolean:
            return boolean[0]
    try:
        return _match(value, values, "value")
    except UsageError as error:
        raise UsageError(f"{value!r} is not a value of the {what} constant {constant}", notes=error.notes) from None


def _resolve(model: PlanningModel, atom: Atom) -> tuple[int, np.ndarray]:
    """Where the atom's constant lives (a block index, or -1 for the observed part) and a
    truth mask over that block's values (over the observed index for -1)."""
    names = [c for v in (*model.observed, *model.hidden) for c in v.constants]
    constant = _match(atom.constant, names, "state constant")
    variable = next(v for v in (*model.observed, *model.hidden) if constant in v.constants)
    value = _value_of(variable, variable.constants.index(constant), atom.value, "state")
    return state_value_mask(model, constant, value)


def _atoms(formula: Formula) -> list[Atom]:
    if isinstance(formula, Atom):
        return [formula]
    if isinstance(formula, Not):
        return _atoms(formula.operand)
    return [atom for operand in formula.operands for atom in _atoms(operand)]


def _evaluate(formula: Formula, resolved: Mapping[Atom, tuple[int, np.ndarray]], blocks: list[int],
              x: int, rank: int) -> np.ndarray:
    """The truth of ``formula`` over the joint of ``blocks`` (a Boolean array broadcastable
    to it) at observed index ``x``."""
    if isinstance(formula, Atom):
        where, mask = resolved[formula]
        if where < 0:
            return np.full((1,) * rank, bool(mask[x]))
        shape = [1] * rank
        shape[blocks.index(where)] = mask.size
        return mask.reshape(shape)
    if isinstance(formula, Not):
        return ~_evaluate(formula.operand, resolved, blocks, x, rank)
    parts = [_evaluate(operand, resolved, blocks, x, rank) for operand in formula.operands]
    combine = np.logical_and if isinstance(formula, And) else np.logical_or
    result = parts[0]
    for part in parts[1:]:
        result = combine(result, part)
    return result
