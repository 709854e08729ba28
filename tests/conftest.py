"""Shared fixtures: paths of the bundled encodings and small helpers."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ENCODINGS = ROOT / "encodings"

TIGER = ENCODINGS / "tiger" / "tiger.lpmln"
TWO_TIGERS = ENCODINGS / "two_tigers" / "two_tigers.lpmln"
DIALOG = ENCODINGS / "dialog" / "dialog.lpmln"


@pytest.fixture
def tmp_file(tmp_path: Path):
    """Write text to a file in a temporary directory and return its path."""

    def make(text: str, name: str = "program.lpmln") -> Path:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path

    return make
