"""Where `-o` writes: a regular file is replaced whole (no partial output on errors), but a
symbolic link, a named pipe or a device is written through, never replaced by a file; a
write that fails (a full device) is an error, exit 1."""

from __future__ import annotations

import os
import stat
import threading
from pathlib import Path

import pytest

from pbcp_dd.cli import main
from tests.solve.models import TIGER_PBCP

TIGER = str(TIGER_PBCP)


def test_a_symbolic_link_is_kept_and_its_target_written(tmp_path: Path) -> None:
    real = tmp_path / "real.pomdp"
    real.write_text("old\n")
    link = tmp_path / "link.pomdp"
    link.symlink_to(real)
    assert main(["compile", TIGER, "-o", str(link), "-q"]) == 0
    assert link.is_symlink() and real.read_text().startswith("# ")


def test_a_named_pipe_is_written_into(tmp_path: Path) -> None:
    fifo = tmp_path / "model.pomdp"
    os.mkfifo(fifo)
    received: list[str] = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_text()))
    reader.start()
    assert main(["compile", TIGER, "-o", str(fifo), "-q"]) == 0
    reader.join(timeout=30)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert received and "states:" in received[0]


@pytest.mark.skipif(not (Path("/dev/full").exists() and stat.S_ISCHR(os.stat("/dev/full").st_mode)),
                    reason="no /dev/full device")
def test_a_full_device_is_an_error_and_stays_a_device(capsys) -> None:
    assert main(["compile", TIGER, "-o", "/dev/full", "--format", "pomdp", "-q"]) == 1
    assert "cannot write '/dev/full'" in capsys.readouterr().err
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)
