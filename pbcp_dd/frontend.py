"""Choose the front end by file extension and load an input into an :class:`LpmlnProgram`."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path

from .errors import UsageError
from .lang.lpmln import load_lpmln
from .lang.pbcp import PBCP_SUFFIXES, load_pbcp
from .lang.program import LpmlnProgram
from .memory import guarded

LPMLN_SUFFIXES = (".lpmln", ".lp", ".asp")

_SMALLER = ("to make it smaller: fewer objects in the sorts, fewer arguments for the pf constants (the "
            "translation checks each instance's distribution), fewer alternatives in the conditions")


@guarded("reading the input", advice=[_SMALLER])
def load_program(paths: Sequence[str | Path], constants: Mapping[str, str] | None = None, *,
                 init: Sequence[str | Path] = (), at_most_one_action: bool = False) -> LpmlnProgram:
    """Load the input files as one program: LPMLN (`.lpmln`, `.lp`) or pBC+ (`.pbcp`).

    The files of one program are in one language (a pBC+ elaboration is another `.pbcp`
    file read with the description it elaborates).  `init` names LPMLN files that hold
    D_init; `at_most_one_action` adds the paper's C(m) (pBC+ says `noconcurrency.`).
    """
    if not paths:
        raise UsageError("no input file given", notes=["name an .lpmln or .pbcp file"])
    kinds = {_kind(Path(path)) for path in paths}
    if len(kinds) > 1:
        raise UsageError("the input files mix pBC+ (.pbcp) and LPMLN files",
                         notes=["give the files of one language; `pbcp-dd translate F.pbcp` shows a "
                                "description's LPMLN program, which can be saved and extended"])
    if kinds == {"pbcp"}:
        if init:
            raise UsageError("--init names an LPMLN file with D_init; pBC+ writes D_init as laws",
                             notes=["write `initially F if G.` laws and initpf declarations in the .pbcp "
                                    "description, or give LPMLN files"])
        program = load_pbcp(paths, constants)
        return dataclasses.replace(program, at_most_one_action=True) if at_most_one_action else program
    for path in init:
        if _kind(Path(path)) != "lpmln":
            raise UsageError(f"the D_init file {path} is not an LPMLN file",
                             notes=["--init takes an .lpmln (or .lp) file of LPMLN rules"])
    return load_lpmln(paths, constants, init=init, at_most_one_action=at_most_one_action)


def declared_parameters(paths: Sequence[str | Path]) -> frozenset[str] | None:
    """The parameters that pBC+ files declare (`:- parameters`), None for LPMLN files
    (whose `-c` constants need no declaration)."""
    if not paths or {_kind(Path(path)) for path in paths} != {"pbcp"}:
        return None
    from .lang.pbcp.parser import load_pbcp_file
    from .lang.pbcp.syntax import Declaration, Parameter

    names: set[str] = set()
    for path in paths:
        for statement in load_pbcp_file(path).statements:
            if isinstance(statement, Declaration) and statement.kind == "parameters":
                names.update(group.name for group in statement.groups if isinstance(group, Parameter))
    return frozenset(names)


def _kind(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix in LPMLN_SUFFIXES:
        return "lpmln"
    if suffix in PBCP_SUFFIXES:
        return "pbcp"
    raise UsageError(
        f"cannot tell the input language of {str(path)!r} from its extension",
        notes=["use .pbcp for pBC+ action descriptions and .lpmln (or .lp) for LPMLN programs"],
    )
