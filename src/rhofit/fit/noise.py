r"""The error model of the data, and the diagnostics of the residuals it leaves.

Hand-marked paths do not have independent errors: a person clicking along a fibre drifts
to one side of it for several marks, and a strain-energy trace carries slow drifts of its
own. rhofit models this as an AR(1) process along each series (a kymograph path in time
order; the whole strain-energy trace),

.. math::

    e_1 \sim N(0, \sigma^2), \qquad e_k = \rho\, e_{k-1} + \sqrt{1 - \rho^2}\,\epsilon_k,

in the order of the marks along each series (their time order: a hand clicks along a path
in time, and the correlation is that of the hand, counted in marks, not in seconds). A
constant offset per path is absorbed by the path's reference position. The likelihood is
that of generalised least squares, with the Prais–Winsten transform :math:`W` (per
series :math:`(We)_1 = \sqrt{1-\rho^2}\,e_1`, :math:`(We)_k = e_k - \rho e_{k-1}`), which
makes the errors independent:

.. math::

    f = n \log(\mathrm{RSS}_W / n) - m \log(1 - \rho^2),
    \qquad \mathrm{RSS}_W = \lVert W r \rVert^2,

(:math:`-2\log L` with the noise variance profiled out, m series). :math:`\rho` is
estimated from the residuals of the independent-error fit (feasible GLS, Cochrane–Orcutt's
two steps): the pooled lag-1 autocorrelation, corrected for the share of the errors the fit
itself absorbed (given its Jacobian, :meth:`AR1.estimate`; without one, for the series
means alone: :math:`E\hat\rho \approx \rho - (1 + 3\rho)/n_s`, Marriott and Pope 1954),
clipped to [0, ``RHO_MAX``]; the fit is then refined under it and the profiles are walked
on the GLS likelihood.

Diagnostics (:func:`diagnostics`): on the whitened residuals, which are independent when
the model and its error model describe the record, (i) the pooled lag-1 autocorrelation,
two-sided, :math:`z = (r_1 + 1/n_s)\sqrt{n}` (corrected for the series means); (ii) the
Wald–Wolfowitz runs test of their signs, series by series and combined, one-sided (too few
runs: long stretches of one sign). Their Bonferroni-combined p-value ``misfit_p`` below
``fit.misfit_alpha`` marks a misfit: structure the error model does not explain, so the
model does not describe the record. A slow drift shows in both ways: unwhitened it gives
long runs; the AR(1) fit then takes a large rho, and the whitened residuals are
anti-correlated (over-differenced).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq
from scipy.special import ndtr  # the normal cdf (scipy.stats.norm's), without its import

__all__ = ["AR1", "RHO_MAX", "diagnostics", "runs_test"]

#: largest correlation the error model accepts; beyond it the residuals are structure
RHO_MAX = 0.9


class AR1:
    """AR(1) errors along series (``groups``, in the given ``order`` within each)."""

    def __init__(self, groups: np.ndarray, order: np.ndarray) -> None:
        groups = np.asarray(groups)
        idx = np.lexsort((np.asarray(order, dtype=float), groups))
        prev = np.full(groups.size, -1)
        same = groups[idx[1:]] == groups[idx[:-1]]
        prev[idx[1:][same]] = idx[:-1][same]
        self.prev = prev
        self.first = prev < 0
        self.n_series = int(np.count_nonzero(self.first))
        self.n = groups.size
        self.rho = 0.0
        self._idx = idx

    def whiten(self, v: np.ndarray) -> np.ndarray:
        """W v (v of shape (n,) or (n, k)), the Prais–Winsten transform; v itself if rho = 0."""
        if self.rho == 0.0:
            return v
        v = np.asarray(v, dtype=float)
        out = v.copy()
        rest = ~self.first
        out[rest] = v[rest] - self.rho * v[self.prev[rest]]
        out[self.first] = math.sqrt(1.0 - self.rho**2) * v[self.first]
        return out

    def log_term(self) -> float:
        """:math:`-m\\log(1 - \\rho^2)`, the determinant's part of -2 log L."""
        return -self.n_series * math.log(1.0 - self.rho**2) if self.rho else 0.0

    def lag1(self, r: np.ndarray) -> float:
        """Pooled lag-1 autocorrelation of ``r`` within the series (series means removed)."""
        r = np.asarray(r, dtype=float)
        groups = np.cumsum(self.first[self._idx]) - 1  # series label in sorted order
        rs = r[self._idx]
        means = np.bincount(groups, rs) / np.bincount(groups)
        c = rs - means[groups]
        same = groups[1:] == groups[:-1]
        den = float(c @ c)
        return float(np.sum(c[1:][same] * c[:-1][same]) / den) if den > 0 else 0.0

    def estimate(self, r: np.ndarray, jacobian: np.ndarray | None = None) -> float:
        r"""Bias-corrected rho from the residuals of the independent-error fit, clipped to
        [0, RHO_MAX] (module docstring).

        ``jacobian``: the residuals' derivatives in every fitted value (n x p, at the fit).
        With it the bias of the fit itself is corrected: least-squares residuals are
        :math:`r = (I - H)e`, H the projection onto the Jacobian's columns, so a fit that
        bends to the errors leaves residuals less correlated than the errors. rho is then the
        value whose expected pooled lag-1 autocorrelation of the residuals (series means
        removed, :meth:`lag1`) is the observed one,

        .. math:: E\hat r_1(\rho) \approx
            \frac{\operatorname{tr}(M^T A M \Sigma_\rho)}{\operatorname{tr}(M^T M \Sigma_\rho)},
            \qquad M = C(I - H),

        with C the removal of the series means, A the within-series lag-1 pairs and
        :math:`\Sigma_\rho` the AR(1) correlation (a ratio of two polynomials in rho,
        solved on [0, RHO_MAX]). Without it: Marriott and Pope's correction for the mean
        alone, which leaves rho too low when the model has other values to fit.
        """
        raw = self.lag1(r)
        n_s = self.n / max(self.n_series, 1)
        if n_s <= 3:
            return 0.0
        if jacobian is not None:
            return self._estimate_given_fit(raw, np.asarray(jacobian, dtype=float))
        corrected = (raw * n_s + 1.0) / (n_s - 3.0)
        return float(min(max(corrected, 0.0), RHO_MAX))

    def _estimate_given_fit(self, observed: float, J: np.ndarray) -> float:
        """rho whose expected lag-1 autocorrelation of the fit's residuals is ``observed``.

        The traces tr(B Sigma_rho) = sum_d s_d rho^d need only the sums s_d of B's entries
        over the pairs of marks d apart in one series (d <= _MAX_LAG: rho^d is negligible
        beyond), computed from the band of C and K = CAC (block diagonal) and the rank-p
        terms of P = QQ^T: O(n p _MAX_LAG), no n x n matrix.
        """
        idx = self._idx
        first = self.first[idx]
        label = np.cumsum(first) - 1  # the series of each mark, marks in series order
        sizes = np.diff(np.append(np.flatnonzero(first), self.n))
        Js = np.asarray(J, dtype=float)[idx]
        norms = np.linalg.norm(Js, axis=0)
        Js = Js[:, norms > 0] / norms[norms > 0]  # the rank cut must not depend on units
        if Js.shape[1]:
            u, sv, _ = np.linalg.svd(Js, full_matrices=False)
            Q = u[:, sv > sv.max() * 1e-9]
        else:
            Q = np.zeros((self.n, 0))
        D = int(min(sizes.max() - 1, _MAX_LAG))
        s0 = _projected_band(Q, label, sizes, D, _center, _band_center)
        s1 = _projected_band(
            Q, label, sizes, D, lambda v, lab: _center(_adjacent(_center(v, lab), lab), lab),
            _band_cac,
        )  # fmt: skip

        def expected(rho: float) -> float:
            powers = rho ** np.arange(D + 1)
            return float(s1 @ powers / (s0 @ powers))

        if observed <= expected(0.0):
            return 0.0
        if observed >= expected(RHO_MAX):
            return RHO_MAX
        return float(brentq(lambda rho: expected(rho) - observed, 0.0, RHO_MAX, xtol=1e-6))


