r"""Intervals widened where the error model is wrong: a sandwich covariance of the estimate.

The profile intervals hold if the residuals are what the error model says (AR(1) along
each series, :mod:`rhofit.fit.noise`). When the misfit test rejects that, the residuals keep
a correlation the model does not have, and model-conditional intervals are too narrow. For
such a fit every quantity's interval is widened by how much the estimate's variance under
the residuals' own correlation exceeds the model's (Eicker–Huber–White with the
heteroskedasticity-and-autocorrelation-consistent meat of Newey & West 1987).

At the estimate, with the whitened residuals :math:`r` (n) and their Jacobian :math:`J`
(n × p, the coordinates, log10; :func:`rhofit.fit.intervals.coordinate_jacobian`), and
:math:`A^{+}` the pseudo-inverse of :math:`J^TJ` (the directions the data see):

.. math::

    V_\mathrm{model} = s^2 A^{+}, \qquad s^2 = r^Tr/n, \qquad
    V_\mathrm{sandwich} = A^{+} M A^{+},

    M = \sum_\mathrm{series} \sum_{|l| \le L} \Bigl(1 - \frac{|l|}{L + 1}\Bigr)
        \sum_k g_k\, g_{k-l}^T, \qquad g_k = J_k^T r_k,

the scores :math:`g_k` in the order of the series (a kymograph's paths in time, a trace in
time; different series independent, as in the error model), Bartlett weights and the
bandwidth :math:`L = \lceil n_s^{1/2} \rceil` marks of a series of :math:`n_s` (at most
:math:`n_s - 1`; wider than the :math:`n_s^{1/3}` that minimises the meat's own error,
because the correlations a misfit leaves are slow: a trace's baseline wandering over tens
of frames). If the error model holds, :math:`M \approx s^2 A` and the two agree. For a
quantity :math:`c = a\cdot\theta` the widening is

.. math::

    \kappa = \max\Bigl(1, \sqrt{a^T V_\mathrm{sandwich} a \,/\, a^T V_\mathrm{model} a}\Bigr),

and its interval is stretched by :math:`\kappa` on the log scale about the estimate
(:func:`widen`; an open side stays open). A sandwich never narrows an interval here: it
is applied only where the test has already said the model's errors are wrong, and it is
itself noisy with few series. A widened interval that spans more than
``fit.identifiable_max_ratio`` is no longer ``identifiable``; a widening above
:data:`KAPPA_MAX` says the error model misses most of the scatter, and the quantity is
classed ``misfit``: its interval would be the sandwich's guess, not a measurement
(:func:`rhofit.fit.misfit.degraded` applies both).

Why a sandwich and not a moving-block bootstrap of the residuals: it needs no refits (one
Jacobian the profiles have already formed, against a few hundred fits), it is defined for a
kymograph's 13-mark paths where blocks of a few marks would cut the correlation it is meant
to keep, and what it widens is the curvature's interval the profiles' threshold is built
on. It corrects the variance for residual correlation and unequal scatter; it does not
correct a bias of a model that is wrong in shape, which is why a located misfit still
classes what it touches ``misfit`` (:mod:`rhofit.fit.misfit`).
"""

from __future__ import annotations

import math

import numpy as np

from rhofit.fit.profiles import Information

__all__ = ["KAPPA_MAX", "sandwich_widening", "widen"]

#: a widening above this (a variance nine times the model's) is no measurement
KAPPA_MAX = 3.0


def _bandwidth(n_s: int) -> int:
    return min(n_s - 1, math.ceil(n_s**0.5))


def _meat(g: np.ndarray, series: np.ndarray, order: np.ndarray) -> np.ndarray:
    """Newey–West sum of the scores ``g`` (n × p) within each series, in ``order``."""
    idx = np.lexsort((np.asarray(order, dtype=float), np.asarray(series).astype(str)))
    g, s = g[idx], np.asarray(series).astype(str)[idx]
    cuts = np.flatnonzero(s[1:] != s[:-1]) + 1
    M = np.zeros((g.shape[1], g.shape[1]))
    for block in np.split(g, cuts):
        M += block.T @ block
        L = _bandwidth(len(block))
        for lag in range(1, L + 1):
            C = block[lag:].T @ block[:-lag]
            M += (1.0 - lag / (L + 1.0)) * (C + C.T)
    return M


def sandwich_widening(
    J: np.ndarray, r: np.ndarray, series, order, weights: dict[str, np.ndarray | None]
) -> dict[str, float]:
    """κ of every quantity of ``weights`` (c = a . theta; module docstring), unclipped: NaN
    where c is not estimable from the data (or ``a`` is None)."""
    J, r = np.asarray(J, dtype=float), np.asarray(r, dtype=float)
    info = Information.of(J)
    s2 = float(r @ r) / r.size
    V_sand = info.plus @ _meat(J * r[:, None], series, order) @ info.plus
    out = {}
    for name, a in weights.items():
        a = None if a is None else np.asarray(a, dtype=float)
        v_model = math.nan if a is None else s2 * info.variance(a)
        if not 0 < v_model < math.inf:
            out[name] = math.nan
            continue
        out[name] = math.sqrt(max(float(a @ V_sand @ a), 0.0) / v_model)
    return out


def widen(value: float, lo: float, hi: float, kappa: float) -> tuple[float, float]:
    """The interval (lo, hi) of a positive ``value`` stretched by ``kappa`` on the log scale
    about the value; an open side (0, inf) stays open."""
    if not (value > 0 and math.isfinite(value)):
        return lo, hi
    lo_w = value * (lo / value) ** kappa if lo > 0 else lo
    hi_w = value * (hi / value) ** kappa if math.isfinite(hi) else hi
    return lo_w, hi_w
