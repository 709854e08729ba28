"""Running SARSOP's pomdpsol from the tests (a helper, not a test module): its final bounds
as printed, and its policy file.  Tests that use it skip without `pomdpsol` on PATH."""

from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

POMDPSOL = shutil.which("pomdpsol")


@dataclass(frozen=True)
class Printed:
    """A number as SARSOP printed it, with half a unit of its last digit."""

    value: float
    rounding: float

    @staticmethod
    def of(text: str) -> Printed:
        decimals = len(text.split(".")[1]) if "." in text else 0
        return Printed(float(text), 0.5 * 10.0 ** -decimals)


def sarsop(model: Path, tmp_path: Path, *, precision: float, timeout: float) -> tuple[Printed, Printed, Path]:
    """pomdpsol's final lower and upper bound and its policy file."""
    assert POMDPSOL is not None
    policy = tmp_path / f"{model.stem}-sarsop.policy"
    result = subprocess.run([POMDPSOL, str(model), "--precision", str(precision), "--timeout", str(timeout),
                             "-o", str(policy)], capture_output=True, text=True, cwd=tmp_path, timeout=timeout + 120)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    rows = re.findall(r"^\s*[\d.]+\s+\d+\s+\d+\s+(-?[\d.]+)\s+(-?[\d.]+)\s", result.stdout, re.M)
    assert rows, result.stdout[-2000:]
    low, high = rows[-1]
    return Printed.of(low), Printed.of(high), policy
