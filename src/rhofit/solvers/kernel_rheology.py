r"""Compiled modal solution of the bar of any rheology (numba): :mod:`rhofit.solvers.rheology`.

Each mode n is driven by :math:`s_n = p_n\sigma_{out} + q_n\sigma_0(t)` through the partial
fractions of its transfer functions (:func:`rhofit.solvers.transfer.mode_transfer`, here
per mode, scalar):

.. math::

    a_n = h_\infty s_n + \sum_j h_j z_j, \qquad
    \varepsilon_n = g_\infty s_n + g_{int}\int_0^t s_n + \sum_j g_j z_j, \qquad
    z_j' = -\lambda_j z_j + s_n,

each filter :math:`z_j` solved by :func:`rhofit.solvers.kernel._coef_into` (the stable forms of
the Maxwell kernel, from the state after the history). The displacement's slowly
converging tail is the creep of the motor stress in closed form,
:math:`u = \sum_{n<N}\varepsilon_n \sin(k_n x)/k_n + (J/c) * (M_N - M)` with
:math:`J * \sigma = j_1\sigma + f_1\int\sigma + \eta_2^{-1}e^{-(E_2/\eta_2)t} * \sigma`
(the retarded element's filter of rate :math:`E_2/\eta_2` solved likewise). The truncation
rule is that of :mod:`rhofit.solvers.rheology`: N from 64, doubled until N and N/2 modes
agree to ``tol``.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from rhofit.models.bar import PJ_PER_PA_UM3
from rhofit.models.rheology import compliance
from rhofit.solvers import kernel as _k
from rhofit.solvers.compile import jit, plain

__all__ = ["rheology_solve"]


def _transfer(alpha, beta, c, j1, f1, kv, E2, eta2):
    """(lam, h, g) of the two poles, h_inf, g_inf, g_int of one mode (transfer.mode_transfer)."""
    A, B = alpha + j1, beta + f1
    lam = np.zeros(2)
    h = np.zeros(2)
    if not kv:
        h_inf = j1 / A
        if B > 0.0:
            lam[0] = B / A
            h[0] = (f1 * alpha - j1 * beta) / A**2
            H0 = f1 / B
        else:
            H0 = h_inf
    else:
        d2, d1, d0 = eta2 * A, E2 * A + eta2 * B + 1.0, E2 * B
        n2, n1, n0 = eta2 * j1, E2 * j1 + eta2 * f1 + 1.0, E2 * f1
        x, y = E2 * A, eta2 * B
        sq = math.sqrt(1.0 + 2.0 * (x + y) + (x - y) ** 2)
        quad = d2 > 0.0
        big = (d1 + sq) / (2.0 * d2) if quad else 0.0
        small = 2.0 * d0 / (d1 + sq) if quad else d0 / d1
        lam[0], lam[1] = small, big
        # residues N(-lam)/R'(-lam), N(-s) = (n2 s - n1) s + n0
        h[0] = ((n2 * small - n1) * small + n0) / (sq if quad else d1)
        h[1] = -((n2 * big - n1) * big + n0) / sq if quad else 0.0
        h_inf = n2 / d2 if quad else n1 / d1
        H0 = n0 / d0 if d0 > 0.0 else n1 / d1
    g = np.zeros(2)
    for j in range(2):
        if lam[j] > 0.0:
            g[j] = -(alpha - beta / lam[j]) * h[j] / c
        else:
            h[j] = 0.0
    return lam, h, g, h_inf, -alpha * h_inf / c, -beta * H0 / c


def _creep(r, lay, t, sig0, isig0, dsig0):
    """(J/c) * sigma_out and (J/c) * sigma_0 since the record's start and their rates
    (n_t, 2) (rheology._Problem._set_creep)."""
    c, j1, f1c, w, rho, s_out, history, rest = r[3], r[6], r[8], r[12], r[13], r[14], r[15], r[16]
    nt = t.size
    val, rate = np.zeros((nt, 2)), np.zeros((nt, 2))
    z, dummy = np.zeros((1, nt)), np.empty((1, nt))
    wgt = np.ones((1, lay[3].shape[1]))
    for j in range(2):
        if w > 0.0:
            pj, qj = (1.0, 0.0) if j == 0 else (0.0, 1.0)
            z0 = np.full(1, _k._initial(rho, 1.0, pj, s_out, history))
            sv = np.full(1, s_out)
            _k._coef(rho, 1.0, 1.0, 0.0, 0.0, pj, qj, sv, z0, wgt, lay, False, z, dummy, dummy)
        for i in range(nt):
            sig = s_out if j == 0 else sig0[i]
            isig = s_out * t[i] if j == 0 else isig0[i]
            dsig = 0.0 if j == 0 else dsig0[i]
            val[i, j] = j1 * sig + f1c * isig + w * z[0, i]
            rate[i, j] = j1 * dsig + f1c * sig + (w * (sig - rho * z[0, i]) if w > 0.0 else 0.0)
    if rest < 0.5:
        for i in range(nt - 1, -1, -1):
            val[i, 0] -= val[0, 0]
            val[i, 1] -= val[0, 1]
    return val / c, rate / c


def _add_modes(n0, n1, r, lay, t, x, xp, want_v, want_w, sig0, isig0, dsig0, sums, keep, ke):
    """Add the modes n0 <= n < n1 to ``sums`` = (S, P, Q, St at x; the stress at xp; W);
    with ``keep``, eps_n to column n of ``ke``."""
    L, l0, free_end, c, af, bf = r[0], r[1], r[2] > 0, r[3], r[4], r[5]
    j1, f1, kv, E2, eta2, s_out, history, rest = (
        r[6],
        r[7],
        r[9] > 0,
        r[10],
        r[11],
        r[14],
        r[15],
        r[16],
    )
    S, PP, QQ, St, ST, WW = sums
    nt = t.size
    zz, dummy = np.empty((1, nt)), np.empty((1, nt))
    Z = np.empty((2, nt))
    wgt = np.ones((1, lay[3].shape[1]))
    sv, z0 = np.full(1, s_out), np.empty(1)
    work, pw = _k._workspace(1, lay[3].shape[1])
    a, eps, deps = np.empty(nt), np.empty(nt), np.empty(nt)
    sk, ck = np.empty(x.size), np.empty(xp.size)
    for n in range(n0, n1):
        k, p, q = _k._mode(n, L, l0, free_end, 1.0, 0.0, 0.0)[:3]
        lam, h, g, h_inf, g_inf, g_int = _transfer(af * k * k, bf * k * k, c, j1, f1, kv, E2, eta2)
        for j in range(2):
            if lam[j] > 0.0:
                z0[0] = _k._initial(lam[j], 1.0, p, s_out, history)
                _k._coef_into(lam[j], 1.0, 1.0, 0.0, 0.0, p, q, sv, z0, wgt, lay, False, zz,
                              dummy, dummy, work, pw)  # fmt: skip
                Z[j] = zz[0]
            else:
                Z[j] = 0.0
        for i in range(nt):
            s = p * s_out + q * sig0[i]
            Is = p * (s_out * t[i]) + q * isig0[i]
            ds = q * dsig0[i]
            a[i] = h_inf * s + h[0] * Z[0, i] + h[1] * Z[1, i]
            eps[i] = g_inf * s + g_int * Is + g[0] * Z[0, i] + g[1] * Z[1, i]
            deps[i] = (g_inf * ds + g_int * s + g[0] * (s - lam[0] * Z[0, i])
                       + g[1] * (s - lam[1] * Z[1, i]))  # fmt: skip
        if rest < 0.5:
            for i in range(nt - 1, -1, -1):
                eps[i] -= eps[0]
        if keep:
            ke[:, n] = eps
        if want_w:
            w = k * k * (L / 2)
            for i in range(nt):
                WW[i, 0] += w * a[i] * a[i]
        for j in range(xp.size):
            ck[j] = math.cos(k * xp[j])
        for j in range(x.size):
            sk[j] = math.sin(k * x[j]) / k if k > 0 else x[j]
            PP[0, j] += p * sk[j]
            QQ[0, j] += q * sk[j]
        for i in range(nt):
            for j in range(xp.size):
                ST[i, j] += a[i] * ck[j]
            for j in range(x.size):
                S[i, j] += eps[i] * sk[j]
            if want_v:
                for j in range(x.size):
                    St[i, j] += deps[i] * sk[j]


def _observables(r, x, want_v, sums, cr, dcr, out):
    """u, v, the stress and W from the sums and the creep's tails (rheology._observables)."""
    l0, wfac = r[1], r[17]
    S, PP, QQ, St, ST, WW = sums
    u, v, sig, W = out
    nt = S.shape[0]
    for i in range(nt):
        for j in range(sig.shape[1]):
            sig[i, j] = ST[i, j]
        W[i, 0] = wfac * WW[i, 0]
    for j in range(x.size):
        tail_out, tail_in = PP[0, j] - x[j], QQ[0, j] - min(x[j], l0)
        for i in range(nt):
            u[i, j] = S[i, j] + cr[i, 0] * tail_out + cr[i, 1] * tail_in
            if want_v:
                v[i, j] = St[i, j] + dcr[i, 0] * tail_out + dcr[i, 1] * tail_in


