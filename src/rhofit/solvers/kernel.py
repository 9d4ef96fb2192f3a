r"""Compiled modal kernel of the 1D Maxwell bar (numba): plain arrays in, series out.

The same solution as :mod:`rhofit.solvers.exact` and :mod:`rhofit.solvers.modal` (their
module docstrings hold the model; seed Suppl. Note eq. 1.3–1.7 with the motor stress of
Fig. 2), written as scalar loops over the modes, so that a solve builds no objects and no
(time, mode) arrays. Each mode

.. math::

    k_n = (n + \tfrac12)\pi/L\ \text{(free end)}\ \text{or}\ n\pi/L\ \text{(fixed)},\qquad
    A_n = 1 + \ell^2 k_n^2,\quad B_n = \tau(1 + l_p^2 k_n^2),\quad \lambda_n = A_n/B_n,\quad
    \beta_n = 1 - \lambda_n\tau,

obeys :math:`z_n' = -\lambda_n z_n + \beta_n s_n`, :math:`a_n = (\tau s_n + z_n)/B_n`,
with :math:`s_n = p_n\sigma_{out} + q_n\sigma_0(t)`, solved in closed form over each segment
between the protocol's break points (where :math:`\sigma_0 = \sum_m c_{0,m} + c_m
e^{-\mu_m (t - t_0)}`, one constant and one exponential per pulse that has started):

.. math::

    z(T) = e^{-\lambda T} z_0 + \beta (p\sigma_{out} + q c_0)\,\Phi_0(T)
        + \sum_m \beta q c_m\,\Phi(\lambda, \mu_m, T),\qquad
    \Phi(\lambda, \mu, T) = \int_0^T e^{-\lambda(T - r)} e^{-\mu r}\,dr,

and its time integral with :math:`\Psi = \int_0^T \Phi`. Every mode takes the stable forms
of :func:`rhofit.solvers.modal.coefficients_general` (divided differences when
:math:`|\lambda - \mu| T` is small), so no rate near a pulse's needs another path: the
kernel is resonance-safe by construction. With substrate springs the slowly converging
elastic part is summed in closed form as in :class:`rhofit.solvers.exact._ElasticPart`
(its two pseudo-modes, rate :math:`\ell^2/(\tau l_p^2)`, are solved by the same function),
and the series hold the remainder. Observables and the truncation rule are those of
:func:`rhofit.solvers.exact.solve_exact`: the series with N modes against its first N/2,
N doubled from 64 (16 with springs) until they agree to ``tol`` relative to each
observable's largest magnitude (only the new modes are added). :mod:`rhofit.solvers.kernel_gram`
forms the strain energy's quadratic form of :class:`rhofit.solvers.gram.EnergyGram`
likewise, :mod:`rhofit.solvers.kernel_rheology` the other rheologies' fields.

numba compiles the functions on their first call and caches the machine code in
``__pycache__`` beside this file (``cache=True``): a fresh clone pays the compile once
(about 30 s on the 2-core machine), later processes load it (about 1 s with numba's
import). numba is imported when a kernel is first asked for, so ``import rhofit`` does not
pay for it. The NumPy path stays as the kernel's test oracle (``SolverOptions(kernel=False)``).
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from rhofit.models.bar import PJ_PER_PA_UM3
from rhofit.solvers.compile import jit, plain
from rhofit.solvers.elastic import ElasticShapes

__all__ = ["bar_solve", "compiled", "parameters", "pulse_rows"]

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


def _psi0(lam, inv_lam, T, phi0):
    r""":math:`\int_0^T \Phi_0 = \int_0^T (1 - e^{-\lambda r})/\lambda\,dr`; ``inv_lam``
    = 1/lam (the kernels form reciprocals once per mode: a product is a few cycles, a
    division a dozen, in a chain per output time)."""
    x = lam * T
    if x > _SMALL:
        return (T - phi0) * inv_lam
    # T^2 sum_j (-x)^j / (j + 2)!, to rounding for x <= 0.1
    acc, term = 0.0, 0.5
    for j in range(12):
        acc += term
        term *= -x / (j + 3)
    return T * T * acc


def _conv(lam, mu, inv_d, T, E, emu):
    r""":math:`\Phi(\lambda, \mu, T)`; ``E`` = :math:`e^{-\lambda T}`, ``emu`` likewise of mu,
    ``inv_d`` = 1/(lam - mu) (inf where they are equal: not used there)."""
    d = lam - mu
    if abs(d) * T > _SMALL:
        return (emu - E) * inv_d
    return T * math.exp(-min(lam, mu) * T) * _h(abs(d) * T)


def _conv2(lam, inv_lam, mu, T, F, phi):
    r""":math:`\Psi = \int_0^T \Phi`; ``F`` = :math:`\int_0^T e^{-\mu r} dr`,
    ``inv_lam`` = 1/lam."""
    if lam * T > _SMALL:
        return (F - phi) * inv_lam
    return T * T * _simplex(mu * T, lam * T)


def _segments(pulses, t_end):
    """Break points below t_end and, per segment and pulse, the constant c_0, the rate mu
    and the amplitude c at the segment's start (0: the pulse has not started): the
    expressions of :meth:`rhofit.models.protocol.StressProtocol.segments`, one column per
    pulse. ``pulses``: (P, 6) rows (t_on, t_off, sigma_act, tau_act, tau_rel, sigma_rel)."""
    P = pulses.shape[0]
    pts = np.empty(2 * P + 1)
    pts[0] = 0.0
    pts[1 : P + 1] = pulses[:, 0]
    pts[P + 1 :] = pulses[:, 1]
    pts = np.unique(pts)
    nseg = 0
    for b in pts:
        if b < t_end:
            nseg += 1
    starts = pts[:nseg].copy()
    C0 = np.zeros((nseg, max(P, 1)))
    MU = np.ones((nseg, max(P, 1)))
    AM = np.zeros((nseg, max(P, 1)))
    for s in range(nseg):
        t0 = starts[s]
        for i in range(P):
            on, off, sa, ta, tr, sr = pulses[i]
            if t0 < on:
                continue
            if t0 < off:  # rising
                C0[s, i] = sa
                MU[s, i] = 1.0 / ta
                AM[s, i] = -sa * math.exp(-(t0 - on) * MU[s, i])
            else:  # relaxing
                s_off = sa * -math.expm1(-(off - on) / ta)
                C0[s, i] = sr
                MU[s, i] = 1.0 / tr
                AM[s, i] = (s_off - sr) * math.exp(-(t0 - off) * MU[s, i])
    return starts, C0, MU, AM


def _pulse_samples(t, pulses):
    r""":math:`\sigma_0`, its integral and its left rate at t (the Pulse expressions)."""
    nt = t.size
    sig, isig, dsig = np.zeros(nt), np.zeros(nt), np.zeros(nt)
    for i in range(pulses.shape[0]):
        on, off, sa, ta, tr, sr = pulses[i]
        drop = sa * -math.expm1(-(off - on) / ta) - sr
        for j in range(nt):
            a = min(max(t[j] - on, 0.0), off - on)
            b = max(t[j] - off, 0.0)
            ea, eb = -a / ta, -b / tr
            rise_e, fall_e = math.expm1(ea), math.expm1(eb)
            sig[j] += -sa * rise_e + drop * fall_e
            isig[j] += sa * (a + ta * rise_e) + (sr * b - drop * tr * fall_e)
            if t[j] > on and t[j] <= off:
                dsig[j] += (sa / ta) * math.exp(ea)
            elif t[j] > off:
                dsig[j] -= (drop / tr) * math.exp(eb)
    return sig, isig, dsig


def _layout(t, pulses):
    """The segments, each output time's segment and time into it, and the pulses'
    exponentials e^{-mu T} and integrals T h(mu T) at the output times and segment ends."""
    t_end = t[-1] if t[-1] > 0 else 1.0
    starts, C0, MU, AM = _segments(pulses, t_end)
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
    return starts, C0, MU, AM, first, T_out, T_end, EMU, FF, EMU_end, FF_end


def _initial(lam, beta, p, s_out, history):
    """z(0) after the history of the background stress (modal.initial_state)."""
    if history == 0.0 or s_out == 0.0:
        return 0.0
    if math.isinf(history):
        return beta * p * s_out / lam
    phi = -math.expm1(-lam * history) / lam if lam > 0 else history
    return beta * p * s_out * phi


def _workspace(S, P):
    """Scratch of :func:`_coef_into` for S sources and P pulses: (9, S) and (3, P)."""
    return np.empty((9, S)), np.empty((3, max(P, 1)))


def _coef(lam, beta, B, taus, A, p, q, s_out, z0, wgt, lay, need_int, a, ia, da):
    """:func:`_coef_into` with its own scratch (for a call or two per solve)."""
    work, pw = _workspace(s_out.size, lay[3].shape[1])
    _coef_into(lam, beta, B, taus, A, p, q, s_out, z0, wgt, lay, need_int, a, ia, da, work, pw)


def _coef_into(lam, beta, B, taus, A, p, q, s_out, z_start, wgt, lay, need_int, a, ia, da, work,
               pw):  # fmt: skip
    """a(t), its integral and its left rate at the output times of one mode (rate lam,
    beta, B, own time constant taus, A; projections p, q) for S sources at once, source i
    being s_out[i] and the pulses weighted by wgt[i], from z(0) = z_start[i]
    (modal.coefficients_general, scalar); a, ia, da: (S, n_t). The exponentials of the
    mode and its convolutions with each pulse are formed once for every source. ``work``,
    ``pw``: scratch from :func:`_workspace`, allocated once by a caller that loops over
    modes."""
    starts, C0, MU, AM, first, T_out, T_end, EMU, FF, EMU_end, FF_end = lay
    nseg, P, S = starts.size, AM.shape[1], s_out.size
    z0, Is0, Iz0, z, s, ds, Is, Iz, const = (work[0], work[1], work[2], work[3], work[4],
                                             work[5], work[6], work[7], work[8])  # fmt: skip
    phi, conv2, inv_d = pw[0], pw[1], pw[2]
    inv_lam = 1.0 / lam if lam > 0 else 0.0  # lam = 0: the branches that take it are not taken
    inv_b = 1.0 / B
    for i in range(S):
        z0[i], Is0[i], Iz0[i] = z_start[i], 0.0, 0.0
    for sgi in range(nseg):
        for i in range(S):
            c0 = 0.0
            for m in range(P):
                c0 += wgt[i, m] * C0[sgi, m]
            const[i] = p * s_out[i] + q * c0
        for m in range(P):
            d = lam - MU[sgi, m]
            inv_d[m] = 1.0 / d if d != 0.0 else math.inf
        last = sgi == nseg - 1
        lo, hi = first[sgi], first[sgi + 1]
        for r in range(lo, hi + (0 if last else 1)):
            at_end = r == hi
            T = T_end[sgi] if at_end else T_out[r]
            em = math.expm1(-lam * T)
            E = 1.0 + em
            phi0 = -em * inv_lam if lam > 0 else T
            psi0 = _psi0(lam, inv_lam, T, phi0) if need_int else 0.0
            for m in range(P):  # the convolutions of the pulses that have started
                if AM[sgi, m] == 0.0:
                    continue
                emu = EMU_end[sgi, m] if at_end else EMU[r, m]
                F = FF_end[sgi, m] if at_end else FF[r, m]
                phi[m] = _conv(lam, MU[sgi, m], inv_d[m], T, E, emu)
                if need_int:
                    conv2[m] = _conv2(lam, inv_lam, MU[sgi, m], T, F, phi[m])
            for i in range(S):
                z[i] = E * z0[i] + beta * const[i] * phi0
                s[i] = const[i]
                ds[i] = 0.0
                Is[i] = Is0[i] + const[i] * T
                Iz[i] = Iz0[i] + z0[i] * phi0 + beta * const[i] * psi0 if need_int else 0.0
                for m in range(P):
                    c = wgt[i, m] * AM[sgi, m]
                    if c == 0.0:
                        continue
                    mu = MU[sgi, m]
                    emu = EMU_end[sgi, m] if at_end else EMU[r, m]
                    F = FF_end[sgi, m] if at_end else FF[r, m]
                    amp = q * c
                    z[i] += beta * amp * phi[m]
                    s[i] += amp * emu
                    ds[i] -= amp * mu * emu
                    Is[i] += amp * F
                    if need_int:
                        Iz[i] += beta * amp * conv2[m]
            for i in range(S):
                if at_end:
                    z0[i], Is0[i], Iz0[i] = z[i], Is[i], Iz[i]
                else:
                    a[i, r] = (taus * s[i] + z[i]) * inv_b
                    # the left rate: at t = 0 (the one row with T = 0) a pulse that starts
                    # there has not yet risen (Pulse.rate(left=True), as the motor term's)
                    rate = ds[i] if T > 0.0 else 0.0
                    da[i, r] = (s[i] - A * a[i, r] + taus * rate) * inv_b
                    ia[i, r] = (taus * Is[i] + Iz[i]) * inv_b


def _mode(n, L, l0, free_end, tau, ell, lp):
    """k, p, q, A, B, lambda, beta of mode n (transfer.wavenumbers, modal.Modes)."""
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
    B = tau * (1.0 + (lp * k) ** 2)
    lam = A / B
    return k, p, q, A, B, lam, 1.0 - lam * tau


def _closed(g, lay, t, pulses, s_out, wgt, sig0, isig0, dsig0, need_int):
    r"""The closed-form part's time functions (exact._ElasticPart): g, its integral and rate
    (n_t, 2), columns sigma_out H(t) and sigma_0(t), from the pseudo-modes of rate
    :math:`\ell^2/(\tau l_p^2)` (B = 1, no own time constant)."""
    tau, ell, lp, history = g[3], g[4], g[5], g[7]
    nt = t.size
    lam = ell**2 / (tau * lp**2)
    kk = (1.0 - ell**2 / lp**2) / tau
    G, IG, DG = np.zeros((nt, 2)), np.zeros((nt, 2)), np.zeros((nt, 2))
    phi, psi, dphi = np.empty((1, nt)), np.empty((1, nt)), np.empty((1, nt))
    for j in range(2):
        pj, qj = (1.0, 0.0) if j == 0 else (0.0, 1.0)
        z0 = np.full(1, _initial(lam, 1.0, pj, s_out, history))
        _coef(lam, 1.0, 1.0, 0.0, 0.0, pj, qj, np.full(1, s_out), z0, wgt.reshape(1, -1), lay,
              need_int, phi, psi, dphi)  # fmt: skip
        for r in range(nt):
            sig = s_out if j == 0 else sig0[r]
            isig = s_out * t[r] if j == 0 else isig0[r]
            dsig = 0.0 if j == 0 else dsig0[r]
            G[r, j] = sig + kk * phi[0, r]
            IG[r, j] = isig + kk * psi[0, r]
            DG[r, j] = dsig + kk * (sig - lam * phi[0, r])
    return G, IG, DG


def _add_modes(n0, n1, g, lay, cl, t, x, xp, want_v, want_w, sums, keep, ka, kia):
    """Add the modes n0 <= n < n1 to ``sums`` = (S, IS, St at x; the stress at xp; W), the
    series of the remainder after the closed-form part ``cl`` = (G, IG, DG) with springs.
    With ``keep``, the coefficients (remainders) and their integrals go to column n of
    ``ka`` and ``kia``."""
    L, l0, free_end, tau, ell, lp = g[0], g[1], g[2] > 0, g[3], g[4], g[5]
    s_out, history, springs = g[6], g[7], g[9] > 0
    S, IS, St, ST, WW = sums
    G, IG, DG = cl
    nt = t.size
    want_u = x.size > 0
    a2, ia2, da2 = np.empty((1, nt)), np.empty((1, nt)), np.empty((1, nt))
    a, ia, da = a2[0], ia2[0], da2[0]
    sk, ck = np.empty(x.size), np.empty(xp.size)
    wgt = np.ones((1, lay[3].shape[1]))
    sv, z0 = np.full(1, s_out), np.empty(1)
    work, pw = _workspace(1, lay[3].shape[1])
    for n in range(n0, n1):
        k, p, q, A, B, lam, beta = _mode(n, L, l0, free_end, tau, ell, lp)
        z0[0] = _initial(lam, beta, p, s_out, history)
        _coef_into(lam, beta, B, tau, A, p, q, sv, z0, wgt, lay, want_u, a2, ia2, da2, work, pw)
        w = k * k * (L / 2)  # int_0^L sin^2(k x) dx = L/2 for k > 0
        for r in range(nt):
            e = 0.0
            if springs:
                wb = tau / B
                e = wb * (G[r, 0] * p + G[r, 1] * q)
                a[r] -= e
                ia[r] -= wb * (IG[r, 0] * p + IG[r, 1] * q)
                da[r] -= wb * (DG[r, 0] * p + DG[r, 1] * q)
            if want_w:
                WW[r, 0] += w * a[r] * (a[r] + 2.0 * e)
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


def _observables(g, t, x, want_v, sums, mot, cl, shp, out):
    """u, v, the stress and W from the sums (solvers.base: c eta u = tau (S - M) +
    int (S - M), after a history less its value at t = 0; v its left time derivative), the
    closed-form part added with springs (exact._observables)."""
    tau, history, ceta, springs, wfac = g[3], g[7], g[8], g[9] > 0, g[10]
    S, IS, St, ST, WW = sums
    m, im, mt = mot
    G, IG, DG = cl
    shp_x, shp_xp, gram = shp
    u, v, sig, W = out
    nt = t.size
    for r in range(nt):
        for j in range(sig.shape[1]):
            sig[r, j] = ST[r, j]
            if springs:
                sig[r, j] += G[r, 0] * shp_xp[0, j] + G[r, 1] * shp_xp[1, j]
        W[r, 0] = WW[r, 0]
        if springs:
            for i in range(2):
                for j in range(2):
                    W[r, 0] += G[r, i] * gram[i, j] * G[r, j]
        W[r, 0] *= wfac
    for j in range(x.size):
        ref = 0.0
        for r in range(nt):
            s_, is_, st_ = S[r, j], IS[r, j], St[r, j]
            if springs:
                s_ += G[r, 0] * shp_x[0, j] + G[r, 1] * shp_x[1, j]
                is_ += IG[r, 0] * shp_x[0, j] + IG[r, 1] * shp_x[1, j]
                st_ += DG[r, 0] * shp_x[0, j] + DG[r, 1] * shp_x[1, j]
            d = s_ - m[r, j]
            if r == 0 and history != 0.0:
                ref = d  # the row at t = 0 after a history
            u[r, j] = (tau * (d - ref) + (is_ - im[r, j])) / ceta
            if want_v:
                v[r, j] = (tau * (st_ - mt[r, j]) + d) / ceta


def _worst(full, part, later):
    """Largest |full - part| over the rows ``later``, relative to the largest |full| there."""
    scale, diff = 0.0, 0.0
    for r in range(full.shape[0]):
        if not later[r]:
            continue
        for j in range(full.shape[1]):
            if not (math.isfinite(full[r, j]) and math.isfinite(part[r, j])):
                return math.inf  # never converged (max would drop a NaN)
            scale = max(scale, abs(full[r, j]))
            diff = max(diff, abs(full[r, j] - part[r, j]))
    return diff / scale if scale > 0.0 else 0.0


def _bar_solve(g, pulses, t, later, x, xp, shp, want_v, want_w, tol, max_modes, keep):
    """The truncation loop of solvers.exact._converge (module doc).

    ``g`` = (L, l0, free end (1) or fixed (0), tau, ell, l_p, s_out, history, c eta,
    springs (1 or 0), the energy factor w h/kN in pJ/(Pa^2 um)); ``pulses``: (P, 6), one
    row (t_on, t_off, sigma_act, tau_act, tau_rel, sigma_rel) per pulse; ``t`` sorted and
    unique (with t = 0 after a history); ``later``: the rows the rule compares; ``x``,
    ``xp`` >= 0; ``shp``: the elastic shapes' integrals at x, values at xp and gradient
    Gram matrix (with springs). Returns u, v, the stress, W (n_t, 1), the modes N, the
    estimated error, with ``keep`` the remainders' coefficients and their integrals of every
    mode (n_t, N), the closed-form part's g and its integral (n_t, 2), and sigma_0 with its
    integral at t.
    """
    l0, s_out, springs = g[1], g[6], g[9] > 0
    lay = _layout(t, pulses)
    nt, nx, nxp = t.size, x.size, xp.size
    sig0, isig0, dsig0 = _pulse_samples(t, pulses)
    wgt = np.ones(max(pulses.shape[0], 1))
    if springs:
        cl = _closed(g, lay, t, pulses, s_out, wgt, sig0, isig0, dsig0, nx > 0)
    else:
        cl = (np.zeros((nt, 2)), np.zeros((nt, 2)), np.zeros((nt, 2)))
    m, im, mt = np.empty((nt, nx)), np.empty((nt, nx)), np.empty((nt, nx))
    for j in range(nx):
        xin = min(x[j], l0)
        for r in range(nt):
            m[r, j] = s_out * x[j] + sig0[r] * xin
            im[r, j] = s_out * t[r] * x[j] + isig0[r] * xin
            mt[r, j] = dsig0[r] * xin
    mot = (m, im, mt)

    sums = (np.zeros((nt, nx)), np.zeros((nt, nx)), np.zeros((nt, nx)), np.zeros((nt, nxp)),
            np.zeros((nt, 1)))  # fmt: skip
    adds = (np.zeros((nt, nx)), np.zeros((nt, nx)), np.zeros((nt, nx)), np.zeros((nt, nxp)),
            np.zeros((nt, 1)))  # fmt: skip
    n = 16 if springs else 64  # with springs the remainder falls like k^-5: a quarter suffices
    ka, kia = np.empty((nt, n if keep else 0)), np.empty((nt, n if keep else 0))
    _add_modes(0, n // 2, g, lay, cl, t, x, xp, want_v, want_w, sums, keep, ka, kia)
    _add_modes(n // 2, n, g, lay, cl, t, x, xp, want_v, want_w, adds, keep, ka, kia)
    part = (np.empty((nt, nx)), np.empty((nt, nx)), np.empty((nt, nxp)), np.empty((nt, 1)))
    full = (np.empty((nt, nx)), np.empty((nt, nx)), np.empty((nt, nxp)), np.empty((nt, 1)))
    while True:
        _observables(g, t, x, want_v, sums, mot, cl, shp, part)
        for i in range(5):
            sums[i][:] += adds[i]
        _observables(g, t, x, want_v, sums, mot, cl, shp, full)
        worst = max(_worst(full[0], part[0], later), _worst(full[2], part[2], later))
        if want_v:
            worst = max(worst, _worst(full[1], part[1], later))
        if want_w:
            worst = max(worst, _worst(full[3], part[3], later))
        if worst <= tol or 2 * n > max_modes:
            return (full[0], full[1], full[2], full[3][:, 0], n, worst, ka, kia, cl[0], cl[1],
                    sig0, isig0)  # fmt: skip
        for i in range(5):
            adds[i][:] = 0.0
        if keep:  # room for the new modes' coefficients
            grown, grown_i = np.empty((nt, 2 * n)), np.empty((nt, 2 * n))
            grown[:, :n] = ka
            grown_i[:, :n] = kia
            ka, kia = grown, grown_i
        _add_modes(n, 2 * n, g, lay, cl, t, x, xp, want_v, want_w, adds, keep, ka, kia)
        n *= 2


_PY = {
    "_h": _h,
    "_simplex": _simplex,
    "_psi0": _psi0,
    "_conv": _conv,
    "_conv2": _conv2,
    "_segments": _segments,
    "_pulse_samples": _pulse_samples,
    "_layout": _layout,
    "_initial": _initial,
    "_workspace": _workspace,
    "_coef": _coef,
    "_coef_into": _coef_into,
    "_mode": _mode,
    "_closed": _closed,
    "_add_modes": _add_modes,
    "_observables": _observables,
    "_worst": _worst,
    "_bar_solve": _bar_solve,
}


@cache
def compiled():
    """The compiled kernels (numba, cached on disk; compiled on first use): a namespace
    with ``bar_solve``. Only entry points are called from Python: a helper compiled as a
    callee and loaded from the disk cache cannot box arrays back to Python (numba's
    'NRT_adapt_ndarray_to_python: descr is NULL')."""
    import types

    jit(globals(), _PY)
    return types.SimpleNamespace(bar_solve=globals()["_bar_solve"])


def pulse_rows(protocol) -> np.ndarray:
    """The kernel's ``pulses``: one row (t_on, t_off, sigma_act, tau_act, tau_rel,
    sigma_rel) per pulse of ``protocol``, (P, 6)."""
    rows = [
        [p.t_on_s, p.t_off_s, p.sigma_act_Pa, p.tau_act_s, p.tau_rel_s, p.sigma_rel_Pa]
        for p in protocol.pulses
    ]
    return np.array(rows, dtype=float).reshape(-1, 6)


def parameters(bar, protocol) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's ``g`` and ``pulses`` of a Maxwell ``bar`` and a ``protocol``."""
    pulses = pulse_rows(protocol)
    springs = bar.has_springs
    g = np.array([
        bar.L_um, bar.l0_um, 1.0 if bar.end == "free" else 0.0, bar.tau_s, bar.ell_um,
        bar.penetration_length_um, protocol.sigma_out_Pa, protocol.history_s,
        bar.c * bar.eta_Pa_s, 1.0 if springs else 0.0,
        bar.energy_factor() * PJ_PER_PA_UM3 if springs else 0.0,
    ])  # fmt: skip
    return g, pulses


def bar_solve(bar, protocol, t, later, x, xp, velocity: bool, energy: bool, tol: float,
              max_modes: int, keep: bool = False):  # fmt: skip
    """Call the compiled :func:`_bar_solve` for a Maxwell ``bar`` and a ``protocol``; ``t``
    sorted and unique, ``x`` and ``xp`` >= 0."""
    g, pulses = parameters(bar, protocol)
    t, later, x, xp = plain(t), plain(later, np.bool_), plain(x), plain(xp)
    if bar.has_springs:
        sh = ElasticShapes.of(bar.L_um, bar.l0_um, bar.penetration_length_um, bar.end)
        shp = (plain(sh.integral(x)), plain(sh.value(xp)), plain(sh.gradient_gram))
    else:
        shp = (np.zeros((2, x.size)), np.zeros((2, xp.size)), np.zeros((2, 2)))
    return compiled().bar_solve(g, pulses, t, later, x, xp, shp, velocity, energy, tol,
                                max_modes, keep)  # fmt: skip
