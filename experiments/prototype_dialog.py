"""The authors' dialog models beside the project's: names mapped, every difference listed.

    python experiments/prototype_dialog.py [--root $PBCPLUS2POMDP_DIR] [--limit N]

The prototype's dialog files (pbcplus2pomdp's ``examples/dialog``) name things their own
way: ``ItemRequested`` is ``ItemReq``, ``Ask2ConfirmItem`` is ``ConfirmItem``, ``YesOrNo``
is ``Confirmed``, ...  :func:`in_project_names` renames an authors' model into the names of
``encodings/dialog/dialog.pbcp``; each comparison then lists what differs, by
:func:`pbcp_dd.model.diff.diff_models` (by names, not by positions):

* the authors' model against ``dialog.pbcp`` at the authors' sizes and the paper's
  parameters (the differences of the text and the files);
* the authors' model against ``dialog.pbcp`` + ``authors.pbcp`` with the ``-c`` parameters
  of :data:`COMPARISONS` (the reproduction: no difference expected).

Writes ``experiments/results/prototype_dialog.md``.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from pbcp_dd.compile import compile_flat
from pbcp_dd.compile.groups import compile_action_groups
from pbcp_dd.frontend import load_program
from pbcp_dd.model.diff import ModelDiff, diff_models, format_diff
from pbcp_dd.model.flat import Assignment, FlatPomdp

ROOT = Path(__file__).resolve().parent.parent
DIALOG = ROOT / "encodings" / "dialog"
RESULTS = Path(__file__).resolve().parent / "results"

CONSTANTS = {
    "ItemRequested": "ItemReq", "PersonRequested": "PersonReq", "RoomRequested": "RoomReq",
    "Terminated": "Terminated",
    "Item": "ItemObs", "Person": "PersonObs", "Room": "RoomObs", "YesOrNo": "Confirmed",
}
"""The authors' fluents and observation constants -> the project's."""

ACTIONS = {
    "AskWhichItem": "WhichItem", "AskWhichPerson": "WhichPerson", "AskWhichRoom": "WhichRoom",
    "Ask2ConfirmItem": "ConfirmItem", "Ask2ConfirmPerson": "ConfirmPerson", "Ask2ConfirmRoom": "ConfirmRoom",
    "Deliver": "Deliver",
}
"""The authors' action names -> the project's (the arguments stay)."""


def in_project_names(model: FlatPomdp, values: Mapping[str, str] | None = None) -> FlatPomdp:
    """The authors' model with the project's names (`values` renames objects, e.g. pepsi)."""
    values = dict(values or {})

    def assignment(items: Assignment) -> Assignment:
        # the project lists constants in name order (its canonical order within a kind)
        return tuple(sorted((CONSTANTS.get(c, c), values.get(v, v)) for c, v in items))

    def action(name: str) -> str:
        match = re.fullmatch(r"(\w+)(?:\((.*)\))?", name)
        if match is None:
            return name
        head, arguments = match.group(1), match.group(2)
        head = ACTIONS.get(head, head)
        if arguments is None:
            return head
        return f"{head}({','.join(values.get(a, a) for a in arguments.split(','))})"

    return FlatPomdp(
        model.discount, tuple(assignment(s) for s in model.states), tuple(action(a) for a in model.actions),
        tuple(assignment(o) for o in model.observations), model.initial, model.trans_a_s_s2,
        model.obs_a_s2_o, model.reward_a_s_s2, model.filled_observation_rows,
        tuple(sorted(CONSTANTS.get(c, c) for c in model.state_constants)),
        tuple(sorted(CONSTANTS.get(c, c) for c in model.observation_constants)), model.notes,
    )


@dataclass(frozen=True)
class Comparison:
    """An authors' input (naive file or grouped folder, relative to examples/dialog) and the
    project's description that reproduces it."""

    authors: str
    sizes: Mapping[str, str]
    parameters: Mapping[str, str] = field(default_factory=dict)
    elaborations: tuple[str, ...] = ("authors.pbcp",)
    values: Mapping[str, str] = field(default_factory=dict)

    def project_files(self, reproduce: bool) -> list[Path]:
        return [DIALOG / "dialog.pbcp", *((DIALOG / e for e in self.elaborations) if reproduce else ())]

    def project_constants(self, reproduce: bool) -> dict[str, str]:
        return {**self.sizes, **(self.parameters if reproduce else {})}


def _sizes(items: int, persons: int, rooms: int) -> dict[str, str]:
    return {"n_items": str(items), "n_persons": str(persons), "n_rooms": str(rooms)}


