"""The prototype's own inputs: every input set of a pbcplus2pomdp checkout, in every method.

    python experiments/prototype.py [--root $PBCPLUS2POMDP_DIR] [--cap SECONDS]

lists each naive file (``pbcplus2pomdp.py FILES``: read as one program, without and with
``--at-most-one-action``) and each grouped folder (``pbcplus2pomdp_compositional.py
NOACTION ACTION_DIR [INIT]``: ``pbcp-dd compile NOACTION --action-dir DIR --init INIT``),
compiles it by the three methods, and writes the sizes, the outcome (or the first line of
the error) and the CPU seconds of each to ``experiments/results/prototype.md``; models of
one input set must be identical in every method that finishes.  The prototype's repository
has no licence: it is read where it lies and nothing of it is copied here.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pbcp_dd.compile import METHODS, compile_flat
from pbcp_dd.compile.groups import compile_action_groups
from pbcp_dd.errors import PbcpError
from pbcp_dd.frontend import load_program
from pbcp_dd.model.flat import FlatPomdp

RESULTS = Path(__file__).resolve().parent / "results"


@dataclass(frozen=True)
class InputSet:
    """One input of the prototype: a naive file, or a grouped folder (NOACTION, actions/, INIT)."""

    name: str
    layout: str  # "naive" or "grouped"
    files: tuple[Path, ...] = ()
    noaction: Path | None = None
    action_dir: Path | None = None
    init: Path | None = None


def input_sets(root: str | Path) -> list[InputSet]:
    """Every input set of a pbcplus2pomdp checkout, in a fixed order (naive files, then folders)."""
    examples = Path(root) / "examples"
    naive = [examples / "tiger.lpmln", examples / "two_tiger.lpmln",
             *sorted((examples / "dialog").glob("dialog-*.lpmln"))]
    sets = [InputSet(str(p.relative_to(examples)), "naive", files=(p,)) for p in naive if p.is_file()]
    for noaction in sorted(examples.rglob("dialog_noaction.lpmln")):
        folder = noaction.parent
        if folder.name == "actions" or not (folder / "actions").is_dir():
            continue
        init = folder / "dialog_init.lpmln"
        sets.append(InputSet(str(folder.relative_to(examples)), "grouped", noaction=noaction,
                             action_dir=folder / "actions", init=init if init.is_file() else None))
    return sets


def compile_input(entry: InputSet, method: str, *, at_most_one_action: bool = False,
                  discount: float = 0.95, deadline: float | None = None) -> FlatPomdp:
    """The flat model of an input set by one method (the grouped layout implies C(m))."""
    if entry.layout == "grouped":
        assert entry.noaction is not None and entry.action_dir is not None
        return compile_action_groups(entry.noaction, entry.action_dir, discount, init=entry.init, method=method)
    program = load_program(entry.files, at_most_one_action=at_most_one_action)
    return compile_flat(program, discount, method, deadline=deadline)


def same_model(a: FlatPomdp, b: FlatPomdp, tolerance: float = 1e-9) -> bool:
    """Entry by entry: the same names in the same order and the same numbers."""
    if (a.states, a.actions, a.observations) != (b.states, b.actions, b.observations):
        return False
    for x, y in ((a.trans_a_s_s2, b.trans_a_s_s2), (a.obs_a_s2_o, b.obs_a_s2_o), (a.reward_a_s_s2, b.reward_a_s_s2)):
        if x.index.shape != y.index.shape or not np.array_equal(x.index, y.index):
            return False
        if not np.allclose(x.values, y.values, rtol=0, atol=tolerance):
            return False
    return bool(np.allclose(a.initial, b.initial, rtol=0, atol=tolerance))


@dataclass(frozen=True)
class Outcome:
    method: str
    seconds: float
    model: FlatPomdp | None
    error: str | None

    def cell(self) -> str:
        if self.model is not None:
            n_s, n_a, n_o = self.model.sizes
            return f"{n_s}/{n_a}/{n_o} ({self.seconds:.1f} s)"
        return f"{self.error} ({self.seconds:.1f} s)"


def run(entry: InputSet, method: str, *, at_most_one_action: bool, cap: float) -> Outcome:
    """Compile and time one input set (CPU seconds); errors become their first line."""
    started = time.process_time()
    deadline = time.monotonic() + cap if method != "symbolic" else None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = compile_input(entry, method, at_most_one_action=at_most_one_action, deadline=deadline)
    except PbcpError as error:
        first = str(error.render()).splitlines()[0].removeprefix("error: ")
        return Outcome(method, time.process_time() - started, None, _short(first))
    return Outcome(method, time.process_time() - started, model, None)


def _short(text: str, width: int = 110) -> str:
    return text if len(text) <= width else text[: width - 1] + "…"


def survey(root: Path, cap: float, say: Callable[[str], None]) -> Iterator[str]:
    """Markdown rows: input set, layout, C(m), one cell per method, whether the models agree."""
    for entry in input_sets(root):
        variants = [False, True] if entry.layout == "naive" else [True]
        for at_most_one in variants:
            outcomes = [run(entry, m, at_most_one_action=at_most_one, cap=cap) for m in METHODS]
            models = [o.model for o in outcomes if o.model is not None]
            errors = {o.error for o in outcomes if o.error is not None and "deadline" not in o.error}
            if models:
                agree = "yes" if all(same_model(models[0], m) for m in models[1:]) else "**no**"
            else:
                agree = "same error" if len(errors) == 1 else ("**no**" if errors else "-")
            if models and errors:
                agree = "**no**"
            row = (f"| {entry.name} | {entry.layout} | {'yes' if at_most_one else 'no'} | "
                   + " | ".join(o.cell() for o in outcomes) + f" | {agree} |")
            say(row)
            yield row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default=os.environ.get("PBCPLUS2POMDP_DIR"),
                        help="a pbcplus2pomdp checkout (default: $PBCPLUS2POMDP_DIR)")
    parser.add_argument("--cap", type=float, default=120.0, help="wall seconds per enumeration run (default 120)")
    parser.add_argument("-o", "--output", default=str(RESULTS / "prototype.md"))
    arguments = parser.parse_args(argv)
    if not arguments.root:
        parser.error("give --root or set PBCPLUS2POMDP_DIR")
    header = ["| input set | layout | C(m) | " + " | ".join(METHODS) + " | models agree |",
              "| --- | --- | --- | " + " | ".join("---" for _ in METHODS) + " | --- |"]
    rows = list(survey(Path(arguments.root), arguments.cap, lambda row: print(row, file=sys.stderr)))
    text = "\n".join([
        "# The prototype's input sets in pbcp-dd",
        "",
        f"`python experiments/prototype.py --cap {arguments.cap:g}` on a pbcplus2pomdp checkout (commit of "
        "github:ywang485/pbcplus2pomdp as fetched beside the project).  Cells: |S|/|A|/|Ω| and CPU "
        "seconds, or the first line of the error.  C(m): `--at-most-one-action` (implied by the "
        "grouped layout).  \"models agree\": every method that finished gave the same model, entry by "
        "entry (1e-9).",
        "",
        *header, *rows, ""])
    Path(arguments.output).write_text(text, encoding="utf-8")
    print(f"wrote {arguments.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
