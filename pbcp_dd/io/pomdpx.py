"""SARSOP's factored POMDPX format: writer and reader.

The writer follows the rules of SARSOP's parser (read from its source and checked by
running `pomdpsol` on what pbcp-dd writes):

* parameters are TBL tables; `-` enumerates a variable's values (the first `-` varies
  slowest), `*` stands for all of them, and a later entry overwrites an earlier one, which
  the writer uses for a default row per action and the actions that differ;
* a hidden next-state variable has no parent in its own slice (compound variables take
  care of correlated next values), observations depend on the action and next-state
  variables, rewards (several functions, summed) on the action, current and next state;
* every action variable and every previous-state variable is a parent of some transition
  table (SARSOP aborts otherwise), so a table gets such a parent, replicated, if needed;
* the initial belief has one table per state variable, conditioned on other state
  variables where the belief is correlated; its entries never overlap (SARSOP sums those).

The reader accepts the same constructs (and `identity`, `uniform`) and gives a factored
model; :func:`pbcp_dd.model.factored.flatten` turns it into a flat one.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import xml.parsers.expat as expat
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TextIO
from xml.sax.saxutils import escape

import numpy as np
import numpy.typing as npt

from .. import __version__
from ..errors import FormatError, ModelError, SourceLocation
from ..model.factored import (
    ACTION,
    ACTION_PARENT,
    FactoredPomdp,
    Parent,
    Slice,
    Table,
    Variable,
    check_factored,
)
from .cassandra import format_number
from .files import read_text
from .names import unique_identifiers

_DENSE_LIMIT = 4096
_NO_OBSERVATION = "no_observation"


class _Names:
    """POMDPX identifiers for variables, values and actions."""

    def __init__(self, model: FactoredPomdp) -> None:
        reserved = frozenset({"action", "null", "identity", "uniform"})
        state_names = unique_identifiers((v.name for v in model.state_variables), "s", reserved)
        used = frozenset(state_names) | reserved
        obs_names = unique_identifiers((v.name for v in model.observation_variables), "o", used)
        self.state = {v.name: n for v, n in zip(model.state_variables, state_names, strict=True)}
        self.observation = {v.name: n for v, n in zip(model.observation_variables, obs_names, strict=True)}
        self.values: dict[str, list[str]] = {}
        for variable in (*model.state_variables, *model.observation_variables):
            self.values[variable.name] = unique_identifiers(variable.values, "v", frozenset({"null"}))
        self.actions = unique_identifiers(model.actions, "a", frozenset({"null"}))

    def parent(self, parent: Parent) -> str:
        if parent.slice is Slice.ACTION:
            return ACTION
        return f"{self.state[parent.variable]}_{0 if parent.slice is Slice.STATE else 1}"

    def parent_values(self, model: FactoredPomdp, parent: Parent) -> list[str]:
        return self.actions if parent.slice is Slice.ACTION else self.values[parent.variable]


def _with_required_parents(model: FactoredPomdp) -> list[Table]:
    """The transition tables, with the action and each previous-state variable made a
    parent of some table (replicated along the new axis) as SARSOP requires."""
    tables = list(model.transitions)
    if tables and not any(ACTION_PARENT in t.parents for t in tables):
        first = tables[0]
        values = np.broadcast_to(first.values, (len(model.actions), *first.values.shape)).copy()
        tables[0] = Table((ACTION_PARENT, *first.parents), values, first.child)
    for variable in model.state_variables:
        needed = Parent.state(variable.name)
        if any(needed in t.parents for t in tables):
            continue
        k = next(i for i, t in enumerate(tables) if t.child == variable.name)
        table = tables[k]
        shape = (*table.shape[:-1], variable.size, table.shape[-1])
        if table.cases is not None:
            # the cases do not read the new parent: they are broadcast along it
            tables[k] = Table((*table.parents, needed), None, table.child, cases=table.cases, shape=shape)
            continue
        values = np.broadcast_to(table.values[..., None, :], shape).copy()
        tables[k] = Table((*table.parents, needed), values, table.child)
    return tables


def _with_a_parent(model: FactoredPomdp, table: Table) -> Table:
    """The table itself, or, where it has no parent (an observation that never depends on
    anything, a constant reward), the same numbers under the action: SARSOP accepts
    ``<Parent>null</Parent>`` in the initial belief only."""
    if table.parents:
        return table
    values = np.broadcast_to(table.values, (len(model.actions), *table.values.shape)).copy()
    return Table((ACTION_PARENT,), values, table.child)


def write_pomdpx(model: FactoredPomdp, out: TextIO, *, source: str | None = None) -> None:
    """Write `model` as POMDPX (after :func:`check_factored`)."""
    check_factored(model)
    names = _Names(model)
    write = out.write
    write('<?xml version="1.0" encoding="ISO-8859-1"?>\n')
    write('<pomdpx version="1.0" id="pbcp-dd" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
          'xsi:noNamespaceSchemaLocation="pomdpx.xsd">\n')
    description = f"POMDP of Definition 1 (Wang, Zhang and Lee 2019), written by pbcp-dd {__version__}"
    if source:
        description += f" from {source}"
    write(f"<Description>{escape(description)}</Description>\n")
    write(f"<Discount>{format_number(model.discount)}</Discount>\n")
    write("<Variable>\n")
    for variable in model.state_variables:
        prev, curr = names.parent(Parent.state(variable.name)), names.parent(Parent.next(variable.name))
        write(f'<StateVar vnamePrev="{prev}" vnameCurr="{curr}" fullyObs="{str(variable.fully_observable).lower()}">'
              f"<ValueEnum>{' '.join(names.values[variable.name])}</ValueEnum></StateVar>\n")
        write(f"<!-- {escape(variable.name)}: {escape(', '.join(f'{n}={v}' for n, v in zip(names.values[variable.name], variable.values, strict=True)))} -->\n")
    for variable in model.observation_variables:
        write(f'<ObsVar vname="{names.observation[variable.name]}"><ValueEnum>{" ".join(names.values[variable.name])}'
              f"</ValueEnum></ObsVar>\n")
    if not model.observation_variables:
        # SARSOP needs an observation variable: one that always takes its only value
        write(f'<ObsVar vname="{_NO_OBSERVATION}"><ValueEnum>none</ValueEnum></ObsVar>\n')
    write(f'<ActionVar vname="{ACTION}"><ValueEnum>{" ".join(names.actions)}</ValueEnum></ActionVar>\n')
    for index in range(max(1, len(model.rewards))):
        write(f'<RewardVar vname="reward_{index}"/>\n')
    write("</Variable>\n")

    write("<InitialStateBelief>\n")
    for table in model.initial:
        assert table.child is not None
        _write_cpt(write, model, names, table, names.parent(Parent.state(table.child)), overlap=False)
    write("</InitialStateBelief>\n")
    write("<StateTransitionFunction>\n")
    for table in _with_required_parents(model):
        assert table.child is not None
        _write_cpt(write, model, names, table, names.parent(Parent.next(table.child)), overlap=True)
    write("</StateTransitionFunction>\n")
    write("<ObsFunction>\n")
    for table in model.observations:
        assert table.child is not None
        _write_cpt(write, model, names, _with_a_parent(model, table), names.observation[table.child], overlap=True)
    if not model.observation_variables:
        write(f"<CondProb><Var>{_NO_OBSERVATION}</Var><Parent>{ACTION}</Parent><Parameter type=\"TBL\">\n"
              f"<Entry><Instance>* -</Instance><ProbTable>1</ProbTable></Entry>\n</Parameter></CondProb>\n")
    write("</ObsFunction>\n")
    write("<RewardFunction>\n")
    for index, table in enumerate(model.rewards):
        _write_reward(write, model, names, _with_a_parent(model, table), f"reward_{index}")
    if not model.rewards:
        # SARSOP needs a reward function: a zero one
        write(f"<Func><Var>reward_0</Var><Parent>{ACTION}</Parent><Parameter type=\"TBL\">\n"
              f"<Entry><Instance>*</Instance><ValueTable>0</ValueTable></Entry>\n</Parameter></Func>\n")
    write("</RewardFunction>\n")
    write("</pomdpx>\n")


def save_pomdpx(model: FactoredPomdp, path: str | Path, *, source: str | None = None) -> None:
    check_factored(model)
    with open(path, "w", encoding="ISO-8859-1", errors="xmlcharrefreplace") as out:
        write_pomdpx(model, out, source=source)


def _numbers(values: npt.NDArray[np.float64]) -> str:
    return " ".join(format_number(float(x)) for x in values.reshape(-1))


def _write_cpt(write: Callable[[str], object], model: FactoredPomdp, names: _Names, table: Table, var: str, *, overlap: bool) -> None:
    out = write  # a callable
    parents = " ".join(names.parent(p) for p in table.parents) or "null"
    out(f"<CondProb><Var>{var}</Var><Parent>{parents}</Parent><Parameter type=\"TBL\">\n")
    k = len(table.parents)
    axes = [names.parent_values(model, p) for p in table.parents]
    if table.child is not None:
        axes.append(names.values[table.child])
    size = math.prod(table.shape)
    if k and table.parents[0] == ACTION_PARENT and (overlap or _sparse(table.values)) and size > _DENSE_LIMIT:
        blocks, keys, nonzero = _action_blocks(table)
        common_key, _ = Counter(keys).most_common(1)[0]
        common = blocks[keys.index(common_key)]
        written: list[tuple[int | None, npt.NDArray[np.float64], bytes]] = [(None, common, common_key)] if overlap else []
        written += [(a, block, key) for a, (block, key) in enumerate(zip(blocks, keys, strict=True))
                    if not overlap or key != common_key]
        free: dict[bytes, tuple[str, npt.NDArray[np.float64]]] = {}  # per distinct block: one pass each
        for _, block, key in written:
            if key not in free:
                free[key] = _free_parents(block)
        reduced = [(a, *free[key]) for a, _, key in written]
        dense_cost = sum(r.size for _, _, r in reduced)
        sparse_cost = nonzero * (k + 1)
        if sparse_cost < dense_cost:
            # each action's nonzero entries (no default block: later entries would not clear it)
            for index, (block, key) in enumerate(zip(blocks, keys, strict=True)):
                if key not in free:
                    free[key] = _free_parents(block)
                pattern, rows = free[key]
                _write_sparse(out, [names.actions[index]], pattern.split(), rows, axes[1:])
        else:
            # a default row block for all actions, then the actions that differ (later entries win)
            for a, pattern, rows in reduced:
                action = "*" if a is None else names.actions[a]
                out(f"<Entry><Instance>{action} {pattern}</Instance><ProbTable>{_numbers(rows)}</ProbTable></Entry>\n")
    elif _sparse(table.values):
        _write_sparse(out, [], ["-"] * (k + 1), table.values, axes)
    else:
        dashes = " ".join(["-"] * (k + 1))
        out(f"<Entry><Instance>{dashes}</Instance><ProbTable>{_numbers(table.values)}</ProbTable></Entry>\n")
    out("</Parameter></CondProb>\n")


def _action_blocks(table: Table) -> tuple[list[npt.NDArray[np.float64]], list[bytes], int]:
    """Each action's rows, a key that is equal exactly where the rows are, and the nonzero
    count of the whole table; a table given per action is read case by case (the blocks
    are views of its cases: the whole array is never built)."""
    if table.cases is None:
        values = table.values
        blocks = [values[a] for a in range(values.shape[0])]
        return blocks, [b.tobytes() for b in blocks], int(np.count_nonzero(values))
    expanded = [table.expanded(case) for case in table.cases]
    case_keys = [np.ascontiguousarray(block).tobytes() for block in expanded]
    nonzero = sum(int(np.count_nonzero(block)) * len(case.actions)
                  for block, case in zip(expanded, table.cases, strict=True))
    chosen = [table.case_of(a) for a in range(table.shape[0])]
    return [expanded[c] for c in chosen], [case_keys[c] for c in chosen], nonzero


def _sparse(values: npt.NDArray[np.float64]) -> bool:
    """Whether one entry per nonzero number is shorter than the dense table (a move over a
    thousand cells: three thousand entries instead of three million numbers)."""
    return values.size > _DENSE_LIMIT and np.count_nonzero(values) * (values.ndim + 1) < values.size


def _write_sparse(out: Callable[[str], object], prefix: Sequence[str], pattern: Sequence[str],
                  block: npt.NDArray[np.float64], axes: Sequence[Sequence[str]]) -> None:
    """One `<Entry>` per nonzero number of `block` (omitted entries are zero in POMDPX); the
    axes of `block` are the `-` positions of `pattern`, whose value names `axes` lists."""
    kept = [axis for axis, p in zip(axes, pattern, strict=True) if p == "-"]
    for index in zip(*np.nonzero(block), strict=True):
        chosen = iter(names[i] for names, i in zip(kept, index, strict=True))
        instance = " ".join([*prefix, *(next(chosen) if p == "-" else "*" for p in pattern)])
        out(f"<Entry><Instance>{instance}</Instance><ProbTable>{format_number(float(block[index]))}</ProbTable></Entry>\n")


def _free_parents(block: npt.NDArray[np.float64]) -> tuple[str, npt.NDArray[np.float64]]:
    """The instance of one action's rows (`*` for a parent they do not depend on, `-` for one
    they do, `-` for the child) and the rows left to write: a check of one rock is written
    over the position and that rock, as one would write it by hand, not over all rocks."""
    pattern: list[str] = []
    for _ in range(block.ndim - 1):
        kept = pattern.count("-")  # the axis of this parent in what is left of the block
        first = np.take(block, [0], axis=kept)
        if (block == first).all():
            block = np.take(block, 0, axis=kept)
            pattern.append("*")
        else:
            pattern.append("-")
    return " ".join([*pattern, "-"]), block


def _write_reward(write: Callable[[str], object], model: FactoredPomdp, names: _Names, table: Table, var: str) -> None:
    out = write
    parents = " ".join(names.parent(p) for p in table.parents)
    out(f"<Func><Var>{var}</Var><Parent>{parents or 'null'}</Parent><Parameter type=\"TBL\">\n")
    size = math.prod(table.shape)
    if table.sparse is not None:
        nonzero, amounts = table.sparse.coordinates, table.sparse.amounts  # C order, as argwhere
    else:
        nonzero = np.argwhere(table.values != 0.0)
        amounts = table.values[tuple(nonzero.T)]
    if not table.parents:
        out(f"<Entry><Instance>-</Instance><ValueTable>{format_number(float(table.values))}</ValueTable></Entry>\n")
    elif size <= _DENSE_LIMIT or len(nonzero) * (len(table.parents) + 1) > size:
        dashes = " ".join(["-"] * len(table.parents))
        out(f"<Entry><Instance>{dashes}</Instance><ValueTable>{_numbers(table.values)}</ValueTable></Entry>\n")
    else:
        value_names = [names.parent_values(model, p) for p in table.parents]
        for index, amount in zip(nonzero, amounts, strict=True):
            instance = " ".join(value_names[i][int(v)] for i, v in enumerate(index))
            out(f"<Entry><Instance>{instance}</Instance>"
                f"<ValueTable>{format_number(float(amount))}</ValueTable></Entry>\n")
    out("</Parameter></Func>\n")


# ---------------------------------------------------------------------------------------
# Reader
# ---------------------------------------------------------------------------------------


def _parse(text: str, path: str) -> tuple[ET.Element, Callable[[ET.Element], SourceLocation]]:
    """The element tree of `text`, and where each element starts (ElementTree keeps no
    positions; expat reports them while the tree is built)."""
    builder = ET.TreeBuilder()
    starts: dict[int, tuple[int, int]] = {}
    parser = expat.ParserCreate()

    def start(tag: str, attributes: dict[str, str]) -> None:
        starts[id(builder.start(tag, attributes))] = (parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)

    parser.StartElementHandler = start
    parser.EndElementHandler = builder.end
    parser.CharacterDataHandler = builder.data
    parser.buffer_text = True
    try:
        parser.Parse(text, True)
    except expat.ExpatError as error:
        raise FormatError(f"not well-formed XML ({expat.ErrorString(error.code)})",
                          SourceLocation(path, error.lineno, error.offset + 1)) from None
    root = builder.close()

    def at(element: ET.Element) -> SourceLocation:
        line, column = starts.get(id(element), (1, 1))
        return SourceLocation(path, line, column)

    return root, at


def read_pomdpx(text: str, path: str = "<input>") -> FactoredPomdp:
    """Parse POMDPX into a factored model (checked with :func:`check_factored`)."""
    root, at = _parse(text, path)
    if root.tag != "pomdpx":
        raise FormatError(f"the root element is <{root.tag}>, not <pomdpx>", at(root))

    def need(parent: ET.Element, tag: str) -> ET.Element:
        found = parent.find(tag)
        if found is None:
            raise FormatError(f"missing <{tag}> in <{parent.tag}>", at(parent))
        return found

    discount_element = need(root, "Discount")
    discount_text = (discount_element.text or "").strip()
    try:
        discount = float(discount_text)
    except ValueError:
        raise FormatError(f"<Discount> holds {discount_text!r}, not a number", at(discount_element),
                          notes=["for example <Discount>0.95</Discount>"]) from None
    if not 0.0 <= discount <= 1.0:
        raise FormatError(f"the discount {discount_text} is not in [0, 1]", at(discount_element),
                          notes=["a discount is a number from 0 to 1, for example <Discount>0.95</Discount>"])
    variable_element = need(root, "Variable")
    state_vars: list[Variable] = []
    prev_name: dict[str, str] = {}
    curr_name: dict[str, str] = {}
    notes: list[str] = []
    declared: dict[str, str] = {}  # every variable name, with what declared it

    def declare(name: str, what: str, element: ET.Element) -> None:
        if name in declared:
            raise FormatError(f"the name {name!r} is declared twice: as {declared[name]} and as {what}", at(element),
                              notes=["state (vnamePrev, vnameCurr), observation, action and reward variables "
                                     "need names of their own"])
        declared[name] = what

    state_elements: dict[str, ET.Element] = {}
    obs_elements: dict[str, ET.Element] = {}
    reward_elements: dict[str, ET.Element] = {}
    for element in variable_element.findall("StateVar"):
        values = _values(element, at, "s")
        if element.get("vnamePrev", "") == element.get("vnameCurr", ""):
            raise FormatError(f"a state variable has vnamePrev and vnameCurr both {element.get('vnamePrev', '')!r}",
                              at(element), notes=["the two time slices need two names, e.g. vnamePrev=\"x_0\" "
                                                  "vnameCurr=\"x_1\""])
        declare(element.get("vnamePrev", ""), "the vnamePrev of a state variable", element)
        declare(element.get("vnameCurr", ""), "the vnameCurr of a state variable", element)
        flag = element.get("fullyObs")
        if flag not in (None, "true", "false"):
            notes.append(f"{at(element)}: fullyObs=\"{flag}\" is read as false (as SARSOP does); "
                         "write true or false")
        previous, current = element.get("vnamePrev", ""), element.get("vnameCurr", "")
        # ItemReq_0 / ItemReq_1 is the state variable ItemReq
        name = previous[:-2] if previous.endswith("_0") and current == previous[:-2] + "_1" else previous
        prev_name[previous] = name
        curr_name[current] = name
        state_elements[name] = element
        state_vars.append(Variable(name, tuple(values), (name,), tuple((v,) for v in values),
                                   element.get("fullyObs") == "true"))
    obs_vars = []
    for e in variable_element.findall("ObsVar"):
        declare(e.get("vname", ""), "an observation variable", e)
        obs_elements[e.get("vname", "")] = e
        obs_values = tuple(_values(e, at, "o"))
        obs_vars.append(Variable(e.get("vname", ""), obs_values, (e.get("vname", ""),), tuple((v,) for v in obs_values)))
    action_elements = variable_element.findall("ActionVar")
    if len(action_elements) != 1:
        raise FormatError(f"pbcp-dd reads models with exactly one action variable, not {len(action_elements)}",
                          at(action_elements[1] if action_elements else variable_element))
    action_var = action_elements[0].get("vname", "")
    declare(action_var, "the action variable", action_elements[0])
    for e in variable_element.findall("RewardVar"):
        declare(e.get("vname", ""), "a reward variable", e)
        reward_elements[e.get("vname", "")] = e
    actions = tuple(_values(action_elements[0], at, "a"))
    domains: dict[str, tuple[str, ...]] = {action_var: actions}
    for v in state_vars:
        domains[v.name] = v.values
    for v in obs_vars:
        domains[v.name] = v.values
    for token, target in [*prev_name.items(), *curr_name.items()]:
        domains[token] = domains[target]

    observation_names = {v.name for v in obs_vars}

    def parent_of(token: str, element: ET.Element) -> Parent:
        if token == action_var:
            return ACTION_PARENT
        if token in prev_name:
            return Parent.state(prev_name[token])
        if token in curr_name:
            return Parent.next(curr_name[token])
        if token in observation_names:
            raise FormatError(f"the observation variable {token!r} is a parent here: only rewards may depend on "
                              "an observation (distributions depend on the action and the state variables)",
                              at(element))
        raise FormatError(f"unknown parent variable {token!r}", at(element),
                          notes=["parents are the action variable and the vnamePrev / vnameCurr names of the state "
                                 "variables"])

    table_at: dict[tuple[str, str], SourceLocation] = {}  # the first table of each (section, variable)

    def tables(section: str, tag: str, value_tag: str, child_kind: str) -> list[Table]:
        element = root.find(section)
        if element is None:
            return []
        result = []
        rewarded: set[str] = set()
        for item in element.findall(tag):
            var = (need(item, "Var").text or "").strip()
            if child_kind == "reward":
                if var in rewarded:
                    raise FormatError(f"a second <Func> for the reward variable {var!r}", at(item),
                                      notes=["each reward variable has one function (SARSOP refuses this too); "
                                             "declare another <RewardVar> for a reward to be added"])
                rewarded.add(var)
            key = (section, curr_name.get(var, prev_name.get(var, var)))
            if child_kind != "reward" and key in table_at:
                raise FormatError(f"a second <{tag}> for {var!r} in <{section}>", at(item),
                                  notes=[f"each variable has one <{tag}> there (the first is at {table_at[key]}); "
                                         "SARSOP refuses this too"])
            table_at.setdefault(key, at(item))
            parameter = need(item, "Parameter")
            kind = parameter.get("type", "TBL")
            if kind != "TBL":
                raise FormatError(f"<Parameter type=\"{kind}\"> is not read: pbcp-dd reads tables (TBL), as "
                                  "SARSOP does (its parser has no DD)", at(parameter),
                                  notes=['write the table as <Parameter type="TBL"> with <Entry> elements'])
            parent_element = need(item, "Parent")
            parent_tokens = [t for t in (parent_element.text or "").split() if t != "null"]
            observed_tokens = [t for t in parent_tokens if t in observation_names] if child_kind == "reward" else []
            parents = tuple(parent_of(t, parent_element) for t in parent_tokens if t not in observed_tokens)
            child_values: tuple[str, ...] | None
            if child_kind == "reward":
                child, child_values = None, None
            else:
                child = curr_name.get(var, prev_name.get(var, var))
                child_values = domains.get(var, domains.get(child))
                if child_values is None:
                    raise FormatError(f"unknown variable {var!r} in <{section}>", at(need(item, "Var")))
            axes = [domains[t] for t in parent_tokens] + ([list(child_values)] if child_values is not None else [])
            values = np.zeros([len(a) for a in axes], dtype=np.float64)
            for entry in parameter.findall("Entry"):
                instance = (need(entry, "Instance").text or "").split()
                table_text = (need(entry, value_tag).text or "").split()
                _fill(values, axes, instance, table_text, at(entry), var,
                      [*parent_tokens, *([var] if child_values is not None else [])])
            if observed_tokens:
                result.append(expected_over_observations(values, parent_tokens, parents, observed_tokens,
                                                         observation_cpts, at(parent_element)))
            else:
                result.append(Table(parents, values, child))
        return result

    observation_tables = tuple(tables("ObsFunction", "CondProb", "ProbTable", "observation"))
    observation_cpts = {t.child: t for t in observation_tables}

    initial_tables = tuple(tables("InitialStateBelief", "CondProb", "ProbTable", "state"))
    transition_tables = tuple(tables("StateTransitionFunction", "CondProb", "ProbTable", "state"))
    reward_tables = tuple(tables("RewardFunction", "Func", "ValueTable", "reward"))
    _check_sections(root, at, state_elements, obs_elements, reward_elements, table_at)
    terminal = root.find("TerminalStateRewardFunction")
    if terminal is not None:
        notes.append(f"{at(terminal)}: <TerminalStateRewardFunction> is ignored (SARSOP ignores it too: "
                     "the model has an infinite horizon)")
    model = FactoredPomdp(
        discount=discount,
        actions=actions,
        state_variables=tuple(state_vars),
        observation_variables=tuple(obs_vars),
        initial=initial_tables,
        transitions=transition_tables,
        observations=observation_tables,
        rewards=reward_tables,
        notes=tuple(notes),
    )
    try:
        check_factored(model, tolerance=1e-6)
    except ModelError as error:
        # the table the message names, where the file has one table for it (the kind of
        # table the message names picks the section: "the transition table of lamp ...")
        message = f" {error.message} "
        named = [(section, at_) for (section, name), at_ in table_at.items() if f" of {name} " in message]
        if len(named) > 1:
            kinds = {"InitialStateBelief": "initial", "StateTransitionFunction": "transition",
                     "ObsFunction": "observation", "RewardFunction": "reward"}
            named = [(section, at_) for section, at_ in named if kinds[section] in message] or named
        if error.location is None and len(named) == 1:
            raise ModelError(error.message, named[0][1], error.notes) from None
        raise
    return model


def _check_sections(root: ET.Element, at: Callable[[ET.Element], SourceLocation],
                    state_elements: Mapping[str, ET.Element], obs_elements: Mapping[str, ET.Element],
                    reward_elements: Mapping[str, ET.Element], table_at: Mapping[tuple[str, str], SourceLocation]) -> None:
    """Every section the model needs is there, with a table for each variable it declares
    (SARSOP's parser refuses a file without them too): a reward function left out would
    otherwise make every reward 0, a plausible-looking value."""
    sections = [("InitialStateBelief", "CondProb", "state variable", state_elements, "its distribution at the start"),
                ("StateTransitionFunction", "CondProb", "state variable", state_elements,
                 "its distribution after each action"),
                ("ObsFunction", "CondProb", "observation variable", obs_elements,
                 "its distribution given the action and the next state")]
    for section, tag, kind, declared, what in sections:
        if declared and root.find(section) is None:
            raise FormatError(f"missing <{section}> in <pomdpx>", at(root),
                              notes=[f"give a <{tag}> for each {kind} there: {what}"])
        for name, element in declared.items():
            if (section, name) not in table_at:
                var = element.get("vnameCurr") or element.get("vname") or name
                raise FormatError(f"the {kind} {name!r} has no <{tag}> in <{section}>", at(element),
                                  notes=[f"add <{tag}><Var>{var}</Var>... with {what} (SARSOP refuses the file "
                                         "too)"])
    if root.find("RewardFunction") is None:
        raise FormatError("missing <RewardFunction> in <pomdpx>: every reward would be 0", at(root),
                          notes=["give a <Func> for each <RewardVar> in <RewardFunction> (SARSOP refuses the file "
                                 "too); a model with no reward at all needs one <Func> of value 0"])
    for name, element in reward_elements.items():
        if ("RewardFunction", name) not in table_at:
            raise FormatError(f"the reward variable {name!r} has no <Func> in <RewardFunction>", at(element),
                              notes=[f"add <Func><Var>{name}</Var>... or remove the <RewardVar> (SARSOP refuses "
                                     "the file too)"])


def expected_over_observations(values: npt.NDArray[np.float64], tokens: Sequence[str], parents: Sequence[Parent],
                               observed: Sequence[str], cpts: Mapping[str | None, Table],
                               where: SourceLocation) -> Table:
    """A reward R(..., o) that depends on observation variables, as its expectation
    Σ_o Π_i O(o_i | parents of o_i) R(..., o): a reward term over the action and state
    variables only, which is what R(s, a) = E[R] of the solver and of SARSOP needs."""
    letters = iter("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ")
    letter_of: dict[object, str] = {}

    def letter(key: object) -> str:
        if key not in letter_of:
            letter_of[key] = next(letters)
        return letter_of[key]

    parent_of_token = dict(zip([t for t in tokens if t not in observed], parents, strict=True))
    reward_axes = "".join(letter(parent_of_token[t]) if t not in observed else letter(("obs", t)) for t in tokens)
    operands: list[npt.NDArray[np.float64]] = [values]
    subscripts = [reward_axes]
    result_parents = list(parents)
    for name in observed:
        cpt = cpts.get(name)
        if cpt is None:
            raise FormatError(f"the reward depends on the observation {name}, which has no <CondProb>", where)
        for parent in cpt.parents:
            if parent not in result_parents:
                result_parents.append(parent)
        subscripts.append("".join(letter(q) for q in cpt.parents) + letter(("obs", name)))
        operands.append(np.asarray(cpt.values))
    output = "".join(letter(q) for q in result_parents)
    folded = np.einsum(",".join(subscripts) + "->" + output, *operands)
    return Table(tuple(result_parents), folded, None)


MAX_VALUES = 1_000_000
"""Most values a <NumValues> may declare (a table over 10^8 values took the reader past 6 GB
before it found the first wrong entry), as the `.pomdp` reader's counts."""


def _values(element: ET.Element, at: Callable[[ET.Element], SourceLocation], prefix: str) -> list[str]:
    """The values of a variable: its <ValueEnum>, or for <NumValues>n</NumValues> the names
    SARSOP's parser gives them (prefix s for states, a for actions, o for observations)."""
    enum = element.find("ValueEnum")
    if enum is not None:
        names = (enum.text or "").split()
        seen: set[str] = set()
        for twice in names:
            if twice not in seen:
                seen.add(twice)
                continue
            raise FormatError(f"the value {twice!r} is given twice for {element.get('vname') or element.get('vnamePrev')}",
                              at(enum), notes=["the values of a variable are distinct names (SARSOP refuses this too)"])
        return names
    count = element.find("NumValues")
    if count is not None:
        text = (count.text or "").strip()
        if not text.isdigit() or int(text) < 1:
            raise FormatError(f"<NumValues> of {element.get('vname') or element.get('vnamePrev')} "
                              f"must be a positive integer, not {text!r}", at(count))
        if int(text) > MAX_VALUES:
            raise FormatError(f"<NumValues> of {element.get('vname') or element.get('vnamePrev')} is {int(text):,}, "
                              f"more than the {MAX_VALUES:,} values a variable may have", at(count),
                              notes=["every value of a variable gets a name and a row in each of its tables; "
                                     "split a large quantity into several variables (digits, coordinates)"])
        return [f"{prefix}{i}" for i in range(int(text))]
    raise FormatError(f"variable {element.get('vname') or element.get('vnamePrev')} has no values", at(element),
                      notes=["give them as <ValueEnum>v1 v2 ...</ValueEnum> or <NumValues>n</NumValues>"])


def _fill(values: npt.NDArray[np.float64], axes: Sequence[Sequence[str]], instance: Sequence[str],
          table: Sequence[str], where_entry: SourceLocation, var: str, names: Sequence[str]) -> None:
    if len(instance) != len(axes):
        raise FormatError(f"the instance {' '.join(instance)!r} of {var} does not match its parents "
                          f"({len(instance)} tokens for {len(axes)} variables)", where_entry)
    index: list[int | slice] = []
    enumerated = []
    for k, (token, domain) in enumerate(zip(instance, axes, strict=True)):
        if token == "-":
            index.append(slice(None))
            enumerated.append(len(domain))
        elif token == "*":
            index.append(slice(None))
        else:
            if token not in domain:
                place = f"{var}, the variable of the table" if names[k] == var else f"{names[k]}, the parent {k + 1} of {var}"
                raise FormatError(f"{token!r} is not a value of {place}", where_entry,
                                  notes=[f"its values: {' '.join(domain)}"] if len(domain) <= 20 else [])
            index.append(list(domain).index(token))
    where = tuple(index)
    target = values[where]
    if len(table) == 1 and table[0].lower() in ("identity", "uniform"):
        keyword = table[0].lower()
        if keyword == "uniform":
            block = np.full(target.shape, 1.0 / values.shape[-1])
        else:
            if len(enumerated) != 2 or enumerated[0] != enumerated[1]:
                raise FormatError(f"identity needs two enumerated variables (`-`) of the same size in {var}",
                                  where_entry)
            # the identity on the two `-` axes, broadcast along the `*` ones between or before them
            shape = [len(domain) if token == "-" else 1 for token, domain in zip(instance, axes, strict=True)
                     if token in ("-", "*")]
            block = np.broadcast_to(np.eye(enumerated[0]).reshape(shape), target.shape)
        values[where] = block
        return
    try:
        numbers = np.array([float(x) for x in table], dtype=np.float64)
    except ValueError:
        raise FormatError(f"a table of {var} holds something that is not a number", where_entry) from None
    expected = int(np.prod(enumerated)) if enumerated else 1
    if numbers.size != expected:
        raise FormatError(f"a table of {var} has {numbers.size} entries, expected {expected}", where_entry)
    shape = []
    for token, domain in zip(instance, axes, strict=True):
        if token == "-":
            shape.append(len(domain))
        elif token == "*":
            shape.append(1)
    block = numbers.reshape(shape) if shape else numbers.reshape(())
    values[where] = np.broadcast_to(block, target.shape) if target.shape else block


def load_pomdpx(path: str | Path) -> FactoredPomdp:
    text = read_text(path, "ISO-8859-1")
    return read_pomdpx(text, str(path))