_GROUPED = {"c1": "4", "c2": "2", "item_odds": "7", "person_odds": "8", "room_odds": "4"}
COMPARISONS: tuple[Comparison, ...] = (
    Comparison("dialog-2i2p2r.lpmln", _sizes(2, 2, 2)),
    Comparison("dialog-2i3p2r.lpmln", _sizes(2, 3, 2), {"person_odds": "8"}),
    Comparison("dialog-3i3p2r.lpmln", _sizes(3, 3, 2), {"person_odds": "8"}),
    Comparison("dialog-4i3p2r.lpmln", _sizes(4, 3, 2), {"item_odds": "7", "person_odds": "8"}),
    Comparison("dialog-comp", _sizes(4, 3, 2), _GROUPED),
    *(Comparison(f"eb1-unavailable-item/dialog-comp-{size}-{p}", _sizes(int(size[0]), 3, 2),
                 {**_GROUPED, "p1": str(p), **({"item_odds": "4"} if size[0] == "2" else {})})
      for size in ("2i3p2r", "4i3p2r") for p in (0, 20, 40, 60, 80)),
    *(Comparison(f"eb2-preference/{folder}", _sizes(4, 3, 2),
                 {**_GROUPED, "c1": "6", "c2": "4", "r": "5", "p1": "5", "preferences": preferences},
                 ("authors.pbcp", "interchangeable.pbcp"), {"pepsi": "cookies"})
      for folder, preferences in (("no-preference", "0"), ("with-preference", "2"))),
    *(Comparison(f"eb3-noise/{r}", _sizes(4, 3, 2), {**_GROUPED, "r": str(r)}) for r in (20, 40)),
    *(Comparison(f"eb3-noise/{r}-noise", _sizes(4, 3, 2),
                 {**_GROUPED, "r": str(r), "item_odds": "50/9", "person_odds": "14/3", "room_odds": "7/3",
                  "confirm_acc": "7/10"}) for r in (20, 40)),
)
"""The authors' dialog inputs with the parameters that reproduce them (on top of
``authors.pbcp``, which sets what all of them share)."""


def authors_model(root: Path, authors: str, discount: float = 0.95) -> FlatPomdp:
    """Compile an authors' input as the prototype read it (naive files with C(m))."""
    path = Path(root) / "examples" / "dialog" / authors
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if path.is_dir():
            init = path / "dialog_init.lpmln"
            return compile_action_groups(path / "dialog_noaction.lpmln", path / "actions", discount,
                                         init=init if init.is_file() else None)
        return compile_flat(load_program([path], at_most_one_action=True), discount)


def project_model(files: Sequence[Path], constants: Mapping[str, str], discount: float = 0.95) -> FlatPomdp:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return compile_flat(load_program(files, constants), discount)


def compare(root: Path, comparison: Comparison, *, reproduce: bool) -> ModelDiff:
    """The differences between an authors' model and the project's description."""
    authors = in_project_names(authors_model(root, comparison.authors), comparison.values)
    project = project_model(comparison.project_files(reproduce), comparison.project_constants(reproduce))
    return diff_models(authors, project)


def summary(diff: ModelDiff) -> str:
    """Differing rows counted by function and action name (the arguments dropped)."""
    counts: dict[tuple[str, str], int] = {}
    for change in diff.changes:
        action = change.key.split(",")[0].removeprefix("a=").split("(")[0] if change.key.startswith("a=") else "-"
        counts[change.function, action] = counts.get((change.function, action), 0) + 1
    return "; ".join(f"{f} {a}: {n}" for (f, a), n in sorted(counts.items())) or "none"


def command(comparison: Comparison, reproduce: bool) -> str:
    files = " ".join(str(p.relative_to(ROOT)) for p in comparison.project_files(reproduce))
    constants = " ".join(f"-c {k}={v}" for k, v in comparison.project_constants(reproduce).items())
    return f"pbcp-dd compile {files} {constants}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default=os.environ.get("PBCPLUS2POMDP_DIR"),
                        help="a pbcplus2pomdp checkout (default: $PBCPLUS2POMDP_DIR)")
    parser.add_argument("--limit", type=int, default=4, help="rows listed per kind of difference (default 4)")
    parser.add_argument("-o", "--output", default=str(RESULTS / "prototype_dialog.md"))
    arguments = parser.parse_args(argv)
    if not arguments.root:
        parser.error("give --root or set PBCPLUS2POMDP_DIR")
    root = Path(arguments.root)
    lines = ["# The authors' dialog models beside encodings/dialog", "",
             "`python experiments/prototype_dialog.py`: A is the authors' model (names mapped to the "
             "project's), B the project's description.  Naive files are read with "
             "`--at-most-one-action`, grouped folders with `--action-dir` and `--init`.", ""]
    for comparison in COMPARISONS:
        for reproduce in (False, True):
            diff = compare(root, comparison, reproduce=reproduce)
            title = "reproduced by" if reproduce else "against the paper's text,"
            lines += [f"## {comparison.authors} {title} `{command(comparison, reproduce)}`", "",
                      f"Differing rows by function and action: {summary(diff)}.", "", "```",
                      format_diff(diff, comparison.authors, "project", limit=arguments.limit), "```", ""]
            print(f"{comparison.authors} {'reproduced' if reproduce else 'text'}: "
                  f"{'identical' if diff.identical else 'differs'}", file=sys.stderr)
    Path(arguments.output).write_text("\n".join(lines), encoding="utf-8")
    print(f"wrote {arguments.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
