"""`pbcp-dd compile`: a description (or the grouped layout of pbcplus2pomdp) compiled into a
flat or factored POMDP and written as .pomdp, .json, .pomdpx or .rddl.

The output format follows the extension (or --format); the factored model comes from the
symbolic compiler and is written as POMDPX or RDDL, the flat one by any method.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from ..errors import UsageError
from ..progress import Progress
from .common import constants_of, text_writer, write_file

OUTPUT_FORMATS = {".pomdp": "pomdp", ".json": "json", ".pomdpx": "pomdpx", ".rddl": "rddl"}
FACTORED_FORMATS = ("pomdpx", "rddl")


def compile_command(arguments: argparse.Namespace) -> int:
    """`pbcp-dd compile`."""
    from ..compile import DEFAULT_METHOD, compile_flat
    from ..frontend import load_program

    output_format = _output_format(arguments)
    factored = arguments.factored or output_format in FACTORED_FORMATS
    if factored and output_format not in FACTORED_FORMATS:
        raise UsageError(
            f"the factored model is written as POMDPX or RDDL, not as {output_format}",
            notes=["use -o MODEL.pomdpx or -o MODEL.rddl with --factored, or leave out --factored for a flat .pomdp or .json"],
        )
    if arguments.horizon < 1:
        raise UsageError(f"--horizon {arguments.horizon} is not a positive number of steps")
    method = arguments.method or DEFAULT_METHOD
    if factored and method != "symbolic":
        raise UsageError(f"the factored model comes from the symbolic compiler, not from --method {method}",
                         notes=["leave out --method, or write a flat model (.pomdp, .json)"])
    if not 0.0 <= arguments.discount <= 1.0:
        raise UsageError(f"--discount {arguments.discount} is not in [0, 1]")
    progress = Progress(enabled=not arguments.quiet)
    started = time.perf_counter()
    if arguments.action_dir is not None:
        return _compile_groups(arguments, output_format, factored, method, progress, started)
    program = load_program(arguments.inputs, constants_of(arguments),
                           init=[arguments.init] if arguments.init else [],
                           at_most_one_action=arguments.at_most_one_action)
    stages = [("front end", time.perf_counter() - started)]
    source = " ".join(arguments.inputs)
    target = "stdout" if arguments.output == "-" else arguments.output
    statistics: list[str] = []
    if factored:
        from ..compile import compile_factored

        mark = time.perf_counter()
        model = compile_factored(program, arguments.discount, progress=progress)
        stages.append((f"{method} compiler", time.perf_counter() - mark))
        mark = time.perf_counter()
        if output_format == "rddl":
            target = _write_rddl(model, arguments, source)
            stages.append(("RDDL writer", time.perf_counter() - mark))
        else:
            from ..io.pomdpx import write_pomdpx

            write_file(lambda out: write_pomdpx(model, out, source=source), arguments.output, "ISO-8859-1")
            stages.append(("POMDPX writer", time.perf_counter() - mark))
        notes = model.notes
        summary = (f"{len(model.state_variables)} state variables ({model.state_space_size} states), "
                   f"{len(model.actions)} actions, {len(model.observation_variables)} observation variables")
        filled = model.filled_observation_rows
        if arguments.verbose:
            statistics = _factored_statistics(model)
    else:
        mark = time.perf_counter()
        flat = compile_flat(program, arguments.discount, method, progress=progress)
        stages.append((f"{method} compiler", time.perf_counter() - mark))
        mark = time.perf_counter()
        _write(flat, output_format, arguments.output, source=source)
        stages.append((f"{output_format} writer", time.perf_counter() - mark))
        notes = flat.notes
        n_s, n_a, n_o = flat.sizes
        summary = f"{n_s} states, {n_a} actions, {n_o} observations"
        filled = len(flat.filled_observation_rows)
        if arguments.verbose:
            statistics = [f"nonzero entries: T {len(flat.trans_a_s_s2)}, O {len(flat.obs_a_s2_o)}, "
                          f"R {len(flat.reward_a_s_s2)}"]
    if arguments.verbose:
        for note in notes:
            print(f"note: {note}", file=sys.stderr)
        if not notes:
            print("note: the compiler left no notes on this model", file=sys.stderr)
        print("seconds per stage: " + ", ".join(f"{name} {seconds:.3f}" for name, seconds in stages), file=sys.stderr)
        for line in statistics:
            print(line, file=sys.stderr)
    if not arguments.quiet:
        print(f"wrote {target}: {summary} ({time.perf_counter() - started:.2f} s)", file=sys.stderr)
        if filled:
            print(f"note: {filled} observation row(s) left undefined by Definition 1 "
                  "were given the all-NA observation", file=sys.stderr)
    return 0


def _output_format(arguments: argparse.Namespace) -> str:
    if arguments.format:
        return str(arguments.format)
    if arguments.output == "-":
        raise UsageError("writing to stdout needs --format", notes=["for example: -o - --format json"])
    suffix = Path(arguments.output).suffix.lower()
    if suffix not in OUTPUT_FORMATS:
        raise UsageError(
            f"cannot tell the output format from {arguments.output!r}",
            notes=["use the extension .pomdpx (factored, SARSOP), .rddl (factored, pyRDDLGym), .pomdp (Cassandra) "
                   "or .json (model dump), or give --format"],
        )
    return OUTPUT_FORMATS[suffix]


def _write_rddl(model: Any, arguments: argparse.Namespace, source: str) -> str:
    """Write one .rddl file, or domain.rddl and instance.rddl into a directory; return what was written."""
    from ..io.rddl import rddl_files

    name = Path(arguments.inputs[0]).stem
    files = rddl_files(model, name=name, horizon=arguments.horizon, source=source)
    output = arguments.output
    if output == "-" or Path(output).suffix.lower() == ".rddl":
        write_file(text_writer(files.text()), output, "utf-8")
        return "stdout" if output == "-" else output
    directory = Path(output)
    if directory.suffix.lower() in OUTPUT_FORMATS:
        raise UsageError(f"{output!r} names a {directory.suffix} file, but --format rddl writes RDDL",
                         notes=["give -o MODEL.rddl for one file, or a directory for domain.rddl and instance.rddl"])
    if directory.exists() and not directory.is_dir():
        raise UsageError(f"cannot write the RDDL files into {output!r}: it is not a directory",
                         notes=["give a directory (it gets domain.rddl and instance.rddl) or a file MODEL.rddl"])
    if not directory.parent.is_dir():
        raise UsageError(f"cannot write {output!r}: the directory {str(directory.parent)!r} does not exist")
    try:
        directory.mkdir(exist_ok=True)
    except OSError as error:
        raise UsageError(f"cannot create {output!r}: {error.strerror or error}") from None
    write_file(text_writer(files.domain), str(directory / "domain.rddl"), "utf-8")
    write_file(text_writer(files.instance), str(directory / "instance.rddl"), "utf-8")
    return f"{directory / 'domain.rddl'} and {directory / 'instance.rddl'}"


def _compile_groups(arguments: argparse.Namespace, output_format: str, factored: bool, method: str,
                    progress: Progress, started: float) -> int:
    """`compile NOACTION --action-dir DIR [--init INIT]`: the prototype's grouped layout."""
    from ..compile.groups import compile_action_groups

    if len(arguments.inputs) != 1:
        raise UsageError("with --action-dir, INPUT is the one program without actions",
                         notes=["pbcp-dd compile NOACTION.lpmln --action-dir DIR [--init INIT.lpmln]"])
    if factored:
        raise UsageError("the grouped layout (--action-dir) gives a flat model",
                         notes=["write -o MODEL.pomdp or -o MODEL.json"])
    model = compile_action_groups(arguments.inputs[0], arguments.action_dir, arguments.discount,
                                  init=arguments.init, method=method, constants=constants_of(arguments),
                                  progress=progress)
    source = f"{arguments.inputs[0]} --action-dir {arguments.action_dir}" + (
        f" --init {arguments.init}" if arguments.init else "")
    _write(model, output_format, arguments.output, source=source)
    if arguments.verbose:
        for note in model.notes:
            print(f"note: {note}", file=sys.stderr)
    if not arguments.quiet:
        target = "stdout" if arguments.output == "-" else arguments.output
        n_s, n_a, n_o = model.sizes
        print(f"wrote {target}: {n_s} states, {n_a} actions, {n_o} observations "
              f"({time.perf_counter() - started:.2f} s)", file=sys.stderr)
        if model.filled_observation_rows:
            print(f"note: {len(model.filled_observation_rows)} observation row(s) left undefined by Definition 1 "
                  "were given the all-NA observation", file=sys.stderr)
    return 0


