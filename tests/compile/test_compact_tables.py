"""Large tables given per action or by their nonzero cells hold exactly the numbers of the
whole arrays: forced on every bundled description, the model and its POMDPX file are the
ones the dense tables give."""

from __future__ import annotations

import io

import numpy as np
import pytest

from pbcp_dd.compile import compile_factored, factor, utilities
from pbcp_dd.frontend import load_program
from pbcp_dd.io import pomdpx
from pbcp_dd.io.pomdpx import write_pomdpx
from pbcp_dd.model.factored import FactoredPomdp
from tests.conftest import DIALOG, DIALOG_PBCP, ELABORATIONS, ENCODINGS, TIGER_PBCP, TWO_TIGERS_PBCP

CASES = {
    "tiger": ([TIGER_PBCP], {}),
    "two tigers": ([TWO_TIGERS_PBCP], {}),
    "dialog 3i2p2r": ([DIALOG_PBCP], {"n_items": "3"}),
    "dialog lpmln": ([DIALOG], {"n_items": "3", "n_persons": "2"}),
    "noise": ([DIALOG_PBCP, ELABORATIONS["noise"]], {}),
    "interchangeable": ([DIALOG_PBCP, ELABORATIONS["interchangeable"]], {"n_items": "4"}),
    "rocksample 3x2": ([ENCODINGS / "rocksample" / "rocksample.pbcp", ENCODINGS / "rocksample" / "map_3_2.pbcp"], {}),
    "corridor": ([ENCODINGS / "corridor" / "corridor.pbcp"], {"n": "12"}),
}


def _compiled(paths, constants) -> tuple[FactoredPomdp, str]:
    model = compile_factored(load_program(paths, constants), 0.9)
    return model, _text(model)


def _compact(monkeypatch: pytest.MonkeyPatch, paths, constants) -> tuple[FactoredPomdp, str]:
    with monkeypatch.context() as patch:
        patch.setattr(factor, "CASE_MINIMUM", 0)
        patch.setattr(utilities, "SPARSE_MINIMUM", 0)
        return _compiled(paths, constants)


@pytest.mark.parametrize("name", sorted(CASES))
def test_compact_tables_hold_the_dense_numbers(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    paths, constants = CASES[name]
    dense, dense_text = _compiled(paths, constants)
    compact, compact_text = _compact(monkeypatch, paths, constants)
    assert all(t.is_dense for t in (*dense.transitions, *dense.observations, *dense.rewards)), \
        "small models keep whole arrays"
    compact_tables = (*compact.transitions, *compact.observations, *compact.rewards)
    assert any(not t.is_dense for t in compact_tables), "the forced thresholds must give compact tables"
    for kind in ("initial", "transitions", "observations", "rewards"):
        for one, other in zip(getattr(dense, kind), getattr(compact, kind), strict=True):
            assert one.parents == other.parents and one.child == other.child and one.shape == other.shape
            if other.cases is not None:
                for action in range(other.shape[0]):
                    assert np.array_equal(other.block(action), one.values[action])
            assert np.array_equal(one.values, other.values), f"{kind} of {one.child}"
    assert compact_text == dense_text
    # and written entry by entry, as large tables are
    with monkeypatch.context() as patch:
        patch.setattr(pomdpx, "_DENSE_LIMIT", 0)
        assert _text(compact) == _text(dense)


def _text(model: FactoredPomdp) -> str:
    out = io.StringIO()
    write_pomdpx(model, out)
    return out.getvalue()


def test_a_large_dialog_gives_its_confirmation_per_action() -> None:
    model = compile_factored(load_program([DIALOG_PBCP], {"n_items": "10", "n_persons": "10", "n_rooms": "10"}), 0.9)
    confirmed = next(t for t in model.observations if t.child == "Confirmed")
    assert confirmed.cases is not None
    cells = int(np.prod(confirmed.shape))
    assert cells >= factor.CASE_MINIMUM
    assert confirmed.stored_entries() * 100 < cells, "the cases hold a small part of the 6 million cells"
    # a question about the item reads the item alone; a delivery reads nothing
    by_action = {model.actions[a]: confirmed.cases[confirmed.case_of(a)] for a in range(len(model.actions))}
    confirm = next(c for name, c in by_action.items() if name.startswith("ConfirmItem"))
    assert [str(p) for p in confirm.parents] == ["ItemReq@1", "Terminated@1"]
    deliver = next(c for name, c in by_action.items() if name.startswith("Deliver"))
    assert len(deliver.actions) >= 1000 and [str(p) for p in deliver.parents] in ([], ["Terminated@1"])
