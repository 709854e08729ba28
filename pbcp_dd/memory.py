"""The memory guard shared by every stage: one setting, $PBCP_DD_GROUNDING_MEMORY_GIB.

Every stage that can grow without bound -- the pBC+ translation, clingo's grounding, the
answer-set BDDs (CUDD), the ADDs and the flat model -- runs inside :func:`guard`.  A
watchdog thread reads the resident memory ten times a second; past the limit it lowers the
address-space limit of the process (`RLIMIT_AS`) to what is mapped already, so that the
next allocation fails wherever it comes from (clingo's C++ reports `bad_alloc`, CUDD a NULL
node, Python a MemoryError), and the guard turns the failure into a
:class:`~pbcp_dd.errors.MemoryLimitError` that names the stage and, where the stage knows
it, what grew and how to make it smaller.  The address-space limit is restored at once.
Such failures are also recognized without the watchdog (`ulimit -v`, CUDD's own limit).

A stage may also give a `precheck`: an estimate, run by the watchdog while the stage works
(clingo releases the GIL while it grounds), that refuses a stage whose size is certainly
far beyond the limit without waiting for the memory to fill.

The solver (:mod:`pbcp_dd.solve`) keeps its own bookkeeping with the same limit: at 70% it
drops its belief graph, at 100% it stops with its policy.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import gc
import os
import resource
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import TypeVar

from .errors import MemoryLimitError, PbcpError, SourceLocation, UsageError

MEMORY_LIMIT_VARIABLE = "PBCP_DD_GROUNDING_MEMORY_GIB"

POLL_SECONDS = 0.1
"""How often the watchdog reads the resident memory."""

PRECHECK_AFTER = 0.3
"""Seconds a stage runs before its precheck (an estimate) runs: quick stages never pay for it."""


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
    ram = physical_memory() or 16 * 2**30
    return int(min(8 * 2**30, 0.7 * ram))


def resident_bytes() -> int:
    """The process's current resident memory (Linux), else its peak so far."""
    sizes = _statm()
    if sizes is not None:
        return sizes[1]
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def _statm() -> tuple[int, int] | None:
    """(mapped, resident) bytes; read with os.read, which allocates next to nothing (the
    watchdog reads it while allocations may fail)."""
    try:
        descriptor = os.open("/proc/self/statm", os.O_RDONLY)
        try:
            fields = os.read(descriptor, 128).split()
        finally:
            os.close(descriptor)
        page = os.sysconf("SC_PAGE_SIZE")
        return int(fields[0]) * page, int(fields[1]) * page
    except (OSError, ValueError, IndexError):
        return None


def gib(size: float) -> str:
    """`512 MiB`, `2.0 GiB`, `1.5 TiB`, `2.4e+04 TiB`."""
    if size >= 10_000 * 2**40:
        return f"{size / 2**40:.1e} TiB"
    if size >= 2**40:
        return f"{size / 2**40:.1f} TiB"
    if size >= 2**30:
        return f"{size / 2**30:.1f} GiB"
    return f"{size / 2**20:.0f} MiB"


def physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        return None


def limit_note(limit: int | None = None, need: float | None = None) -> str:
    """How to give the process more memory, for the notes of an error (`need`: what the stage
    would take, when known)."""
    limit = memory_limit() if limit is None else limit
    ram = physical_memory()
    if need is not None and ram is not None and need > ram:
        return (f"this machine has {gib(ram)} of memory: raising the limit ({MEMORY_LIMIT_VARIABLE}, now "
                f"{gib(limit)}) would not help")
    return (f"the limit is {MEMORY_LIMIT_VARIABLE} (now {gib(limit)}); if the machine has the memory, "
            f"raise it, e.g. {MEMORY_LIMIT_VARIABLE}={max(2, 2 * round(limit / 2**30))}")


@dataclass(frozen=True)
class Growth:
    """What grew in a stage, for the error: `what` ends the message, at `location`."""

    what: str
    location: SourceLocation | None = None
    notes: Sequence[str] = ()


