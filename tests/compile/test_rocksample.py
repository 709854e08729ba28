"""RockSample in pBC+ (encodings/rocksample) against SARSOP's file and the definition.

The compiled factored model is compared entry by entry, over the variable combinations of
the other model, with names mapped (`robot` is `Pos`, `s23` is `c(2,3)`, `st` is `exit`,
`rock3` is `Rock(3)`, `amn` is `Move(north)`, `ac3` is `Check(3)`, `as` is `Sample`,
`ogood` is `Sensor = good`); the observation value `na` of the pBC+ model must have no mass.
"""

from __future__ import annotations

import os
import re
import shutil
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

from pbcp_dd.compile import compile_factored, compile_flat
from pbcp_dd.errors import PbcpError
from pbcp_dd.frontend import load_program
from pbcp_dd.io.pomdpx import load_pomdpx, save_pomdpx
from pbcp_dd.model.factored import FactoredPomdp, Parent, Slice, Table
from pbcp_dd.solve import solve
from tests.compile.rocksample_reference import MAP_3_2, MAP_7_8, accuracy, rocksample
from tests.compile.same_models import assert_same_flat_models
from tests.conftest import ENCODINGS

ROCKSAMPLE = ENCODINGS / "rocksample" / "rocksample.pbcp"
MAP_3_2_FILE = ENCODINGS / "rocksample" / "map_3_2.pbcp"
SARSOP_DIR = os.environ.get("SARSOP_DIR")
SARSOP_7_8 = Path(SARSOP_DIR) / "examples" / "POMDPX" / "RockSample_7_8.pomdpx" if SARSOP_DIR else None

_ACTIONS = {"amn": "Move(north)", "ame": "Move(east)", "ams": "Move(south)", "amw": "Move(west)", "as": "Sample"}


def _action(name: str) -> str:
    return _ACTIONS.get(name) or f"Check({name[2:]})"


def _variable(name: str) -> str:
    return "Pos" if name == "robot" else "Sensor" if name == "obs_sensor" else f"Rock({name[4:]})"


def _value(variable: str, value: str) -> str:
    if variable == "robot":
        match = re.fullmatch(r"s(\d)(\d)", value)
        return "exit" if value == "st" else f"c({match[1]},{match[2]})" if match else value
    return {"ogood": "good", "obad": "bad"}.get(value, value)


def _key(parent: Parent) -> tuple[Slice, str]:
    return parent.slice, parent.variable


def _aligned(ours: FactoredPomdp, table: Table, reference: FactoredPomdp, axes: Sequence[Parent],
             child: str | None) -> npt.NDArray[np.float64]:
    """`table` of `ours` on the axes of the reference (parents `axes`, then the child's values)."""
    mapped = {_key(Parent(p.slice, _variable(p.variable)) if p.slice is not Slice.ACTION else p): i
              for i, p in enumerate(axes)}
    missing = [str(p) for p in table.parents if _key(p) not in mapped]
    assert not missing, f"our table for {table.child} has parents {missing} that the reference's has not"
    values = table.values
    positions = []
    for axis, parent in enumerate(table.parents):
        position = mapped[_key(parent)]
        if parent.slice is Slice.ACTION:
            names, wanted = ours.actions, [_action(a) for a in reference.actions]
        else:
            theirs = axes[position].variable
            names = ours.state_variable(parent.variable).values
            wanted = [_value(theirs, v) for v in reference.state_variable(theirs).values]
        values = np.take(values, [names.index(w) for w in wanted], axis=axis)
        positions.append(position)
    full = [len(reference.actions) if p.slice is Slice.ACTION else reference.state_variable(p.variable).size for p in axes]
    if child is not None:
        variable = next(v for v in (*reference.state_variables, *reference.observation_variables) if v.name == child)
        own = next(v for v in (*ours.state_variables, *ours.observation_variables) if v.name == _variable(child))
        values = np.take(values, [own.values.index(_value(child, v)) for v in variable.values], axis=-1)
        positions.append(len(axes))
        full.append(variable.size)
    # our axes in the reference's order; the reference's parents that we do not have broadcast
    values = np.transpose(values, np.argsort(positions))
    shape = [1] * len(full)
    for position, size in zip(sorted(positions), values.shape, strict=True):
        shape[position] = size
    return np.broadcast_to(values.reshape(shape), full)


