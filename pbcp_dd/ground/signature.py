"""Read the pBC+ signature off the ground atoms: constants, their values and time steps.

The prototype's naming convention (the paper's appendix):

* predicate prefixes ``fl_`` (fluent), ``act_`` (action), ``obs_`` (observation constant),
  ``pf_`` (pf constant) and ``initpf_`` (initpf constant);
* the last argument is the time step and the one before it the value, the other
  arguments name the constant: ``fl_TigerPosition(t1, left, 0)`` is constant
  ``TigerPosition(t1)`` with value ``left`` at step 0;
* a predicate with the time argument only is a Boolean constant, true when the atom holds
  (``act_Listen(0)``);
* ``utility(V, T, ...)`` atoms carry the reward ``V`` of the transition into step ``T``;
* an action without a value argument that only normal rules derive and no rule reads
  (``act_noact(I) :- astep(I).``, the prototype's "doing nothing") is chosen by no one and
  cannot change a state, an observation, a probability or a reward: it is an auxiliary
  atom, so the assignment where it is the only action is ``none`` (a chosen action without
  effect, ``{act_Stay(I)} :- astep(I).``, stays an action);
* ``rigid_`` atoms (``rigid_Noise(t)``, the value last, no time step) are rigid
  constants: not part of the state, the same in every stable model (Assumption 4,
  :mod:`pbcp_dd.compile.rigid`), so the compilers treat them as auxiliary atoms.

Everything else is an auxiliary atom.
"""

from __future__ import annotations

import warnings
from collections import defaultdict
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from fractions import Fraction

from clingo.symbol import Function, Symbol, SymbolType

from ..errors import InputError, PbcpWarning, SourceLocation
from ..lang.constants import SIGNATURE_KINDS, Kind
from ..lang.program import UNSAT_PREDICATE, LpmlnProgram
from .program import Atom, GroundProgram, GroundRule

_KIND_RANK = {kind: rank for rank, kind in enumerate(Kind)}
_PREFIXES = sorted(((kind.prefix, kind) for kind in SIGNATURE_KINDS), key=lambda item: -len(item[0]))

TRUE = Function("true")
FALSE = Function("false")
UTILITY_PREDICATE = "utility"
RIGID_PREFIX = Kind.RIGID.prefix


@dataclass(frozen=True)
class Constant:
    """A pBC+ constant such as ``TigerPosition(t1)``."""

    kind: Kind
    name: str
    arguments: tuple[Symbol, ...] = ()
    by_presence: bool = False
    """A Boolean constant written as an atom with the time step only (true when it holds)."""

    def __str__(self) -> str:
        if not self.arguments:
            return self.name
        return f"{self.name}({','.join(str(a) for a in self.arguments)})"

    @property
    def sort_key(self) -> tuple[int, str, tuple[Symbol, ...]]:
        return (_KIND_RANK[self.kind], self.name, self.arguments)

    def predicate(self) -> tuple[str, int]:
        """The predicate signature of this constant's atoms."""
        return (self.kind.prefix + self.name, len(self.arguments) + (1 if self.by_presence else 2))


@dataclass(frozen=True)
class ConstantAtom:
    """Atom ``step:constant=value``."""

    constant: Constant
    value: Symbol
    step: int


@dataclass(frozen=True)
class UtilityAtom:
    """Atom ``utility(value, step, ...)``."""

    value: Fraction
    step: int


@dataclass(frozen=True)
class SoftAtom:
    """The ``__pbcp_unsat`` atom of a ground instance of soft rule `rule`."""

    rule: int


Role = ConstantAtom | UtilityAtom | SoftAtom