#: the largest lag the estimate of rho sums (0.9**200 ~ 1e-9)
_MAX_LAG = 200


def _center(v: np.ndarray, label: np.ndarray) -> np.ndarray:
    """C v: each series' mean removed (v of marks in series order, columns kept)."""
    v2 = v.reshape(v.shape[0], -1)
    sums = np.zeros((label.max() + 1, v2.shape[1]))
    np.add.at(sums, label, v2)
    means = sums / np.bincount(label)[:, None]
    return (v2 - means[label]).reshape(v.shape)


def _adjacent(v: np.ndarray, label: np.ndarray) -> np.ndarray:
    """A v, A = half the within-series lag-1 pairs: (v_(k-1) + v_(k+1)) / 2 in a series."""
    v2 = v.reshape(v.shape[0], -1)
    out = np.zeros_like(v2)
    same = (label[1:] == label[:-1])[:, None]
    out[1:] += 0.5 * np.where(same, v2[:-1], 0.0)
    out[:-1] += 0.5 * np.where(same, v2[1:], 0.0)
    return out.reshape(v.shape)


def _lag_sums(U: np.ndarray, V: np.ndarray, label: np.ndarray, D: int) -> np.ndarray:
    """Sums over the ordered pairs (k, l) of one series |k - l| = d of (U V^T)_kl, d <= D."""
    out = np.empty(D + 1)
    out[0] = float(np.sum(U * V))
    for d in range(1, D + 1):
        same = label[:-d] == label[d:]
        out[d] = float(np.sum((U[:-d] * V[d:])[same]) + np.sum((V[:-d] * U[d:])[same]))
    return out


