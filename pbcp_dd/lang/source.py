"""Input files: reading them as UTF-8 (a located error for bytes that are not), and the
span of the text a node of either front end was read from."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError, SourceLocation


def read_source(path: Path, including: SourceLocation | None = None) -> str:
    """The text of an input file; a missing, unreadable or non-UTF-8 file is an InputError."""
    try:
        return path.read_text(encoding="utf-8-sig")  # a byte-order mark is not part of the text
    except FileNotFoundError:
        raise InputError(
            f"cannot open {str(path)!r}: no such file", including,
            notes=["check the path; #include paths are relative to the including file" if including
                   else "check the path (relative paths start in the current directory)"],
        ) from None
    except IsADirectoryError:
        raise InputError(f"cannot read {str(path)!r}: it is a directory", including,
                         notes=["give the action description's file"]) from None
    except UnicodeDecodeError as error:
        raw = path.read_bytes()
        line = raw.count(b"\n", 0, error.start) + 1
        column = error.start - (raw.rfind(b"\n", 0, error.start) + 1) + 1
        raise InputError(
            f"cannot read {str(path)!r}: byte 0x{raw[error.start]:02x} is not UTF-8",
            SourceLocation(str(path), line, column),
            notes=["save the file as UTF-8"]) from None
    except OSError as error:
        raise InputError(f"cannot read {str(path)!r}: {error.strerror or error}", including) from None


@dataclass(frozen=True)
class Span:
    """Where a node was written (1-based lines and columns)."""

    path: str
    line: int
    column: int
    end_line: int
    end_column: int

    def location(self) -> SourceLocation:
        return SourceLocation(self.path, self.line, self.column, self.end_line, self.end_column)


NO_SPAN = Span("<generated>", 0, 0, 0, 0)


def located_error(message: str, span: Span | None, *notes: str) -> InputError:
    """An InputError at `span` (none for a span without a line, such as NO_SPAN)."""
    location = span.location() if span is not None and span.line else None
    return InputError(message, location, notes)