@dataclass
class Guard:
    """One guarded stage (see :func:`guard`)."""

    stage: str
    limit: int
    growth: Callable[[], Growth | None] | None = None
    advice: Sequence[str] = ()
    precheck: Callable[[int], MemoryLimitError | None] | None = None
    started: float = field(default_factory=time.monotonic)
    resident_at_start: int = field(default_factory=resident_bytes)
    tripped: MemoryLimitError | tuple[int, float] | None = None
    """The error a precheck found, or (resident bytes, seconds) when the limit was crossed."""
    prechecked: bool = False

    @property
    def allowance(self) -> int:
        """The bytes this stage may still add."""
        return max(0, self.limit - self.resident_at_start)

    def check(self) -> None:
        """Stop the stage if it tripped, or if the process is past the limit now (for Python
        loops and clingo callbacks that can stop themselves): raises MemoryError, which the
        guard turns into its error (clingo rebuilds a callback's exception from its text,
        so the error itself is not raised here)."""
        if self.tripped is None:
            used = resident_bytes()
            if used > self.limit:
                self.tripped = (used, time.monotonic() - self.started)
        if self.tripped is not None:
            raise MemoryError(f"{self.stage}: memory limit")

    def error(self, failure: BaseException | None = None) -> MemoryLimitError:
        """The error for this stage: the precheck's, or the limit's (with what grew)."""
        if isinstance(self.tripped, MemoryLimitError):
            return self.tripped
        used = self.tripped[0] if isinstance(self.tripped, tuple) else resident_bytes()
        growth = None
        if self.growth is not None:
            with contextlib.suppress(Exception):
                growth = self.growth()
        if isinstance(self.tripped, tuple):
            message = f"{self.stage} stopped at the memory limit ({gib(used)} resident, limit {gib(self.limit)})"
        elif failure is not None and _cudd_failure(failure):
            message = (f"{self.stage} stopped at the memory limit (the decision diagrams filled the memory the "
                       f"limit left them; {gib(used)} resident, limit {gib(self.limit)})")
        else:  # an allocation failed below the limit: the address space is bounded (`ulimit -v`)
            message = (f"{self.stage} ran out of memory at {gib(used)} resident, below the limit of "
                       f"{gib(self.limit)} (an allocation failed: {_failure_text(failure)}; the address space is "
                       "bounded, `ulimit -v`, or the machine is out of memory)")
        notes: list[str] = []
        location = None
        if growth is not None:
            message += f": {growth.what}"
            location = growth.location
            notes.extend(growth.notes)
        notes.extend(self.advice)
        notes.append(limit_note(self.limit))
        return MemoryLimitError(message, location, notes)


_lock = threading.Lock()
_active: list[Guard] = []
_watchdog: threading.Thread | None = None
_cut: tuple[int, int] | None = None
"""The address-space limit before the watchdog lowered it."""


@contextlib.contextmanager
def guard(stage: str, *, growth: Callable[[], Growth | None] | None = None, advice: Sequence[str] = (),
          precheck: Callable[[int], MemoryLimitError | None] | None = None,
          limit: int | None = None) -> Iterator[Guard]:
    """Run a stage that may grow without bound under the memory limit.

    `stage` names it in the error ("grounding D1 (m = 1)"); `growth` says lazily what grew
    (a rule and its number of instances); `advice` how to make it smaller; `precheck(allowance)`
    may refuse the stage early (see the module docstring); `limit` lowers the limit.
    Guards nest: the innermost one names the error."""
    if limit is None:
        limit = memory_limit()
    for outer in _active:
        limit = min(limit, outer.limit)
    current = Guard(stage, limit, growth, tuple(advice), precheck)
    with _lock:
        _active.append(current)
        _start_watchdog()
    error: MemoryLimitError | None = None
    try:
        yield current
    except (MemoryLimitError, KeyboardInterrupt):
        raise
    except BaseException as failure:
        # past the limit, whatever fails fails for want of memory (a GroundingError from a
        # clingo callback that could not allocate, too)
        if current.tripped is None and (isinstance(failure, PbcpError) or not _allocation_failure(failure)):
            raise
        _restore()
        error = current.error(failure)
        failure.__traceback__ = None  # the frames of the failed stage hold what it built
    finally:
        with _lock:
            _active.remove(current)
        if not _active:
            _restore()
    if error is None and current.tripped is not None:
        _restore()
        error = current.error()
    if error is not None:
        with _lock:
            for outer in _active:  # the memory this stage held is given back below
                if isinstance(outer.tripped, tuple):
                    outer.tripped = None
        gc.collect()
        release_memory()
        raise error