def _band_center(sizes: np.ndarray, D: int) -> np.ndarray:
    """Lag sums of C: 1 - 1/n_s on the diagonal, -1/n_s off it, within each series."""
    d = np.arange(D + 1)[:, None]
    n = sizes[None, :].astype(float)
    pairs = np.where(d == 0, n, 2.0 * np.maximum(n - d, 0.0))
    return np.sum(pairs * (np.where(d == 0, 1.0, 0.0) - 1.0 / n), axis=1)


def _band_cac(sizes: np.ndarray, D: int) -> np.ndarray:
    """Lag sums of K = C A C per series, K = A - (a 1^T + 1 a^T)/n + (1^T a) 1 1^T / n^2
    with a = A 1 (1 inside a series, 1/2 at its ends)."""
    out = np.zeros(D + 1)
    for n in sizes:
        if n < 2:
            continue
        a = np.ones(n)
        a[0] = a[-1] = 0.5
        total = a.sum()
        for d in range(min(D, n - 1) + 1):
            if d == 0:
                out[0] += -2.0 * total / n + n * total / n**2
                continue
            pair_a = float(np.sum(a[:-d] + a[d:]))
            out[d] += 2.0 * (-pair_a / n + (n - d) * total / n**2) + (
                2.0 * (n - 1) * 0.5 if d == 1 else 0.0
            )
    return out


def _projected_band(Q, label, sizes, D, apply_x, band_x) -> np.ndarray:
    """Lag sums of (I - P) X (I - P), P = Q Q^T, X symmetric and block diagonal:
    band(X) - 2 band(Q Y^T) + band(Q G Q^T), Y = X Q, G = Q^T Y."""
    out = band_x(sizes, D)
    if Q.shape[1] == 0:
        return out
    Y = apply_x(Q, label)
    G = Q.T @ Y
    return (
        out - _lag_sums(Q, Y, label, D) - _lag_sums(Y, Q, label, D) + _lag_sums(Q @ G, Q, label, D)
    )


def runs_test(signs_by_series: list[np.ndarray]) -> tuple[int, float, float]:
    """Wald–Wolfowitz runs of signs, combined over series: (runs, z, one-sided p).

    p is the probability of as few runs or fewer under independence (normal
    approximation of the summed counts); small p: long stretches of one sign.
    """
    runs, mean, var = 0, 0.0, 0.0
    for s in signs_by_series:
        s = s[s != 0]
        n1, n2 = int(np.sum(s > 0)), int(np.sum(s < 0))
        n = n1 + n2
        if n1 == 0 or n2 == 0 or n < 2:
            continue
        runs += 1 + int(np.count_nonzero(s[1:] != s[:-1]))
        mean += 2.0 * n1 * n2 / n + 1.0
        var += 2.0 * n1 * n2 * (2.0 * n1 * n2 - n) / (n**2 * (n - 1.0))
    if var <= 0:
        return runs, 0.0, 1.0
    z = (runs - mean) / math.sqrt(var)
    return runs, float(z), float(ndtr(z))


def diagnostics(model: AR1, residuals: np.ndarray) -> dict[str, float]:
    """Lag-1 autocorrelation and runs test of whitened residuals (module docstring)."""
    w = np.asarray(residuals, dtype=float)
    groups = np.cumsum(model.first[model._idx]) - 1
    ws = w[model._idx]
    series = [ws[groups == g] for g in np.unique(groups)]
    runs, z, p_runs = runs_test([np.sign(s) for s in series])
    lag1 = model.lag1(w)
    n_s = model.n / max(model.n_series, 1)
    z1 = (lag1 + 1.0 / n_s) * math.sqrt(model.n)
    p_lag = float(2.0 * ndtr(-abs(z1)))
    return {
        "lag1": lag1,
        "lag1_p": p_lag,
        "runs": runs,
        "runs_z": z,
        "runs_p": p_runs,
        "misfit_p": min(1.0, 2.0 * min(p_lag, p_runs)),
    }
