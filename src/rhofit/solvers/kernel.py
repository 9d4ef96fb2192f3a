r"""Compiled modal kernel of the Maxwell bar on glass (numba): plain arrays in, series out.

The same solution as :mod:`rhofit.solvers.exact` and :mod:`rhofit.solvers.modal` (their
module docstrings hold the model; seed Suppl. Note eq. 1.3, 1.5–1.7 with the motor stress of
Fig. 2), written as scalar loops over the modes, so that a solve builds no objects and no
(time, mode) arrays. On glass (friction, no springs, :math:`l_p = 0`) each mode

.. math::

    k_n = (n + \tfrac12)\pi/L\ \text{(free end)}\ \text{or}\ n\pi/L\ \text{(fixed)},\qquad
    A_n = 1 + \ell^2 k_n^2,\quad B_n = \tau,\quad \lambda_n = A_n/B_n,\quad
    \beta_n = 1 - \lambda_n\tau,

obeys :math:`z_n' = -\lambda_n z_n + \beta_n s_n`, :math:`a_n = (\tau s_n + z_n)/B_n`,
with :math:`s_n = p_n\sigma_{out} + q_n\sigma_0(t)`, solved in closed form over each segment
between the protocol's break points (where :math:`\sigma_0 = c_0 + \sum_m c_m
e^{-\mu_m (t - t_0)}`, one exponential per pulse that has started):

.. math::

    z(T) = e^{-\lambda T} z_0 + \beta (p\sigma_{out} + q c_0)\,\Phi_0(T)
        + \sum_m \beta q c_m\,\Phi(\lambda, \mu_m, T),\qquad
    \Phi(\lambda, \mu, T) = \int_0^T e^{-\lambda(T - r)} e^{-\mu r}\,dr,

and its time integral with :math:`\Psi = \int_0^T \Phi`. Every mode takes the stable forms
of :func:`rhofit.solvers.modal.coefficients_general` (divided differences when
:math:`|\lambda - \mu| T` is small), so no rate near a pulse's needs another path: the
kernel is resonance-safe by construction. Observables and the truncation rule are those of
:func:`rhofit.solvers.exact.solve_exact`: the series with N modes against its first N/2,
N doubled from 64 until they agree to ``tol`` relative to each observable's largest
magnitude (only the new modes are added).

numba compiles the functions on their first call and caches the machine code beside this
file (``cache=True``): a fresh clone pays the compile once (a few seconds), later processes
load it. numba is imported when a kernel is first asked for, so ``import rhofit`` does not
pay for it. :func:`rhofit.solvers.exact.solve_exact` keeps the NumPy path as the kernel's
test oracle (``SolverOptions(kernel=False)``).
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

__all__ = ["glass_solve", "glass_kernel"]

_N0 = 64  # first truncation, as solvers.exact
_SMALL = 0.1  # below this argument the direct formulas lose digits: use the stable ones


def _h(x):
    """(1 - e^-x)/x, 1 at 0, for x >= 0 (modal._h)."""
    if x > 1e-8:
        return -math.expm1(-x) / x
    return 1.0 - 0.5 * x


def _simplex(a, b):
    r""":math:`\iint_{s_1+s_2\le1} e^{-a s_1 - b s_2}` for a, b >= 0 (modal._simplex)."""
    m, big = min(a, b), max(a, b)
    if big < 1e-2:  # sum_{j,k} (-a)^j (-b)^k / (j + k + 2)!, to total order 6
        x, y = -a, -b
        acc, hm_prev, hm, fact = 0.5, 1.0, x + y, 2.0
        for order in range(1, 7):
            fact *= order + 2
            acc += hm / fact
            hm_prev, hm = hm, (x + y) * hm - x * y * hm_prev
        return acc
    return (_h(m) - math.exp(-m) * _h(big - m)) / big


def _psi0(lam, T, phi0):
    r""":math:`\int_0^T \Phi_0 = \int_0^T (1 - e^{-\lambda r})/\lambda\,dr`."""
    x = lam * T
    if x > _SMALL:
        return (T - phi0) / lam
    # T^2 sum_j (-x)^j / (j + 2)!, to rounding for x <= 0.1
    acc, term = 0.0, 0.5
    for j in range(12):
        acc += term
        term *= -x / (j + 3)
    return T * T * acc


def _conv(lam, mu, T, E, emu):
    r""":math:`\Phi(\lambda, \mu, T)`; ``E`` = :math:`e^{-\lambda T}`, ``emu`` likewise of mu."""
    d = lam - mu
    if abs(d) * T > _SMALL:
        return (emu - E) / d
    return T * math.exp(-min(lam, mu) * T) * _h(abs(d) * T)


def _conv2(lam, mu, T, F, phi):
    r""":math:`\Psi = \int_0^T \Phi`; ``F`` = :math:`\int_0^T e^{-\mu r} dr`."""
    if lam * T > _SMALL:
        return (F - phi) / lam
    return T * T * _simplex(mu * T, lam * T)


def _segments(on, off, sa, ta, tr, sr, t_end):
    """Break points below t_end and, per segment, c_0 and (mu_m, c_m) per pulse (0: not on).

    The expressions of :meth:`rhofit.models.protocol.StressProtocol.segments`; a pulse that
    has not started has amplitude 0 and adds nothing.
    """
    P = on.size
    pts = np.empty(2 * P + 1)
    pts[0] = 0.0
    pts[1 : P + 1] = on
    pts[P + 1 :] = off
    pts = np.unique(pts)
    n_in = 0
    for b in pts:
        if b < t_end:
            n_in += 1
    starts = pts[:n_in].copy()
    nseg = n_in
    C0 = np.zeros(nseg)
    MU = np.ones((nseg, max(P, 1)))
    AM = np.zeros((nseg, max(P, 1)))
    for s in range(nseg):
        t0 = starts[s]
        for i in range(P):
            if t0 < on[i]:
                continue
            if t0 < off[i]:  # rising
                C0[s] += sa[i]
                mu = 1.0 / ta[i]
                MU[s, i] = mu
                AM[s, i] = -sa[i] * math.exp(-(t0 - on[i]) * mu)
            else:  # relaxing
                s_off = sa[i] * -math.expm1(-(off[i] - on[i]) / ta[i])
                C0[s] += sr[i]
                mu = 1.0 / tr[i]
                MU[s, i] = mu
                AM[s, i] = (s_off - sr[i]) * math.exp(-(t0 - off[i]) * mu)
    return starts, C0, MU, AM


def _pulse_samples(t, on, off, sa, ta, tr, sr):
    r""":math:`\sigma_0`, its integral and its left rate at t (the Pulse expressions)."""
    nt, P = t.size, on.size
    sig, isig, dsig = np.zeros(nt), np.zeros(nt), np.zeros(nt)
    for i in range(P):
        s_off = sa[i] * -math.expm1(-(off[i] - on[i]) / ta[i])
        drop = s_off - sr[i]
        for j in range(nt):
            a = min(max(t[j] - on[i], 0.0), off[i] - on[i])
            b = max(t[j] - off[i], 0.0)
            ea, eb = -a / ta[i], -b / tr[i]
            rise_e, fall_e = math.expm1(ea), math.expm1(eb)
            sig[j] += -sa[i] * rise_e + drop * fall_e
            isig[j] += sa[i] * (a + ta[i] * rise_e) + (sr[i] * b - drop * tr[i] * fall_e)
            if t[j] > on[i] and t[j] <= off[i]:
                dsig[j] += (sa[i] / ta[i]) * math.exp(ea)
            elif t[j] > off[i]:
                dsig[j] -= (drop / tr[i]) * math.exp(eb)
    return sig, isig, dsig


def _mode(n, L, l0, free_end, tau, ell):
    """k, p, q, A, B, lambda, beta of mode n on glass (transfer.wavenumbers, modal.Modes)."""
    if free_end:
        k = (n + 0.5) * math.pi / L
        norm = L / 2
    else:
        k = n * math.pi / L
        norm = L if n == 0 else L / 2
    if k > 0:
        p, q = math.sin(k * L) / k / norm, math.sin(k * l0) / k / norm
    else:
        p, q = L / norm, l0 / norm
    A = 1.0 + (ell * k) ** 2
    B = tau
    lam = A / B
    return k, p, q, A, B, lam, 1.0 - lam * tau


def _add_modes(n0, n1, g, lay, t, x, xp, want_u, want_v, S, IS, St, ST, keep, ka, kia):
    """Add the modes n0 <= n < n1 to the sums S, IS, St (at x) and ST (at xp).

    ``g``: the parameters of :func:`_glass_solve`; ``lay``: the time layout of
    :func:`_layout`. With ``keep``, the coefficients a_n and their integrals are written to
    column n of ``ka`` and ``kia``.
    """
    L, l0, free_end, tau, ell, s_out, history = g[0], g[1], g[2] > 0, g[3], g[4], g[5], g[6]
    starts, C0, MU, AM, seg_of, first, T_out, T_end, EMU, FF, EMU_end, FF_end = lay
    nt, nseg, P = t.size, starts.size, AM.shape[1]
    need_int = want_u
    a = np.empty(nt)
    ia = np.empty(nt)
    da = np.empty(nt)
    sk, ck = np.empty(x.size), np.empty(xp.size)
    for n in range(n0, n1):
        k, p, q, A, B, lam, beta = _mode(n, L, l0, free_end, tau, ell)
        if history == 0.0 or s_out == 0.0:
            z0 = 0.0
        elif math.isinf(history):
            z0 = beta * p * s_out / lam
        else:
            z0 = beta * p * s_out * (-math.expm1(-lam * history) / lam)
        Is0, Iz0 = 0.0, 0.0
        for sgi in range(nseg):
            const = p * s_out + q * C0[sgi]
            last = sgi == nseg - 1
            lo, hi = first[sgi], first[sgi + 1]
            for r in range(lo, hi + (0 if last else 1)):
                at_end = r == hi
                T = T_end[sgi] if at_end else T_out[r]
                em = math.expm1(-lam * T)
                E = 1.0 + em
                phi0 = -em / lam  # lam > 0 on glass
                z = E * z0 + beta * const * phi0
                s = const
                ds = 0.0
                Is = Is0 + const * T
                Iz = 0.0
                if need_int:
                    Iz = Iz0 + z0 * phi0 + beta * const * _psi0(lam, T, phi0)
                for m in range(P):
                    c = AM[sgi, m]
                    if c == 0.0:
                        continue
                    mu = MU[sgi, m]
                    emu = EMU_end[sgi, m] if at_end else EMU[r, m]
                    F = FF_end[sgi, m] if at_end else FF[r, m]
                    amp = q * c
                    phi = _conv(lam, mu, T, E, emu)
                    z += beta * amp * phi
                    s += amp * emu
                    ds -= amp * mu * emu
                    Is += amp * F
                    if need_int:
                        Iz += beta * amp * _conv2(lam, mu, T, F, phi)
                if at_end:
                    z0, Is0, Iz0 = z, Is, Iz
                else:
                    a[r] = (tau * s + z) / B
                    da[r] = (s - A * a[r] + tau * ds) / B
                    ia[r] = (tau * Is + Iz) / B
        if keep:
            ka[:, n] = a
            kia[:, n] = ia
        for j in range(xp.size):
            ck[j] = math.cos(k * xp[j])
        for j in range(x.size):
            sk[j] = math.sin(k * x[j]) / k if k > 0 else x[j]
        for r in range(nt):
            for j in range(xp.size):
                ST[r, j] += a[r] * ck[j]
            if want_u:
                for j in range(x.size):
                    S[r, j] += a[r] * sk[j]
                    IS[r, j] += ia[r] * sk[j]
            if want_v:
                for j in range(x.size):
                    St[r, j] += da[r] * sk[j]


def _layout(t, on, off, sa, ta, tr, sr):
    """The segments, each output time's segment and time into it, and the pulses'
    exponentials e^{-mu T} and integrals T h(mu T) at the output times and segment ends."""
    t_end = t[-1] if t[-1] > 0 else 1.0
    starts, C0, MU, AM = _segments(on, off, sa, ta, tr, sr, t_end)
    nseg, P, nt = starts.size, AM.shape[1], t.size
    seg_of = np.empty(nt, np.int64)
    for r in range(nt):  # a time on a break point (t > 0) belongs to the segment before it
        s = np.searchsorted(starts, t[r], side="left") - 1
        seg_of[r] = min(max(s, 0), nseg - 1)
    first = np.zeros(nseg + 1, np.int64)  # the output rows of segment s: first[s]:first[s + 1]
    for s in range(nseg + 1):
        first[s] = np.searchsorted(seg_of, s, side="left")
    T_out = np.empty(nt)
    for r in range(nt):
        T_out[r] = t[r] - starts[seg_of[r]]
    T_end = np.zeros(nseg)
    for s in range(nseg - 1):
        T_end[s] = starts[s + 1] - starts[s]
    EMU, FF = np.zeros((nt, P)), np.zeros((nt, P))
    EMU_end, FF_end = np.zeros((nseg, P)), np.zeros((nseg, P))
    for m in range(P):
        for r in range(nt):
            mu, T = MU[seg_of[r], m], T_out[r]
            EMU[r, m] = math.exp(-mu * T)
            FF[r, m] = T * _h(mu * T)
        for s in range(nseg):
            mu, T = MU[s, m], T_end[s]
            EMU_end[s, m] = math.exp(-mu * T)
            FF_end[s, m] = T * _h(mu * T)
    return starts, C0, MU, AM, seg_of, first, T_out, T_end, EMU, FF, EMU_end, FF_end


def _observables(tau, ceta, at_rest, t, x, xp, want_v, S, IS, St, ST, m, im, mt, u, v, sig):
    """u, v and the stress from the sums (solvers.base: c eta u = tau (S - M) + int (S - M),
    after a history less its value at t = 0; v its left time derivative)."""
    nt = t.size
    for j in range(xp.size):
        for r in range(nt):
            sig[r, j] = ST[r, j]
    for j in range(x.size):
        ref = 0.0 if at_rest else S[0, j] - m[0, j]
        for r in range(nt):
            d = S[r, j] - m[r, j]
            u[r, j] = (tau * (d - ref) + (IS[r, j] - im[r, j])) / ceta
            if want_v:
                v[r, j] = (tau * (St[r, j] - mt[r, j]) + d) / ceta


def _worst(full, part, later):
    """Largest |full - part| over the rows ``later``, relative to the largest |full| there."""
    scale, diff = 0.0, 0.0
    for r in range(full.shape[0]):
        if not later[r]:
            continue
        for j in range(full.shape[1]):
            scale = max(scale, abs(full[r, j]))
            diff = max(diff, abs(full[r, j] - part[r, j]))
    return diff / scale if scale > 0.0 else 0.0


def _glass_solve(g, pulses, t, later, x, xp, want_v, tol, max_modes, keep):
    """The truncation loop of solvers.exact._converge on glass (module doc).

    ``g`` = (L, l0, free end (1) or fixed (0), tau, ell, s_out, history, c eta), floats;
    ``pulses``: (P, 6), one row (t_on, t_off, sigma_act, tau_act, tau_rel, sigma_rel) per
    pulse, sorted; ``t`` sorted and unique (with t = 0 after a history); ``later``: the rows the
    rule compares; ``x``, ``xp`` >= 0. Returns u, v, the stress, the modes N, the estimated
    error and, with ``keep``, the coefficients a_n and their integrals of every mode,
    (n_t, N) each.
    """
    on, off, sa, ta, tr = pulses[:, 0], pulses[:, 1], pulses[:, 2], pulses[:, 3], pulses[:, 4]
    sr = pulses[:, 5]
    l0, tau, s_out, history, ceta = g[1], g[3], g[5], g[6], g[7]
    lay = _layout(t, on, off, sa, ta, tr, sr)
    nt, nx, nxp = t.size, x.size, xp.size
    want_u = nx > 0
    sig0, isig0, dsig0 = _pulse_samples(t, on, off, sa, ta, tr, sr)
    m = np.empty((nt, nx))
    im = np.empty((nt, nx))
    mt = np.empty((nt, nx))
    for j in range(nx):
        xin = min(x[j], l0)
        for r in range(nt):
            m[r, j] = s_out * x[j] + sig0[r] * xin
            im[r, j] = s_out * t[r] * x[j] + isig0[r] * xin
            mt[r, j] = dsig0[r] * xin
    at_rest = history == 0.0
    n = _N0
    cap = n if keep else 0
    ka, kia = np.empty((nt, cap)), np.empty((nt, cap))
    S, IS, St, ST = np.zeros((nt, nx)), np.zeros((nt, nx)), np.zeros((nt, nx)), np.zeros((nt, nxp))
    _add_modes(0, n // 2, g, lay, t, x, xp, want_u, want_v, S, IS, St, ST, keep, ka, kia)
    aS, aIS, aSt = np.zeros((nt, nx)), np.zeros((nt, nx)), np.zeros((nt, nx))
    aST = np.zeros((nt, nxp))
    _add_modes(n // 2, n, g, lay, t, x, xp, want_u, want_v, aS, aIS, aSt, aST, keep, ka, kia)
    pu, pv, ps = np.empty((nt, nx)), np.empty((nt, nx)), np.empty((nt, nxp))
    fu, fv, fs = np.empty((nt, nx)), np.empty((nt, nx)), np.empty((nt, nxp))
    while True:
        _observables(tau, ceta, at_rest, t, x, xp, want_v, S, IS, St, ST, m, im, mt, pu, pv, ps)
        S += aS
        IS += aIS
        St += aSt
        ST += aST
        _observables(tau, ceta, at_rest, t, x, xp, want_v, S, IS, St, ST, m, im, mt, fu, fv, fs)
        worst = max(_worst(fu, pu, later), _worst(fs, ps, later))
        if want_v:
            worst = max(worst, _worst(fv, pv, later))
        if worst <= tol or 2 * n > max_modes:
            return fu, fv, fs, n, worst, ka, kia
        aS[:] = 0.0
        aIS[:] = 0.0
        aSt[:] = 0.0
        aST[:] = 0.0
        if keep:  # room for the new modes' coefficients
            grown, grown_i = np.empty((nt, 2 * n)), np.empty((nt, 2 * n))
            grown[:, :n] = ka
            grown_i[:, :n] = kia
            ka, kia = grown, grown_i
        _add_modes(n, 2 * n, g, lay, t, x, xp, want_u, want_v, aS, aIS, aSt, aST, keep, ka, kia)
        n *= 2


_PY = {
    "_h": _h,
    "_simplex": _simplex,
    "_psi0": _psi0,
    "_conv": _conv,
    "_conv2": _conv2,
    "_segments": _segments,
    "_pulse_samples": _pulse_samples,
    "_mode": _mode,
    "_add_modes": _add_modes,
    "_layout": _layout,
    "_observables": _observables,
    "_worst": _worst,
    "_glass_solve": _glass_solve,
}


@cache
def glass_kernel():
    """The compiled :func:`_glass_solve` (numba, cached on disk; compiled on first use)."""
    import numba

    # compile the helpers first, each bound in this module's namespace, so that the callers
    # compiled after them call machine code
    for name, fn in _PY.items():
        globals()[name] = numba.njit(cache=True, error_model="numpy")(fn)
    return globals()["_glass_solve"]


def glass_solve(bar, protocol, t, later, x, xp, velocity: bool, tol: float, max_modes: int,
                keep: bool = False):  # fmt: skip
    """Call the compiled kernel for a Maxwell ``bar`` on glass and a ``protocol``; ``t``
    sorted and unique, ``x`` and ``xp`` >= 0 (see :func:`_glass_solve`)."""
    pulses = np.array(
        [
            [p.t_on_s, p.t_off_s, p.sigma_act_Pa, p.tau_act_s, p.tau_rel_s, p.sigma_rel_Pa]
            for p in protocol.pulses
        ]  # fmt: skip
    ).reshape(-1, 6)
    g = np.array([
        bar.L_um, bar.l0_um, 1.0 if bar.end == "free" else 0.0, bar.tau_s, bar.ell_um,
        protocol.sigma_out_Pa, protocol.history_s, bar.c * bar.eta_Pa_s,
    ])  # fmt: skip
    return glass_kernel()(g, pulses, t, later, x, xp, velocity, tol, max_modes, keep)
