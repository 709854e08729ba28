"""The entry point: parse the command line, run the command, turn user errors into status 1.

User errors (:class:`pbcp_dd.errors.PbcpError`) print one paragraph and exit with status 1;
nothing else turns errors into exit codes.  Warnings (:class:`~pbcp_dd.errors.PbcpWarning`)
are printed once each, as they arise.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import io
import os
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from ..errors import PbcpError, PbcpWarning, UsageError
from ..memory import limit_note, release_memory
from .compiling import compile_command
from .descriptions import bench_command, diff_command, info_command, translate_command
from .parser import build_parser
from .planning import policy_graph_command, query_command, simulate_command, solve_command

COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "compile": compile_command,
    "info": info_command,
    "bench": bench_command,
    "translate": translate_command,
    "diff": diff_command,
    "solve": solve_command,
    "simulate": simulate_command,
    "query": query_command,
    "policy-graph": policy_graph_command,
}
"""The function of each command."""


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
    parser = build_parser()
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
    except BrokenPipeError:
        # the reader of the output went away (`pbcp-dd simulate ... | head`): stop quietly,
        # with the status of a process ended by SIGPIPE, and keep Python from complaining
        # again when it flushes stdout at exit
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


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
    command = COMMANDS.get(arguments.command)
    if command is None:
        raise UsageError(f"unknown command {arguments.command}")
    return command(arguments)