def _factored_statistics(model: Any) -> list[str]:
    """One line per kind of table of a factored model: variables and their sizes, entries."""
    lines = ["state variables: " + ", ".join(
        f"{v.name} ({v.size}{', observable' if v.fully_observable else ''})" for v in model.state_variables)]
    lines.append("observation variables: " + ", ".join(f"{v.name} ({v.size})" for v in model.observation_variables))
    for label, tables in (("transition", model.transitions), ("observation", model.observations),
                          ("reward", model.rewards), ("initial", model.initial)):
        entries = sum(t.stored_entries() for t in tables)
        per_action = sum(t.cases is not None for t in tables)
        lines.append(f"{label} tables: {len(tables)}, {entries} entries"
                     + (f" ({per_action} given per action)" if per_action else ""))
    return lines


def _write(model: object, output_format: str, output: str, *, source: str) -> None:
    from ..io.cassandra import write_cassandra
    from ..io.json_model import write_json
    from ..model.check import check_model
    from ..model.flat import FlatPomdp

    assert isinstance(model, FlatPomdp)
    check_model(model)
    if output_format == "pomdpx":
        raise UsageError("POMDPX holds the factored model", notes=["add --factored"])
    writer = {"pomdp": lambda out: write_cassandra(model, out, source=source),
              "json": lambda out: write_json(model, out)}[output_format]
    write_file(writer, output, "utf-8")
