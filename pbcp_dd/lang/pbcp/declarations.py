"""Each instance of a pf or initpf constant must have exactly one applicable declaration.

In the LPMLN translation a pf atom is derivable only through an applicable declaration:
without one, the instance has no value and the whole program no stable model; with two,
their weights multiply and the renormalized product is neither distribution.  Whether a
declaration applies depends only on rigid constants (and abnormality atoms defined from
them), the same in every stable model (Assumption 4).  So the question is answered on the
part of the translation that defines those atoms (`Translation.rigid_statements`, plain ASP,
a bottom part of the whole program in the sense of the splitting set theorem), at m = 1
for pf and with D_init for initpf constants, by clingo's brave and cautious consequences.
Declarations whose applicability that part does not determine are left to the compilers'
Assumption 4 check.
"""

from __future__ import annotations

from collections import defaultdict

import clingo
from clingo import ast
from clingo.symbol import Symbol

from ...consequences import consequences
from ...errors import InputError
from ..program import BASE_PART, INIT_PART
from .translate import DECLARATION_PREDICATE, Translation

Instance = tuple[str, Symbol]
"""(pf predicate, argument tuple)."""


def check_declarations(translation: Translation) -> None:
    """Raise InputError for a pf instance with no applicable declaration, or with two."""
    for initpf in (False, True):
        instances = {(predicate, clingo.parse_term(arguments)): name
                     for predicate, name, arguments, is_initpf in translation.pf_instances if is_initpf == initpf}
        if not instances:
            continue
        consequences = _consequences(translation.rigid_statements(), 0 if initpf else 1, initpf)
        if consequences is not None:
            _check(translation, instances, *consequences)


def _consequences(statements: list[ast.AST], horizon: int,
                  with_init: bool) -> tuple[set[Symbol], set[Symbol]] | None:
    """Brave and cautious `pbcp_applies` atoms at step 0, or None without a stable model."""
    control = clingo.Control(["-c", f"m={horizon}"], logger=lambda _code, _message: None)
    with ast.ProgramBuilder(control) as builder:
        for statement in statements:
            builder.add(statement)
    control.ground([(BASE_PART, []), *([(INIT_PART, [])] if with_init else [])])
    result = []
    for mode in ("brave", "cautious"):
        found = consequences(control, mode)
        if found is None:
            return None
        result.append({s for s in found if s.name == DECLARATION_PREDICATE and s.arguments[-1] == clingo.Number(0)})
    return result[0], result[1]


def _check(translation: Translation, instances: dict[Instance, str], brave: set[Symbol], cautious: set[Symbol]) -> None:
    applying: dict[Instance, set[tuple[int, Symbol]]] = defaultdict(set)
    undetermined: set[Instance] = set()
    for symbol in brave:
        identifier, predicate, arguments, others, _step = symbol.arguments
        key = (predicate.name, arguments)
        applying[key].add((identifier.number, others))
        if symbol not in cautious:
            undetermined.add(key)
    for key, name in instances.items():
        if key in undetermined:
            continue
        laws = sorted({identifier for identifier, _ in applying.get(key, set())})
        kind = "initpf" if key[0].startswith("initpf_") else "pf"
        if not laws:
            declared = [span for span, constant in translation.declarations if constant == name.split("(")[0]]
            if not declared:
                continue  # no declaration at all: the translator reports it
            raise InputError(
                f"no {kind} declaration applies to {name}: the conditions of its declarations are false",
                declared[0].location(),
                notes=["every instance of a pf constant needs one distribution; add a declaration for the "
                       "remaining case (for instance a default one, `... unless ab`)"])
        if len(applying[key]) > 1:
            span = translation.declarations[laws[-1]][0]
            first = translation.declarations[laws[0]][0]
            message = (f"two {kind} declarations give {name} a distribution; the declaration at "
                       f"{first.location()} applies too" if len(laws) > 1 else
                       f"the {kind} declaration gives {name} a distribution more than once: it applies with "
                       "several values of the variables of its condition")
            raise InputError(
                message, span.location(),
                notes=["make them exclusive: `... unless ab` on the default declaration and "
                       "`caused ab if CONDITION` (as in the paper's Elaboration 3)",
                       "pbcp-dd does not multiply two distributions"])