@dataclass(frozen=True)
class Signature:
    """The classified atoms of one grounding.

    `roles` gives the role of every atom that is not auxiliary; `atoms` maps
    ``(constant, step)`` to the atom of each value (for a constant `by_presence`, only the
    value ``true`` has an atom); `domains` lists each constant's values, sorted.
    """

    program: GroundProgram
    constants: tuple[Constant, ...]
    domains: Mapping[Constant, tuple[Symbol, ...]]
    roles: Mapping[Atom, Role]
    atoms: Mapping[tuple[Constant, int], Mapping[Symbol, Atom]]
    warnings: tuple[str, ...] = field(default=(), compare=False)

    def of_kind(self, kind: Kind) -> tuple[Constant, ...]:
        """The constants of one kind, sorted."""
        return tuple(c for c in self.constants if c.kind == kind)

    def constant_atoms(self, constant: Constant, step: int) -> Mapping[Symbol, Atom]:
        """Value -> atom at `step` (values without an atom at that step are absent)."""
        return self.atoms.get((constant, step), {})

    def action_atoms(self, constant: Constant, step: int = 0) -> tuple[Atom | None, Atom | None]:
        """An action's atoms (`t` or presence, `f`) at `step`; None where there is none."""
        by_value = self.constant_atoms(constant, step)
        if constant.by_presence:
            return by_value.get(TRUE), None
        return (next((a for v, a in by_value.items() if str(v) == "t"), None),
                next((a for v, a in by_value.items() if str(v) == "f"), None))

    def utility_atoms(self, step: int) -> dict[Atom, Fraction]:
        """The utility atoms of a step with their values."""
        return {a: r.value for a, r in self.roles.items() if isinstance(r, UtilityAtom) and r.step == step}

    def soft_atoms(self) -> dict[Atom, int]:
        """The `__pbcp_unsat` atoms with the index of their soft rule."""
        return {a: r.rule for a, r in self.roles.items() if isinstance(r, SoftAtom)}


def sort_values(values: Iterable[Symbol]) -> tuple[Symbol, ...]:
    """Canonical order of a constant's values: clingo's symbol order (false before true)."""
    return tuple(sorted(set(values)))


def classify(program: GroundProgram, source: LpmlnProgram) -> Signature:
    """Classify the atoms of a ground program by the naming convention.

    Raises :class:`InputError` for atoms that use a prefix but are ill-formed (no integer
    time step, a step outside 0..m, a non-Boolean action, a conflicting arity).
    """
    horizon = program.horizon
    roles: dict[Atom, Role] = {}
    atoms: dict[tuple[Constant, int], dict[Symbol, Atom]] = defaultdict(dict)
    values: dict[Constant, set[Symbol]] = defaultdict(set)
    shapes: dict[tuple[Kind, str, tuple[Symbol, ...]], tuple[bool, Symbol]] = {}
    outside: dict[str, int] = defaultdict(int)
    unread: set[str] = set()
    utilities: dict[tuple[Symbol, Symbol], UtilityAtom] = {}

    for atom, symbol in sorted(program.symbols.items()):
        if symbol.type != SymbolType.Function or symbol.negative:
            continue
        name = symbol.name
        if name == UTILITY_PREDICATE:
            roles[atom] = _utility(symbol, source, utilities)
            continue
        if name == UNSAT_PREDICATE:
            roles[atom] = SoftAtom(symbol.arguments[0].number)
            continue
        kind = _kind_of(name)
        if kind is None:
            continue
        constant_name = name[len(kind.prefix):]
        arguments = symbol.arguments
        where = source.location_of(name, len(arguments))
        if not arguments or arguments[-1].type != SymbolType.Number:
            raise InputError(
                f"atom {symbol} has no time step: the last argument of a {kind.prefix} atom must be an integer",
                where,
                notes=[f"{kind.prefix} atoms read {kind.prefix}Name(arguments..., value, step)"
                       f" or {kind.prefix}Name(step) for a Boolean {kind.description}"],
            )
        step = arguments[-1].number
        by_presence = len(arguments) == 1
        constant = Constant(kind, constant_name, tuple(arguments[:-2]) if not by_presence else (), by_presence)
        value = TRUE if by_presence else arguments[-2]
        key = (kind, constant_name, constant.arguments)
        previous = shapes.setdefault(key, (by_presence, symbol))
        if previous[0] != by_presence:
            raise InputError(
                f"{kind.description} {constant} is written both as {previous[1]} and as {symbol}",
                where,
                notes=["a Boolean constant is either an atom with the step only (true when it holds)"
                       " or has the values t and f; use one form throughout"],
            )
        if kind == Kind.ACTION and not by_presence and str(value) not in ("t", "f"):
            raise InputError(
                f"action {constant} has the value {value} in {symbol}; actions are Boolean",
                where, notes=["write act_Name(..., t, I) and act_Name(..., f, I), or act_Name(..., I)"],
            )
        if kind == Kind.INITPF and step != 0:
            raise InputError(f"initpf atom {symbol} is not at step 0", where,
                             notes=["initpf constants belong to D_init and exist at step 0 only"])
        if step < 0 or step > horizon:
            raise InputError(
                f"atom {symbol} is at step {step}, outside 0..m (m = {horizon})", where,
                notes=["generate time steps from the constant m, e.g. step(0..m) and astep(0..m-1)"],
            )
        if kind in (Kind.ACTION, Kind.PF) and step >= horizon:
            outside[kind.description] += 1
            continue  # outside D_m's signature: an auxiliary atom
        if kind == Kind.ACTION and by_presence and (name, 1) in source.idle_predicates:
            unread.add(constant_name)
            continue  # doing nothing: derived, and read by no rule (see the module docstring)
        roles[atom] = ConstantAtom(constant, value, step)
        atoms[(constant, step)][value] = atom
        values[constant].add(value)

    domains: dict[Constant, tuple[Symbol, ...]] = {}
    for constant, seen in values.items():
        domains[constant] = (FALSE, TRUE) if constant.by_presence else sort_values(seen)
    constants = tuple(sorted(domains, key=lambda c: c.sort_key))
    if not constants:
        files = ", ".join(source.sources) or "the program"
        pbcp = bool(source.sources) and all(s.lower().endswith(".pbcp") for s in source.sources)
        why = ("no constant has an instance (the sorts of their arguments have no objects)" if pbcp else
               "no atom names a constant (fl_, act_, obs_, pf_, initpf_ prefixes, the time step last)")
        warnings.warn(PbcpWarning(
            f"{files}: {why}, so the POMDP has one state, the action none and one observation"), stacklevel=2)
    _warn_unnormalized(program, source, roles, atoms, domains)
    if horizon > 0:
        _warn_observed_past(program, source, roles)
    remarks = tuple(
        f"{count} {what} atom(s) at step m = {horizon} lie outside D{horizon}'s signature "
        f"(actions and pf constants exist at steps 0..m-1) and are treated as auxiliary atoms"
        for what, count in sorted(outside.items())
    )
    off_step = sorted({r.step for r in roles.values() if isinstance(r, UtilityAtom) and r.step != horizon})
    if off_step and horizon > 0:
        steps = ", ".join(str(step) for step in off_step)
        remarks += (
            f"utility atoms at step {steps} count toward the reward as those at step {horizon} do (Definition 1 "
            f"sums every utility atom of a stable model of D{horizon}); a reward on the state at step I is then "
            f"received for the current state and again for the next one: write utility(V, I+1, ...) with "
            f"fl_...(I+1) to count each state once",)
    remarks += tuple(
        f"action {name} is derived by rules, never chosen, and read by no rule (no effect, no cost, no "
        f"observation): it stands for doing nothing, so the assignment in which it is the only action is none"
        for name in sorted(unread)
    )
    return Signature(program, constants, domains, roles, {k: dict(v) for k, v in atoms.items()}, remarks)


