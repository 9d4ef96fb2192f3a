"""The sandwich widening of a misfit's intervals (rhofit.fit.robust) and how the classes
follow it (rhofit.fit.misfit.degraded)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rhofit.fit.locate import Finding
from rhofit.fit.misfit import degraded
from rhofit.fit.robust import KAPPA_MAX, sandwich_widening, widen


def _ar1(rng, n: int, rho: float) -> np.ndarray:
    e = np.empty(n)
    e[0] = rng.normal()
    for k in range(1, n):
        e[k] = rho * e[k - 1] + math.sqrt(1 - rho**2) * rng.normal()
    return e


def _design(n: int) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n)
    return np.column_stack([np.ones(n), t])


def test_independent_errors_need_no_widening():
    rng = np.random.default_rng(1)
    J, order = _design(3000), np.arange(3000)
    kappas = [sandwich_widening(J, rng.normal(size=3000), np.zeros(3000), order,
                                {"mean": np.array([1.0, 0.5])})["mean"]
              for _ in range(20)]  # fmt: skip
    assert np.median(kappas) == pytest.approx(1.0, abs=0.08)


def test_correlation_the_model_missed_widens_as_the_long_run_variance():
    # AR(1) rho 0.6 errors read as independent: the mean's variance is (1 + rho)/(1 - rho)
    # = 4 times the model's, a widening of 2 (Bartlett's kernel falls a little short of it)
    rng = np.random.default_rng(2)
    n = 3000
    J, order = _design(n), np.arange(n)
    kappas = [sandwich_widening(J, _ar1(rng, n, 0.6), np.zeros(n), order,
                                {"mean": np.array([1.0, 0.5])})["mean"]
              for _ in range(20)]  # fmt: skip
    assert 1.6 < np.median(kappas) < 2.1


def test_series_are_independent_and_their_rows_in_any_order():
    rng = np.random.default_rng(3)
    n, m = 40, 10
    series = np.repeat(np.arange(m), n)
    order = np.tile(np.arange(n), m)
    J = np.column_stack([np.ones(n * m), np.tile(np.linspace(0, 1, n), m)])
    r = np.concatenate([_ar1(rng, n, 0.7) for _ in range(m)])
    a = {"slope": np.array([0.0, 1.0]), "none": None}
    one = sandwich_widening(J, r, series, order, a)
    perm = rng.permutation(n * m)
    two = sandwich_widening(J[perm], r[perm], series[perm].astype(str), order[perm], a)
    assert one["slope"] == pytest.approx(two["slope"], rel=1e-12)
    assert one["slope"] > 1.3 and math.isnan(one["none"])
    # a quantity the data do not see (a direction of no information) gets no widening
    J0 = np.column_stack([J, np.zeros(n * m)])
    three = sandwich_widening(J0, r, series, order, {"unseen": np.array([0.0, 0.0, 1.0])})
    assert math.isnan(three["unseen"])


def test_widen_stretches_on_the_log_scale_and_keeps_open_sides():
    assert widen(10.0, 5.0, 20.0, 2.0) == pytest.approx((2.5, 40.0))
    assert widen(10.0, 0.0, 20.0, 2.0) == pytest.approx((0.0, 40.0))
    assert widen(10.0, 5.0, math.inf, 3.0) == pytest.approx((1.25, math.inf))
    assert widen(10.0, 5.0, 20.0, 1.0) == pytest.approx((5.0, 20.0))


def _row(name, lo, hi, ident="identifiable"):
    return dict(parameter=name, value=1.0, ci_low=lo, ci_high=hi, identifiability=ident)


def test_a_misfit_widens_every_interval_and_classes_by_the_widening():
    rows = [_row("a", 0.9, 1.1), _row("b", 0.8, 1.25), _row("c", 0.9, 1.1),
            _row("d", 0.9, 1.1), _row("e", 0.5, 2.0, "practically_non_identifiable")]  # fmt: skip
    factors = {"a": 0.7, "b": 2.0, "c": KAPPA_MAX + 0.5, "d": math.nan, "e": 1.5}
    located = [Finding("window", "w", 0.001, 0.0, 100.0, size=2.0, rows=(0, 1))]
    # located, touching nothing here (no weights): the widening alone decides
    degraded(rows, {}, None, located, True, factors, 2.0)
    by = {r["parameter"]: r for r in rows}
    # below 1: never narrowed, recorded as 1
    assert by["a"]["widening"] == 1.0 and by["a"]["ci_low"] == 0.9
    assert by["a"]["identifiability"] == "identifiable"
    # widened by 2 on the log scale: 0.64-1.5625, wider than a factor 2
    assert by["b"]["ci_low"] == pytest.approx(0.64) and by["b"]["ci_high"] == pytest.approx(1.5625)
    assert by["b"]["identifiability"] == "practically_non_identifiable"
    assert by["c"]["identifiability"] == "misfit" and by["c"]["widening"] > KAPPA_MAX
    assert by["d"]["identifiability"] == "identifiable" and math.isnan(by["d"]["widening"])
    assert by["e"]["ci_low"] == pytest.approx(0.5**1.5)
    assert by["e"]["identifiability"] == "practically_non_identifiable"


def test_an_unlocated_misfit_touches_everything_and_is_widened():
    rows = [_row("a", 0.9, 1.1)]
    degraded(rows, {}, None, [], True, {"a": 1.2}, 2.0)
    assert rows[0]["identifiability"] == "misfit" and rows[0]["widening"] == 1.2
    assert rows[0]["ci_low"] == pytest.approx(0.9**1.2)


def test_no_factors_no_widening_and_widened_without_a_misfit_no_misfit_class():
    rows = [_row("a", 0.9, 1.1)]
    degraded(rows, {}, None, [], False, {}, 2.0)  # fit.widen: misfit, and no misfit
    assert rows[0]["ci_low"] == 0.9 and math.isnan(rows[0]["widening"])
    assert rows[0]["identifiability"] == "identifiable"
    rows = [_row("a", 0.9, 1.1), _row("b", 0.9, 1.1)]
    degraded(rows, {}, None, [], False, {"a": 1.5, "b": 0.5}, 2.0)  # fit.widen: always
    assert rows[0]["identifiability"] == "identifiable" and rows[0]["widening"] == 1.5
    assert rows[1]["ci_low"] == 0.9 and rows[1]["widening"] == 1.0
