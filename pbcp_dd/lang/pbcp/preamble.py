"""The implicit rules of a description: time steps, sorts, and for every constant the choice
of its initial value (regular fluents), its choices at each step (actions, observations,
NA by default), and the uniqueness and existence of its value."""

from __future__ import annotations

from ..source import Span
from .formulas import atom_text
from .symbols import Symbols, value_text

PAIRWISE_UP_TO = 32
"""A constant with more values says "one value at a time" with one #count, not a rule per pair."""


def preamble(symbols: Symbols) -> tuple[list[tuple[str, Span | None]], list[tuple[str, Span | None]]]:
    """The implicit rules (steps, sorts, choices, uniqueness and existence of values),
    each paired with the declaration it comes from; the second list goes to D_init."""
    lines: list[tuple[str, Span | None]] = [
        ("% --- time steps, sorts and the implicit rules of every constant", None),
        ("pbcp_step(0..m).", None), ("pbcp_astep(0..m-1).", None), ("pbcp_sort_boolean(t; f).", None)]
    for name, sorts in symbols.abnormalities.items():
        lines.append((f"#defined pbcp_ab_{name}/{len(sorts) + 1}.", None))
    # the front end has checked every name, so clingo's "atom does not occur in any rule
    # head" could only be about an implicit rule (a Boolean rigid constant no law makes true)
    for constant in symbols.constants.values():
        if constant.kind == "initpf":
            continue  # D_init only
        arity = len(constant.argument_sorts) + (1 if constant.kind == "rigid" else 2)
        lines.append((f"#defined {constant.prefix}{constant.name}/{arity}.", None))
    for sort, objects in symbols.sorts.items():
        if objects:
            lines.append((f"pbcp_sort_{sort}({'; '.join(value_text(o) for o in objects)}).",
                          symbols.sort_spans.get(sort)))
    init_lines: list[tuple[str, Span | None]] = []
    for constant in symbols.constants.values():
        emitted: list[str] = []
        init_emitted: list[str] = []
        arguments = [f"A{i}" for i in range(len(constant.argument_sorts))]
        guards = [f"pbcp_sort_{s}(A{i})" for i, s in enumerate(constant.argument_sorts)]
        predicate = constant.prefix + constant.name
        sort = constant.sort

        def atom(value: str, step: str | None, predicate: str = predicate, arguments: list[str] = arguments) -> str:
            return atom_text(predicate, arguments, value, step)

        def unique(step: str | None, steps: str | None, values: int = len(symbols.sorts.get(sort, ()))) -> list[str]:
            """The body of "two values at once": a rule per pair of values, ``c(V1), c(V2),
            V1 != V2`` (the shape the explanations of a violation read), or, past
            PAIRWISE_UP_TO values, one count, linear in the values when grounded where the
            pairs are quadratic (half a million rules for a 1,000-cell fluent)."""
            if values <= PAIRWISE_UP_TO:
                return [atom("V1", step), atom("V2", step), "V1 != V2"]
            return [*([steps] if steps else []), f"#count {{ V : {atom('V', step)} }} >= 2"]

        def rule(head: str | None, body: list[str], guards: list[str] = guards) -> str:
            body = [*guards, *body]
            if head is None:
                return f":- {', '.join(body)}."
            return f"{head} :- {', '.join(body)}." if body else f"{head}."

        kind = constant.kind
        emitted.append(f"% {constant.describe()}")
        if kind == "regular":
            emitted.append(rule("{" + atom("V", "0") + "}", [f"pbcp_sort_{sort}(V)"]))
            if constant.inertial:
                emitted.append(rule("{" + atom("V", "I+1") + "}", [atom("V", "I"), "pbcp_astep(I)"]))
        if kind in ("regular", "sd", "observation"):
            emitted.append(rule(None, unique("I", "pbcp_step(I)")))
            values = f"{atom('V', 'I')} : pbcp_sort_{sort}(V)"
            if kind == "observation":
                values = f"{atom('na', 'I')}; not {atom('V', 'I')} : pbcp_sort_{sort}(V)"
                emitted.append(rule(None, ["pbcp_step(I)", "not " + values]))
                emitted.append(rule("{" + atom("V", "0") + "}", [f"pbcp_sort_{sort}(V)"]))
                emitted.append(rule("{" + atom("na", "I") + "}", ["pbcp_step(I)"]))
            else:
                emitted.append(rule(None, ["pbcp_step(I)", "not " + values]))
        if kind == "action":
            emitted.append(rule("{" + atom("t", "I") + "; " + atom("f", "I") + "}", ["pbcp_astep(I)"]))
            emitted.append(rule(None, [atom("t", "I"), atom("f", "I")]))
            emitted.append(rule(None, ["pbcp_astep(I)", "not " + atom("t", "I"), "not " + atom("f", "I")]))
        if kind == "pf":
            emitted.append(rule(None, unique("I", "pbcp_astep(I)")))
            emitted.append(rule(None, ["pbcp_astep(I)", f"not {atom('V', 'I')} : pbcp_sort_{sort}(V)"]))
        if kind == "rigid":
            emitted.append(rule(None, unique(None, None)))
            emitted.append(rule(None, [f"not {atom('V', None)} : pbcp_sort_{sort}(V)"]))
            if constant.boolean:
                emitted.append(rule(atom("f", None), [f"not {atom('t', None)}"]))
        if kind == "initpf":
            init_emitted.append(f"% {constant.describe()}")
            init_emitted.append(rule(None, unique("0", None)))
            init_emitted.append(rule(None, [f"not {atom('V', '0')} : pbcp_sort_{sort}(V)"]))
        if len(emitted) > 1:
            lines += [(line, None if line.startswith("%") else constant.span) for line in emitted]
        init_lines += [(line, None if line.startswith("%") else constant.span) for line in init_emitted]
    return lines, init_lines
