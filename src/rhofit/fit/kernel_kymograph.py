r"""The kymograph objective's inner problem, compiled: the unit fields at the marks and the
Gauss–Newton solve of the reference positions and the linear stresses.

The readable NumPy version is :meth:`rhofit.fit.kymograph.KymographObjective._gauss_newton`
(with ``kernel=False``), the oracle these kernels are tested against
(tests/fit/test_kernel_kymograph.py). What they compute, with the notation of
:mod:`rhofit.fit.kymograph`:

- each unit field j at mark i (path p, time row r), from the arrays of
  :meth:`rhofit.solvers.fields.ModalField.kernel_arrays`,

  .. math::

      U_j = \operatorname{sgn} X_p \Bigl[\sum_n P_{j,rn}\,\frac{\sin k_n|X_p|}{k_n}
            - \alpha_{j,r}|X_p| - \beta_{j,r}\min(|X_p|, l_0)
            + w_{j,r}\,e^{(|X_p| - L)/\ell}\,\frac{1 - e^{-2|X_p|/\ell}}{1 + e^{-2L/\ell}}\Bigr],

  and its strain :math:`\partial_X U_j` likewise (cos, 1, the step at :math:`l_0`, and the
  steady flow's :math:`(1 + e^{-2|X|/\ell})/\ell`), 0 on the rows at rest at t = 0;
- the model :math:`u = \sum_j (w^0_j + \sum_c W_{cj} s_c)\,U_j`: ``w0`` the held and
  constant stresses with their dependents, ``Wf`` the free ones' columns (a stress fixed
  proportional to the scale stress is in the scale's row);
- Gauss–Newton on the whitened residuals :math:`W(x - X_p - u)` with each :math:`X_p`
  eliminated in closed form and the :math:`s_c` kept within their bounds by an active set,
  the steps, tolerances and order of operations of the NumPy version.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from rhofit.solvers.compile import jit

__all__ = ["compiled", "warm"]

_EPS = 2.220446049250313e-16  # float64's machine epsilon
_RESYNC = 32  # modes between fresh sin and cos in _trig's recurrence


def _trig(k, nmax, X, sk, ck):
    """sin(k_n |X_p|)/k_n (|X_p| where k = 0) and cos(k_n |X_p|), (nmax, paths).

    The wave numbers are evenly spaced, k_n = k_0 + n dk: the angles of one point advance by
    a rotation of dk |X| (two products each), formed afresh from sin and cos every
    ``_RESYNC`` modes so that the rounding of the recurrence stays below 1e-14."""
    uniform = nmax > 1
    if uniform:
        dk = k[1] - k[0]
        for n in range(nmax):
            if abs(k[n] - (k[0] + n * dk)) > 1e-12 * abs(k[n]):
                uniform = False
                break
    for j in range(X.size):
        xs = abs(X[j])
        if uniform:
            sd, cd = math.sin(dk * xs), math.cos(dk * xs)
        sn, cn = 0.0, 0.0
        for n in range(nmax):
            if not uniform or n % _RESYNC == 0:
                kx = k[n] * xs
                sn, cn = math.sin(kx), math.cos(kx)
            else:
                sn, cn = sn * cd + cn * sd, cn * cd - sn * sd
            sk[n, j] = sn / k[n] if k[n] > 0 else xs
            ck[n, j] = cn


def _marks(P, nk, k, alpha, beta, stv, at0, ell, cosh_l, L, l0, X, ti, p, want_e, U, E):
    """Every unit field and its strain at the marks (module docstring), U and E (F, n)."""
    F, nmax = P.shape[0], P.shape[2]
    sk, ck = np.empty((nmax, X.size)), np.empty((nmax, X.size))
    _trig(k, nmax, X, sk, ck)
    for i in range(ti.size):
        r, j = ti[i], p[i]
        xs = abs(X[j])
        sg = -1.0 if X[j] < 0 else 1.0
        inside = 1.0 if xs < l0 else 0.0
        for f in range(F):
            if at0[f, r]:
                U[f, i] = 0.0
                if want_e:
                    E[f, i] = 0.0
                continue
            u = 0.0
            e = 0.0
            for n in range(nk[f]):
                u += P[f, r, n] * sk[n, j]
                if want_e:
                    e += P[f, r, n] * ck[n, j]
            u -= alpha[f, r] * xs + beta[f, r] * min(xs, l0)
            e -= alpha[f, r] + beta[f, r] * inside
            if stv[f, r] != 0.0:
                near = math.exp((xs - L) / ell[f]) / cosh_l[f]
                back = -2.0 * xs / ell[f]
                u += stv[f, r] * near * -math.expm1(back)
                e += stv[f, r] / ell[f] * near * (1.0 + math.exp(back))
            U[f, i] = sg * u
            if want_e:
                E[f, i] = e


def _whiten(v, rho, prev, first, out):
    """W v of one vector (noise.AR1.whiten: Prais–Winsten within each path)."""
    if rho == 0.0:
        out[:] = v
        return
    c = math.sqrt(1.0 - rho * rho)
    for i in range(v.size):
        out[i] = c * v[i] if first[i] else v[i] - rho * v[prev[i]]


def _step(dudx, A, r, p, m, rho, prev, first, dX):
    """The Gauss–Newton step (KymographObjective._step): dX into ``dX``, ds returned."""
    n, q = A.shape
    c, wr = np.empty(n), np.empty(n)
    _whiten(dudx, rho, prev, first, c)
    _whiten(r, rho, prev, first, wr)
    cc, cr = np.zeros(m), np.zeros(m)
    for i in range(n):
        cc[p[i]] += c[i] * c[i]
        cr[p[i]] += c[i] * wr[i]
    inv = np.empty(m)
    for j in range(m):
        inv[j] = 1.0 / cc[j] if cc[j] > 0 else 0.0
    if q == 0:
        for j in range(m):
            dX[j] = cr[j] * inv[j]
        return np.empty(0)
    wa = np.empty((n, q))
    col, wcol = np.empty(n), np.empty(n)
    for k in range(q):
        for i in range(n):
            col[i] = A[i, k]
        _whiten(col, rho, prev, first, wcol)
        for i in range(n):
            wa[i, k] = wcol[i]
    ca = np.zeros((m, q))
    for i in range(n):
        for k in range(q):
            ca[p[i], k] += c[i] * wa[i, k]
    M, b = np.empty((n, q)), np.empty((n, 1))
    for i in range(n):
        j = p[i]
        for k in range(q):
            M[i, k] = wa[i, k] - c[i] * (ca[j, k] * inv[j])
        b[i, 0] = wr[i] - c[i] * (cr[j] * inv[j])
    # numpy's rcond=None: machine precision times the larger dimension
    ds = np.linalg.lstsq(M, b, rcond=_EPS * max(n, q))[0][:, 0].copy()
    for j in range(m):
        acc = cr[j]
        for k in range(q):
            acc -= ca[j, k] * ds[k]
        dX[j] = acc * inv[j]
    return ds


def _bounded(dudx, A, r, s, ds, lo, hi, p, m, rho, prev, first, dX):
    """The step with every s_c it would take past a bound held there, the rest solved again
    (KymographObjective._bounded)."""
    q = s.size
    npast = 0
    for k in range(q):
        if s[k] + ds[k] < lo[k] or s[k] + ds[k] > hi[k]:
            npast += 1
    if npast == 0:
        return ds
    n = r.size
    rest = np.empty(q - npast, np.int64)
    d_held = np.empty(q)
    r2 = r.copy()
    nr = 0
    for k in range(q):
        d_held[k] = min(max(s[k] + ds[k], lo[k]), hi[k]) - s[k]
        if s[k] + ds[k] < lo[k] or s[k] + ds[k] > hi[k]:
            for i in range(n):
                r2[i] -= A[i, k] * d_held[k]
        else:
            rest[nr] = k
            nr += 1
    A_rest = np.empty((n, nr))
    for k in range(nr):
        for i in range(n):
            A_rest[i, k] = A[i, rest[k]]
    d_rest = _step(dudx, A_rest, r2, p, m, rho, prev, first, dX)
    out = d_held.copy()
    for k in range(nr):
        out[rest[k]] = d_rest[k]
    return out


def _gauss_newton(P, nk, k, alpha, beta, stv, at0, ell, cosh_l, L, l0, ti, p, x_obs, X0, s0,
                  lo, hi, w0, Wf, rho, prev, first):  # fmt: skip
    """The inner solve (module docstring): X, s, the iterations (-1: a residual or a strain
    is not finite), 1 + du/dX and the free columns A at the last iterate before its step
    (the inner Jacobian's), and the unit fields U (F, n) at the solution."""
    F, n, m, q = P.shape[0], ti.size, X0.size, Wf.shape[0]
    X = X0.copy()
    s = s0.copy()
    U, E = np.empty((F, n)), np.empty((F, n))
    A, r, dudx = np.zeros((n, q)), np.empty(n), np.empty(n)
    dX, X_new, s_new = np.empty(m), np.empty(m), np.empty(q)
    iterations = 0
    for _ in range(30):
        iterations += 1
        _marks(P, nk, k, alpha, beta, stv, at0, ell, cosh_l, L, l0, X, ti, p, True, U, E)
        finite = True
        for i in range(n):
            off, eoff = 0.0, 0.0
            for f in range(F):
                off += w0[f] * U[f, i]
                eoff += w0[f] * E[f, i]
            u, e = off, 1.0 + eoff
            for c in range(q):
                a_u, a_e = 0.0, 0.0
                for f in range(F):
                    a_u += Wf[c, f] * U[f, i]
                    a_e += Wf[c, f] * E[f, i]
                A[i, c] = a_u
                u += a_u * s[c]
                e += a_e * s[c]
            r[i] = x_obs[i] - X[p[i]] - u
            dudx[i] = e
            if not (math.isfinite(r[i]) and math.isfinite(e)):
                finite = False
        if not finite:
            return X, s, -1, dudx, A, U
        ds = _step(dudx, A, r, p, m, rho, prev, first, dX)
        if q > 0:
            ds = _bounded(dudx, A, r, s, ds, lo, hi, p, m, rho, prev, first, dX)
        big = 0.0
        for j in range(m):
            X_new[j] = min(max(X[j] + dX[j], -L), L)
            big = max(big, abs(X_new[j] - X[j]))
        done = big < 1e-5
        if q > 0:
            rel = 0.0
            for c in range(q):
                s_new[c] = min(max(s[c] + ds[c], lo[c]), hi[c])
                rel = max(rel, abs(s_new[c] - s[c]) / max(abs(s[c]), 1e-30))
            done = done and rel < 1e-5
            s[:] = s_new
        X[:] = X_new
        if done:
            break
    # the unit fields at the solution (the model and the Jacobian's columns)
    _marks(P, nk, k, alpha, beta, stv, at0, ell, cosh_l, L, l0, X, ti, p, False, U, E)
    return X, s, iterations, dudx, A, U


def _fields_at(P, nk, k, alpha, beta, stv, at0, ell, cosh_l, L, l0, X, ti, p):
    """The unit fields at the marks for the reference positions X, (F, n) (an entry point:
    :func:`_marks` is a callee of the solve too)."""
    U, E = np.empty((P.shape[0], ti.size)), np.empty((0, 0))
    _marks(P, nk, k, alpha, beta, stv, at0, ell, cosh_l, L, l0, X, ti, p, False, U, E)
    return U


_PY = {
    "_trig": _trig,
    "_marks": _marks,
    "_whiten": _whiten,
    "_step": _step,
    "_bounded": _bounded,
    "_gauss_newton": _gauss_newton,
    "_fields_at": _fields_at,
}


@cache
def compiled():
    """The compiled kernels (numba, cached on disk): ``gauss_newton`` and ``fields_at``."""
    import types

    jit(globals(), _PY)
    return types.SimpleNamespace(gauss_newton=globals()["_gauss_newton"],
                                 fields_at=globals()["_fields_at"])  # fmt: skip


def warm() -> None:
    """Compile both entry points (or load them from the disk cache) with one tiny call each,
    so that later processes, run in parallel, load them (as solvers.warm_kernels)."""
    ns = compiled()
    F, nt, n = 1, 2, 3
    P, nk, k = np.ones((F, nt, 2)), np.array([2], np.int64), np.array([0.5, 1.5])
    rows, at0 = np.zeros((F, nt)), np.zeros((F, nt), np.bool_)
    ell, cosh_l = np.ones(F), np.ones(F)
    ti, p = np.array([0, 1, 1], np.int64), np.array([0, 0, 1], np.int64)
    X = np.array([1.0, 2.0])
    ns.fields_at(P, nk, k, rows, rows, rows, at0, ell, cosh_l, 5.0, 1.0, X, ti, p)
    ns.gauss_newton(P, nk, k, rows, rows, rows, at0, ell, cosh_l, 5.0, 1.0, ti, p, np.ones(n),
                    X, np.array([0.1]), np.array([1e-3]), np.array([1e3]), np.zeros(F),
                    np.ones((1, F)), 0.0, np.full(n, -1), np.ones(n, np.bool_))  # fmt: skip