def _reachable(reference: FactoredPomdp) -> npt.NDArray[np.bool_]:
    """reachable[a, robot', rock0', ...]: some state leads there by a (the rocks start free).

    Each rock's CPT has the parents (action, robot, the rock), as in SARSOP's file, so the
    rocks are independent given the action and the robot's cell."""
    robot, *rocks = reference.transitions
    result = robot.values > 0  # [a, r, r']
    shape = result.shape
    joint = result.reshape(*shape, *(1,) * len(rocks)).astype(np.float64)
    for i, rock in enumerate(rocks):
        can = (rock.values > 0).any(axis=2)  # [a, r, v']
        index = [slice(None), slice(None), np.newaxis, *(np.newaxis,) * len(rocks)]
        index[3 + i] = slice(None)
        joint = joint * can[tuple(index)]
    assert joint.shape[:3] == shape
    return joint.any(axis=1)


def _compare(ours: FactoredPomdp, reference: FactoredPomdp, tolerance: float) -> dict[str, float]:
    """The largest difference per table; asserts the shape of item 5 on the way."""
    assert sorted(ours.actions) == sorted(_action(a) for a in reference.actions)
    differences: dict[str, float] = {}
    for kind in ("initial", "transitions", "observations"):
        ours_by_child = {t.child: t for t in getattr(ours, kind)}
        for table in getattr(reference, kind):
            assert table.child is not None
            own = ours_by_child[_variable(table.child)]
            if kind != "initial":  # a CPT with only the parents it needs, as in SARSOP's file
                assert {_key(p) for p in own.parents} == {
                    _key(Parent(p.slice, _variable(p.variable)) if p.slice is not Slice.ACTION else p) for p in table.parents
                }, f"{own.child}: parents {[str(p) for p in own.parents]}"
            values = _aligned(ours, own, reference, table.parents, table.child)
            expected = table.values
            if kind == "observations":
                # Definition 1 leaves O(s', a, .) undefined where a never leads to s'; pbcp-dd gives
                # those rows NA, SARSOP's file ogood: they must be exactly the unreachable rows
                mass = values.sum(axis=-1)
                reachable = _reachable(reference)
                np.testing.assert_allclose(mass[reachable], 1.0, rtol=0, atol=1e-12)
                assert not mass[~reachable].any()
                values, expected = values[reachable], expected[reachable]
                differences["unreachable observation rows"] = float((~reachable).sum())
            differences[f"{kind} {table.child}"] = float(np.max(np.abs(values - expected)))
    (reward,) = reference.rewards
    total = np.zeros(reward.values.shape)
    for term in ours.rewards:
        assert all(p.slice is not Slice.NEXT for p in term.parents), "a reward that depends on the next state"
        total = total + _aligned(ours, term, reference, reward.parents, None)
    differences["rewards"] = float(np.max(np.abs(total - reward.values)))
    bad = {name: d for name, d in differences.items() if d > tolerance and name != "unreachable observation rows"}
    assert not bad, f"entries differ by more than {tolerance}: {bad}"
    return differences


def _compiled(*paths: Path) -> FactoredPomdp:
    return compile_factored(load_program(list(paths)), 0.95)


def test_shape_is_the_one_a_person_would_write() -> None:
    model = _compiled(ROCKSAMPLE, MAP_3_2_FILE)
    pos, *rocks = model.state_variables
    assert (pos.name, pos.fully_observable, pos.size) == ("Pos", True, 10)
    assert [(r.name, r.values, r.fully_observable) for r in rocks] == [
        ("Rock(0)", ("bad", "good"), False), ("Rock(1)", ("bad", "good"), False)]
    assert [v.name for v in model.observation_variables] == ["Sensor"]


def test_rocksample_3_2_is_the_definition() -> None:
    """The compiled model is the table derived from the definition (exactly, up to float rounding)."""
    differences = _compare(_compiled(ROCKSAMPLE, MAP_3_2_FILE), rocksample(3, *MAP_3_2), 1e-12)
    assert differences["rewards"] == 0.0


def test_rocksample_3_2_symbolic_agrees_with_enumeration() -> None:
    program = load_program([ROCKSAMPLE, MAP_3_2_FILE])
    symbolic, enumerated = compile_flat(program, 0.95, "symbolic"), compile_flat(program, 0.95, "enumerate")
    assert symbolic.sizes == (40, 7, 3)
    assert_same_flat_models(symbolic, enumerated)


def test_accuracy_is_rounded_as_in_sarsops_file() -> None:
    assert accuracy(2.0) == 0.966516  # (1 + 2^(-1/10)) / 2, the file's ac0 at s00
    assert accuracy(0.0) == 1.0


