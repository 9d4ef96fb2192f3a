r"""The strain-energy objective's inner problem, compiled: the stresses of the quadratic form.

With :math:`G(t)` the energy's Gram matrix of the unit sources (times the observable's
share) and :math:`c` the stresses (σ_out, then each pulse's σ_act), the model is
:math:`W(t) = c^\top G(t)\,c` and :meth:`rhofit.fit.energy.EnergyObjective.profiled`
solves

.. math::

    \min_{c_{lo} \le c_{free} \le c_{hi},\; b}\ \lVert A(w - c^\top G c - b h)\rVert^2

by projected Gauss–Newton (the Jacobian :math:`\partial W/\partial c_i = 2 (G c)_i`, the
drift b h solved exactly at every step, A the AR(1) whitening): a step that does not
lower the RSS is halved, an amplitude at a bound whose step points out is held there and
the step solved again without it. :func:`_solve_amplitudes` is that loop of the NumPy
version, :meth:`~rhofit.fit.energy.EnergyObjective._solve_amplitudes` (its test oracle
with ``kernel=False``), step for step.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from rhofit.fit import kernel_kymograph as _kk
from rhofit.solvers.compile import jit

__all__ = ["compiled", "warm"]


def _residual(G, c, base, Gc, raw):
    """(G c)_j(t) into Gc (S, n) and the raw residuals w - c.G c into raw."""
    S, n = G.shape[0], G.shape[2]
    for j in range(S):
        for t in range(n):
            acc = 0.0
            for i in range(S):
                acc += c[i] * G[i, j, t]
            Gc[j, t] = acc
    for t in range(n):
        m = 0.0
        for j in range(S):
            m += c[j] * Gc[j, t]
        raw[t] = base[t] - m


def _rss(raw, hw, hh, drift, rho, prev, first, rw):
    """The whitened RSS, the best drift b h removed when it is fitted."""
    _kk._whiten(raw, rho, prev, first, rw)
    if drift:
        b = 0.0
        for t in range(raw.size):
            b += hw[t] * rw[t]
        b /= hh
        for t in range(raw.size):
            rw[t] -= b * hw[t]
    acc = 0.0
    for t in range(raw.size):
        acc += rw[t] * rw[t]
    return acc


def _solve_amplitudes(G, c0, free, c_lo, c_hi, base, h, drift, rho, prev, first):
    """The amplitudes and the RSS (module docstring; the NumPy version's loop)."""
    S, n, k = G.shape[0], G.shape[2], free.size
    q = k + (1 if drift else 0)
    hw, rw, rwt = np.empty(n), np.empty(n), np.empty(n)
    _kk._whiten(h, rho, prev, first, hw)
    hh = 0.0
    for t in range(n):
        hh += hw[t] * hw[t]
    c = c0.copy()
    for a in range(k):
        c[free[a]] = min(max(c[free[a]], c_lo[a]), c_hi[a])
    Gc, raw = np.empty((S, n)), np.empty(n)
    Gc_t, raw_t = np.empty((S, n)), np.empty(n)
    _residual(G, c, base, Gc, raw)
    rss = _rss(raw, hw, hh, drift, rho, prev, first, rwt)
    Jw, col, wcol = np.empty((n, q)), np.empty(n), np.empty(n)
    x, d, trial = np.empty(k), np.zeros(k), np.empty(S)
    use = np.empty(q, np.bool_)
    for _ in range(100):
        for a in range(q):  # the whitened Jacobian: 2 (G c)_free, then the drift's h
            for t in range(n):
                col[t] = 2.0 * Gc[free[a], t] if a < k else h[t]
            _kk._whiten(col, rho, prev, first, wcol)
            for t in range(n):
                Jw[t, a] = wcol[t]
        _kk._whiten(raw, rho, prev, first, rw)
        for a in range(k):
            x[a] = c[free[a]]
        use[:] = True
        for _ in range(k + 1):
            step = np.zeros(q)
            idx = np.nonzero(use)[0]
            m = idx.size
            if m:
                A = np.empty((n, m))
                for b in range(m):
                    A[:, b] = Jw[:, idx[b]]
                AtA, Atr = A.T @ A, A.T @ rw
                if not (np.isfinite(AtA).all() and np.isfinite(Atr).all()):
                    return c, math.nan  # as the NumPy loop ends: the caller names the cell
                try:  # normal equations: a handful of columns, solved at every step
                    sol = np.linalg.solve(AtA, Atr)
                except Exception:  # singular: the least-squares solution of least norm
                    sol = np.linalg.lstsq(A, rw, rcond=2.220446049250313e-16 * max(n, m))[0]
                for b in range(m):
                    step[idx[b]] = sol[b]
            stop = True
            for a in range(k):
                d[a] = step[a]
                out = (x[a] <= c_lo[a] and d[a] < 0) or (x[a] >= c_hi[a] and d[a] > 0)
                if out and use[a]:
                    stop = False
                    use[a] = False
            if stop:
                break
        moving = False
        for a in range(k):
            if abs(d[a]) > 1e-12 * x[a]:
                moving = True
        if not moving:  # converged: no step left to try
            break
        alpha, improved, rss_t = 1.0, False, 0.0
        while alpha > 1e-6:
            trial[:] = c
            for a in range(k):
                trial[free[a]] = min(max(x[a] + alpha * d[a], c_lo[a]), c_hi[a])
            _residual(G, trial, base, Gc_t, raw_t)
            rss_t = _rss(raw_t, hw, hh, drift, rho, prev, first, rwt)
            if rss_t <= rss:
                improved = True
                break
            alpha *= 0.5
        if not improved:
            break
        change = rss - rss_t
        moved = 0.0
        for a in range(k):
            moved = max(moved, abs(trial[free[a]] - x[a]) / x[a])
        c[:] = trial
        raw[:] = raw_t
        Gc[:, :] = Gc_t
        rss = rss_t
        if change <= 1e-13 * rss or moved <= 1e-12:
            break
    return c, rss


_PY = {"_residual": _residual, "_rss": _rss, "_solve_amplitudes": _solve_amplitudes}


@cache
def compiled():
    """The compiled kernel (numba, cached on disk): ``solve_amplitudes``."""
    import types

    _kk.compiled()  # _whiten first: these functions call it as an attribute of _kk
    jit(globals(), _PY, depends=(_kk.__file__,))
    return types.SimpleNamespace(solve_amplitudes=globals()["_solve_amplitudes"])


def warm() -> None:
    """Compile the entry point (or load it from the disk cache) with one tiny call."""
    G = np.ones((2, 2, 3))
    compiled().solve_amplitudes(G, np.ones(2), np.array([1], np.int64), np.array([0.1]),
                                np.array([10.0]), np.ones(3), np.ones(3), True, 0.0,
                                np.full(3, -1), np.ones(3, np.bool_))  # fmt: skip
