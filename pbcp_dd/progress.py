"""Progress reporting for long runs: counters for enumerations, the stage a compile is in
(tqdm on stderr when it is a terminal; silent by default in library use)."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass


@dataclass(frozen=True)
class Progress:
    """Where progress goes: `enabled` shows tqdm counters on stderr when it is a terminal."""

    enabled: bool = False

    @contextmanager
    def counter(self, description: str, unit: str = "models") -> Iterator[Callable[[int], None]]:
        """Yield a function that advances a counter by n."""
        if not self.enabled or not sys.stderr.isatty():
            yield _ignore
            return
        from tqdm import tqdm  # imported lazily: most runs never show a bar

        with tqdm(desc=description, unit=unit, unit_scale=True, mininterval=0.5, leave=False, file=sys.stderr) as bar:
            yield bar.update


    @contextmanager
    def stage(self, description: str) -> Iterator[None]:
        """Show `description` while the block runs (cleared after it): the symbolic compile
        of a large domain spends a minute in a few long stages."""
        if not self.enabled or not sys.stderr.isatty():
            yield
            return
        from tqdm import tqdm

        with tqdm(desc=description, bar_format="{desc} ...", leave=False, file=sys.stderr):
            yield


def _ignore(_n: int) -> None:
    return None


QUIET = Progress(False)
