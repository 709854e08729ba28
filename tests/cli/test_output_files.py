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


def test_a_reader_that_goes_away_ends_the_command_quietly(tmp_path: Path) -> None:
    """`pbcp-dd ... | head`: the pipe closed before the output is written; no traceback."""
    import subprocess
    import sys

    process = subprocess.Popen([sys.executable, "-m", "pbcp_dd", "compile", TIGER, "--format", "pomdp", "-o", "-", "-q"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert process.stdout is not None and process.stderr is not None
    process.stdout.close()  # long before the compiled model is printed
    error = process.stderr.read().decode()
    assert process.wait(timeout=120) == 141
    assert "Traceback" not in error and "BrokenPipe" not in error, error


def test_simulate_says_when_the_step_limit_cuts_the_discounted_reward(tmp_path: Path, capsys) -> None:
    model = tmp_path / "stay.pomdp"
    model.write_text("discount: 0.999\nvalues: reward\nstates: 1\nactions: stay\nobservations: 1\nstart: 1.0\n"
                     "T: * identity\nO: * uniform\nR: stay : * : * : * 1\n")
    policy = tmp_path / "stay.policy"
    assert main(["solve", str(model), "-o", str(policy), "-q"]) == 0
    capsys.readouterr()
    assert main(["simulate", str(model), "--policy", str(policy), "--trials", "3"]) == 0
    err = capsys.readouterr().err
    assert "note: trials stop after 100 steps, where the discount still weighs 0.905: the discounted reward " \
           "leaves out up to 904.8 per trial; --steps 4603 weighs the rest below 1%" in err
    assert main(["simulate", str(model), "--policy", str(policy), "--trials", "3", "--steps", "5000"]) == 0
    assert "note: trials stop" not in capsys.readouterr().err
