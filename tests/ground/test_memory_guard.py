"""The memory guard holds in every stage that can grow without bound (issue 10, item 2).

The pBC+ description of the issue, `Pos(cell, cell) :: inertialFluent(cell)`, grew to 10 GB
in 139 s over 1..1000 cells (its uniqueness constraint has cells^4 ground instances) and
ended in clingo's `MemoryError: bad_alloc` under `ulimit -v`.  Each test bounds the memory
by a small limit, 0.5 GiB above what the test process holds.
"""

from __future__ import annotations

import gc
import resource
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from pbcp_dd import memory
from pbcp_dd.errors import MemoryLimitError
from pbcp_dd.frontend import load_program
from pbcp_dd.ground.grounder import Grounding
from pbcp_dd.ground.size import estimate
from pbcp_dd.lang.lpmln import parse_lpmln
from pbcp_dd.memory import MEMORY_LIMIT_VARIABLE, guard, resident_bytes


def positions(path: Path, cells: int) -> Path:
    """The issue's description over 1..cells."""
    path.write_text(
        ":- sorts cell.\n"
        f":- objects 1..{cells} :: cell.\n"
        ":- constants\n"
        "    Pos(cell, cell) :: inertialFluent(cell);\n"
        "    Move :: exogenousAction.\n"
        ":- variables c, d :: cell.\n"
        "caused Pos(c, d) = c after Move.\n")
    return path


@pytest.fixture
def small_limit(monkeypatch: pytest.MonkeyPatch) -> Iterator[int]:
    """The limit, 0.5 GiB above the resident memory now."""
    gc.collect()
    memory.release_memory()
    limit = resident_bytes() + 2**29
    monkeypatch.setenv(MEMORY_LIMIT_VARIABLE, str(limit / 2**30))
    yield limit
    gc.collect()
    memory.release_memory()


