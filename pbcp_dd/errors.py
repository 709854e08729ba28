"""User-facing errors: one root class, a source location where there is one, and notes.

Every error a user can cause derives from :class:`PbcpError`.  Its :meth:`~PbcpError.render`
gives the text the command line prints::

    tiger.lpmln:4:1: error: a weight must be followed by a rule
      note: write `@log(0.85) head :- body.` or `2.5 head :- body.`

Only the command line turns these into exit codes; library code raises them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True, order=True)
class SourceLocation:
    """A position in an input file (lines and columns count from 1)."""

    path: str
    line: int
    column: int
    end_line: int | None = None
    end_column: int | None = None

    def __str__(self) -> str:
        return f"{self.path}:{self.line}:{self.column}"


class PbcpError(Exception):
    """An error caused by the input or the invocation, never by a bug in pbcp-dd."""

    kind = "error"

    def __init__(
        self,
        message: str,
        location: SourceLocation | None = None,
        notes: Sequence[str] = (),
    ) -> None:
        super().__init__(message)
        self.message = message
        self.location = location
        self.notes = tuple(notes)

    def render(self) -> str:
        """Return the complete message: `file:line:col: error: text` and indented notes."""
        prefix = f"{self.location}: " if self.location is not None else ""
        lines = [f"{prefix}{self.kind}: {self.message}"]
        lines.extend(f"  note: {note}" for note in self.notes)
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.render()


class PbcpWarning(UserWarning):
    """Something in the input that is probably a mistake but leaves the model defined, such as
    an atom that occurs in no rule head (clingo's message, with its location)."""


class InputError(PbcpError):
    """The input program is malformed: syntax, an ill-formed weight or atom, a bad declaration."""


class GroundingError(PbcpError):
    """clingo could not ground the program (unsafe variables, undefined operations, ...)."""


class AssumptionViolation(PbcpError):
    """The action description violates one of the paper's Assumptions 1-4."""

    def __init__(
        self,
        assumption: int,
        message: str,
        notes: Sequence[str] = (),
        location: SourceLocation | None = None,
    ) -> None:
        super().__init__(f"Assumption {assumption} violated: {message}", location, notes)
        self.assumption = assumption


class UnsupportedError(PbcpError):
    """The input uses a construct pbcp-dd does not support (said with what to do instead)."""


class ModelError(PbcpError):
    """A POMDP model is not well formed (a row does not sum to one, an index is out of range)."""


class FormatError(PbcpError):
    """A model file (.pomdp, .pomdpx, .json) cannot be read."""


class UsageError(PbcpError):
    """The command line was used wrongly (unknown format, conflicting options)."""


class MemoryLimitError(PbcpError):
    """A stage (translation, grounding, diagrams, the flat model) outgrew the memory limit,
    $PBCP_DD_GROUNDING_MEMORY_GIB, or would: the message names what grew, the notes how to
    make it smaller (see :mod:`pbcp_dd.memory`)."""


def location_note(location: SourceLocation | None) -> list[str]:
    """Return a note naming `location`, or nothing if it is unknown."""
    return [f"defined at {location}"] if location is not None else []