F = TypeVar("F", bound=Callable[..., object])


def guarded(stage: str, advice: Sequence[str] = ()) -> Callable[[F], F]:
    """The decorator form of :func:`guard`."""
    def decorate(function: F) -> F:
        @functools.wraps(function)
        def run(*args: object, **kwargs: object) -> object:
            with guard(stage, advice=advice):
                return function(*args, **kwargs)
        return run  # type: ignore[return-value]
    return decorate


def innermost() -> Guard | None:
    """The guard of the stage running now (None outside every guard)."""
    with _lock:
        return _active[-1] if _active else None


def room(size: float, stage: str, what: str, *, location: SourceLocation | None = None,
         notes: Sequence[str] = ()) -> None:
    """Refuse a stage that would need `size` bytes, more than the limit leaves: an error
    before anything is built, for a size known in advance (a lower bound)."""
    limit = min([memory_limit(), *(g.limit for g in list(_active))])
    allowance = max(0, limit - resident_bytes())
    if size <= allowance:
        return
    raise MemoryLimitError(f"{stage} would need at least {gib(size)} of memory, more than the limit leaves "
                           f"({gib(allowance)} of {gib(limit)}): {what}", location, [*notes, limit_note(limit, size)])


# ---------------------------------------------------------------------------------------
# The watchdog
# ---------------------------------------------------------------------------------------


def _start_watchdog() -> None:
    global _watchdog
    if _watchdog is None or not _watchdog.is_alive():
        _watchdog = threading.Thread(target=_watch, name="pbcp-dd memory guard", daemon=True)
        _watchdog.start()


def _watch() -> None:
    while True:
        time.sleep(POLL_SECONDS)
        try:
            _look()
        except BaseException:  # allocations may fail here too: never die
            continue


def _look() -> None:
    with _lock:
        guards = list(_active)
    if not guards:
        return
    sizes = _statm()
    if sizes is None:
        return
    mapped, used = sizes
    now = time.monotonic()
    for current in guards:
        if current.tripped is not None:
            continue
        if used > current.limit:
            current.tripped = (used, now - current.started)
            _lower(mapped)
        elif current.precheck is not None and not current.prechecked and now - current.started >= PRECHECK_AFTER:
            current.prechecked = True  # in a thread of its own: the watchdog keeps watching
            threading.Thread(target=_precheck, args=(current,), name="pbcp-dd memory estimate", daemon=True).start()


def _precheck(current: Guard) -> None:
    try:
        assert current.precheck is not None
        refusal = current.precheck(current.allowance)
    except Exception:  # an estimate that fails refuses nothing
        return
    with _lock:
        if refusal is None or current not in _active or current.tripped is not None:
            return
        current.tripped = refusal
    sizes = _statm()
    if sizes is not None:
        _lower(sizes[0])


def _lower(mapped: int) -> None:
    """Make every further allocation fail: the address-space limit becomes what is mapped."""
    global _cut
    with _lock:
        if _cut is not None:
            return
        try:
            soft, hard = resource.getrlimit(resource.RLIMIT_AS)
            target = mapped if hard == resource.RLIM_INFINITY else min(mapped, hard)
            resource.setrlimit(resource.RLIMIT_AS, (target, hard))
            _cut = (soft, hard)
        except (ValueError, OSError):
            pass


def _restore() -> None:
    global _cut
    with _lock:
        if _cut is None:
            return
        with contextlib.suppress(ValueError, OSError):
            resource.setrlimit(resource.RLIMIT_AS, _cut)
        _cut = None


_ALLOCATION_MESSAGES = ("bad_alloc", "out of memory", "`DdNode *node` is `NULL` pointer", "CUDD appears to have run out",
                        "std::bad_alloc", "cannot allocate memory")


