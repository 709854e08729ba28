"""The command line's grammar: one argparse subcommand per command, with its options.

A wrong command line is a :class:`~pbcp_dd.errors.UsageError` (status 1, one paragraph),
like every other user error.
"""

from __future__ import annotations

import argparse
from typing import NoReturn

from .. import __version__
from ..errors import UsageError
from .compiling import OUTPUT_FORMATS


class _ArgumentParser(argparse.ArgumentParser):
    """argparse that reports a wrong command line as a UsageError (status 1, one paragraph)."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message, notes=[f"run `{self.prog} --help` for the options"])


def build_parser() -> argparse.ArgumentParser:
    """The parser of `pbcp-dd` and its subcommands."""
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
                             help="output file; the format follows the extension (.pomdpx, .pomdp, .json, .rddl), "
                             "or - for stdout; with --format rddl a directory that gets domain.rddl and instance.rddl "
                             "(pyRDDLGym's layout)")
    compile_cmd.add_argument("--format", choices=sorted(set(OUTPUT_FORMATS.values())),
                             help="output format (default: from the extension of OUT)")
    compile_cmd.add_argument("--factored", action="store_true",
                             help="write the factored model (state and observation variables, CPTs) as POMDPX "
                             "(or RDDL, with .rddl)")
    compile_cmd.add_argument("--horizon", type=int, default=100, metavar="H",
                             help="the horizon written into an RDDL instance (default 100)")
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
    diff_cmd.add_argument("--exit-code", action="store_true",
                          help="exit with 1 when the models differ (as git diff --exit-code), 0 when identical")

    def model_inputs(sub: argparse.ArgumentParser) -> None:
        sub.add_argument("inputs", nargs="+", metavar="INPUT",
                         help=".pbcp or .lpmln files (compiled first, factored), or one .pomdpx or .pomdp model file")
        sub.add_argument("-c", "--const", action="append", default=[], metavar="NAME=VALUE",
                         help="define a constant of the description")
        sub.add_argument("--discount", type=float, default=None, metavar="G",
                         help="discount factor (descriptions: default 0.95; model files: replaces the file's own)")
        sub.add_argument("-q", "--quiet", action="store_true", help="no progress output, no warnings")
        sub.add_argument("--init", default=None, metavar="INIT.lpmln", help="an LPMLN file holding D_init")
        sub.add_argument("--at-most-one-action", action="store_true",
                         help="add the paper's C(m) to LPMLN input: at most one action is true at a time")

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
                           help="write the policy as a SARSOP .policy file (or, named *.alpha, as pomdp-solve's "
                           "alpha vectors, for flat models)")
    solve_cmd.add_argument("--log", default=None, metavar="FILE.jsonl",
                           help="write the progress as JSON lines (the last one with the stop reason)")

    def policy_command(name: str, help: str, description: str) -> argparse.ArgumentParser:
        """A command on a model and a policy for it."""
        sub = commands.add_parser(name, help=help, description=description)
        model_inputs(sub)
        sub.add_argument("--policy", required=True, metavar="POLICY", help="a policy for this model: SARSOP's .policy (pbcp-dd writes it too) or "
                         "pomdp-solve's .alpha")
        return sub

    simulate_cmd = policy_command(
        "simulate", help="run a policy in simulation with exact belief tracking",
        description="Simulate POLICY (pbcp-dd's or SARSOP's .policy, or pomdp-solve's .alpha) from the initial belief: mean discounted "
        "and undiscounted reward with 95% confidence intervals, actions taken and the reward per action.")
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

    graph_cmd = policy_command(
        "policy-graph", help="draw the policy as a graph of beliefs (Graphviz DOT)",
        description="The beliefs the policy reaches from b0, as a DOT graph: nodes are beliefs with their action, "
        "edges the observations with their probabilities (like SARSOP's polgraph).")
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
