"""The reported point is the best one found (rhofit.fit.repair): a fit restarts from the better
point a later stage meets, adopts it and computes its intervals again."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from rhofit.fit.budget import Budget, Budgeted
from rhofit.fit.cell import _objective, fit_cell
from rhofit.fit.optimize import fit_options
from rhofit.fit.repair import REPAIR_TOL, theta_of_physical
from rhofit.io.cells import read_cell_data
from rhofit.io.parameter_table import read_parameter_table
from rhofit.io.sheet import read_cell_sheet

ROOT = Path(__file__).resolve().parents[2]
TABLE = read_parameter_table(ROOT / "config" / "parameters.tsv")


def _shipped(cell_id: str):
    import yaml

    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    cells = {c.cell_id: c for c in read_cell_sheet(ROOT / "data/synthetic/cells.tsv", root=ROOT)}
    return read_cell_data(cells[cell_id]).record, fit_options(cfg["fit"])


@pytest.fixture(scope="module")
def zyxin_k01():
    """The shipped cell whose multistart (all four starts) misses the best optimum: the
    profile of tau_rel_s walks to a point 3.5 lower in f, tau_rel at its lower bound."""
    record, options = _shipped("zyxin_null_k01")
    fixed = fit_cell(record, TABLE, options)
    unrepaired = fit_cell(record, TABLE, dataclasses.replace(options, max_repairs=0))
    return fixed, unrepaired


def test_a_better_point_a_profile_meets_is_adopted_and_its_intervals_recomputed(zyxin_k01):
    fixed, unrepaired = zyxin_k01
    # without repairs the status says so, naming the stage that met the point
    assert "the profile of tau_rel_s found a better optimum" in unrepaired.meta["status"]
    assert unrepaired.meta["repairs"] == []
    # with them, the better optimum is the estimate
    assert "better optimum" not in fixed.meta["status"]
    reps = fixed.meta["repairs"]
    assert len(reps) == 1 and reps[0]["origin"] == "repair: the profile of tau_rel_s"
    assert fixed.meta["f"] < unrepaired.meta["f"] - 3.0
    assert reps[0]["f_before"] == pytest.approx(unrepaired.meta["f"], abs=1e-9)
    assert reps[0]["f"] == pytest.approx(fixed.meta["f"], abs=1e-9)
    assert reps[0]["f"] <= reps[0]["f_met"] + 1e-9  # the restart ends at or below the point met
    # the waterfall records it: one more row, its origin and how far f fell
    starts = fixed.starts
    assert list(starts.origin) == ["multistart"] * 4 + ["repair: the profile of tau_rel_s"]
    assert starts.delta_f.iloc[-1] == pytest.approx(reps[0]["f"] - reps[0]["f_before"])
    # the profiles are those of the new point: none of them meets a lower f any more
    assert fixed.profiles.delta_f.min() >= -REPAIR_TOL
    assert unrepaired.profiles.delta_f.min() < -3.0
    # and the tables are those of the new point: tau_rel at its bound, every estimate in its
    # own interval
    p = fixed.parameters.set_index("parameter")
    assert p.loc["tau_rel_s", "bound"] == "lower" and fixed.meta["status"].startswith("at_bound")
    closed = p[p.interval == "profile"]
    inside = (closed.ci_low <= closed.value * (1 + 1e-9)) & (closed.value <= closed.ci_high * 1.01)
    assert inside.all()


def test_the_restarts_are_bounded_and_each_moves_f_down():
    """A multistart cut short (a few evaluations): the profiles meet better points over and
    over; the fit restarts at most fit.max_repairs times, each lower than the last."""
    record, options = _shipped("3T3_k02")
    options = dataclasses.replace(options, n_starts=1, maxfev_per_dim=3, max_repairs=2,
                                  error_model="iid")  # fmt: skip
    fit = fit_cell(record, TABLE, options)
    reps = fit.meta["repairs"]
    assert 1 <= len(reps) <= 2
    for r in reps:
        assert r["f"] < r["f_before"] - REPAIR_TOL
    for a, b in zip(reps, reps[1:], strict=False):
        assert b["f_before"] == pytest.approx(a["f"])
    assert fit.meta["f"] == pytest.approx(reps[-1]["f"])


def test_the_lowest_point_is_watched_from_the_estimate_on_until_a_restart():
    record, options = _shipped("3T3_k02")
    raw = _objective(record, TABLE, options)
    obj = Budgeted(raw, Budget())
    lo, hi, nom = obj.bounds()
    obj.evaluate(nom[obj.nl_pos])  # before watch: not kept
    assert obj.lowest is None
    ev = obj.evaluate(nom[obj.nl_pos])
    low = obj.watch(ev.f + 1.0)
    low.stage = "a test"
    obj.evaluate(nom[obj.nl_pos])
    assert low.below(ev.f + 1.0, 0.5) and low.source == "a test"
    np.testing.assert_allclose(low.theta, ev.theta, atol=1e-9)  # X, s_j warm-started
    obj.unwatch()
    assert obj.lowest is None


def test_the_coordinates_of_physical_parameters_are_their_reported_quantities():
    record, options = _shipped("3T3_k02")
    raw = _objective(record, TABLE, options)
    _, _, nom = raw.bounds()
    theta = nom + 0.1
    back = theta_of_physical(raw.coords, raw.coords.to_physical(theta))
    np.testing.assert_allclose(back, theta, atol=1e-12)
