"""Profile intervals: the small-sample threshold and its coverage on a linear model."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2, t

from rhofit.fit.optimize import FitOptions
from rhofit.fit.profiles import interval_threshold, profile


def _line(n: int, rng: np.random.Generator):
    x = np.linspace(-1.0, 1.0, n)
    X = np.column_stack([np.ones(n), x, x**2])  # intercept, slope, curvature: p = 3
    y = X @ np.array([0.3, 1.0, -0.5]) + rng.normal(0.0, 0.2, n)
    return X, y


def test_threshold_is_the_exact_t_interval_of_linear_least_squares():
    rng = np.random.default_rng(1)
    n, p = 9, 3
    X, y = _line(n, rng)
    beta, rss, *_ = np.linalg.lstsq(X, y, rcond=None)
    rss = float(rss[0])
    cov = np.linalg.inv(X.T @ X) * rss / (n - p)
    edge = beta[1] + t.ppf(0.975, n - p) * np.sqrt(cov[1, 1])
    # profile RSS at the edge of the t interval: the slope held, the others refitted
    rest = np.delete(X, 1, axis=1)
    _, rss_edge, *_ = np.linalg.lstsq(rest, y - edge * X[:, 1], rcond=None)
    delta_f = n * np.log(float(rss_edge[0]) / rss)
    assert delta_f == pytest.approx(interval_threshold(0.95, n, p), rel=1e-10)
    assert interval_threshold(0.95, n, p) > chi2.ppf(0.95, 1) + 1.0  # few points: much wider


def test_threshold_tends_to_chi_square_and_refuses_too_few_points():
    assert interval_threshold(0.95, 10**8, 17) == pytest.approx(chi2.ppf(0.95, 1), rel=1e-6)
    assert interval_threshold(0.95, 130, 17) == pytest.approx(4.44, abs=0.01)
    with pytest.raises(ValueError, match="cannot bound"):
        interval_threshold(0.95, 17, 17)


def test_profile_intervals_cover_at_their_level():
    """400 noise draws of a 9-point, 3-parameter fit: the threshold's intervals cover the
    truth 95 % of the time, the asymptotic chi-square ones (3.84) only about 89 %."""
    rng = np.random.default_rng(20170619)
    n, p, slope = 9, 3, 1.0
    thr = interval_threshold(0.95, n, p)
    hits = {"exact": 0, "chi2": 0}
    draws = 400
    for _ in range(draws):
        X, y = _line(n, rng)
        beta, rss, *_ = np.linalg.lstsq(X, y, rcond=None)
        f_best = n * np.log(float(rss[0]) / n)
        se = float(np.sqrt(np.linalg.inv(X.T @ X)[1, 1] * rss[0] / (n - p)))

        def res_of(b, others, X=X, y=y):
            return y - b * X[:, 1] - others[0] * X[:, 0] - others[1] * X[:, 2]

        others = np.delete(beta, 1)
        for key, level_thr in (("exact", thr), ("chi2", None)):
            prof = profile(
                res_of, "slope", float(beta[1]), others, f_best, (-50.0, 50.0),
                np.full(2, -50.0), np.full(2, 50.0), se, FitOptions(), None, level_thr,
            )  # fmt: skip
            lo, hi = prof.ci
            hits[key] += int(lo <= slope <= hi)
    assert 0.92 <= hits["exact"] / draws <= 0.98, hits
    assert hits["chi2"] < hits["exact"] - 0.04 * draws, hits


def test_wald_interval_of_an_unbounded_direction_is_open_not_an_overflow():
    from rhofit.fit.cell import _wald

    assert _wald(2.0, np.ones(1), np.array([[1e6]]), 2.1) == (0.0, np.inf)  # 2100 decades
    lo, hi = _wald(2.0, np.ones(1), np.array([[0.01]]), 2.0)  # 0.2 decades either side
    assert (lo, hi) == pytest.approx((2.0 / 10**0.2, 2.0 * 10**0.2))


def test_interval_of_a_quadratic_profile_is_exact_between_coarse_points():
    from rhofit.fit.profiles import _interval

    x = np.array([-3.0, -1.2, 0.0, 0.7, 2.9])  # coarse, uneven walk
    (lo, hi), closed = _interval(x, (x / 0.5) ** 2, 0.0, 4.0)  # crossing at +-1.0
    assert closed == (True, True)
    assert (lo, hi) == pytest.approx((-1.0, 1.0), abs=1e-12)
