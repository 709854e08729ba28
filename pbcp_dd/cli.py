"""The `pbcp-dd` command line: compile, info (and more as the stages land).

User errors (:class:`pbcp_dd.errors.PbcpError`) print one paragraph and exit with status 1;
nothing else turns errors into exit codes.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from . import __version__
from .errors import PbcpError, UsageError
from .progress import Progress

OUTPUT_FORMATS = {".pomdp": "pomdp", ".json": "json"}


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pbcp-dd",
        description="Compile pBC+ action descriptions (or LPMLN programs in the style of "
        "pbcplus2pomdp) into POMDPs.",
    )
    parser.add_argument("--version", action="version", version=f"pbcp-dd {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    def common(sub: argparse.ArgumentParser) -> None:
        sub.add_argument("inputs", nargs="+", metavar="INPUT", help=".lpmln/.lp (LPMLN) or .pbcp (pBC+) files")
        sub.add_argument("-c", "--const", action="append", default=[], metavar="NAME=VALUE",
                         help="define a constant (like clingo's -c); numbers with decimals are allowed")
        sub.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
        sub.add_argument("-v", "--verbose", action="store_true", help="print clingo's warnings and statistics")

    compile_cmd = commands.add_parser("compile", help="compile an action description into a POMDP file")
    common(compile_cmd)
    compile_cmd.add_argument("-o", "--output", required=True, metavar="OUT",
                             help="output file; the format follows the extension (.pomdp, .json), or - for stdout")
    compile_cmd.add_argument("--format", choices=sorted(set(OUTPUT_FORMATS.values())),
                             help="output format (default: from the extension of OUT)")
    compile_cmd.add_argument("--method", default=None,
                             help="enumerate (reference oracle) or compositional")
    compile_cmd.add_argument("--discount", type=float, default=0.95, metavar="G", help="discount factor (default 0.95)")

    info_cmd = commands.add_parser("info", help="sizes of S, A, Ω, the groundings and the answer sets of D1")
    common(info_cmd)
    info_cmd.add_argument("--count-seconds", type=float, default=10.0, metavar="S",
                          help="time budget for counting the answer sets of D1 (default 10)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `pbcp-dd` command."""
    parser = _parser()
    arguments = parser.parse_args(argv)
    if arguments.command is None:
        parser.print_help(sys.stderr)
        return 1
    try:
        if arguments.command == "compile":
            return _compile(arguments)
        if arguments.command == "info":
            return _info(arguments)
        raise UsageError(f"unknown command {arguments.command}")
    except PbcpError as error:
        print(error.render(), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except RecursionError:
        print("error: the input is nested too deeply for pbcp-dd", file=sys.stderr)
        return 1


def _constants(arguments: argparse.Namespace) -> dict[str, str]:
    from .lang.lpmln import parse_constant_assignment

    constants: dict[str, str] = {}
    for text in arguments.const:
        name, value = parse_constant_assignment(text)
        constants[name] = value
    return constants


def _output_format(arguments: argparse.Namespace) -> str:
    if arguments.format:
        return str(arguments.format)
    if arguments.output == "-":
        raise UsageError("writing to stdout needs --format", notes=["for example: -o - --format json"])
    suffix = Path(arguments.output).suffix.lower()
    if suffix not in OUTPUT_FORMATS:
        raise UsageError(
            f"cannot tell the output format from {arguments.output!r}",
            notes=["use the extension .pomdp (Cassandra) or .json (model dump), or give --format"],
        )
    return OUTPUT_FORMATS[suffix]


def _compile(arguments: argparse.Namespace) -> int:
    from .compile import DEFAULT_METHOD, compile_flat
    from .frontend import load_program

    output_format = _output_format(arguments)
    if not 0.0 <= arguments.discount <= 1.0:
        raise UsageError(f"--discount {arguments.discount} is not in [0, 1]")
    progress = Progress(enabled=not arguments.quiet)
    started = time.perf_counter()
    program = load_program(arguments.inputs, _constants(arguments))
    model = compile_flat(program, arguments.discount, arguments.method or DEFAULT_METHOD, progress=progress)
    _write(model, output_format, arguments.output, source=" ".join(arguments.inputs))
    if arguments.verbose:
        for note in model.notes:
            print(f"note: {note}", file=sys.stderr)
    if not arguments.quiet:
        n_s, n_a, n_o = model.sizes
        target = "stdout" if arguments.output == "-" else arguments.output
        print(f"wrote {target}: {n_s} states, {n_a} actions, {n_o} observations "
              f"({time.perf_counter() - started:.2f} s)", file=sys.stderr)
        if model.filled_observation_rows:
            print(f"note: {len(model.filled_observation_rows)} observation row(s) left undefined by Definition 1 "
                  "were given the all-NA observation", file=sys.stderr)
    return 0


def _write(model: object, output_format: str, output: str, *, source: str) -> None:
    from .io.cassandra import write_cassandra
    from .io.json_model import write_json
    from .model.check import check_model
    from .model.flat import FlatPomdp

    assert isinstance(model, FlatPomdp)
    check_model(model)
    writer = {"pomdp": lambda out: write_cassandra(model, out, source=source),
              "json": lambda out: write_json(model, out)}[output_format]
    if output == "-":
        writer(sys.stdout)
        return
    target = Path(output)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise UsageError(f"cannot write {output!r}: the directory {str(directory)!r} does not exist")
    handle, temporary = tempfile.mkstemp(prefix=f".{target.name}.", dir=directory)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as out:
            writer(out)
        os.replace(temporary, target)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def _info(arguments: argparse.Namespace) -> int:
    from .compile.info import describe
    from .frontend import load_program

    program = load_program(arguments.inputs, _constants(arguments))
    info = describe(program, count_seconds=arguments.count_seconds, progress=Progress(not arguments.quiet))
    print(f"states |S| = {info.states}, actions |A| = {info.actions}, observations |Ω| = {info.observations}")
    for size in info.groundings:
        print(f"{size.name}: {size.atoms} ground atoms, {size.rules} ground rules")
    bound = "" if info.d1_count_complete else f"at least (counting stopped after {arguments.count_seconds:g} s) "
    print(f"answer sets of D1: {bound}{info.d1_answer_sets}")
    print(f"soft rules: {info.soft_rules}")
    print("constants:")
    for kind, constant, values in info.constants:
        print(f"  {kind} {constant}: {{{', '.join(values)}}}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
