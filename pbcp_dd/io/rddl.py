"""RDDL (the language of the probabilistic planning competitions) for pyRDDLGym: a writer.

The factored model becomes a POMDP domain and an instance:

* one enumerated type per distinct set of values (``@left``; a value that two types share is
  prefixed with its variable's name, ``@Heard_left``, since an enum literal belongs to one
  type in pyRDDLGym);
* a ``state-fluent`` per state variable, an ``observ-fluent`` per observation variable and a
  Boolean ``action-fluent`` per action; ``none`` (where A has it) is the default, no action
  set; ``max-nondef-actions = 1``, and where A has no ``none`` an action precondition asks
  for some action;
* one ``cpfs`` expression per next-state and observation variable, built from its CPT as a
  decision tree over the parents the CPT has (``if`` over actions, ``if``/``switch`` over
  values, the largest group of equal rows as the default branch, a parent the rows do not
  depend on left out, an unchanged variable written as itself), with ``Discrete(type, ...)``
  leaves; the reward is the sum of its terms (pyRDDLGym evaluates it after the next-state
  expressions, so terms on next values read the primed fluents);
* the instance holds the initial state, the discount and the horizon.

RDDL's initial state is a single state.  Where b0 is uncertain, the nearest faithful
encoding draws it at the first step: a state fluent ``pbcp_started`` (false at first) and,
per uncertain variable X, an interm fluent ``X_now`` = ``X`` once started and a draw from
b0 before; every expression on the current state reads ``X_now``.  The first step is then
exactly a step of the POMDP from a state drawn from b0 (the value of X before it, the
fluent's default, is never used).

Nothing in a factored model is unexportable: every CPT is a finite table.  A model without
observation variables gets a constant observation fluent (RDDL would make it an MDP).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np
import numpy.typing as npt

from .. import __version__
from ..errors import UsageError
from ..model.factored import FactoredPomdp, Parent, Slice, Variable, check_factored
from .names import unique_identifiers

NO_ACTION = "none"
_CERTAIN = 1e-12
"""A row with one nonzero entry this close to 1 is a certain value (float rounding of 1)."""
_SEARCH_LIMIT = 4096
"""Tables up to this many cells get the split order that gives the shortest expression."""
STARTED = "pbcp_started"
NO_OBSERVATION = "pbcp_no_observation"

RESERVED = frozenset({
    "domain", "instance", "horizon", "discount", "objects", "init-state", "requirements",
    "state-action-constraints", "action-preconditions", "termination", "state-invariants", "types",
    "object", "bool", "int", "real", "neg-inf", "pos-inf", "pvariables", "non-fluent", "non-fluents",
    "state-fluent", "interm-fluent", "derived-fluent", "observ-fluent", "action-fluent", "param-fluent",
    "level", "default", "max-nondef-actions", "terminate-when", "terminal", "cpfs", "cdfs", "policy",
    "reward", "forall", "exists", "argmax", "argmin", "sum", "prod", "min", "max", "true", "false",
    "if", "then", "else", "switch", "case", "otherwise", "KronDelta", "DiracDelta", "Uniform",
    "Bernoulli", "Discrete", "UnnormDiscrete", "Normal", "Poisson", "Exponential", "Weibull", "Gamma",
    "Binomial", "NegativeBinomial", "Beta", "Geometric", "Pareto", "Student", "Gumbel", "Laplace",
    "Cauchy", "Gompertz", "ChiSquare", "Kumaraswamy", "MultivariateNormal", "MultivariateStudent",
    "Dirichlet", "Multinomial", "det", "inverse", "pinverse", "cholesky", "row", "col",
    "abs", "sgn", "round", "floor", "ceil", "cos", "sin", "tan", "exp", "ln", "log", "sqrt", "pow",
    STARTED, NO_OBSERVATION,
})

_INVALID = re.compile(r"[^A-Za-z0-9]+")


def rddl_identifier(text: str, prefix: str = "x") -> str:
    """An RDDL identifier for `text` (letters, digits and inner underscores)."""
    name = _INVALID.sub("_", text.replace("*", "_x_")).strip("_") or prefix
    if not name[0].isalpha():
        name = f"{prefix}_{name}"
    return name


def _unique(texts: Sequence[str], prefix: str, used: set[str]) -> list[str]:
    return unique_identifiers(texts, prefix, RESERVED, make=rddl_identifier, used=used)


@dataclass(frozen=True)
class RddlFiles:
    """The domain and the instance, as pyRDDLGym reads them (two texts)."""

    domain: str
    instance: str
    domain_name: str
    instance_name: str

    def text(self) -> str:
        """Both in one file."""
        return f"{self.domain}\n{self.instance}"


class RddlNames:
    """RDDL names of the types, literals, fluents and actions of a model."""

    def __init__(self, model: FactoredPomdp) -> None:
        used: set[str] = set()
        variables = (*model.state_variables, *model.observation_variables)
        names = _unique([v.name for v in variables], "v", used)
        self.fluent = {v.name: n for v, n in zip(variables, names, strict=True)}
        acting = [a for a in model.actions if a != NO_ACTION]
        self.action = dict(zip(acting, _unique(acting, "a", used), strict=True))
        self.now = {v.name: n for v, n in zip(model.state_variables,
                                              _unique([f"{self.fluent[v.name]}_now" for v in model.state_variables], "v", used),
                                              strict=True)}
        # one enumerated type per distinct tuple of values, named after its first variable
        self.type: dict[str, str] = {}
        self.literals: dict[str, list[str]] = {}
        self.types: list[tuple[str, list[str]]] = []
        by_values: dict[tuple[str, ...], tuple[str, list[str]]] = {}
        literal_owner: dict[str, str] = {}
        for variable in variables:
            if variable.values not in by_values:
                type_name = _unique([f"{self.fluent[variable.name]}_value"], "t", used)[0]
                plain = [rddl_identifier(v, "v") for v in variable.values]
                clash = len(set(plain)) != len(plain) or any(p in literal_owner for p in plain)
                # a compound variable's literals take the name of its first constant's function
                owner = rddl_identifier(variable.constants[0].split("(")[0]) if variable.is_compound else self.fluent[variable.name]
                literals = [f"{owner}_{p}" for p in plain] if clash else plain
                if len(set(literals)) != len(literals) or any(p in literal_owner for p in literals):
                    literals = [f"{type_name}_{i}" for i in range(len(plain))]
                for literal in literals:
                    literal_owner[literal] = type_name
                by_values[variable.values] = (type_name, literals)
                self.types.append((type_name, literals))
            self.type[variable.name], self.literals[variable.name] = by_values[variable.values]


def _number(value: float) -> str:
    """A decimal with at most 15 significant digits (pyRDDLGym's lexer has no exponents):
    0.7999999999999999 is written 0.8."""
    if value == int(value) and abs(value) < 1e15:
        return str(int(value))
    return np.format_float_positional(float(value), precision=15, unique=True, fractional=False, trim="-")


def _signed(value: float) -> str:
    text = _number(value)
    return f"({text})" if value < 0 else text


class _Writer:
    """Builds the expressions of one model."""

    def __init__(self, model: FactoredPomdp, names: RddlNames, uncertain: set[str]) -> None:
        self.model = model
        self.names = names
        self.uncertain = uncertain
        self.memo: dict[tuple[object, ...], str] = {}
        self.leaves: dict[str, Callable[[npt.NDArray[np.float64]], str]] = {}

    def leaf(self, variable: str) -> Callable[[npt.NDArray[np.float64]], str]:
        """The leaf of `variable`'s distributions (one object per type, kept: the memo keys on it)."""
        type_name = self.names.type[variable]
        if type_name not in self.leaves:
            self.leaves[type_name] = _distribution_leaf(type_name, self.names.literals[variable])
        return self.leaves[type_name]

    def reference(self, parent: Parent, *, initial: bool = False) -> str:
        if parent.slice is Slice.NEXT:
            return f"{self.names.fluent[parent.variable]}'"
        if parent.variable in self.uncertain:
            return self.names.now[parent.variable]
        return self.names.fluent[parent.variable]

    def condition(self, parent: Parent, indices: Sequence[int], reference: Callable[[Parent], str]) -> str:
        if parent.slice is Slice.ACTION:
            atoms = [self.names.action[self.model.actions[i]] for i in indices]
        else:
            literals = self.names.literals[parent.variable]
            ref = reference(parent)
            atoms = [f"{ref} == @{literals[i]}" for i in indices]
            if len(atoms) > 1:
                atoms = [f"({atom})" for atom in atoms]
        return " | ".join(atoms)

    def tree(self, values: npt.NDArray[np.float64], parents: Sequence[Parent], leaf: Callable[[npt.NDArray[np.float64]], str],
             reference: Callable[[Parent], str], depth: int, child: str | None = None) -> str:
        """An expression for `values` (one axis per parent, then the leaf's axes)."""
        key = (values.tobytes(), values.shape, tuple(parents), depth, child, id(leaf))
        if key not in self.memo:
            self.memo[key] = self._tree(values, parents, leaf, reference, depth, child)
        return self.memo[key]

    def _tree(self, values: npt.NDArray[np.float64], parents: Sequence[Parent], leaf: Callable[[npt.NDArray[np.float64]], str],
              reference: Callable[[Parent], str], depth: int, child: str | None) -> str:
        kept = []
        for axis in range(len(parents)):
            first = np.take(values, [0], axis=axis)
            if not np.array_equal(np.broadcast_to(first, values.shape), values):
                kept.append(axis)
        values = values[tuple(slice(None) if axis in kept else 0 for axis in range(len(parents)))]
        parents = [parents[axis] for axis in kept]
        if not parents:
            return leaf(values)
        if len(parents) > 1 and values.size <= _SEARCH_LIMIT:
            best = None
            for k in range(len(parents)):
                order = [k, *(j for j in range(len(parents)) if j != k)]
                moved = np.moveaxis(values, order, list(range(len(parents))))
                text = self.split(moved, [parents[j] for j in order], leaf, reference, depth, child)
                if best is None or len(text) < len(best):
                    best = text
            assert best is not None
            return best
        return self.split(values, parents, leaf, reference, depth, child)

    def split(self, values: npt.NDArray[np.float64], parents: Sequence[Parent], leaf: Callable[[npt.NDArray[np.float64]], str],
              reference: Callable[[Parent], str], depth: int, child: str | None) -> str:
        """The expression that branches on the first parent."""
        parent = parents[0]
        if (len(parents) == 1 and child is not None and parent.slice is not Slice.ACTION
                and self.names.type[parent.variable] == self.names.type[child]
                and np.array_equal(values, np.eye(values.shape[0]))):
            return reference(parent)  # the value is kept
        n = values.shape[0]
        pad = "    " * (depth + 1)
        texts = [self.tree(values[i], parents[1:], leaf, reference, depth + 1, child) for i in range(n)]
        groups: dict[str, list[int]] = {}
        for i, text in enumerate(texts):
            groups.setdefault(text, []).append(i)
        if len(groups) == 1:
            return texts[0]
        ordered = list(groups.values())
        if parent.slice is Slice.ACTION and NO_ACTION in self.model.actions:
            none = self.model.actions.index(NO_ACTION)
            default = next(g for g in ordered if none in g)
        else:
            default = max(ordered, key=len)
        branches = [g for g in ordered if g is not default]
        if parent.slice is not Slice.ACTION and len(branches) > 1:
            literals = self.names.literals[parent.variable]
            cases = [f"{pad}case @{literals[i]} : {texts[g[0]]}" for g in branches for i in g]
            cases.append(f"{pad}default : {texts[default[0]]}")
            return f"switch ({reference(parent)}) {{\n" + ",\n".join(cases) + "\n" + "    " * depth + "}"
        text = ""
        for g in branches:
            text += f"if ({self.condition(parent, g, reference)}) then\n{pad}{texts[g[0]]}\n{'    ' * depth}else "
        # the default branch continues the chain at this depth
        tail = self.tree(values[default[0]], parents[1:], leaf, reference, depth, child)
        return text + tail


def _distribution_leaf(type_name: str, literals: Sequence[str]) -> Callable[[npt.NDArray[np.float64]], str]:
    def leaf(row: npt.NDArray[np.float64]) -> str:
        support = np.nonzero(row)[0]
        if len(support) == 1 and abs(row[support[0]] - 1.0) <= _CERTAIN:
            return f"@{literals[int(support[0])]}"
        cases = ", ".join(f"@{literal} : {_number(float(p))}" for literal, p in zip(literals, row, strict=True))
        return f"Discrete({type_name}, {cases})"

    return leaf


def _reward_leaf(value: npt.NDArray[np.float64]) -> str:
    return _signed(float(value))


def _uncertain_variables(model: FactoredPomdp) -> tuple[set[str], dict[str, int]]:
    """The state variables b0 does not fix, and the start value of the others."""
    fixed: dict[str, int] = {}
    for table in model.initial:
        assert table.child is not None
        rows = table.values.reshape(-1, table.values.shape[-1])
        first = rows[0]
        if np.all(rows == first) and np.count_nonzero(first) == 1:
            fixed[table.child] = int(np.nonzero(first)[0][0])
    uncertain = {v.name for v in model.state_variables if v.name not in fixed}
    # a fixed variable whose table reads an uncertain one cannot occur (it would not be fixed)
    return uncertain, fixed


def rddl_files(model: FactoredPomdp, *, name: str = "pbcp", horizon: int = 100, source: str | None = None) -> RddlFiles:
    """The RDDL domain and instance of `model` (after :func:`check_factored`)."""
    check_factored(model)
    if horizon < 1:
        raise UsageError(f"the RDDL horizon must be at least 1, not {horizon}")
    names = RddlNames(model)
    uncertain, fixed = _uncertain_variables(model)
    writer = _Writer(model, names, uncertain)
    domain_name = rddl_identifier(name, "pbcp")
    instance_name = f"{domain_name}_inst"
    lines: list[str] = []
    add = lines.append
    add(f"// POMDP of Definition 1 (Wang, Zhang and Lee 2019), written by pbcp-dd {__version__}"
        + (f" from {source}" if source else ""))
    add(f"// {len(model.state_variables)} state variables, {len(model.actions)} actions, "
        f"{len(model.observation_variables)} observation variables")
    if uncertain:
        add("// b0 is uncertain: it is drawn at the first step (pbcp_started, the *_now fluents)")
    add(f"domain {domain_name} {{")
    add("    requirements = { partially-observed };")
    add("")
    add("    types {")
    for type_name, literals in names.types:
        add(f"        {type_name} : {{{', '.join('@' + lit for lit in literals)}}};")
    if not model.observation_variables:
        add(f"        {NO_OBSERVATION}_value : {{@{NO_OBSERVATION}}};")
    add("    };")
    add("")
    add("    pvariables {")
    for variable in model.state_variables:
        literals = names.literals[variable.name]
        default = literals[fixed.get(variable.name, 0)]
        comment = _variable_comment(variable, literals)
        add(f"        {names.fluent[variable.name]} : {{ state-fluent, {names.type[variable.name]}, default = @{default} }};"
            + comment)
    if uncertain:
        add(f"        {STARTED} : {{ state-fluent, bool, default = false }};   // b0 has been drawn")
        for variable in model.state_variables:
            if variable.name in uncertain:
                add(f"        {names.now[variable.name]} : {{ interm-fluent, {names.type[variable.name]} }};"
                    f"   // {names.fluent[variable.name]}, drawn from b0 at the first step")
    for variable in model.observation_variables:
        add(f"        {names.fluent[variable.name]} : {{ observ-fluent, {names.type[variable.name]} }};"
            + _variable_comment(variable, names.literals[variable.name]))
    if not model.observation_variables:
        add(f"        {NO_OBSERVATION} : {{ observ-fluent, {NO_OBSERVATION}_value }};   // nothing is observed")
    for action, fluent in names.action.items():
        add(f"        {fluent} : {{ action-fluent, bool, default = false }};"
            + (f"   // {action}" if fluent != action else ""))
    add("    };")
    add("")
    add("    cpfs {")
    initial = {t.child: t for t in model.initial}
    for variable in model.state_variables:
        if variable.name not in uncertain:
            continue
        table = initial[variable.name]
        leaf = writer.leaf(variable.name)
        draw = writer.tree(table.values, table.parents, leaf, writer.reference, 2)
        add(f"        {names.now[variable.name]} = if ({STARTED}) then {names.fluent[variable.name]}")
        add(f"            else {draw};")
    for table in model.transitions:
        assert table.child is not None
        leaf = writer.leaf(table.child)
        add(f"        {names.fluent[table.child]}' = {writer.tree(table.values, table.parents, leaf, writer.reference, 2, table.child)};")
    if uncertain:
        add(f"        {STARTED}' = true;")
    for table in model.observations:
        assert table.child is not None
        leaf = writer.leaf(table.child)
        add(f"        {names.fluent[table.child]} = {writer.tree(table.values, table.parents, leaf, writer.reference, 2)};")
    if not model.observation_variables:
        add(f"        {NO_OBSERVATION} = @{NO_OBSERVATION};")
    add("    };")
    add("")
    terms = [writer.tree(t.values, t.parents, _reward_leaf, writer.reference, 2) for t in model.rewards if np.any(t.values)]
    if terms:
        add("    reward = " + "\n        + ".join(t if " " not in t else f"({t})" for t in terms) + ";")
    else:
        add("    reward = 0;")
    if NO_ACTION not in model.actions:
        add("")
        add("    action-preconditions {")
        add("        // A has no `none`: an action at every step (and at most one, max-nondef-actions)")
        add("        " + " | ".join(names.action.values()) + ";")
        add("    };")
    add("}")
    domain = "\n".join(lines) + "\n"

    inst: list[str] = [f"non-fluents {domain_name}_nf {{", f"    domain = {domain_name};", "}", ""]
    inst.append(f"instance {instance_name} {{")
    inst.append(f"    domain = {domain_name};")
    inst.append(f"    non-fluents = {domain_name}_nf;")
    starts = [f"{names.fluent[v.name]} = @{names.literals[v.name][fixed[v.name]]};" for v in model.state_variables
              if v.name in fixed]
    if uncertain:
        starts.append(f"{STARTED} = false;")
    inst.append("    init-state {")
    inst.extend(f"        {s}" for s in starts)
    inst.append("    };")
    inst.append("    max-nondef-actions = 1;")
    inst.append(f"    horizon = {horizon};")
    inst.append(f"    discount = {_number(model.discount)};")
    inst.append("}")
    return RddlFiles(domain, "\n".join(inst) + "\n", domain_name, instance_name)


def _variable_comment(variable: Variable, literals: Sequence[str]) -> str:
    if variable.is_compound:
        mapping = "; ".join(f"@{lit} = {', '.join(f'{c}={v}' for c, v in zip(variable.constants, combo, strict=True))}"
                            for lit, combo in zip(literals, variable.assignments, strict=True))
        return f"   // {variable.name}: {mapping}"
    if rddl_identifier(variable.name) != variable.name:
        return f"   // {variable.name}"
    return ""


def write_rddl(model: FactoredPomdp, out: TextIO, *, horizon: int = 100, source: str | None = None,
               name: str = "pbcp") -> None:
    """Write the domain and the instance of `model` into one RDDL file."""
    out.write(rddl_files(model, horizon=horizon, source=source, name=name).text())


def save_rddl_directory(model: FactoredPomdp, directory: str | Path, *, horizon: int = 100,
                        source: str | None = None, name: str = "pbcp") -> tuple[Path, Path]:
    """Write `domain.rddl` and `instance.rddl` into `directory` (pyRDDLGym's layout)."""
    files = rddl_files(model, horizon=horizon, source=source, name=name)
    target = Path(directory)
    target.mkdir(parents=True, exist_ok=True)
    domain, instance = target / "domain.rddl", target / "instance.rddl"
    domain.write_text(files.domain, encoding="utf-8")
    instance.write_text(files.instance, encoding="utf-8")
    return domain, instance