def constant_location(source: LpmlnProgram, constant: Constant) -> SourceLocation | None:
    """Where a rule with an atom of `constant` in its head is first written (its predicate
    has the constant's arguments, the value unless it is Boolean by presence, and the step)."""
    return source.location_of(constant.kind.prefix + constant.name,
                              len(constant.arguments) + (1 if constant.by_presence else 2))


def _warn_observed_past(program: GroundProgram, source: LpmlnProgram, roles: Mapping[Atom, Role]) -> None:
    """Warn when an observation at step i+1 is derived from (or constrained by) a fluent at
    step i.  Definition 1 has O(s', a, o) = P(o | s', a): the previous state is not given,
    so such an observation is averaged over D1's uniform choice of it, which is rarely meant
    (the paper's observation laws read fluents at i+1 and actions and pf constants at i)."""
    def observation_step(atom: Atom) -> int | None:
        role = roles.get(atom)
        return role.step if isinstance(role, ConstantAtom) and role.constant.kind == Kind.OBSERVATION else None

    def past_fluent(atom: Atom, step: int) -> bool:
        role = roles.get(atom)
        return isinstance(role, ConstantAtom) and role.constant.kind == Kind.FLUENT and role.step < step

    bodies_of: dict[Atom, list[list[Atom]]] = {}
    flagged: dict[Constant, Atom] = {}
    for rule in program.all_rules():
        body = [abs(lit) for lit in rule.body] if isinstance(rule, GroundRule) else [abs(lit) for lit, _ in rule.body]
        if not rule.head:
            steps = [t for t in map(observation_step, body) if t is not None]
            for t in steps:
                if any(past_fluent(a, t) for a in body):
                    observed = next(a for a in body if observation_step(a) == t)
                    flagged.setdefault(roles[observed].constant, observed)  # type: ignore[union-attr]
            continue
        for head in rule.head:
            if head not in roles or observation_step(head) is not None:
                bodies_of.setdefault(head, []).append(body)
    def reads_past(atom: Atom, step: int) -> bool:
        """Some rule deriving `atom`, or an auxiliary atom it rests on, reads a fluent before `step`."""
        seen, stack = {atom}, [atom]
        while stack:
            for body in bodies_of.get(stack.pop(), []):
                if any(past_fluent(a, step) for a in body):
                    return True
                fresh = [a for a in body if a not in roles and a not in seen]
                seen.update(fresh)
                stack.extend(fresh)
        return False

    for atom in bodies_of:
        step = observation_step(atom)
        if step is not None and roles[atom].constant not in flagged and reads_past(atom, step):  # type: ignore[union-attr]
            flagged[roles[atom].constant] = atom  # type: ignore[union-attr]
    for constant, atom in sorted(flagged.items(), key=lambda item: item[0].sort_key):
        location = constant_location(source, constant)
        where = f"{location}: " if location else ""
        warnings.warn(PbcpWarning(
            f"{where}observation {program.symbols[atom]} depends on a fluent of the previous step; Definition 1 "
            f"gives O(s', a, o) = P(o | s', a) without the previous state, so this observation is averaged over "
            f"D1's uniform choice of it; read the fluents at the step of the observation (I+1)"), stacklevel=3)


