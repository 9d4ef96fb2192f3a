"""The AR(1) error model and the residual diagnostics (rhofit.fit.noise)."""

import numpy as np
import pytest

from rhofit.fit.noise import AR1, RHO_MAX, diagnostics, runs_test


def _ar1(rng, n_series, n, rho, sd=1.0):
    e = np.empty((n_series, n))
    e[:, 0] = rng.normal(0, sd, n_series)
    for k in range(1, n):
        e[:, k] = rho * e[:, k - 1] + np.sqrt(1 - rho**2) * rng.normal(0, sd, n_series)
    return e


def _model(n_series, n, rng):
    groups = np.repeat(np.arange(n_series), n)
    t = np.tile(np.arange(n, dtype=float), n_series)
    perm = rng.permutation(groups.size)  # the rows of a table need not be in order
    return groups[perm], t[perm], perm


@pytest.mark.parametrize("rho", [0.0, 0.4, 0.7])
def test_rho_is_recovered_from_short_paths_with_fitted_offsets(rng, rho):
    """200 paths of 13 marks, each with its own offset removed (the reference position)."""
    e = _ar1(rng, 200, 13, rho) + rng.normal(0, 3.0, (200, 1))
    groups, t, perm = _model(200, 13, rng)
    model = AR1(groups, t)
    r = e.ravel()[perm]
    est = model.estimate(r)
    assert abs(est - rho) < 0.08, (est, rho)


def test_rho_is_corrected_for_what_the_fit_absorbs(rng):
    """10 paths of 13 marks, as the seed's design: each path's offset and slope and a shared
    curve in time (3 values) fitted by least squares. The fit bends to the errors, so its
    residuals are less correlated than they are: the correction for the means alone leaves
    rho far too low (0.47 for 0.7); with the fit's Jacobian it is recovered."""
    n_series, n, rho = 10, 13, 0.7
    groups, t, perm = _model(n_series, n, rng)
    model = AR1(groups, t)
    offsets = (groups[:, None] == np.arange(n_series)[None, :]).astype(float)
    slopes = offsets * ((t - 6.0) / 6.0)[:, None]
    J = np.column_stack([offsets, slopes, *(((t - 6.0) / 6.0) ** k for k in range(2, 5))])
    means, corrected = [], []
    for _ in range(150):
        e = _ar1(rng, n_series, n, rho).ravel()[perm]
        r = e - J @ np.linalg.lstsq(J, e, rcond=None)[0]
        means.append(model.estimate(r))
        corrected.append(model.estimate(r, J))
    assert np.mean(means) < rho - 0.15  # biased low
    assert abs(np.median(corrected) - rho) < 0.04, np.median(corrected)
    white = rng.normal(size=t.size)
    white_residuals = white - J @ np.linalg.lstsq(J, white, rcond=None)[0]
    assert model.estimate(white_residuals, J) < 0.2  # independent errors: about 0


def _dense_expected(model: AR1, J: np.ndarray, rho: float) -> float:
    """E lag-1 of C (I - H) e under AR(1) errors, with n x n matrices (the definition)."""
    n = model.n
    order = np.empty(n, dtype=int)
    label = np.cumsum(model.first[model._idx]) - 1
    lab = np.empty(n, dtype=int)
    lab[model._idx] = label
    starts = np.flatnonzero(model.first[model._idx])
    order[model._idx] = np.arange(n) - starts[label]
    same = lab[:, None] == lab[None, :]
    lag = np.abs(order[:, None] - order[None, :])
    Q = np.linalg.qr(J)[0]
    C = np.eye(n) - same / np.bincount(lab)[lab][:, None]
    M = C - (C @ Q) @ Q.T
    A = 0.5 * (same & (lag == 1))
    Sigma = np.where(same, rho**lag, 0.0)
    return float(np.trace(M.T @ A @ M @ Sigma) / np.trace(M.T @ M @ Sigma))


@pytest.mark.parametrize("rho", [0.0, 0.35, 0.8])
def test_the_banded_estimate_is_the_dense_definition(rng, rho):
    """rho from lag sums (no n x n matrix) against the traces of the definition, on uneven
    series of marks in any row order and a Jacobian with columns of very different scales."""
    groups = np.repeat(np.arange(4), [13, 9, 2, 20])
    t = np.concatenate([rng.permutation(k).astype(float) for k in (13, 9, 2, 20)])
    model = AR1(groups, t)
    offsets = (groups[:, None] == np.arange(4)[None, :]).astype(float)
    J = np.column_stack([offsets, 1e-6 * t, 1e4 * np.sin(t / 3.0)])
    target = _dense_expected(model, J, rho)
    found = model._estimate_given_fit(target, J)
    if rho == 0.0:
        assert found == 0.0 or _dense_expected(model, J, found) == pytest.approx(target, abs=1e-9)
    else:
        assert found == pytest.approx(rho, abs=1e-5)


def test_whitening_makes_ar1_errors_independent(rng):
    e = _ar1(rng, 300, 13, 0.7)
    groups, t, perm = _model(300, 13, rng)
    model = AR1(groups, t)
    model.rho = 0.7
    w = model.whiten(e.ravel()[perm])
    assert abs(model.lag1(w) + 1 / 13) < 0.04  # 0, less the bias -1/n of removing means
    assert np.var(w) == pytest.approx(1 - 0.7**2, rel=0.1)  # the innovations' variance
    assert model.log_term() == pytest.approx(-300 * np.log(1 - 0.49))


def test_whitening_a_matrix_acts_on_each_column():
    model = AR1(np.array([0, 0, 0, 1, 1]), np.array([0.0, 1, 2, 0, 1]))
    model.rho = 0.5
    J = np.arange(10.0).reshape(5, 2)
    W = np.column_stack([model.whiten(J[:, 0]), model.whiten(J[:, 1])])
    np.testing.assert_allclose(model.whiten(J), W)
    np.testing.assert_allclose(
        model.whiten(np.array([1.0, 1, 1, 2, 2])), [np.sqrt(0.75), 0.5, 0.5, 2 * np.sqrt(0.75), 1]
    )


def test_estimate_is_clipped_to_the_model():
    model = AR1(np.zeros(50, dtype=int), np.arange(50.0))
    assert model.estimate(np.sin(np.arange(50) / 20.0)) == RHO_MAX  # a smooth trend
    assert model.estimate(np.tile([1.0, -1.0], 25)) == 0.0  # anti-correlated


def test_runs_test_sees_long_runs_and_not_noise(rng):
    trend = [np.sin(np.linspace(0, 3, 13)) - 0.3 for _ in range(10)]
    assert runs_test([np.sign(s) for s in trend])[2] < 1e-4
    ps = [runs_test([np.sign(rng.normal(size=13)) for _ in range(10)])[2] for _ in range(400)]
    assert 0.02 < np.mean(np.array(ps) < 0.05) < 0.1  # about its level under independence


def test_diagnostics_of_whitened_ar1_residuals_show_no_misfit(rng):
    e = _ar1(rng, 20, 13, 0.7)
    groups, t, perm = _model(20, 13, rng)
    model = AR1(groups, t)
    model.rho = model.estimate(e.ravel()[perm])
    d = diagnostics(model, model.whiten(e.ravel()[perm]))
    assert d["runs_p"] > 0.01 and abs(d["lag1"]) < 0.2