class Crossing:
    """When the resident memory first exceeded a limit (sampled every 20 ms)."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.at: float | None = None
        self.peak = 0
        self._stop = False
        self._thread = threading.Thread(target=self._watch, daemon=True)

    def _watch(self) -> None:
        while not self._stop:
            used = resident_bytes()
            self.peak = max(self.peak, used)
            if self.at is None and used > self.limit:
                self.at = time.monotonic()
            time.sleep(0.02)

    def __enter__(self) -> Crossing:
        self._thread.start()
        return self

    def __exit__(self, *_: object) -> None:
        self._stop = True
        self._thread.join()


def test_the_issue_description_is_refused_before_it_grows(tmp_path: Path, small_limit: int) -> None:
    path = positions(tmp_path / "pos.pbcp", 1000)
    program = load_program([path])
    started = time.monotonic()
    with Crossing(small_limit) as crossing, pytest.raises(MemoryLimitError) as error:
        Grounding(program, 0)
    assert time.monotonic() - started < 10
    assert crossing.at is None  # refused by the estimate, long before the limit
    message = error.value.render()
    # the uniqueness of Pos's value is one count per instance (linear in the values), so the
    # largest rule is the choice of the initial value: 1,000 x 1,000 instances x 1,000 values
    assert message.startswith(f"{path}:4:5: error: grounding D0 (m = 0) would need about 456.7 GiB of memory, "
                              "far more than the limit leaves (")
    assert message.splitlines()[0].endswith("): an LPMLN rule generated here has about 1,000,000,000 ground instances")
    notes = message.splitlines()[1:]
    assert notes[0] == "  note: the rule: `{ fl_Pos(A0,A1,V,0) } :- pbcp_sort_cell(A0); pbcp_sort_cell(A1); pbcp_sort_cell(V).`"
    assert f"  note: also large: {path}:4:5: about 1,000,000 instances of `#false :- pbcp_sort_cell(A0); " in notes[1]
    assert notes[3] == "  note: it ranges over the sort cell (1,000 objects)"
    assert notes[4].startswith("  note: to make it smaller: fewer objects in the sorts it ranges over")
    assert notes[5] == "  note: the estimate: about 1,002,001,004 ground rules and 1,000,001,003 atoms, at about 250 bytes a rule"
    assert notes[6].endswith(f"raising the limit ({MEMORY_LIMIT_VARIABLE}, now "
                             f"{memory.gib(small_limit)}) would not help")


def test_a_grounding_past_the_limit_stops_within_seconds(tmp_path: Path, small_limit: int) -> None:
    # 120 cells: 1.7 million choices of the initial value (the uniqueness of the value is one
    # count per instance), about 0.6 GiB -- not certainly too large for the estimate, so the
    # limit itself stops it
    path = positions(tmp_path / "pos.pbcp", 120)
    program = load_program([path])
    with Crossing(small_limit) as crossing, pytest.raises(MemoryLimitError) as error:
        Grounding(program, 0)
    stopped = time.monotonic()
    assert crossing.at is not None
    assert stopped - crossing.at < 5
    assert crossing.peak < small_limit + 2**28
    message = error.value.render()
    assert message.startswith(f"{path}:4:5: error: grounding D0 (m = 0) stopped at the memory limit (")
    assert message.splitlines()[0].endswith(f", limit {memory.gib(small_limit)}): an LPMLN rule generated here "
                                            "has about 1,728,000 ground instances")
    assert "  note: the rule: `{ fl_Pos(A0,A1,V,0) } :- pbcp_sort_cell(A0); pbcp_sort_cell(A1); pbcp_sort_cell(V).`" in message
    assert "  note: it ranges over the sort cell (120 objects)" in message
    assert f"  note: the limit is {MEMORY_LIMIT_VARIABLE} (now {memory.gib(small_limit)}); if the machine" in message
    del error
    gc.collect()
    memory.release_memory()
    assert resident_bytes() < small_limit  # clingo's memory is given back


def test_the_command_line_says_it_without_a_traceback(tmp_path: Path, small_limit: int,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    from pbcp_dd.cli import main

    path = positions(tmp_path / "pos.pbcp", 3000)
    started = time.monotonic()
    assert main(["compile", str(path), "-o", str(tmp_path / "pos.pomdp")]) == 1
    assert time.monotonic() - started < 20
    err = capsys.readouterr().err
    assert err.startswith(f"{path}:4:5: error: grounding D0 (m = 0) would need about 12.0 TiB of memory")
    assert "an LPMLN rule generated here has about 27,000,000,000 ground instances" in err
    assert "Traceback" not in err
    assert not (tmp_path / "pos.pomdp").exists()


def test_clingo_bad_alloc_under_an_address_space_limit_is_the_same_error(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    # `ulimit -v`: clingo's allocation fails below the memory limit (which is left high)
    monkeypatch.setenv(MEMORY_LIMIT_VARIABLE, "64")
    program = load_program([positions(tmp_path / "pos.pbcp", 120)])
    statm = Path("/proc/self/statm").read_text().split()
    mapped = int(statm[0]) * resource.getpagesize()
    before = resource.getrlimit(resource.RLIMIT_AS)
    resource.setrlimit(resource.RLIMIT_AS, (mapped + 2**27, before[1]))
    try:
        with pytest.raises(MemoryLimitError) as error:
            Grounding(program, 0)
    finally:
        resource.setrlimit(resource.RLIMIT_AS, before)
    message = error.value.render()
    assert "error: grounding D0 (m = 0) ran out of memory at " in message
    assert ", below the limit of 64.0 GiB (an allocation failed: MemoryError" in message
    assert "; the address space is bounded, `ulimit -v`, or the machine is out of memory)" in message
    assert "an LPMLN rule generated here has about 1,728,000 ground instances" in message


def test_python_growth_stops_at_the_limit_and_the_address_space_comes_back(small_limit: int) -> None:
    before = resource.getrlimit(resource.RLIMIT_AS)
    kept: list[list[int]] = []
    with Crossing(small_limit) as crossing, pytest.raises(MemoryLimitError) as error, \
            guard("a test stage", advice=["grow less"]):
        while True:
            kept.append(list(range(1000)))
    stopped = time.monotonic()
    kept.clear()
    # the watchdog reacts within a second or two; the bound only catches a guard that never
    # fires (a loaded machine stretches wall time)
    assert crossing.at is not None and stopped - crossing.at < 30
    assert resource.getrlimit(resource.RLIMIT_AS) == before
    message = error.value.render()
    assert message.startswith("error: a test stage stopped at the memory limit (")
    assert "  note: grow less" in message


@pytest.mark.parametrize(("failure", "says"), [
    (MemoryError("bad_alloc"), "(an allocation failed: MemoryError bad_alloc; the address space is bounded"),
    (RuntimeError("CUDD appears to have run out of memory."), "the decision diagrams filled the memory"),
    (ValueError("`DdNode *node` is `NULL` pointer."), "the decision diagrams filled the memory"),
])
def test_allocation_failures_become_the_memory_error(failure: BaseException, says: str) -> None:
    with pytest.raises(MemoryLimitError, match="a stage") as error, guard("a stage"):
        raise failure
    assert says in error.value.render()
    assert error.value.__cause__ is None


def test_other_failures_pass_through_the_guard() -> None:
    with pytest.raises(RuntimeError, match="unrelated"), guard("a stage"):
        raise RuntimeError("unrelated")


def test_cudd_stops_at_what_the_limit_leaves() -> None:
    from dd import cudd

    memory.quiet_cudd()
    with pytest.raises(MemoryLimitError) as error, guard("a BDD"):
        bdd = cudd.BDD()
        bdd.configure(reordering=False, max_memory=64 * 2**20)
        n = 80
        bdd.declare(*(f"x{i}" for i in range(n)))
        f = bdd.false
        for i in range(n // 2):  # x_i = x_{i+n/2} for some i, in the worst order: exponential
            f |= bdd.var(f"x{i}") & bdd.var(f"x{i + n // 2}") & ~bdd.var(f"x{(i * 7 + 3) % n}")
            g = bdd.true
            for j in range(i):
                g &= bdd.var(f"x{j}").equiv(bdd.var(f"x{j + n // 2}"))
            f |= g
    del f, g, bdd  # before the manager goes
    assert "a BDD stopped at the memory limit (the decision diagrams filled the memory the limit left them" \
        in error.value.render()


def test_a_flat_model_with_too_many_states_is_refused(tmp_path: Path) -> None:
    from pbcp_dd.compile import compile_flat

    path = positions(tmp_path / "pos.pbcp", 5)  # 25 fluents of 5 values
    started = time.monotonic()
    with pytest.raises(MemoryLimitError) as error:
        compile_flat(load_program([path]), 0.95)
    assert time.monotonic() - started < 30
    message = error.value.render()
    assert message.startswith("error: the flat POMDP would need at least ")
    assert ": it has about 2.980e+17 states, the combinations of 25 fluents (Pos(1,1), Pos(1,2), " \
        "Pos(1,3), Pos(1,4), ...)" in message
    assert "`pbcp-dd compile FILE --factored -o MODEL.pomdpx`" in message


def test_a_bdd_deeper_than_the_stack_is_refused() -> None:
    with pytest.raises(MemoryLimitError, match="more than the stack of the process lets CUDD recurse through"):
        memory.stack_room(10**9, "the BDD", "a test")
    memory.stack_room(10_000, "the BDD", "a test")


@pytest.mark.parametrize(("text", "rules", "atoms"), [
    ("s(1..30). p(X, Y) :- s(X), s(Y).", 30 + 900, 930),
    ("s(1..30). p(X, Y) :- s(X), s(Y), X = Y.", 30 + 30, 60),
    ("s(1..30). p(X) :- s(X), X < 11.", 30 + 10, 40),
    ("s(1..30). q(f(X, X)) :- s(X). r(X) :- q(f(X, Y)).", 30 + 30 + 30, 90),
    ("p(0). p(X+1) :- p(X), X < 10.", 1 + 10, 11),
])
def test_the_estimate(text: str, rules: float, atoms: float) -> None:
    program = parse_lpmln(text, "t.lpmln")
    found = estimate(program.statements, {}, 0)
    assert (found.ground_rules, found.ground_atoms) == (rules, atoms)


def test_the_estimate_of_the_issue_description_and_of_the_dialog_domain(tmp_path: Path) -> None:
    # within 10% of the real grounding where the variables are independent; an upper bound
    # (at most 3.5 times) where comparisons filter instances out
    program = load_program([positions(tmp_path / "pos.pbcp", 20)])
    grounding = Grounding(program, 1)
    real = len(grounding.program.rules) + len(grounding.program.weight_rules)
    assert real <= estimate(program.statements, {}, 1).ground_rules <= 1.1 * real
    dialog = load_program(["encodings/dialog/dialog.lpmln"], {"n_items": "4", "n_persons": "3", "n_rooms": "2"})
    grounding = Grounding(dialog, 1)
    real = len(grounding.program.rules) + len(grounding.program.weight_rules)
    assert real <= estimate(dialog.statements, dialog.constants, 1).ground_rules <= 3.5 * real
