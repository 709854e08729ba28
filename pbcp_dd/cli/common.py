"""What several commands share: the -c constants, atomic writing of output files, and the
check that an output path can be written before a long computation starts."""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TextIO

from ..errors import UsageError


def constants_of(arguments: argparse.Namespace) -> dict[str, str]:
    """The constants given with -c NAME=VALUE, by name (a later one wins)."""
    from ..lang.constants import parse_constant_assignment

    constants: dict[str, str] = {}
    for text in arguments.const:
        name, value = parse_constant_assignment(text)
        constants[name] = value
    return constants


def text_writer(text: str) -> Callable[[TextIO], None]:
    """A writer for :func:`write_file` that writes `text`."""
    def write(out: TextIO) -> None:
        out.write(text)

    return write


def write_file(writer: Callable[[TextIO], None], output: str, encoding: str) -> None:
    """Write through a temporary file renamed at the end: no partial output on errors."""
    if output == "-":
        writer(sys.stdout)
        return
    target = Path(output)
    if target.is_symlink() and target.exists():
        target = target.resolve()  # write what the link points to, and keep the link
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise UsageError(f"cannot write {output!r}: the directory {str(directory)!r} does not exist")
    if target.is_dir():
        raise UsageError(f"cannot write {output!r}: it is a directory", notes=["give a file name, e.g. -o model.pomdpx"])
    if target.exists() and not target.is_file():
        # a device or a named pipe (/dev/stdout, a FIFO): written in place, never replaced
        try:
            with open(target, "w", encoding=encoding, errors="xmlcharrefreplace") as out:
                writer(out)
        except OSError as error:
            raise UsageError(f"cannot write {output!r}: {error.strerror or error}") from None
        return
    try:
        handle, temporary = tempfile.mkstemp(prefix=f".{target.name}.", dir=directory)
    except OSError as error:
        raise UsageError(f"cannot write {output!r}: {error.strerror or error}",
                         notes=[f"pbcp-dd writes a temporary file in {str(directory)!r} first; choose a writable directory"]) from None
    try:
        with os.fdopen(handle, "w", encoding=encoding, errors="xmlcharrefreplace") as out:
            writer(out)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)
        os.replace(temporary, target)
    except OSError as error:
        Path(temporary).unlink(missing_ok=True)
        raise UsageError(f"cannot write {output!r}: {error.strerror or error}") from None
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def check_writable(path: str) -> None:
    """Refuse, before the work starts, an output path in a missing directory or naming one."""
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise UsageError(f"cannot write {path!r}: the directory {str(directory)!r} does not exist")
    if target.is_dir():
        raise UsageError(f"cannot write {path!r}: it is a directory")
