"""Commands on a POMDP: `solve` (a policy with certified bounds), `simulate` (a policy run
with exact belief tracking), `query` (probabilities after a history) and `policy-graph`.

Each takes a description (compiled, factored) or one model file (.pomdpx, .pomdp).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from ..errors import UsageError
from ..progress import Progress
from .common import check_writable, constants_of, text_writer, write_file

MODEL_FILES = (".pomdpx", ".pomdp")


def _load_model(arguments: argparse.Namespace) -> tuple[Any, str]:
    """The model of the inputs: a model file as it is, a description compiled (factored),
    with --discount applied; and a name for messages."""
    import dataclasses

    from ..model.factored import FactoredPomdp

    inputs = list(arguments.inputs)
    discount = arguments.discount
    if discount is not None and not 0.0 <= discount < 1.0:
        raise UsageError(f"--discount {discount} is not in [0, 1)", notes=["planning needs a discount below 1"])
    suffixes = {Path(p).suffix.lower() for p in inputs}
    if suffixes & set(MODEL_FILES):
        if len(inputs) != 1:
            raise UsageError("give one model file (.pomdpx or .pomdp), or the files of a description",
                             notes=[f"got {len(inputs)} inputs: {' '.join(inputs)}"])
        if arguments.const or arguments.init or arguments.at_most_one_action:
            raise UsageError("-c, --init and --at-most-one-action apply to descriptions, not to model files")
        path = inputs[0]
        if Path(path).suffix.lower() == ".pomdpx":
            from ..io.pomdpx import load_pomdpx

            model: Any = load_pomdpx(path)
        else:
            from ..io.cassandra import load_cassandra

            model = load_cassandra(path)
        if not arguments.quiet:
            for note in model.notes:
                print(f"note: {note}", file=sys.stderr)
        if discount is None and model.discount >= 1.0:
            raise UsageError(f"the discount {model.discount:g} is not below 1: the solver needs a "
                             "discounted model", _discount_location(path),
                             notes=["give --discount G with G < 1, for example --discount 0.95"])
        if discount is not None and discount != model.discount:
            if not arguments.quiet:
                print(f"note: --discount {discount} replaces the discount {model.discount} of {path}", file=sys.stderr)
            model = dataclasses.replace(model, discount=discount) if isinstance(model, FactoredPomdp) else \
                model.with_discount(discount)
        return model, path
    from ..compile import compile_factored
    from ..frontend import load_program

    program = load_program(inputs, constants_of(arguments), init=[arguments.init] if arguments.init else [],
                           at_most_one_action=arguments.at_most_one_action)
    started = time.perf_counter()
    model = compile_factored(program, 0.95 if discount is None else discount, progress=Progress(not arguments.quiet))
    if not arguments.quiet:
        print(f"compiled {' '.join(inputs)}: {model.state_space_size} states, {len(model.actions)} actions "
              f"({time.perf_counter() - started:.2f} s)", file=sys.stderr)
    return model, " ".join(inputs)


def solve_command(arguments: argparse.Namespace) -> int:
    from ..model.access import planning_model
    from ..solve import JsonLog, SolverOptions, extract_policy
    from ..solve.search import SolverRun

    options = SolverOptions(precision=arguments.precision, timeout=arguments.timeout, seed=arguments.seed)
    options.check()  # before compiling: a wrong option is reported at once
    if arguments.output is not None:
        check_writable(arguments.output)
    if arguments.log is not None:
        check_writable(arguments.log)
    model, name = _load_model(arguments)
    planning = planning_model(model)
    if arguments.output is not None:
        if str(arguments.output).lower().endswith(".alpha"):
            from ..io.alpha import check_alpha_model

            check_alpha_model(planning, arguments.output)
        else:
            from ..io.policy import check_policy_writable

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
    written = ""
    if arguments.output is not None:
        # the expansion for SARSOP's tools gets a share of the solving time, at most a minute
        seconds = EXPANSION_SECONDS if options.timeout is None else \
            min(EXPANSION_SECONDS, max(EXPANSION_LEAST, EXPANSION_SHARE * options.timeout))
        expansion = policy.write(arguments.output, model_name=name, seconds=seconds)
        alpha_file = str(arguments.output).lower().endswith(".alpha")
        if policy.canonical is not None:
            if alpha_file:
                written = (f"; the expansion of a policy of {policy.size} canonical vectors, {expansion.policy.size} "
                           f"vectors, written to {arguments.output}")
            else:
                written = (f"; policy of {policy.size} canonical vectors and an expansion of {expansion.policy.size} "
                           f"written to {arguments.output}")
            if not expansion.complete and not quiet:
                reach = "every belief" if expansion.exhausted else f"the first {expansion.beliefs:,} beliefs"
                covered = (f"in the frames of {reach} that it reaches from b0 with probability times discount at "
                           f"least 1e-6 ({expansion.seconds:.1f} s)")
                if alpha_file:
                    rest = (f"{arguments.output} holds its vectors {covered}; beyond them it may earn less than the "
                            "lower bound (a .policy file keeps the canonical vectors too)")
                else:
                    rest = (f"for SARSOP's tools {arguments.output} also holds vectors {covered}; beyond them "
                            "pomdpsim and pomdpeval may earn less than the lower bound. pbcp-dd simulate and "
                            "policy-graph use the canonical vectors, which keep it")
                print(f"note: the policy is solved on canonical beliefs (interchangeable values sorted); {rest}",
                      file=sys.stderr)
        else:
            written = f"; policy of {policy.size} vectors written to {arguments.output}"
    print(f"stop: {stop}; lower {_bound(lower, -1)}, upper {_bound(final.upper, 1)}, gap {final.upper - lower:.4g} "
          f"after {final.seconds:.2f} s ({final.cpu_seconds:.2f} s CPU), {run.trials} trials, {run.backups} backups"
          + written)
    return 0


EXPANSION_SECONDS = 60.0
EXPANSION_SHARE = 0.2
EXPANSION_LEAST = 5.0
"""`solve -o` gives the expansion of a canonical policy for SARSOP's tools (see
:meth:`pbcp_dd.solve.AlphaVectorPolicy.expansion`) EXPANSION_SHARE of --timeout, at least
EXPANSION_LEAST and at most EXPANSION_SECONDS seconds (60 without --timeout)."""


def _discount_location(path: str) -> Any:
    """Where a model file states its discount (`<Discount>` or `discount:`), if it can be found."""
    import re

    from ..errors import SourceLocation

    pattern = re.compile(r"<Discount>|^\s*discount\s*:", re.IGNORECASE)
    try:
        with open(path, encoding="utf-8", errors="replace") as lines:
            for number, line in enumerate(lines, 1):
                match = pattern.search(line)
                if match:
                    return SourceLocation(path, number, len(line) - len(line.lstrip()) + 1)
    except OSError:
        pass
    return None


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


def _policy_for(arguments: argparse.Namespace) -> tuple[Any, Any]:
    from ..model.access import planning_model
    from ..solve import read_policy

    model, _ = _load_model(arguments)
    planning = planning_model(model)
    policy = read_policy(arguments.policy, planning)
    if not getattr(arguments, "quiet", False):
        for text in policy.notes:
            print(f"note: {text}", file=sys.stderr)
    return planning, policy


def simulate_command(arguments: argparse.Namespace) -> int:
    from ..solve import simulate

    start: dict[str, str] = {}
    for text in arguments.start:
        if "=" not in text:
            raise UsageError(f"--start {text!r} is not CONSTANT=VALUE", notes=["for example --start ItemReq=coke"])
        constant, value = text.split("=", 1)
        if constant.strip() in start and start[constant.strip()] != value.strip():
            raise UsageError(f"--start gives {constant.strip()} two values, {start[constant.strip()]} and "
                             f"{value.strip()}", notes=["fix each constant once"])
        start[constant.strip()] = value.strip()
    planning, policy = _policy_for(arguments)
    result = simulate(planning, policy, trials=arguments.trials, steps=arguments.steps, seed=arguments.seed,
                      start=start)
    for line in result.lines():
        print(line)
    gamma = planning.discount
    if not arguments.quiet and result.ended_absorbing < result.trials and gamma ** arguments.steps > 0.01:
        import math

        low, high = planning.reward_bounds()
        tail = gamma ** arguments.steps / (1.0 - gamma) * max(abs(low), abs(high))
        enough = math.ceil(math.log(0.01) / math.log(gamma)) if 0 < gamma < 1 else arguments.steps
        print(f"note: trials stop after {arguments.steps} steps, where the discount still weighs "
              f"{gamma ** arguments.steps:.3g}: the discounted reward leaves out up to {tail:.4g} per trial; "
              f"--steps {enough} weighs the rest below 1%", file=sys.stderr)
    return 0


def query_command(arguments: argparse.Namespace) -> int:
    from ..model.access import planning_model
    from ..solve.query import marginals, parse_formula, parse_step, posterior, probability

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


def policy_graph_command(arguments: argparse.Namespace) -> int:
    from ..solve.graph import policy_graph

    if arguments.depth < 0 or arguments.max_nodes < 1:
        raise UsageError("--depth must be at least 0 and --max-nodes at least 1")
    planning, policy = _policy_for(arguments)
    if not 0.0 <= arguments.min_probability <= 1.0:
        raise UsageError(f"--min-probability must lie in [0, 1], not {arguments.min_probability}")
    text = policy_graph(planning, policy, depth=arguments.depth, min_probability=arguments.min_probability,
                        max_nodes=arguments.max_nodes)
    write_file(text_writer(text), arguments.output, "utf-8")
    return 0
