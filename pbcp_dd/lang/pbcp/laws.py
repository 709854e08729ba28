"""The laws of a pBC+ description as rules (the paper's Figure 1), with the time step as the
last argument of every atom, as the LPMLN front end expects:

    static law            caused F if G                α: i:F ← i:G                 (i = 0..m)
    fluent dynamic law    caused F if G after H        α: i+1:F ← i+1:G ∧ i:H       (i = 0..m-1)
    pf declaration        caused c = {v: p, ...} if F  ln(p): i:c=v ← i:F
    initpf declaration    caused c = {v: p, ...}       ln(p): 0:c=v                 (in D_init)
    initial static law    initially F if G             α: ⊥ ← ¬0:F ∧ 0:G            (in D_init)
    observation law       observed F if G after H      α: i+1:F ← i+1:G ∧ i:H
    utility law           reward v if F after G        α: utility(v, i+1, id, X⃗) ← i+1:F ∧ i:G
    no concurrency        noconcurrency                α: ⊥ ← 2 {i:a=t : a an action}   (i = 0..m-1)
    an action every step  exactly one action           α: pbcp_some_action(i) ← i:a=t   (each action a)
                                                       α: ⊥ ← not pbcp_some_action(i)   (i = 0..m-1)
                                                       and the rule of noconcurrency
                          at least one action          the first two rules only

plus the usual BC+ abbreviations (`inertial`, `exogenous`, `default`, `nonexecutable`,
`unless`, and `noconcurrency` for "at most one action at a time").  `exactly one action`
removes the assignment with no action true (`none`) from A; with `noconcurrency` as well the
at-most-one constraint is written twice, once for each law, which changes nothing (a hard
rule).  Schematic variables range over their sorts (domain atoms in the rule bodies);
clingo does the grounding.  The pf declarations are :mod:`.distributions`.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Iterator
from fractions import Fraction

from ...errors import AssumptionViolation, PbcpError, PbcpWarning
from ..source import Span, located_error
from . import rules
from .distributions import Distributions
from .expressions import evaluate, mentions_variables, variables_in
from .formulas import USER, Context, Formulas, atom_of, reward_term, sort_atom
from .rules import Rule
from .symbols import BOOLEAN, PbcpKind
from .syntax import (
    And,
    Choice,
    Distribution,
    Expression,
    Formula,
    HeadItem,
    Law,
    Literal,
    Name,
    Not,
    Or,
    Term,
    Truth,
)

_VALUE = rules.Variable("X_V")
_FIRST_STEP = rules.Ground("0")

SOME_ACTION_PREDICATE = "pbcp_some_action"
"""pbcp_some_action(step): some action is true at that step (`exactly one action`, `at least one action`)."""


class Laws:
    """Translates the laws one by one; remembers what the checks after the last law need."""

    def __init__(self, formulas: Formulas) -> None:
        self.formulas = formulas
        self.symbols = formulas.symbols
        self.distributions = Distributions(formulas)
        self.utility_ids = itertools.count()
        self.ab_causes: dict[str, list[tuple[Span, str | None, set[str]]]] = {}
        self.caused: set[str] = set()
        self.static_values: dict[str, set[bool]] = {}
        """Per Boolean constant, the truth values the static laws and defaults may cause
        (the laws that give D0 its stable models)."""

    def _record_abnormality_cause(self, law: Law, choice: bool) -> None:
        """Remember what an abnormality atom depends on (Assumption 4 for pf `unless`)."""
        kinds: set[PbcpKind] = set()
        abnormalities: set[str] = set()
        for formula in (law.if_, law.after):
            if formula is not None:
                for name in _constant_names(formula):
                    if name in self.symbols.constants:
                        kinds.add(self.symbols.constants[name].kind)
                    elif name in self.symbols.abnormalities:
                        abnormalities.add(name)
        for term in law.unless:
            if isinstance(term, Name):
                abnormalities.add(term.name)
        for item in law.head:
            literal = item.literal if isinstance(item, Choice) else item
            if isinstance(literal, Literal) and isinstance(literal.term, Name) and literal.term.name in self.symbols.abnormalities:
                reason = None
                if choice or isinstance(item, Choice):
                    reason = "a choice (default)"
                elif law.after is not None:
                    reason = "a dynamic law"
                elif kinds - {PbcpKind.RIGID}:
                    kind = min(kinds - {PbcpKind.RIGID}, key=lambda k: k.value)
                    reason = f"a law that mentions a {kind.words}"
                self.ab_causes.setdefault(literal.term.name, []).append((law.span, reason, abnormalities))

    def check_abnormalities(self) -> None:
        """An abnormality in the `unless` part of a pf declaration must be rigid (Assumption 4)."""
        varying: dict[str, tuple[Span, str]] = {}
        changed = True
        while changed:
            changed = False
            for name, causes in self.ab_causes.items():
                if name in varying:
                    continue
                for span, reason, depends in causes:
                    inherited = next((d for d in sorted(depends) if d in varying), None)
                    if reason is None and inherited is not None:
                        reason = f"a law that depends on the abnormality {inherited}"
                    if reason is not None:
                        varying[name] = (span, reason)
                        changed = True
                        break
        for name, span in self.distributions.pf_unless:
            if name in varying:
                cause_span, reason = varying[name]
                raise AssumptionViolation(
                    4, f"the pf declaration depends on the abnormality {name}, which is not rigid",
                    notes=[f"{name} is caused at {cause_span.location()} by {reason}",
                           "a pf declaration may depend only on rigid constants, so that its distribution "
                           "is the same in every state"],
                    location=span.location())

    def law(self, law: Law) -> list[Rule]:
        """The rules of a law (and what it gives a value to, for `check_values_given`)."""
        handler = getattr(self, f"_law_{law.kind}")
        rules: list[Rule] = handler(law)
        heads: list[Term] = list(law.constants) if law.kind in ("inertial", "exogenous") else []
        for item in law.head:
            if isinstance(item, Distribution):
                heads.append(item.constant)
            elif isinstance(item, Choice):
                heads.append(item.literal.term)
            elif isinstance(item, Literal):
                heads.append(item.term)
        self.caused.update(t.name for t in heads if isinstance(t, Name))
        if law.kind in ("caused", "default") and law.after is None:
            for item in law.head:
                self._record_static_value(item)
        return rules

    def _record_static_value(self, item: HeadItem) -> None:
        if isinstance(item, Distribution):
            if isinstance(item.constant, Name):
                self.static_values.setdefault(item.constant.name, set()).update((True, False))
            return
        literal = item.literal if isinstance(item, Choice) else item
        if not isinstance(literal, Literal) or not isinstance(literal.term, Name):
            return
        values = self.static_values.setdefault(literal.term.name, set())
        if literal.value is None:
            values.add(not literal.tilde)
        elif isinstance(literal.value, Truth):
            values.add(bool(literal.value.value) != literal.tilde)
        else:
            values.update((True, False))  # a variable or an expression: either

    def check_values_given(self) -> None:
        """Constants without a default value need some law that gives them one; a Boolean
        statically determined fluent that only one of its values can be caused for loses the
        states where that value is not caused (a warning: usually a forgotten default)."""
        for constant in self.symbols.constants.values():
            values = self.static_values.get(constant.name, set())
            if constant.kind is PbcpKind.SD and constant.boolean and len(values) == 1:
                (value,) = values
                missing = "~" + constant.name if value else constant.name
                warnings.warn(PbcpWarning(
                    f"{constant.span.location()}: the statically determined fluent {constant.name} is caused only to "
                    f"be {'true' if value else 'false'}, so the states where no law causes that have no value for it "
                    f"and are not in S; if it is {'false' if value else 'true'} otherwise, add `default {missing}.`"),
                    stacklevel=2)
            if constant.name in self.caused:
                continue
            kind = constant.kind
            if kind in (PbcpKind.PF, PbcpKind.INITPF):
                raise located_error(f"the {kind.words} {constant.name} has no declaration", constant.span,
                                    f"give its distribution: `caused {constant.name} = {{v1: p1, ..., vn: pn}}.`")
            if kind is PbcpKind.SD or (kind is PbcpKind.RIGID and not constant.boolean) or (
                    kind is PbcpKind.REGULAR and not constant.inertial):
                raise located_error(f"the {kind.words} {constant.name} has no law that gives it a value",
                                    constant.span,
                                    f"add a law such as `caused {constant.name} = v if ...` or `default {constant.name} = v`"
                                    + ("" if kind is not PbcpKind.REGULAR else ", or declare it as an inertialFluent"))

    def _law_caused(self, law: Law) -> list[Rule]:
        distributions = [h for h in law.head if isinstance(h, Distribution)]
        if distributions:
            if len(law.head) != 1:
                raise located_error("a pf declaration has a single head c = {v1: p1, ...}", law.span)
            return self.distributions.declaration(law, distributions[0])
        dynamic = law.after is not None
        self._record_abnormality_cause(law, choice=False)
        constraint = all(isinstance(item, Truth) and not item.value for item in law.head)
        kind = "dynamic" if dynamic else "constraint" if constraint else "static"
        if not dynamic and any(self._is_rigid(item) for item in law.head):
            kind = "rigid"
            if law.unless:
                raise located_error("a law that causes a rigid constant cannot have an `unless` part", law.span,
                                    "abnormality atoms depend on the time step; rigid constants do not")
        context = Context(kind, law.span)
        head_step = rules.NEXT_STEP if dynamic else rules.STEP
        body_step = rules.STEP
        bodies = self._bodies(law, context, head_step, body_step)
        result = []
        for item in law.head:
            head: rules.Head | None
            if isinstance(item, Truth):
                if item.value:
                    raise located_error("`caused true` says nothing", item.span, "write the atom the law causes")
                head = None
            elif isinstance(item, Choice):
                atom, comparison = self.formulas.atom(item.literal, context, "head", head_step)
                if comparison is not None:
                    raise located_error("a choice {c = v} needs a constant", item.span)
                assert atom is not None
                head = rules.Choice((atom,))
            else:
                assert isinstance(item, Literal)
                atom, comparison = self.formulas.atom(item, context, "head", head_step)
                if comparison is not None:
                    raise located_error("the head of a law is a constant atom, `false` or a choice", item.span)
                head = atom
            result.extend(self._rules(head, bodies, context, rules.ACTION_STEP if dynamic else rules.EVERY_STEP))
        return result

    def _is_rigid(self, item: HeadItem) -> bool:
        literal = item.literal if isinstance(item, Choice) else item
        if not isinstance(literal, Literal) or not isinstance(literal.term, Name):
            return False
        constant = self.symbols.constants.get(literal.term.name)
        return constant is not None and constant.kind is PbcpKind.RIGID

    def _bodies(self, law: Law, context: Context, if_step: rules.Term,
                after_step: rules.Term) -> list[list[rules.BodyElement]]:
        bodies: list[list[rules.BodyElement]] = [[]]
        if law.if_ is not None:
            bodies = self.formulas.dnf(law.if_, context, "if", if_step)
        if law.after is not None:
            after = self.formulas.dnf(law.after, context, "after", after_step)
            bodies = [left + right for left in bodies for right in after]
        unless = [self.formulas.unless(term, context, if_step) for term in law.unless]
        where = self.formulas.where(law.where, context)
        return [[*body, *unless, *where] for body in bodies]

    def _rules(self, head: rules.Head | None, bodies: list[list[rules.BodyElement]], context: Context,
               step: rules.Literal) -> list[Rule]:
        """A rule for each body, with the step guard where the rule mentions the step and the
        sorts of the law's variables."""
        uses_step = (head is not None and "X_I" in str(head)) or any("X_I" in str(e) for body in bodies for e in body)
        # a dynamic law holds for each step i < m even when it mentions nothing of step i
        # (`nonexecutable true`): without its guard it would also constrain D0
        dynamic = step == rules.ACTION_STEP
        guards = ([step] if uses_step or dynamic else []) + self.formulas.sort_atoms(context)
        return [Rule(head, (*guards, *body)) for body in bodies]

    def _law_inertial(self, law: Law) -> list[Rule]:
        result = []
        for term in law.constants:
            context = Context("dynamic", law.span)
            constant, predicate, arguments = self.formulas.constant(term, context, "head")
            if constant is None or constant.kind is not PbcpKind.REGULAR:
                raise located_error(f"`inertial` takes regular fluents; {term.name} is {'an abnormality' if constant is None else 'a ' + constant.kind.words}",  # type: ignore[union-attr]
                                    law.span, "inertial c says that c keeps its value unless a law changes it")
            value_sort = constant.sort
            now = atom_of(predicate, arguments, _VALUE, rules.STEP)
            nxt = atom_of(predicate, arguments, _VALUE, rules.NEXT_STEP)
            guards = [*self.formulas.sort_atoms(context), sort_atom(value_sort, _VALUE),
                      *self.formulas.where(law.where, context)]
            result.append(Rule(rules.Choice((nxt,)), (rules.Literal(now), *guards, rules.ACTION_STEP)))
        return result

    def _law_exogenous(self, law: Law) -> list[Rule]:
        result = []
        for term in law.constants:
            context = Context("static", law.span)
            if not isinstance(term, Name) or term.name not in self.symbols.constants:
                raise located_error("`exogenous` takes actions or fluents", getattr(term, "span", None))
            constant = self.symbols.constants[term.name]
            if constant.kind is PbcpKind.ACTION:
                self.formulas.constant(term, Context("dynamic", law.span), "after")
                continue  # actions are exogenous already
            if constant.kind not in (PbcpKind.REGULAR, PbcpKind.SD):
                raise located_error(f"`exogenous` takes actions or fluents, not the {constant.kind.words} {constant.name}", law.span)
            _, predicate, arguments = self.formulas.constant(term, context, "head")
            atom = atom_of(predicate, arguments, _VALUE, rules.STEP)
            result.append(Rule(rules.Choice((atom,)), (rules.EVERY_STEP, *self.formulas.sort_atoms(context),
                                                       sort_atom(constant.sort, _VALUE),
                                                       *self.formulas.where(law.where, context))))
        return result

    def _law_default(self, law: Law) -> list[Rule]:
        (literal,) = law.head
        assert isinstance(literal, Literal)
        return self._law_caused(Law("caused", (Choice(literal, literal.span),), law.if_, law.after, law.unless,
                                    law.where, span=law.span))

    def _law_nonexecutable(self, law: Law) -> list[Rule]:
        context = Context("nonexecutable", law.span)
        assert law.formula is not None
        bodies = self.formulas.dnf(law.formula, context, "formula", rules.STEP)
        if law.if_ is not None:
            condition = self.formulas.dnf(law.if_, context, "if", rules.STEP)
            bodies = [left + right for left in bodies for right in condition]
        unless = [self.formulas.unless(term, context, rules.STEP) for term in law.unless]
        bodies = [[*b, *unless, *self.formulas.where(law.where, context)] for b in bodies]
        return self._rules(None, bodies, context, rules.ACTION_STEP)

    def _law_initially(self, law: Law) -> list[Rule]:
        context = Context("initially", law.span)
        (literal,) = law.head
        assert isinstance(literal, Literal)
        atom, comparison = self.formulas.atom(literal, context, "head", _FIRST_STEP)
        if comparison is not None:
            raise located_error("`initially` takes a fluent atom", literal.span)
        assert atom is not None
        bodies = self.formulas.dnf(law.if_, context, "if", _FIRST_STEP) if law.if_ is not None else [[]]
        where = self.formulas.where(law.where, context)
        return [Rule(None, (rules.Literal(atom, 1), *self.formulas.sort_atoms(context), *body, *where), init=True)
                for body in bodies]

    def _law_observed(self, law: Law) -> list[Rule]:
        context = Context("observed", law.span)
        (literal,) = law.head
        assert isinstance(literal, Literal)
        atom, comparison = self.formulas.atom(literal, context, "head", rules.NEXT_STEP)
        if comparison is not None:
            raise located_error("`observed` takes an observation atom", literal.span)
        bodies = self._bodies(law, context, rules.NEXT_STEP, rules.STEP)
        return self._rules(atom, bodies, context, rules.ACTION_STEP)

    def _law_reward(self, law: Law) -> list[Rule]:
        context = Context("reward", law.span)
        bodies = self._bodies(law, context, rules.NEXT_STEP, rules.STEP)
        assert law.value is not None
        value, lookup = self._reward_value(law.value, context)
        for name in variables_in(law.value, self.symbols) if lookup is None else ():
            sort = self.symbols.variables[name]
            objects = self.symbols.sorts.get(sort, []) if sort != BOOLEAN else ["t", "f"]
            if any(not isinstance(o, Fraction) for o in objects):
                raise located_error(f"the reward depends on the variable {name}, which ranges over {sort}, "
                                    "a sort that is not all numbers", getattr(law.value, "span", law.span),
                                    "a reward is a number: use a variable over a numeric sort, or a parameter")
        identifier = next(self.utility_ids)
        variables = rules.Function("", tuple(rules.Variable(f"{USER}{name}") for name in context.variables))
        head = rules.Atom("utility", (value, rules.NEXT_STEP, rules.Ground(str(identifier)), variables), spaced=True)
        extra = () if lookup is None else (lookup,)
        return [Rule(head, (rules.ACTION_STEP, *self.formulas.sort_atoms(context), *extra, *body)) for body in bodies]

    def _reward_value(self, expression: Expression, context: Context) -> tuple[rules.Term, rules.Literal | None]:
        """The reward of a utility law as a clingo term: a constant one as a number, or as the
        string of the number where clingo's integers cannot hold it (the string is exact); one
        with variables as clingo's integer arithmetic, or where that cannot compute it (a
        table, a function, a fraction) as a value looked up in facts the translator computes
        exactly for every binding (the literal that binds it)."""
        if mentions_variables(expression, self.symbols):
            try:
                return self.formulas.expression(expression, context), None
            except PbcpError:
                if not all(self._numeric(name) for name in variables_in(expression, self.symbols)):
                    raise  # a variable over objects that are not numbers: clingo's message says why
                return self.formulas.tabulated_value(expression, context)
        value = evaluate(expression, self.symbols)
        span = getattr(expression, "span", context.span)
        try:
            finite = math.isfinite(float(value))
        except OverflowError:
            finite = False
        if not finite:
            raise located_error("the reward is too large for a reward of the POMDP", span,
                                "rewards are floating-point numbers (at most about 1.8e308 in size)")
        return reward_term(value), None

    def _numeric(self, name: str) -> bool:
        """Whether the variable ranges over numbers only."""
        sort = self.symbols.variables[name]
        return sort != BOOLEAN and all(isinstance(o, Fraction) for o in self.symbols.sorts.get(sort, []))

    def _action_atoms(self, law: Law, written: str) -> list[tuple[rules.Atom, tuple[rules.Literal, ...]]]:
        """Every action constant as the atom `i:a = t` (arguments Y0, Y1, ...) with the sort
        atoms of its arguments; a located error if the description has no actions."""
        atoms = []
        for constant in self.symbols.constants.values():
            if constant.kind is not PbcpKind.ACTION:
                continue
            variables = [rules.Variable(f"Y{i}") for i in range(len(constant.argument_sorts))]
            atom = atom_of(constant.prefix + constant.name, variables, rules.Ground("t"), rules.STEP)
            atoms.append((atom, tuple(sort_atom(s, v) for s, v in zip(constant.argument_sorts, variables, strict=True))))
        if not atoms:
            raise located_error(f"`{written}` needs actions", law.span,
                                "declare them in `:- constants`, e.g. `Listen, Open(door) :: exogenousAction`")
        return atoms

    def _at_most_one_action(self, law: Law, written: str) -> Rule:
        """⊥ ← two actions at step i (i < m)."""
        return Rule(None, (rules.ACTION_STEP, rules.TwoOf(tuple(self._action_atoms(law, written)))))

    def _at_least_one_action_rules(self, law: Law, written: str) -> list[Rule]:
        """pbcp_some_action(i) ← i:a = t for every action a, and ⊥ ← not pbcp_some_action(i)
        (i < m): some action happens at every step."""
        some = rules.Atom(SOME_ACTION_PREDICATE, (rules.STEP,))
        result = [Rule(some, (rules.ACTION_STEP, *conditions, rules.Literal(atom)))
                  for atom, conditions in self._action_atoms(law, written)]
        result.append(Rule(None, (rules.ACTION_STEP, rules.Literal(some, 1))))
        return result

    def _law_noconcurrency(self, law: Law) -> list[Rule]:
        return [self._at_most_one_action(law, "noconcurrency")]

    def _law_exactly_one_action(self, law: Law) -> list[Rule]:
        # with `noconcurrency.` too the at-most-one constraint appears twice (once per law,
        # each located at its own law): a hard rule twice is the same hard rule
        return [*self._at_least_one_action_rules(law, "exactly one action"),
                self._at_most_one_action(law, "exactly one action")]

    def _law_at_least_one_action(self, law: Law) -> list[Rule]:
        return self._at_least_one_action_rules(law, "at least one action")



def _constant_names(formula: Formula) -> Iterator[str]:
    """The names used as atoms in a formula (constants and abnormalities)."""
    if isinstance(formula, Literal):
        if isinstance(formula.term, Name):
            yield formula.term.name
    elif isinstance(formula, Not):
        yield from _constant_names(formula.operand)
    elif isinstance(formula, (And, Or)):
        for operand in formula.operands:
            yield from _constant_names(operand)

