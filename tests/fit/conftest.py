"""Shared checks of the fit tests."""

from __future__ import annotations

import numpy as np
import pytest

from rhofit.fit.cell import fit_cell


@pytest.fixture
def same_fit_both_ways(monkeypatch):
    """A check: ``fit_cell`` of a record with an objective's compiled inner problem and with
    its NumPy oracle (``objective_cls.kernel = False``) gives the same estimates and
    interval ends (to ``rtol``), identifiability classes and status."""

    def check(record, table, options, objective_cls, rtol: float) -> None:
        fast = fit_cell(record, table, options)
        monkeypatch.setattr(objective_cls, "kernel", False)
        slow = fit_cell(record, table, options)
        a = fast.parameters.set_index("parameter")
        b = slow.parameters.set_index("parameter")
        for col in ("value", "ci_low", "ci_high"):
            np.testing.assert_allclose(a[col].to_numpy(float), b[col].to_numpy(float), rtol=rtol)
        assert (a["identifiability"] == b["identifiability"]).all()
        assert fast.meta["status"] == slow.meta["status"]

    return check