def _warn_unnormalized(program: GroundProgram, source: LpmlnProgram, roles: Mapping[Atom, Role],
                       atoms: Mapping[tuple[Constant, int], Mapping[Symbol, Atom]],
                       domains: Mapping[Constant, tuple[Symbol, ...]]) -> None:
    """Warn when the `@log(p)` facts of a pf or initpf instance do not give the
    probabilities they name: they do not sum to 1 (LPMLN normalizes them), a value has two
    facts (their weights multiply), or a Boolean pf without a value argument has one fact
    (its absence weighs 1, so @log(p) gives it p / (1 + p))."""
    fact_weight: dict[Atom, Fraction] = {}
    fact_rules: dict[Atom, set[int]] = {}  # the soft facts of each atom (by rule index)
    rules_of: dict[Atom, set[int]] = {}  # the rules deriving each atom (by index)
    for index, rule in enumerate(program.rules):
        for head in rule.head:
            rules_of.setdefault(head, set()).add(index)
        if len(rule.head) != 1 or rule.choice or len(rule.body) != 1 or rule.body[0] > 0:
            continue
        role = roles.get(-rule.body[0])
        head_role = roles.get(rule.head[0])
        if (isinstance(role, SoftAtom) and isinstance(head_role, ConstantAtom)
                and head_role.constant.kind in (Kind.PF, Kind.INITPF)):
            probability = source.soft_rules[role.rule].probability
            if probability is not None:
                fact_weight[rule.head[0]] = fact_weight.get(rule.head[0], Fraction(1)) * probability
                fact_rules.setdefault(rule.head[0], set()).add(index)
    for (constant, step), by_value in atoms.items():
        if constant.kind not in (Kind.PF, Kind.INITPF):
            continue
        values = (TRUE,) if constant.by_presence else domains[constant]
        instance = [by_value.get(v) for v in values]
        plain = [a is not None and a in fact_weight and rules_of.get(a) == fact_rules[a] for a in instance]
        unweighted = [v for v, a in zip(values, instance, strict=True)
                      if a is not None and a not in fact_weight and rules_of.get(a)
                      and all(program.rules[i].choice for i in rules_of[a])]
        if not constant.by_presence and any(plain) and unweighted and sum(plain) + len(unweighted) == len(values):
            # an unweighted choice weighs 1: next to @log facts it is a probability of its own
            weights = [fact_weight[a] if a in fact_weight else Fraction(1) for a in instance if a is not None]
            total = sum(weights, Fraction(0))
            shares = ", ".join(f"{v}: {float(w / total):.6g}" for v, w in zip(values, weights, strict=True))
            location = constant_location(source, constant)
            warnings.warn(PbcpWarning(
                (f"{location}: " if location else "")
                + f"the value(s) {', '.join(map(str, unweighted))} of {constant.kind.prefix}{constant} at step {step} "
                "have no @log weight, only a choice rule, so each weighs 1 beside the @log facts of the others: "
                f"the distribution is {shares}; give every value its @log(p)"), stacklevel=3)
            continue
        if not all(plain):
            continue  # a value without a fact, or other rules derive it: not a plain distribution
        weights = [fact_weight[a] for a in instance if a is not None]
        if constant.by_presence:
            weights.append(Fraction(1))
        total = sum(weights, Fraction(0))
        doubled = [v for v, a in zip(values, instance, strict=True) if a is not None and len(fact_rules[a]) > 1]
        if abs(total - 1) <= Fraction(1, 10**9) and not doubled and not constant.by_presence:
            continue
        name = f"{constant.kind.prefix}{constant}"
        location = constant_location(source, constant)
        where = f"{location}: " if location else ""
        if constant.by_presence:
            p = weights[0]
            why = (f"{name} at step {step} has no value argument, so only its presence has a weight: LPMLN gives "
                   f"@log({float(p):.6g}) the probability {float(p):.6g} / (1 + {float(p):.6g}) = {float(p / total):.6g}; "
                   f"for the probability {float(p):.6g} write values, "
                   f"@log({float(p):.6g}) {constant.kind.prefix}{constant.name}(t, I) and "
                   f"@log({float(1 - p):.6g}) {constant.kind.prefix}{constant.name}(f, I)")
        else:
            shares = ", ".join(f"{v}: {float(w / total):.6g}" for v, w in zip(values, weights, strict=True))
            if doubled:
                why = (f"the @log probabilities of {name} at step {step}: the value(s) {', '.join(map(str, doubled))} "
                       f"have several @log facts, whose weights multiply (a file given twice doubles every fact), "
                       f"so they act as {shares}")
            else:
                why = (f"the @log probabilities of {name} at step {step} sum to {float(total):.6g}, not 1; "
                       f"LPMLN normalizes them, so they act as {shares}")
        warnings.warn(PbcpWarning(where + why), stacklevel=3)