def _allocation_failure(failure: BaseException) -> bool:
    """An exception that a failed allocation raises: Python's MemoryError, clingo's
    `bad_alloc`, CUDD's NULL result (dd raises RuntimeError or ValueError)."""
    if isinstance(failure, MemoryError):
        return True
    if isinstance(failure, (RuntimeError, ValueError)):
        text = str(failure)
        return any(message in text for message in _ALLOCATION_MESSAGES)
    return False


def _cudd_failure(failure: BaseException) -> bool:
    text = str(failure)
    return isinstance(failure, (RuntimeError, ValueError)) and ("NULL" in text or "CUDD" in text)


def _failure_text(failure: BaseException | None) -> str:
    if failure is None:
        return "no detail"
    text = " ".join(str(failure).split())
    if isinstance(failure, MemoryError):
        return f"MemoryError {text}".strip()
    return text[:80]


def release_memory() -> None:
    """Return freed heap memory to the system (glibc keeps it otherwise)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6").malloc_trim(0)


def bdd_memory_cap() -> int:
    """Bytes a new CUDD manager may use (its hard limit, `max_memory`): what the limit
    leaves.  CUDD runs with the GIL held, so the watchdog cannot see inside one long
    operation; CUDD stops itself at this bound and returns no node."""
    limit = min([memory_limit(), *(g.limit for g in list(_active))])
    return max(64 * 2**20, limit - resident_bytes())


STACK_BYTES = 100 * 2**20
"""The main thread's stack, raised to this at the first BDD: CUDD recurses once per level
(the 55,802 variables of `Pos(cell, cell) :: inertialFluent(cell)` over 30 cells overflow
the usual 8 MiB: a segmentation fault).  Linux leaves at least 128 MiB below the main
stack free, so the soft limit can grow that far while the process runs."""

CUDD_FRAME_BYTES = 200
"""Stack per level of CUDD's recursion, at most (8 MiB held 27,900 levels, not 55,802)."""


@functools.cache
def deepen_stack() -> int:
    """Raise the soft stack limit to :data:`STACK_BYTES` (never above the hard limit); returns
    the stack the main thread may use (0: unlimited)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_STACK)
    if soft == resource.RLIM_INFINITY:
        return 0
    target = STACK_BYTES if hard == resource.RLIM_INFINITY else min(STACK_BYTES, hard)
    if target > soft:
        with contextlib.suppress(ValueError, OSError):
            resource.setrlimit(resource.RLIMIT_STACK, (target, hard))
            soft = target
    return soft


def stack_room(levels: int, stage: str, what: str) -> None:
    """Refuse a BDD of `levels` variables that CUDD's recursion could not hold (a crash otherwise)."""
    stack = deepen_stack() if threading.current_thread() is threading.main_thread() else threading.stack_size()
    if not stack or levels * CUDD_FRAME_BYTES <= stack:
        return
    raise MemoryLimitError(
        f"{stage} would have {levels:,} variables, more than the stack of the process lets CUDD recurse "
        f"through ({gib(stack)} for about {stack // CUDD_FRAME_BYTES:,} levels): {what}",
        notes=["raise the stack limit (`ulimit -s unlimited`) or make the program smaller: fewer constants "
               "or fewer values (each value of each instance of a constant at each step is a variable)"])


@functools.cache
def quiet_cudd() -> None:
    """CUDD's default out-of-memory handler exits the process: install its silent one, so
    that an allocation that fails returns NULL (and dd raises)."""
    with contextlib.suppress(OSError, AttributeError, ImportError):
        from dd import cudd

        library = ctypes.CDLL(cudd.__file__)
        library.Cudd_InstallOutOfMemoryHandler.restype = ctypes.c_void_p
        library.Cudd_InstallOutOfMemoryHandler.argtypes = [ctypes.c_void_p]
        library.Cudd_InstallOutOfMemoryHandler(ctypes.cast(library.Cudd_OutOfMemSilent, ctypes.c_void_p))


__all__ = ["MEMORY_LIMIT_VARIABLE", "Growth", "Guard", "bdd_memory_cap", "deepen_stack", "gib", "guard", "guarded",
           "innermost", "memory_limit", "quiet_cudd", "release_memory", "resident_bytes", "room", "stack_room"]
