"""The `pbcp-dd` command line: compile, info, translate, diff, bench.

User errors (:class:`pbcp_dd.errors.PbcpError`) print one paragraph and exit with status 1;
nothing else turns errors into exit codes.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import io
import os
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, NoReturn, TextIO

# The solver multiplies small matrices: BLAS threads only cost (measured: the same wall time,
# twice the CPU time).  Set before numpy is imported; an explicit setting wins.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

from . import __version__  # noqa: E402
from .errors import PbcpError, PbcpWarning, UsageError  # noqa: E402
from .memory import guard, limit_note, release_memory  # noqa: E402
from .progress import Progress  # noqa: E402

OUTPUT_FORMATS = {".pomdp": "pomdp", ".json": "json", ".pomdpx": "pomdpx"}


class _ArgumentParser(argparse.ArgumentParser):
    """argparse that reports a wrong command line as a UsageError (status 1, one paragraph)."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message, notes=[f"run `{self.prog} --help` for the options"])


def _parser() -> argparse.ArgumentParser:
    parser = _ArgumentParser(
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
        sub.add_argument("-q", "--quiet", action="store_true", help="no progress bars, no warnings")

    compile_cmd = commands.add_parser("compile", help="compile an action description into a POMDP file")
    common(compile_cmd)
    compile_cmd.add_argument("-v", "--verbose", action="store_true",
                             help="print the model's notes and statistics: seconds per stage (front end, compiler, "
                             "writer), the sizes of the model (`pbcp-dd info` shows the groundings and diagrams)")
    compile_cmd.add_argument("-o", "--output", required=True, metavar="OUT",
                             help="output file; the format follows the extension (.pomdpx, .pomdp, .json), or - for stdout")
    compile_cmd.add_argument("--format", choices=sorted(set(OUTPUT_FORMATS.values())),
                             help="output format (default: from the extension of OUT)")
    compile_cmd.add_argument("--factored", action="store_true",
                             help="write the factored model (state and observation variables, CPTs) as POMDPX")
    compile_cmd.add_argument("--method", default=None, choices=["symbolic", "enumerate", "compositional"],
                             help="symbolic (decision diagrams, the default), enumerate (the reference oracle) "
                             "or compositional (enumeration per group of actions)")
    compile_cmd.add_argument("--discount", type=float, default=0.95, metavar="G", help="discount factor (default 0.95)")
    compile_cmd.add_argument("--init", default=None, metavar="INIT.lpmln",
                             help="an LPMLN file holding D_init (as if it began with `#program init.`)")
    compile_cmd.add_argument("--at-most-one-action", action="store_true",
                             help="add the paper's C(m) to LPMLN input: at most one action is true at a time")
    compile_cmd.add_argument("--action-dir", default=None, metavar="DIR",
                             help="pbcplus2pomdp's grouped layout: INPUT is the program without actions (S, "
                             "Omega), each .lpmln file of DIR a complete program for one group of actions, "
                             "compiled on its own with --at-most-one-action; the POMDP joins the groups")

    translate_cmd = commands.add_parser("translate", help="print the LPMLN program of a pBC+ description")
    translate_cmd.add_argument("inputs", nargs="+", metavar="INPUT", help=".pbcp files (read together)")
    translate_cmd.add_argument("-c", "--const", action="append", default=[], metavar="NAME=VALUE",
                               help="set a parameter of the description")
    translate_cmd.add_argument("-o", "--output", default="-", metavar="OUT", help="output file (default: stdout)")

    diff_cmd = commands.add_parser(
        "diff", help="what changes between two POMDPs: sizes, states, actions, rows of T, O, R, b0",
        description="Compare the POMDPs of A and B (`pbcp-dd diff A B`), or of a description and the "
        "description with an elaboration (`pbcp-dd diff dialog.pbcp -e unavailable.pbcp`).")
    diff_cmd.add_argument("inputs", nargs="+", metavar="INPUT",
                          help="A and B, or the files of the description elaborated with -e")
    diff_cmd.add_argument("-e", "--elaboration", action="append", default=[], metavar="FILE",
                          help="compare INPUT... with INPUT... plus these files")
    diff_cmd.add_argument("-c", "--const", action="append", default=[], metavar="NAME=VALUE",
                          help="define a constant for both models")
    diff_cmd.add_argument("--method", default=None, choices=["symbolic", "enumerate", "compositional"],
                          help="the compiler (default: symbolic)")
    diff_cmd.add_argument("--limit", type=int, default=10, help="rows and names listed per kind (default 10)")
    diff_cmd.add_argument("-q", "--quiet", action="store_true", help="no progress bars")

    def model_inputs(sub: argparse.ArgumentParser) -> None:
        sub.add_argument("inputs", nargs="+", metavar="INPUT",
                         help=".pbcp or .lpmln files (compiled first, factored), or one .pomdpx or .pomdp model file")
        sub.add_argument("-c", "--const", action="append", default=[], metavar="NAME=VALUE",
                         help="define a constant of the description")
        sub.add_argument("--discount", type=float, default=None, metavar="G",
                         help="discount factor (descriptions: default 0.95; model files: replaces the file's own)")
        sub.add_argument("-q", "--quiet", action="store_true", help="no progress output, no warnings")

    solve_cmd = commands.add_parser(
        "solve", help="compute a policy with certified bounds on its value (point-based, anytime)",
        description="Solve the POMDP from its initial belief: an anytime point-based search that keeps a "
        "lower bound (the value of the policy it writes) and an upper bound on the optimal value, and stops "
        "when they are PRECISION apart, after TIMEOUT seconds, or at the memory limit "
        "($PBCP_DD_GROUNDING_MEMORY_GIB, as for grounding).")
    model_inputs(solve_cmd)
    solve_cmd.add_argument("--precision", type=float, default=1e-3, metavar="P",
                           help="stop when upper - lower <= P at the initial belief (default 0.001)")
    solve_cmd.add_argument("--timeout", type=float, default=None, metavar="S",
                           help="wall-clock seconds of solving (compilation excluded; default: no limit)")
    solve_cmd.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the random generator (default 0)")
    solve_cmd.add_argument("-o", "--output", default=None, metavar="POLICY",
                           help="write the policy as a SARSOP .policy file")
    solve_cmd.add_argument("--log", default=None, metavar="FILE.jsonl",
                           help="write the progress as JSON lines (the last one with the stop reason)")

    simulate_cmd = commands.add_parser(
        "simulate", help="run a policy in simulation with exact belief tracking",
        description="Simulate POLICY (pbcp-dd's or SARSOP's .policy) from the initial belief: mean discounted "
        "and undiscounted reward with 95% confidence intervals, actions taken and the reward per action.")
    model_inputs(simulate_cmd)
    simulate_cmd.add_argument("--policy", required=True, metavar="POLICY", help="a .policy file for this model")
    simulate_cmd.add_argument("--trials", type=int, default=1000, metavar="N", help="number of trials (default 1000)")
    simulate_cmd.add_argument("--steps", type=int, default=100, metavar="K",
                              help="steps per trial unless an absorbing state ends it first (default 100)")
    simulate_cmd.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the random generator (default 0)")
    simulate_cmd.add_argument("--start", action="append", default=[], metavar="CONSTANT=VALUE",
                              help="fix part of the true start state (the agent still starts from b0)")

    query_cmd = commands.add_parser(
        "query", help="the probability of a formula about the state after a history of actions and observations",
        description="Track the belief exactly from b0 through the history (each --step is an action, with the "
        "values of the observation constants seen after it; those not given are summed over) and print "
        "P(FORMULA | history) for each --formula, or, without one, the posterior distribution of every state constant.  "
        "Formulas are written as in pBC+ bodies: C = v, C != v, a Boolean C, ~F, F & G, F | G, parentheses.")
    model_inputs(query_cmd)
    query_cmd.add_argument("-f", "--formula", action="append", default=[], metavar="FORMULA",
                           help="a formula to evaluate after the history, for example 'ItemReq = coffee & "
                           "~Terminated' (quote it for the shell; repeat for several)")
    query_cmd.add_argument("--step", action="append", default=[], metavar="'ACTION[: OBS=VALUE, ...]'",
                           help="one step of the history, in order (for example --step 'Listen: Heard=left')")

    graph_cmd = commands.add_parser(
        "policy-graph", help="draw the policy as a graph of beliefs (Graphviz DOT)",
        description="The beliefs the policy reaches from b0, as a DOT graph: nodes are beliefs with their action, "
        "edges the observations with their probabilities (like SARSOP's polgraph).")
    model_inputs(graph_cmd)
    graph_cmd.add_argument("--policy", required=True, metavar="POLICY", help="a .policy file for this model")
    graph_cmd.add_argument("-o", "--output", required=True, metavar="GRAPH.dot", help="the DOT file to write (- for stdout)")
    graph_cmd.add_argument("--depth", type=int, default=5, metavar="D", help="steps from b0 (default 5)")
    graph_cmd.add_argument("--min-probability", type=float, default=0.0, metavar="P",
                           help="leave out edges of lower probability (default 0)")
    graph_cmd.add_argument("--max-nodes", type=int, default=200, metavar="N", help="stop after N beliefs (default 200)")

    info_cmd = commands.add_parser("info", help="sizes of S, A, Ω, the groundings, their answer sets and diagrams")
    common(info_cmd)

    bench_cmd = commands.add_parser("bench", help="time the symbolic compiler on the dialog family")
    bench_cmd.add_argument("--encoding", default="encodings/dialog/dialog.lpmln",
                           help="the dialog encoding (default: encodings/dialog/dialog.lpmln)")
    bench_cmd.add_argument("--sizes", nargs="+", default=None, metavar="NiNpNr",
                           help="domain sizes such as 2i2p2r 10i10p10r (default: the paper's and larger)")
    bench_cmd.add_argument("--repeat", type=int, default=3, help="runs per measurement (the median is shown)")
    bench_cmd.add_argument("--cap", type=float, default=600.0, help="seconds per run before giving up")
    bench_cmd.add_argument("--enumerate-up-to", type=int, default=0, metavar="STATES",
                           help="also run the enumeration (minutes per domain) for domains with at most this many "
                           "states (default 0: not run)")
    bench_cmd.add_argument("--compositional-up-to", type=int, default=0, metavar="STATES",
                           help="also run the compositional enumeration up to this many states (default 0: not run)")
    return parser


def _quiet_dd_shutdown(unraisable: Any) -> None:
    """Ignore dd's complaint when a BDD manager is freed before its functions.

    After an error the traceback keeps diagram functions alive; the garbage collector may
    free their manager first, and CUDD's wrapper then reports nodes still referenced.
    The memory is released either way; anything else goes to the default hook.
    """
    if isinstance(unraisable.exc_value, AssertionError) and "nodes referenced" in str(unraisable.exc_value):
        return
    sys.__unraisablehook__(unraisable)


def _release(error: BaseException) -> None:
    """Free what the traceback holds (diagrams) now, while the hook above is in place.

    dd's Cython wrapper also prints that complaint itself (as a traceback "during handling"
    of the error), past any hook: what the collection prints is dropped."""
    error.__traceback__ = None
    error.__context__ = None
    error.__cause__ = None
    with contextlib.redirect_stderr(io.StringIO()):
        gc.collect()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `pbcp-dd` command."""
    sys.unraisablehook = _quiet_dd_shutdown
    parser = _parser()
    try:
        arguments = parser.parse_args(argv)
    except UsageError as error:
        print(error.render(), file=sys.stderr)
        return 1
    if arguments.command is None:
        parser.print_help(sys.stderr)
        return 1
    try:
        with _warnings_printed(quiet=getattr(arguments, "quiet", False)):
            return _run(arguments)
    except PbcpError as error:
        print(error.render(), file=sys.stderr)
        _release(error)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except MemoryError:  # outside every guarded stage (the guards turn theirs into errors)
        release_memory()
        print(f"error: out of memory\n  note: {limit_note()}", file=sys.stderr)
        return 1
    except RecursionError:
        print("error: the input is nested too deeply for pbcp-dd", file=sys.stderr)
        return 1


@contextlib.contextmanager
def _warnings_printed(*, quiet: bool) -> Iterator[None]:
    """Print each distinct :class:`PbcpWarning` once, as it arises, as `warning: file:line:col: text`
    (also when the command then fails: a misspelled atom often explains the error)."""
    seen: set[str] = set()

    def show(message: Warning | str, category: type[Warning], *args: object, **kwargs: object) -> None:
        text = str(message)
        if text not in seen and not quiet:
            seen.add(text)
            print(f"warning: {text}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.simplefilter("always", PbcpWarning)
        warnings.showwarning = show
        yield


def _run(arguments: argparse.Namespace) -> int:
    if arguments.command == "compile":
        return _compile(arguments)
    if arguments.command == "info":
        return _info(arguments)
    if arguments.command == "bench":
        return _bench(arguments)
    if arguments.command == "translate":
        return _translate(arguments)
    if arguments.command == "diff":
        return _diff(arguments)
    if arguments.command == "solve":
        return _solve(arguments)
    if arguments.command == "simulate":
        return _simulate(arguments)
    if arguments.command == "query":
        return _query(arguments)
    if arguments.command == "policy-graph":
        return _policy_graph(arguments)
    raise UsageError(f"unknown command {arguments.command}")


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
            notes=["use the extension .pomdpx (factored, SARSOP), .pomdp (Cassandra) or .json (model dump), "
                   "or give --format"],
        )
    return OUTPUT_FORMATS[suffix]


def _compile(arguments: argparse.Namespace) -> int:
    from .compile import DEFAULT_METHOD, compile_flat
    from .frontend import load_program

    output_format = _output_format(arguments)
    factored = arguments.factored or output_format == "pomdpx"
    if factored and output_format != "pomdpx":
        raise UsageError(
            f"the factored model is written as POMDPX, not as {output_format}",
            notes=["use -o MODEL.pomdpx with --factored, or leave out --factored for a flat .pomdp or .json"],
        )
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
    program = load_program(arguments.inputs, _constants(arguments),
                           init=[arguments.init] if arguments.init else [],
                           at_most_one_action=arguments.at_most_one_action)
    stages = [("front end", time.perf_counter() - started)]
    source = " ".join(arguments.inputs)
    target = "stdout" if arguments.output == "-" else arguments.output
    statistics: list[str] = []
    if factored:
        from .compile import compile_factored
        from .io.pomdpx import write_pomdpx

        mark = time.perf_counter()
        model = compile_factored(program, arguments.discount, progress=progress)
        stages.append((f"{method} compiler", time.perf_counter() - mark))
        mark = time.perf_counter()
        _write_file(lambda out: write_pomdpx(model, out, source=source), arguments.output, "ISO-8859-1")
        stages.append(("POMDPX writer", time.perf_counter() - mark))
        notes = model.notes
        summary = (f"{len(model.state_variables)} state variables ({model.state_space_size} states), "
                   f"{len(model.actions)} actions, {len(model.observation_variables)} observation variables")
        filled = 0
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


def _compile_groups(arguments: argparse.Namespace, output_format: str, factored: bool, method: str,
                    progress: Progress, started: float) -> int:
    """`compile NOACTION --action-dir DIR [--init INIT]`: the prototype's grouped layout."""
    from .compile.groups import compile_action_groups

    if len(arguments.inputs) != 1:
        raise UsageError("with --action-dir, INPUT is the one program without actions",
                         notes=["pbcp-dd compile NOACTION.lpmln --action-dir DIR [--init INIT.lpmln]"])
    if factored:
        raise UsageError("the grouped layout (--action-dir) gives a flat model",
                         notes=["write -o MODEL.pomdp or -o MODEL.json"])
    model = compile_action_groups(arguments.inputs[0], arguments.action_dir, arguments.discount,
                                  init=arguments.init, method=method, constants=_constants(arguments),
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
        entries = sum(int(t.values.size) for t in tables)
        lines.append(f"{label} tables: {len(tables)}, {entries} entries")
    return lines


def _write(model: object, output_format: str, output: str, *, source: str) -> None:
    from .io.cassandra import write_cassandra
    from .io.json_model import write_json
    from .model.check import check_model
    from .model.flat import FlatPomdp

    assert isinstance(model, FlatPomdp)
    check_model(model)
    if output_format == "pomdpx":
        raise UsageError("POMDPX holds the factored model", notes=["add --factored"])
    writer = {"pomdp": lambda out: write_cassandra(model, out, source=source),
              "json": lambda out: write_json(model, out)}[output_format]
    _write_file(writer, output, "utf-8")


def _write_file(writer: Callable[[TextIO], None], output: str, encoding: str) -> None:
    """Write through a temporary file renamed at the end: no partial output on errors."""
    if output == "-":
        writer(sys.stdout)
        return
    target = Path(output)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise UsageError(f"cannot write {output!r}: the directory {str(directory)!r} does not exist")
    if target.is_dir():
        raise UsageError(f"cannot write {output!r}: it is a directory", notes=["give a file name, e.g. -o model.pomdpx"])
    try:
        handle, temporary = tempfile.mkstemp(prefix=f".{target.name}.", dir=directory)
    except OSError as error:
        raise UsageError(f"cannot write {output!r}: {error.strerror or error}",
                         notes=[f"pbcp-dd writes a temporary file in {str(directory)!r} first; choose a writable directory"]) from None
    try:
        with os.fdopen(handle, "w", encoding=encoding, errors="xmlcharrefreplace") as out:
            writer(out)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)
        os.replace(temporary, target)
    except OSError as error:
        Path(temporary).unlink(missing_ok=True)
        raise UsageError(f"cannot write {output!r}: {error.strerror or error}") from None
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def _info(arguments: argparse.Namespace) -> int:
    from .compile.info import describe
    from .frontend import load_program

    program = load_program(arguments.inputs, _constants(arguments))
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


def _bench(arguments: argparse.Namespace) -> int:
    from .bench import DEFAULT_SIZES, growth, parse_size, run, table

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


def _require_pbcp(paths: Sequence[str]) -> None:
    from .lang.pbcp import is_pbcp

    for path in paths:
        if not is_pbcp(path):
            raise UsageError(f"{path!r} is not a pBC+ description (.pbcp)",
                             notes=["translate reads .pbcp files; LPMLN programs need no translation"])


def _translate(arguments: argparse.Namespace) -> int:
    from .lang.pbcp import program_of, translate_files

    _require_pbcp(arguments.inputs)
    with guard("reading the input"):
        translation = translate_files(arguments.inputs, _constants(arguments))
        program_of(translation)  # the LPMLN front end's checks, with locations in the .pbcp files
    def write(out: TextIO) -> None:
        out.write(translation.text)

    _write_file(write, arguments.output, "utf-8")
    return 0


def _diff(arguments: argparse.Namespace) -> int:
    from .compile import DEFAULT_METHOD, compile_flat
    from .frontend import declared_parameters, load_program
    from .model.diff import diff_models, format_diff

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
    constants = _constants(arguments)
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
    return 0


MODEL_FILES = (".pomdpx", ".pomdp")


def _load_model(arguments: argparse.Namespace) -> tuple[Any, str]:
    """The model of the inputs: a model file as it is, a description compiled (factored),
    with --discount applied; and a name for messages."""
    import dataclasses

    from .model.factored import FactoredPomdp

    inputs = list(arguments.inputs)
    discount = arguments.discount
    if discount is not None and not 0.0 <= discount < 1.0:
        raise UsageError(f"--discount {discount} is not in [0, 1)", notes=["planning needs a discount below 1"])
    suffixes = {Path(p).suffix.lower() for p in inputs}
    if suffixes & set(MODEL_FILES):
        if len(inputs) != 1:
            raise UsageError("give one model file (.pomdpx or .pomdp), or the files of a description",
                             notes=[f"got {len(inputs)} inputs: {' '.join(inputs)}"])
        if arguments.const:
            raise UsageError("-c sets constants of descriptions, not of model files")
        path = inputs[0]
        if Path(path).suffix.lower() == ".pomdpx":
            from .io.pomdpx import load_pomdpx

            model: Any = load_pomdpx(path)
        else:
            from .io.cassandra import load_cassandra

            model = load_cassandra(path)
        if discount is not None and discount != model.discount:
            if not arguments.quiet:
                print(f"note: --discount {discount} replaces the discount {model.discount} of {path}", file=sys.stderr)
            model = dataclasses.replace(model, discount=discount) if isinstance(model, FactoredPomdp) else \
                model.with_discount(discount)
        return model, path
    from .compile import compile_factored
    from .frontend import load_program

    program = load_program(inputs, _constants(arguments))
    started = time.perf_counter()
    model = compile_factored(program, 0.95 if discount is None else discount, progress=Progress(not arguments.quiet))
    if not arguments.quiet:
        print(f"compiled {' '.join(inputs)}: {model.state_space_size} states, {len(model.actions)} actions "
              f"({time.perf_counter() - started:.2f} s)", file=sys.stderr)
    return model, " ".join(inputs)


def _solve(arguments: argparse.Namespace) -> int:
    from .model.access import planning_model
    from .solve import JsonLog, SolverOptions, extract_policy
    from .solve.search import SolverRun

    options = SolverOptions(precision=arguments.precision, timeout=arguments.timeout, seed=arguments.seed)
    options.check()  # before compiling: a wrong option is reported at once
    if arguments.output is not None:
        _check_writable(arguments.output)
    if arguments.log is not None:
        _check_writable(arguments.log)
    model, name = _load_model(arguments)
    planning = planning_model(model)
    if arguments.output is not None:
        from .io.policy import check_policy_writable

        check_policy_writable(planning)
    quiet = arguments.quiet
    log_file = open(arguments.log, "w", encoding="utf-8") if arguments.log else None  # noqa: SIM115
    log = JsonLog(log_file) if log_file else None
    if not quiet:
        for line in planning.describe():
            print(f"note: {line}", file=sys.stderr)
        print(f"{'time (s)':>9} {'trials':>8} {'backups':>9} {'alphas':>8} {'points':>8} "
              f"{'lower':>12} {'upper':>12} {'gap':>11}")

    def report(record: Any) -> None:
        if log is not None:
            log.record(record)
        if not quiet:
            print(f"{record.seconds:9.2f} {record.trials:8d} {record.backups:9d} {record.alpha_vectors:8d} "
                  f"{record.points:8d} {_bound(record.lower, -1):>12} {_bound(record.upper, 1):>12} {record.gap:11.5g}",
                  flush=True)

    try:
        run = SolverRun(planning, options, report=report,
                        note=(lambda text: print(f"note: {text}", file=sys.stderr)) if not quiet else None)
        stop = run.run()
        policy = extract_policy(run)
        final = run.progress()
        lower = sum(p * policy.value(node.belief) for p, node in run.roots)
        if log is not None:
            log.finish(final, stop)
    finally:
        if log_file is not None:
            log_file.close()
    if arguments.output is not None:
        policy.write(arguments.output, model_name=name)
    print(f"stop: {stop}; lower {_bound(lower, -1)}, upper {_bound(final.upper, 1)}, gap {final.upper - lower:.4g} "
          f"after {final.seconds:.2f} s ({final.cpu_seconds:.2f} s CPU), {run.trials} trials, {run.backups} backups"
          + (f"; policy of {policy.size} vectors written to {arguments.output}" if arguments.output else ""))
    return 0


def _bound(value: float, direction: int, digits: int = 6) -> str:
    """`value` to `digits` significant digits, rounded down (`direction` -1, a lower bound)
    or up (+1, an upper bound), so that the printed bounds still hold."""
    import math

    text = f"{value:.{digits}g}"
    if not math.isfinite(value) or value == 0 or (float(text) - value) * direction >= 0:
        return text
    scale = 10.0 ** (math.floor(math.log10(abs(value))) - digits + 1)
    rounded = (math.floor if direction < 0 else math.ceil)(value / scale) * scale
    text = f"{rounded:.{digits}g}"
    return text if (float(text) - value) * direction >= 0 else repr(value)


def _check_writable(path: str) -> None:
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise UsageError(f"cannot write {path!r}: the directory {str(directory)!r} does not exist")
    if target.is_dir():
        raise UsageError(f"cannot write {path!r}: it is a directory")


def _policy_for(arguments: argparse.Namespace) -> tuple[Any, Any]:
    from .model.access import planning_model
    from .solve import read_policy

    model, _ = _load_model(arguments)
    planning = planning_model(model)
    return planning, read_policy(arguments.policy, planning)


def _simulate(arguments: argparse.Namespace) -> int:
    from .solve import simulate

    start = {}
    for text in arguments.start:
        if "=" not in text:
            raise UsageError(f"--start {text!r} is not CONSTANT=VALUE", notes=["for example --start ItemReq=coke"])
        constant, value = text.split("=", 1)
        start[constant.strip()] = value.strip()
    planning, policy = _policy_for(arguments)
    result = simulate(planning, policy, trials=arguments.trials, steps=arguments.steps, seed=arguments.seed,
                      start=start)
    for line in result.lines():
        print(line)
    return 0


def _query(arguments: argparse.Namespace) -> int:
    from .model.access import planning_model
    from .solve.query import marginals, parse_formula, parse_step, posterior, probability

    formulas = [(text, parse_formula(text)) for text in arguments.formula]
    history = [parse_step(text) for text in arguments.step]
    model, _ = _load_model(arguments)
    planning = planning_model(model, blocks=True)
    belief = posterior(planning, history)
    steps = len(history)
    print(f"P(history observations | actions) = {belief.evidence:.10g} after {steps} step{'s' if steps != 1 else ''}")
    for text, formula in formulas:
        shown = text.strip() if "|" not in text else f"({text.strip()})"
        print(f"P({shown} | history) = {probability(planning, belief, formula):.10g}")
    if formulas:
        return 0
    for constant, distribution in marginals(planning, belief).items():
        shown = ", ".join(f"{value}: {p:.6g}" for value, p in sorted(distribution.items()) if p > 0)
        print(f"{constant}: {{{shown}}}")
    return 0


def _policy_graph(arguments: argparse.Namespace) -> int:
    from .solve.graph import policy_graph

    if arguments.depth < 0 or arguments.max_nodes < 1:
        raise UsageError("--depth must be at least 0 and --max-nodes at least 1")
    planning, policy = _policy_for(arguments)
    text = policy_graph(planning, policy, depth=arguments.depth, min_probability=arguments.min_probability,
                        max_nodes=arguments.max_nodes)

    def write(out: TextIO) -> None:
        out.write(text)

    _write_file(write, arguments.output, "utf-8")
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


if __name__ == "__main__":
    sys.exit(main())
