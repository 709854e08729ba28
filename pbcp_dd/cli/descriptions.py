"""Commands about a description itself: `info` (sizes of the groundings and diagrams),
`translate` (the LPMLN of a pBC+ description), `diff` (what an elaboration changes in the
POMDP) and `bench` (the symbolic compiler timed on the dialog family)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from ..errors import UsageError
from ..memory import guard
from ..progress import Progress
from .common import constants_of, text_writer, write_file


def info_command(arguments: argparse.Namespace) -> int:
    from ..compile.info import describe
    from ..frontend import load_program

    program = load_program(arguments.inputs, constants_of(arguments))
    info = describe(program, progress=Progress(not arguments.quiet))
    print(f"states |S| = {info.states}, actions |A| = {info.actions}, observations |Ω| = {info.observations}")
    for size in info.groundings:
        print(f"{size.name}: {size.atoms} ground atoms, {size.rules} ground rules, {size.answer_sets} answer sets; "
              f"BDD of {size.bdd_nodes} nodes over {size.bdd_variables} variables")
        print(f"  variable order: {size.order}")
    print(f"soft rules: {info.soft_rules}; utility atoms kept out of the BDD of D1: {info.direct_utilities}")
    print("constants:")
    for line in _constant_lines(info.constants):
        print("  " + line)
    return 0


def translate_command(arguments: argparse.Namespace) -> int:
    from ..lang.pbcp import program_of, translate_files

    _require_pbcp(arguments.inputs)
    with guard("reading the input"):
        translation = translate_files(arguments.inputs, constants_of(arguments))
        program_of(translation)  # the LPMLN front end's checks, with locations in the .pbcp files
    write_file(text_writer(translation.text), arguments.output, "utf-8")
    return 0


def _require_pbcp(paths: Sequence[str]) -> None:
    from ..lang.pbcp import is_pbcp

    for path in paths:
        if not is_pbcp(path):
            raise UsageError(f"{path!r} is not a pBC+ description (.pbcp)",
                             notes=["translate reads .pbcp files; LPMLN programs need no translation"])


def diff_command(arguments: argparse.Namespace) -> int:
    from ..compile import DEFAULT_METHOD, compile_flat
    from ..frontend import declared_parameters, load_program
    from ..model.diff import diff_models, format_diff

    if arguments.elaboration:
        first, second = list(arguments.inputs), list(arguments.inputs) + list(arguments.elaboration)
    elif len(arguments.inputs) == 2:
        first, second = [arguments.inputs[0]], [arguments.inputs[1]]
    else:
        raise UsageError(f"diff compares two inputs, got {len(arguments.inputs)}",
                         notes=["write `pbcp-dd diff A B`, or `pbcp-dd diff A... -e ELABORATION...` to compare a "
                                "description with its elaboration"])
    if arguments.limit < 0:
        raise UsageError("--limit must be at least 0")
    constants = constants_of(arguments)
    method = arguments.method or DEFAULT_METHOD
    progress = Progress(enabled=not arguments.quiet)
    # a parameter goes to each side that declares it (an elaboration's own parameters to B
    # only); one that neither declares is reported by B's front end
    sides = []
    for files in (first, second):
        declared = declared_parameters(files)
        sides.append(dict(constants) if declared is None else {k: v for k, v in constants.items() if k in declared})
    undeclared = [k for k in constants if all(k not in side for side in sides)]
    if undeclared:
        sides[1] = {**sides[1], **{k: constants[k] for k in undeclared}}
    model_a, model_b = (compile_flat(load_program(files, side), 0.95, method, progress=progress)
                        for files, side in zip((first, second), sides, strict=True))
    diff = diff_models(model_a, model_b)
    print(format_diff(diff, " + ".join(first), " + ".join(second), arguments.limit))
    return 1 if arguments.exit_code and not diff.identical else 0


def bench_command(arguments: argparse.Namespace) -> int:
    from ..bench import DEFAULT_SIZES, growth, parse_size, run, table

    if not Path(arguments.encoding).is_file():
        raise UsageError(f"cannot find the dialog encoding {arguments.encoding!r}",
                         notes=["run from the project directory or give --encoding PATH"])
    sizes = arguments.sizes or list(DEFAULT_SIZES)
    for size in sizes:
        try:
            parse_size(size)
        except ValueError as error:
            raise UsageError(str(error)) from None
    rows = run(arguments.encoding, sizes, repeat=arguments.repeat, cap=arguments.cap,
               enumerate_up_to=arguments.enumerate_up_to, compositional_up_to=arguments.compositional_up_to)
    print(table(rows, {}))
    print()
    print(growth(rows))
    return 0


def _constant_lines(constants: Sequence[tuple[str, str, tuple[str, ...]]], limit: int = 6) -> list[str]:
    """One line per constant, or per family (same kind and name) when a family is large."""
    families: dict[tuple[str, str], list[tuple[str, tuple[str, ...]]]] = {}
    for kind, constant, values in constants:
        families.setdefault((kind, constant.split("(")[0]), []).append((constant, values))
    lines: list[str] = []
    for (kind, name), members in families.items():
        if len(members) <= limit:
            lines.extend(f"{kind} {constant}: {{{', '.join(values)}}}" for constant, values in members)
            continue
        domains = {values for _, values in members}
        shown = f"{{{', '.join(members[0][1])}}}" if len(domains) == 1 else "various values"
        lines.append(f"{kind} {name}: {len(members)} constants ({members[0][0]}, ..., {members[-1][0]}), {shown}")
    return lines