def _kind_of(name: str) -> Kind | None:
    for prefix, kind in _PREFIXES:
        if name.startswith(prefix) and len(name) > len(prefix):
            return kind
    return None


def _utility(symbol: Symbol, source: LpmlnProgram,
             known: dict[tuple[Symbol, Symbol], UtilityAtom]) -> UtilityAtom:
    """The reward and step of a utility atom; `known` holds those of the (reward, step) pairs
    already read (a large domain has hundreds of thousands of utility atoms, few pairs)."""
    arguments = symbol.arguments
    if len(arguments) >= 2:
        cached = known.get((arguments[0], arguments[1]))
        if cached is not None:
            return cached
    where: SourceLocation | None = source.location_of(symbol.name, len(arguments))
    if len(arguments) < 2:
        raise InputError(
            f"utility atom {symbol} needs a value and a time step", where,
            notes=["write utility(V, T, ...) with V the reward and T the step it is received at"],
        )
    value = utility_value(arguments[0])
    if value is None:
        raise InputError(
            f"the reward {arguments[0]} of {symbol} is not a number", where,
            notes=['write an integer or a string holding a decimal or fraction, e.g. utility("2.5", I+1, id)'],
        )
    if arguments[1].type != SymbolType.Number:
        raise InputError(f"the time step {arguments[1]} of {symbol} is not an integer", where,
                         notes=["the second argument of utility(V, T, ...) is the step T"])
    if arguments[0].type == SymbolType.Number and abs(arguments[0].number) >= WRAP_WARNING:
        warnings.warn(PbcpWarning(
            f"{str(where) + ': ' if where else ''}the reward {arguments[0].number} of {symbol} is near the end of "
            "clingo's 32-bit integers: arithmetic beyond ±2147483647 wraps around silently, so it may not be "
            'the number meant; a large reward can be written as a string, e.g. utility("3000000000", I+1, id)'),
            stacklevel=3)
    known[arguments[0], arguments[1]] = UtilityAtom(value, arguments[1].number)
    return known[arguments[0], arguments[1]]


WRAP_WARNING = 2**30
"""Integer rewards of at least this size are reported: clingo's arithmetic wraps at 2^31."""


def utility_value(symbol: Symbol) -> Fraction | None:
    """The number a utility value stands for: an integer or a numeric string."""
    if symbol.type == SymbolType.Number:
        return Fraction(symbol.number)
    if symbol.type == SymbolType.String:
        try:
            return Fraction(symbol.string.replace(" ", ""))
        except (ValueError, ZeroDivisionError):
            return None
    return None
