"""What a solver run is told and what it reports: its options, its stop reasons, the
progress records and their JSON-lines log.

Kept apart from the search itself (:mod:`.search`) so that the command line, the policy
writer and the tests can name settings and read records without the solver's machinery.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import IO

from ..errors import UsageError

STOP_PRECISION = "precision reached"
STOP_TIMEOUT = "timeout"
STOP_MEMORY = "memory limit"
STOP_INTERRUPTED = "interrupted"
STOP_TRIALS = "trial limit"


@dataclass(frozen=True)
class SolverOptions:
    """Settings of a solver run (see :func:`pbcp_dd.solve.solve`)."""

    precision: float = 1e-3
    """Stop when the gap between the bounds at the start belief is at most this."""
    timeout: float | None = None
    """Wall-clock seconds for the whole run (initial bounds included); None: no limit."""
    seed: int = 0
    """Seed of the random generator (ties between equally good outcomes)."""
    improvement: float = 0.5
    """A trial aims to shrink the gap at the root to this fraction (SARSOP's κ)."""
    max_depth: int = 500
    max_trials: int | None = None
    memory_limit: int | None = None
    """Bytes of resident memory; None: the limit of :func:`pbcp_dd.memory.memory_limit`."""
    progress_interval: float = 1.0
    """Seconds between two progress records."""
    information: bool = True
    """Bound actions that change nothing by how much they can reveal (see
    :mod:`pbcp_dd.solve.information`)."""
    symmetries: bool = True
    """Compare beliefs in the canonical form of the model's symmetries (upper bound)."""
    observed_limit: int = 4096
    """Observed values the initial bounds cover at most (the nearest to the start)."""
    entries_limit: int = 1 << 26
    """Numbers the initial bounds may hold (observed values x actions x hidden states)."""
    fibers: bool | None = None
    """Use the bound along each belief block's fiber (see :mod:`pbcp_dd.solve.fibers`): True
    always (with two blocks or more), False never, None where the model has 2 to
    :data:`~pbcp_dd.solve.fibers.FIBER_BLOCKS` belief blocks (few blocks with much
    uncertainty each, as the dialog's; with many small blocks, RockSample's eight rocks, the
    faces cost more time than their bound saves)."""
    face_descent: bool = True
    """Trials may descend into a face of a belief's fibers when its weighted gap is the largest."""
    face_trials: bool = True
    """After each trial, one trial from the face whose gap weighs most on its beliefs."""
    distance: bool = True
    """Bound beliefs by their distance to the points too, beside the sawtooth (see
    :mod:`pbcp_dd.solve.bounds.upper`); dropped during the run where it rarely helps."""
    escapes: bool = True
    """When a trial leaves the gap at the start where it was: corner backups, the upper bound
    settled over the belief graph and a trial from its heaviest unexpanded belief (see
    :meth:`pbcp_dd.solve.search.SolverRun.run`)."""

    def check(self) -> None:
        import numbers

        if not isinstance(self.seed, numbers.Integral) or isinstance(self.seed, bool):
            raise UsageError(f"the seed must be a non-negative integer, not {self.seed!r}", notes=["for example seed=1"])
        for name in ("precision", "timeout", "improvement"):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, numbers.Real) or isinstance(value, bool)):
                raise UsageError(f"the {name} must be a number, not {value!r}")
        if self.seed < 0:
            raise UsageError(f"the seed must be a non-negative integer, not {self.seed}", notes=["for example --seed 1"])
        if not (self.precision > 0) or math.isinf(self.precision):
            raise UsageError(f"the precision must be a positive number, not {self.precision}",
                             notes=["for example --precision 0.01"])
        if (self.timeout is not None and not (self.timeout >= 0)) or self.timeout == math.inf:
            raise UsageError(f"the timeout must be a non-negative number of seconds, not {self.timeout}")
        if not 0.0 < self.improvement < 1.0:
            raise UsageError(f"the improvement factor must lie in (0, 1), not {self.improvement}")


@dataclass(frozen=True)
class Progress:
    """One line of the progress table (also a line of the JSON log)."""

    seconds: float
    cpu_seconds: float
    trials: int
    backups: int
    alpha_vectors: int
    points: int
    lower: float
    upper: float

    @property
    def gap(self) -> float:
        return self.upper - self.lower

    def as_dict(self) -> dict[str, float | int]:
        return {"seconds": round(self.seconds, 4), "cpu_seconds": round(self.cpu_seconds, 4), "trials": self.trials,
                "backups": self.backups, "alpha_vectors": self.alpha_vectors, "belief_points": self.points,
                "lower": self.lower, "upper": self.upper, "gap": self.gap}



@dataclass
class JsonLog:
    """Writes progress records as JSON lines, the last with the stop reason."""

    out: IO[str]
    extra: dict[str, object] = field(default_factory=dict)

    def record(self, progress: Progress) -> None:
        self.out.write(json.dumps(progress.as_dict()) + "\n")
        self.out.flush()

    def finish(self, progress: Progress, stop: str) -> None:
        line: dict[str, object] = dict(progress.as_dict())
        line["stop"] = stop
        line.update(self.extra)
        self.out.write(json.dumps(line) + "\n")
        self.out.flush()
