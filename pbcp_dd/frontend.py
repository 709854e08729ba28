"""Choose the front end by file extension and load an input into an :class:`LpmlnProgram`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from .errors import UsageError
from .lang.lpmln import load_lpmln
from .lang.program import LpmlnProgram

LPMLN_SUFFIXES = (".lpmln", ".lp", ".asp")


def load_program(paths: Sequence[str | Path], constants: Mapping[str, str] | None = None) -> LpmlnProgram:
    """Load LPMLN files (`.lpmln`, `.lp`) as one program."""
    if not paths:
        raise UsageError("no input file given", notes=["name an .lpmln or .pbcp file"])
    for path in paths:
        _kind(Path(path))
    return load_lpmln(paths, constants)


def _kind(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix in LPMLN_SUFFIXES:
        return "lpmln"
    raise UsageError(
        f"cannot tell the input language of {str(path)!r} from its extension",
        notes=["use .lpmln (or .lp) for LPMLN programs"],
    )
