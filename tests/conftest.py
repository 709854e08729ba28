"""Shared fixtures: paths of the bundled encodings and small helpers."""

from __future__ import annotations

from pathlib import Path

import pytest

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
