"""Reading model and policy files: one place that turns an unreadable file into a
FormatError naming it (no traceback for a missing file, a directory, a bad encoding)."""

from __future__ import annotations

from pathlib import Path

from ..errors import FormatError


def read_text(path: str | Path, encoding: str = "utf-8") -> str:
    """The text of `path` (POMDPX and SARSOP policies are read as ISO-8859-1, which
    accepts every byte; the parsers then say what is wrong with the content)."""
    try:
        return Path(path).read_text(encoding=encoding)
    except IsADirectoryError:
        raise FormatError(f"cannot read {str(path)!r}: it is a directory") from None
    except UnicodeDecodeError as error:
        raise FormatError(f"cannot read {str(path)!r}: byte 0x{error.object[error.start]:02x} at offset "
                          f"{error.start} is not {encoding}") from None
    except OSError as error:
        raise FormatError(f"cannot read {str(path)!r}: {error.strerror or error}") from None