def _rheology_solve(r, pulses, t, later_u, later_o, x, xp, want_v, want_w, tol, max_modes, keep):
    """The truncation loop of rheology._converge; ``r`` of :func:`parameters`. Returns u, v,
    the stress, W, N, the estimated error, with ``keep`` eps of every mode (n_t, N), and
    the creep (n_t, 2)."""
    lay = _k._layout(t, pulses)
    nt, nx, nxp = t.size, x.size, xp.size
    sig0, isig0, dsig0 = _k._pulse_samples(t, pulses)
    cr, dcr = _creep(r, lay, t, sig0, isig0, dsig0)
    sums = (np.zeros((nt, nx)), np.zeros((1, nx)), np.zeros((1, nx)), np.zeros((nt, nx)),
            np.zeros((nt, nxp)), np.zeros((nt, 1)))  # fmt: skip
    adds = (np.zeros((nt, nx)), np.zeros((1, nx)), np.zeros((1, nx)), np.zeros((nt, nx)),
            np.zeros((nt, nxp)), np.zeros((nt, 1)))  # fmt: skip
    n = 64
    ke = np.empty((nt, n if keep else 0))
    _add_modes(0, n // 2, r, lay, t, x, xp, want_v, want_w, sig0, isig0, dsig0, sums, keep, ke)
    _add_modes(n // 2, n, r, lay, t, x, xp, want_v, want_w, sig0, isig0, dsig0, adds, keep, ke)
    part = (np.empty((nt, nx)), np.empty((nt, nx)), np.empty((nt, nxp)), np.empty((nt, 1)))
    full = (np.empty((nt, nx)), np.empty((nt, nx)), np.empty((nt, nxp)), np.empty((nt, 1)))
    all_rows = np.ones(nt, np.bool_)
    while True:
        _observables(r, x, want_v, sums, cr, dcr, part)
        for i in range(6):
            sums[i][:] += adds[i]
        _observables(r, x, want_v, sums, cr, dcr, full)
        worst = max(_k._worst(full[0], part[0], later_u), _k._worst(full[2], part[2], later_o))
        if want_v:
            worst = max(worst, _k._worst(full[1], part[1], later_o))
        if want_w:
            worst = max(worst, _k._worst(full[3], part[3], all_rows))
        if worst <= tol or 2 * n > max_modes:
            return full[0], full[1], full[2], full[3][:, 0], n, worst, ke, cr
        for i in range(6):
            adds[i][:] = 0.0
        if keep:
            grown = np.empty((nt, 2 * n))
            grown[:, :n] = ke
            ke = grown
        _add_modes(n, 2 * n, r, lay, t, x, xp, want_v, want_w, sig0, isig0, dsig0, adds, keep,
                   ke)  # fmt: skip
        n *= 2


_PY = {
    "_transfer": _transfer,
    "_creep": _creep,
    "_add_modes": _add_modes,
    "_observables": _observables,
    "_rheology_solve": _rheology_solve,
}


@cache
def _compiled():
    _k.compiled()  # the helpers first: these functions call them as _k attributes
    jit(globals(), _PY, depends=(_k.__file__,))
    return globals()["_rheology_solve"]


def parameters(bar, protocol) -> np.ndarray:
    """The kernel's ``r``: (L, l0, free end, c, c/kN, c/gamma, j1, f1, the creep's f1,
    Kelvin-Voigt element (1/0), E2, eta2, its creep weight 1/eta2, rate E2/eta2, s_out,
    history, from rest (1/0), the energy factor)."""
    comp = compliance(bar)
    f1c, w, rho = comp.f1, 0.0, 0.0
    kv = comp.eta2 is not None
    if kv:
        if comp.E2 > 0.0:
            w, rho = 1.0 / comp.eta2, comp.E2 / comp.eta2
        else:
            f1c = f1c + 1.0 / comp.eta2
    gamma = bar.gamma_Pa_s_per_um2 if bar.has_friction else math.inf
    springs = bar.has_springs
    return np.array([
        bar.L_um, bar.l0_um, 1.0 if bar.end == "free" else 0.0, bar.c, bar.c / bar.kN,
        bar.c / gamma, comp.j1, comp.f1, f1c, 1.0 if kv else 0.0, comp.E2 if kv else 0.0,
        comp.eta2 if kv else 1.0, w, rho, protocol.sigma_out_Pa, protocol.history_s,
        1.0 if protocol.starts_at_rest else 0.0,
        bar.energy_factor() * PJ_PER_PA_UM3 if springs else 0.0,
    ])  # fmt: skip


def rheology_solve(bar, protocol, t, later_u, later_o, x, xp, velocity: bool, energy: bool,
                   tol: float, max_modes: int, keep: bool = False):  # fmt: skip
    """Call the compiled :func:`_rheology_solve` for a ``bar`` of any rheology; ``t`` sorted
    and unique (with t = 0 after a history), ``x`` and ``xp`` >= 0; ``later_u``,
    ``later_o``: the rows the rule compares for u and for the other observables."""
    r, pulses = parameters(bar, protocol), _k.pulse_rows(protocol)
    flags = (plain(later_u, np.bool_), plain(later_o, np.bool_))
    run = _compiled()
    return run(r, pulses, plain(t), *flags, plain(x), plain(xp), velocity, energy, tol,
               max_modes, keep)  # fmt: skip
