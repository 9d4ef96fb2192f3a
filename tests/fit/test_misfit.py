"""A misfit located, named and carried to what it touches; an isolated outlier excluded
(rhofit.fit.locate, rhofit.fit.misfit), on shipped-design cells the fitted model did not
generate as they are: a refocus step, one bad frame, one bad mark."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from rhofit.fit.cell import fit_cell
from rhofit.fit.locate import findings, information_share, outliers
from rhofit.fit.optimize import fit_options
from rhofit.io.cells import read_cell_data
from rhofit.io.parameter_table import read_parameter_table
from rhofit.io.sheet import read_cell_sheet

ROOT = Path(__file__).resolve().parents[2]
TABLE = read_parameter_table(ROOT / "config" / "parameters.tsv")
PULSES = ((300.0, 600.0), (1500.0, 1800.0), (2700.0, 3000.0))


def _shipped(cell_id: str, edit=None):
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    cells = {c.cell_id: c for c in read_cell_sheet(ROOT / "data/synthetic/cells.tsv", root=ROOT)}
    record = read_cell_data(cells[cell_id]).record
    if edit is not None:
        table = record.table.copy()
        edit(table)
        record = dataclasses.replace(record, table=table)
    return record, fit_options(cfg["fit"])


def _step(table):  # a refocus: +30 % from 2000 s on
    table.loc[table.t_s >= 2000, "strain_energy_pJ"] *= 1.3


def _frame(table):  # one bad frame, 20x, at 1510 s
    table.loc[(table.t_s - 1510).abs().idxmin(), "strain_energy_pJ"] *= 20


@pytest.fixture(scope="module")
def step_fit():
    record, options = _shipped("3T3_s01", _step)
    return fit_cell(record, TABLE, options)


def test_a_step_is_a_misfit_named_with_its_time_and_what_it_touches_is_not_identifiable(step_fit):
    status = step_fit.meta["status"]
    assert "misfit (a step of +" in status and "at 2000 s" in status, status
    size = float(status.split("a step of ")[1].split("%")[0])
    assert 20 <= size <= 35  # +30 % in the data; the fit absorbs a little of it
    d = step_fit.diagnostics
    step = d[d.kind == "step"].iloc[0]
    assert step.finding and step.t_start_s == 2000.0 and step.p < 0.01
    p = step_fit.parameters.set_index("parameter")
    # the third pulse's quantities are measured after the step only: not identifiable
    for name in ("tau_rel_s_3", "sigma_act_sq_over_E_Pa_3"):
        assert p.loc[name, "identifiability"] == "misfit", name
    # the first pulse, long before the step, keeps what its data say
    assert (p.filter(like="_1", axis=0).identifiability != "misfit").all()


def test_a_misfit_class_is_left_out_of_the_condition_tests():
    from rhofit.studies.conditions import condition_tests

    rows = [dict(scene="kymograph", parameter="tau_s", condition=c, value=v, identifiability=i)
            for c, v, i in [("a", 1, "identifiable"), ("a", 2, "identifiable"),
                            ("a", 9, "misfit"), ("b", 3, "identifiable"),
                            ("b", 4, "identifiable")]]  # fmt: skip
    out = condition_tests(pd.DataFrame(rows), ("tau_s",), ["a", "b"])
    assert out.n_a.iloc[0] == 2 and out.n_b.iloc[0] == 2


def test_one_bad_frame_is_named_and_excluded_before_it_derails_the_fit():
    record, options = _shipped("3T3_s01", _frame)
    fit = fit_cell(record, TABLE, options)
    status = fit.meta["status"]
    m = re.search(r"one frame at 1510 s is ([\d.]+)× its neighbours \(\d+ sd\): excluded", status)
    assert m and 15 < float(m.group(1)) < 25, status  # 20x the true value, noisy neighbours
    assert "misfit" not in status
    p = fit.parameters
    assert (p.bound == "").all()  # not pinned at a bound (tau_act_s_2 was, kept in)
    res = fit.residuals
    gone = res[res.excluded]
    assert list(gone.t_s) == [1510.0] and gone.fit_pJ.isna().all()
    assert len(res) == len(record.table)  # nothing lost: the frame is in the table, flagged
    d = fit.diagnostics
    assert (d[d.kind == "outlier"].label.str.contains("excluded")).all()
    # kept, it is named all the same
    kept = fit_cell(record, TABLE, dataclasses.replace(options, outliers="keep", profiles=False))
    assert "one frame at 1510 s is" in kept.meta["status"]
    assert "kept (fit.outliers: keep)" in kept.meta["status"]
    assert not kept.residuals.excluded.any()


def test_one_mark_far_off_its_path_is_excluded_and_named_with_its_path():
    def edit(table):
        i = table.index[(table.path_id == "path_03")][5]
        table.loc[i, "x_um"] += 1.5

    record, options = _shipped("3T3_k01", edit)
    fit = fit_cell(record, TABLE, dataclasses.replace(options, profiles=False))
    assert "one mark of path path_03 at" in fit.meta["status"], fit.meta["status"]
    assert fit.residuals.excluded.sum() == 1


def test_the_clean_shipped_cells_have_no_findings():
    for cid in ("3T3_s01", "3T3_k01"):
        record, options = _shipped(cid)
        fit = fit_cell(record, TABLE, dataclasses.replace(options, profiles=False))
        assert not fit.diagnostics.finding.any(), (cid, fit.diagnostics[fit.diagnostics.finding])
        assert not fit.residuals.excluded.any()


def test_outliers_and_their_tails_on_synthetic_residuals():
    rng = np.random.default_rng(3)
    n = 200
    t = np.arange(n) * 10.0
    w = 10.0 + rng.normal(0, 0.1, n)
    res = pd.DataFrame({"t_s": t, "strain_energy_pJ": w})
    assert outliers(res, 0.01) == []
    spiked = res.copy()
    spiked.loc[50, "strain_energy_pJ"] = 30.0
    (one,) = outliers(spiked, 0.01)
    assert one.kind == "outlier" and one.t_s == 500.0 and one.rows == (50,)
    heavy = res.copy()
    heavy.loc[10::20, "strain_energy_pJ"] += 5.0  # ten points: heavier tails, not one point
    (tails,) = outliers(heavy, 0.01)
    assert tails.kind == "tails" and tails.text.startswith("10 points")


def test_a_drift_is_named_and_a_flat_record_has_no_findings():
    rng = np.random.default_rng(5)
    t = np.arange(360) * 10.0
    fit = np.full(t.size, 100.0)
    e = rng.normal(0, 1.0, t.size)
    flat = pd.DataFrame({"t_s": t, "strain_energy_pJ": fit + e, "fit_pJ": fit,
                         "residual_pJ": e, "whitened_pJ": e})  # fmt: skip
    table, found, p = findings(flat, PULSES, 0.0, 0.01)
    assert found == [] and p > 0.01 and set(table.kind) == {"window"}
    r = e + 0.002 * (t - t.mean())  # 7.2 pJ an hour
    drift = flat.assign(residual_pJ=r, whitened_pJ=r, strain_energy_pJ=fit + r)
    _, found, p = findings(drift, PULSES, 0.0, 0.01)
    assert found[0].kind == "drift" and "+7% of the mean energy per hour" in found[0].text


def test_information_share_is_that_of_the_rows_a_quantity_is_measured_by():
    J = np.zeros((20, 2))
    J[:10, 0] = 1.0  # the first coordinate seen by the first half only, the second by the rest
    J[10:, 1] = 1.0
    a = np.array([1.0, 0.0])
    assert information_share(J, range(10), a) == 1.0  # not estimable without them
    assert information_share(J, range(10, 20), a) == pytest.approx(0.0, abs=1e-12)
    assert information_share(J, range(5), a) == pytest.approx(0.5)  # half its rows
    both = np.array([1.0, 1.0])
    assert information_share(J, range(10), both) == 1.0
    J[:, 1] = 1.0  # correlated: without the first half the two cannot be told apart
    assert information_share(J, range(10), a) == 1.0


def test_clean_traces_under_ar1_noise_have_no_step_and_no_located_misfit():
    """The step's standard error comes from the noise's own correlation, read from the
    first differences (a flat trace with AR(1) noise rho 0.5 was named a step 84 times in
    200 when it came from their scatter alone)."""
    rng = np.random.default_rng(11)
    rho, n, located = 0.5, 360, 0
    t = np.arange(n) * 10.0
    fit = np.full(n, 100.0)
    for _ in range(100):
        e = np.empty(n)
        e[0] = rng.normal()
        for i in range(1, n):
            e[i] = rho * e[i - 1] + math.sqrt(1 - rho**2) * rng.normal()
        w = np.concatenate([[e[0]], e[1:] - rho * e[:-1]])
        res = pd.DataFrame({"t_s": t, "strain_energy_pJ": fit + e, "fit_pJ": fit,
                            "residual_pJ": e, "whitened_pJ": w})  # fmt: skip
        _, found, p = findings(res, PULSES, rho, 0.01)
        assert not any(f.kind == "step" for f in found)
        located += p < 0.01
    assert located <= 3


def test_a_bad_frame_at_an_end_or_beside_another_is_found():
    rng = np.random.default_rng(3)
    t = np.arange(200) * 10.0
    w = 10.0 + rng.normal(0, 0.1, t.size)
    for bad in ([0], [199], [3], [50, 51]):
        y = w.copy()
        y[bad] *= 3
        found = outliers(pd.DataFrame({"t_s": t, "strain_energy_pJ": y}), 0.01)
        assert sorted(i for f in found for i in f.rows) == bad, bad
