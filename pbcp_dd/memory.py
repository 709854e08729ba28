"""The memory guard shared by every stage: one setting, $PBCP_DD_GROUNDING_MEMORY_GIB.

Grounding a program without a finite grounding, and a solver run that keeps adding belief
points, both stop with an error when the process outgrows the limit, instead of a hang or
the OOM killer.
"""

from __future__ import annotations

import os
import resource

from .errors import UsageError

MEMORY_LIMIT_VARIABLE = "PBCP_DD_GROUNDING_MEMORY_GIB"


def memory_limit() -> int:
    """Bytes the process may reach while grounding or solving: $PBCP_DD_GROUNDING_MEMORY_GIB, else 8 GiB
    or 70% of the RAM if that is less (the dialog domain 10i10p10r peaks at 0.7 GiB).

    A program without a finite grounding (a step argument no rule bounds by m) makes clingo
    ground forever; the limit turns that into an error instead of a hang or the OOM killer."""
    setting = os.environ.get(MEMORY_LIMIT_VARIABLE)
    if setting:
        try:
            gib = float(setting)
        except ValueError:
            gib = float("nan")
        if not gib > 0 or gib == float("inf"):
            raise UsageError(f"{MEMORY_LIMIT_VARIABLE} must be a positive number of GiB, not {setting!r}",
                             notes=[f"for example {MEMORY_LIMIT_VARIABLE}=12, or unset it for the default"])
        return int(gib * 2**30)
    try:
        ram = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        ram = 16 * 2**30
    return int(min(8 * 2**30, 0.7 * ram))


def resident_bytes() -> int:
    """The process's current resident memory (Linux), else its peak so far."""
    try:
        with open("/proc/self/statm", "rb") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