@pytest.mark.skipif(SARSOP_7_8 is None or not SARSOP_7_8.exists(),
                    reason="needs $SARSOP_DIR with examples/POMDPX/RockSample_7_8.pomdpx (a SARSOP checkout)")
def test_reference_is_sarsops_file() -> None:
    """The definition above is SARSOP's RockSample_7_8 entry by entry (6-decimal rounding)."""
    assert SARSOP_7_8 is not None
    file = load_pomdpx(SARSOP_7_8)
    reference = rocksample(7, *MAP_7_8)
    for kind in ("initial", "transitions", "observations", "rewards"):
        for mine, theirs in zip(getattr(reference, kind), getattr(file, kind), strict=True):
            assert (mine.child, mine.parents) == (theirs.child, theirs.parents)
            assert np.max(np.abs(mine.values - theirs.values)) <= 5e-7, (kind, mine.child)


@pytest.fixture(scope="module")
def rocksample_7_8() -> FactoredPomdp:
    return _compiled(ROCKSAMPLE)


@pytest.mark.skipif(SARSOP_7_8 is None or not SARSOP_7_8.exists(),
                    reason="needs $SARSOP_DIR with examples/POMDPX/RockSample_7_8.pomdpx (a SARSOP checkout)")
def test_rocksample_7_8_is_sarsops_file(rocksample_7_8: FactoredPomdp) -> None:
    """RockSample(7, 8) compiled from pBC+ is SARSOP's file, entry by entry, within its rounding."""
    assert SARSOP_7_8 is not None
    _compare(rocksample_7_8, load_pomdpx(SARSOP_7_8), 5e-7)


def test_rocksample_7_8_is_written_compactly_and_reads_back(rocksample_7_8: FactoredPomdp, tmp_path: Path) -> None:
    """Each action's rows are written over the parents they depend on (`*` for the others):
    a check of rock i over the position and rock i, a move over nothing but the position."""
    path = tmp_path / "rocksample_7_8.pomdpx"
    save_pomdpx(rocksample_7_8, path)
    text = path.read_text(encoding="ISO-8859-1")
    assert "<Instance>Check_3 - * * * - * * * * -</Instance>" in text
    assert len(text) < 300_000  # 3.9 MB when every action's rows were written over every rock
    back = load_pomdpx(path)
    for kind in ("initial", "transitions", "observations", "rewards"):
        for mine, read in zip(getattr(rocksample_7_8, kind), getattr(back, kind), strict=True):
            assert [str(p) for p in read.parents] == [str(p).replace("(", "_").replace(")", "") for p in mine.parents]
            assert np.array_equal(mine.values, read.values), (kind, mine.child)


@pytest.mark.skipif(shutil.which("pomdpsol") is None, reason="SARSOP's pomdpsol is not on PATH")
def test_sarsop_solves_our_rocksample_3_2_to_the_value_of_the_definition(tmp_path: Path) -> None:
    """Item 5 at a size SARSOP solves in a second: our POMDPX file and the one written from
    the definition have the same value (bounds within SARSOP's precision of each other)."""
    from tests.solve.sarsop_runs import sarsop

    ours, reference = tmp_path / "ours.pomdpx", tmp_path / "reference.pomdpx"
    save_pomdpx(_compiled(ROCKSAMPLE, MAP_3_2_FILE), ours)
    save_pomdpx(rocksample(3, *MAP_3_2), reference)
    (low, high, _), (low_ref, high_ref, _) = (sarsop(p, tmp_path, precision=1e-3, timeout=60) for p in (ours, reference))
    assert high.value - low.value <= 1e-3 + low.rounding + high.rounding
    assert abs(low.value - low_ref.value) <= 1e-3 and abs(high.value - high_ref.value) <= 1e-3
    # and pbcp-dd's solver agrees
    solution = solve(load_pomdpx(ours), precision=1e-3)
    assert solution.lower - 1e-3 <= high_ref.value + high_ref.rounding and low_ref.value - low_ref.rounding <= solution.upper + 1e-3


def test_a_rock_off_the_grid_is_an_error_that_names_the_law() -> None:
    """RockSample(5, 8) with the rocks of the 7 x 7 map: rock 3 at (6, 3) is off the grid."""
    line = next(i for i, text in enumerate(ROCKSAMPLE.read_text(encoding="utf-8").splitlines(), start=1)
                if text.startswith("caused false where max("))
    with pytest.raises(PbcpError) as caught:
        compile_flat(load_program([ROCKSAMPLE], {"n": "5"}), 0.95)
    assert f"{ROCKSAMPLE}:{line}:1: caused false where max(rock_x(r), rock_y(r)) >= n." in caught.value.render()
