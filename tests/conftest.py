"""Shared fixtures: paths of the bundled encodings, Hypothesis profiles and small helpers.

Hypothesis profiles (choose with ``HYPOTHESIS_PROFILE``): ``ci`` (the default, what CI and
the README's test command run: every property test with the number of examples written in
it), ``dev`` (a fifth of them, for a quick loop; with ``-m "not slow"`` the suite takes a
fraction of its time) and ``thorough`` (five times as many, before a release).
"""

from __future__ import annotations

import os
from pathlib import Path

# the workers share the cores (pytest-xdist): BLAS threads would only compete (set before
# numpy is imported, as the CLI does; an explicit setting wins)
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

settings.register_profile("ci", deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None, max_examples=20)
settings.register_profile("thorough", deadline=None, max_examples=500, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def examples(count: int) -> int:
    """``count`` examples under the ``ci`` profile, scaled for the others."""
    return max(1, round(count * settings.default.max_examples / 100))


ROOT = Path(__file__).resolve().parent.parent
ENCODINGS = ROOT / "encodings"

TIGER = ENCODINGS / "tiger" / "tiger.lpmln"
TWO_TIGERS = ENCODINGS / "two_tigers" / "two_tigers.lpmln"
DIALOG = ENCODINGS / "dialog" / "dialog.lpmln"

TIGER_PBCP = ENCODINGS / "tiger" / "tiger.pbcp"
TWO_TIGERS_PBCP = ENCODINGS / "two_tigers" / "two_tigers.pbcp"
DIALOG_PBCP = ENCODINGS / "dialog" / "dialog.pbcp"
ELABORATIONS = {name: ENCODINGS / "dialog" / f"{name}.pbcp" for name in ("unavailable", "interchangeable", "noise", "busy")}
BUSY_LPMLN = ENCODINGS / "dialog" / "busy.lpmln"
ROCKSAMPLE_FILES = sorted((ENCODINGS / "rocksample").glob("*.pbcp"))
PBCP_FILES = [TIGER_PBCP, TWO_TIGERS_PBCP, DIALOG_PBCP, *ELABORATIONS.values(), *ROCKSAMPLE_FILES]


@pytest.fixture
def tmp_file(tmp_path: Path):
    """Write text to a file in a temporary directory and return its path."""

    def make(text: str, name: str = "program.lpmln") -> Path:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path

    return make
