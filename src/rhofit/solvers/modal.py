r"""Mode coefficients of the modal solution (used by :mod:`rhofit.solvers.exact`).

For every mode n, :math:`a_n(t) = (\tau_n s_n + z_n)/B_n` with
:math:`z_n' = -\lambda_n z_n + (1 - \lambda_n\tau) s_n`, evaluated in closed form over the
piecewise-exponential protocol (see :mod:`rhofit.solvers.exact` for the model and the
notation). From rest :math:`z_n(0) = 0`; after a history :math:`t_h` of the background stress
alone (:func:`initial_state`)

.. math::

    z_n(0) = (1 - \lambda_n\tau)\, p_n \sigma_{out}\, \frac{1 - e^{-\lambda_n t_h}}{\lambda_n},

which for :math:`t_h \to \infty` is the steady state :math:`a_n = p_n\sigma_{out}/A_n`.
:func:`coefficients` returns :math:`a_n`, :math:`a_n'` and :math:`\int_0^t a_n` at the
output times.
"""

from __future__ import annotations

import math

import numpy as np

from rhofit.models.bar import MaxwellBar
from rhofit.models.protocol import StressProtocol
from rhofit.solvers.transfer import wavenumbers

__all__ = ["Timeline", "Modes", "coefficients", "initial_state"]

_SMALL = 0.1  # below this argument the direct formulas lose digits: use the stable ones


def _h(x: np.ndarray) -> np.ndarray:
    """:math:`h(x) = (1 - e^{-x})/x`, :math:`h(0) = 1`, for x >= 0."""
    x = np.asarray(x, dtype=float)
    out = 1.0 - 0.5 * x
    big = x > 1e-8
    xb = x[big]
    out[big] = -np.expm1(-xb) / xb
    return out


def _simplex(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    r""":math:`G(a, b) = \iint_{s_1+s_2\le 1} e^{-a s_1 - b s_2}\,ds`, symmetric, for a, b >= 0."""
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    m = np.minimum(a, b)
    big = np.maximum(a, b)
    out = np.empty(m.shape)
    small = big < 1e-2
    # series: sum_{j,k} (-a)^j (-b)^k / (j + k + 2)!, to total order 4
    if small.any():
        # complete homogeneous polynomials h_m(x, y) = sum_j x^j y^(m-j), by recursion
        x, y = -a[small], -b[small]
        acc = np.full(x.shape, 0.5)
        hm_prev, hm = np.ones(x.shape), x + y  # h_0, h_1
        for order in range(1, 5):
            acc = acc + hm / math.factorial(order + 2)
            hm_prev, hm = hm, (x + y) * hm - x * y * hm_prev
        out[small] = acc
    rest = ~small
    if rest.any():
        mr, Mr = m[rest], big[rest]
        out[rest] = (_h(mr) - np.exp(-mr) * _h(Mr - mr)) / Mr
    return out


def _conv(lam: np.ndarray, mu: float, T: np.ndarray, E: np.ndarray) -> np.ndarray:
    r""":math:`\Phi = \int_0^T e^{-\lambda(T-r)} e^{-\mu r} dr`; ``E`` = :math:`e^{-\lambda T}`."""
    d = lam - mu
    dT = np.abs(d) * T
    direct = dT > _SMALL
    safe = np.where(direct, d, 1.0)
    out = np.where(direct, (np.exp(-mu * T) - E) / safe, 0.0)
    if not direct.all():
        lamb = np.broadcast_to(lam, out.shape)
        Tb = np.broadcast_to(T, out.shape)
        close = ~direct
        lc, Tc = lamb[close], Tb[close]
        out[close] = Tc * np.exp(-np.minimum(lc, mu) * Tc) * _h(np.abs(lc - mu) * Tc)
    return out


def _conv2(lam: np.ndarray, mu: float, T: np.ndarray, F: np.ndarray, Phi: np.ndarray) -> np.ndarray:
    r""":math:`\Psi = \int_0^T \Phi`, with ``F`` = :math:`\int_0^T e^{-\mu r} dr`."""
    lT = lam * T
    direct = lT > _SMALL
    safe = np.where(direct, lam, 1.0)
    out = np.where(direct, (F - Phi) / safe, 0.0)
    if not direct.all():
        lamb = np.broadcast_to(lam, out.shape)
        Tb = np.broadcast_to(T, out.shape)
        close = ~direct
        lc, Tc = lamb[close], Tb[close]
        out[close] = Tc**2 * _simplex(mu * Tc, lc * Tc)
    return out


class Timeline:
    """The protocol sampled once per solve: its segments and sigma_0 at the output times."""

    def __init__(self, protocol: StressProtocol, t: np.ndarray) -> None:
        t_end = float(t.max())
        self.t = t
        self.protocol = protocol
        self.sigma_out = protocol.sigma_out_Pa
        self.history = protocol.history_s
        self.segs = protocol.segments(t_end) if t_end > 0 else protocol.segments(1.0)[:1]
        self.rates = np.array(sorted({r for sg in self.segs for r in sg.rates}))
        self.sig0, self.isig0, self.dsig0 = protocol.samples(t, left=True)


class Modes:
    r"""Wave numbers, rates and projections of the modes ``n0 <= n < n1``.

    ``extra`` appends pseudo-modes with (p, q) = (1, 0), (0, 1), rate ``extra``, B = 1 and no
    own time constant: their coefficient is the convolution of the protocol with
    :math:`e^{-\lambda t}` (used by :class:`_ElasticPart`).
    """

    def __init__(self, bar: MaxwellBar, n0: int, n1: int, extra: float | None = None) -> None:
        k, p, q = wavenumbers(bar.L_um, bar.l0_um, bar.end, n0, n1)
        tau = bar.tau_s
        A = 1.0 + (bar.ell_um * k) ** 2
        B = tau * (1.0 + (bar.penetration_length_um * k) ** 2)
        taus = np.full(k.size, tau)
        self.n = k.size
        if extra is not None:
            k = np.concatenate([k, [0.0, 0.0]])
            p, q = np.concatenate([p, [1.0, 0.0]]), np.concatenate([q, [0.0, 1.0]])
            A, B = np.concatenate([A, [0.0, 0.0]]), np.concatenate([B, [1.0, 1.0]])
            taus = np.concatenate([taus, [0.0, 0.0]])
        self.k, self.p, self.q, self.A, self.B, self.taus = k, p, q, A, B, taus
        self.lam = A / B if extra is None else np.concatenate([A[:-2] / B[:-2], [extra] * 2])
        self.beta = (
            1.0 - self.lam * taus
            if extra is None
            else np.concatenate([1.0 - self.lam[:-2] * taus[:-2], [1.0, 1.0]])
        )

    def subset(self, mask: np.ndarray) -> Modes:
        """The columns selected by ``mask`` (a shallow copy)."""
        sub = object.__new__(Modes)
        for name in ("k", "p", "q", "A", "B", "taus", "lam", "beta"):
            setattr(sub, name, getattr(self, name)[mask])
        sub.n = int(np.count_nonzero(mask))
        return sub

    def sin_over_k(self, x: np.ndarray, cols: slice) -> np.ndarray:
        """Matrix (n_modes, n_x) of sin(k_n x)/k_n (x for k = 0)."""
        return sin_over_k(self.k[cols], x)


def sin_over_k(k: np.ndarray, x: np.ndarray, kx: np.ndarray | None = None) -> np.ndarray:
    """Matrix (n_modes, n_x) of sin(k_n x)/k_n (x where k = 0); ``kx``: the products k x,
    if already formed. On a free end every k_n > 0, and no k = 0 row is taken apart."""
    kx = k[:, None] * x[None, :] if kx is None else kx
    if k.size and k.min() > 0.0:
        return np.sin(kx) / k[:, None]
    kk = np.where(k > 0, k, 1.0)[:, None]
    return np.where(k[:, None] > 0, np.sin(kx) / kk, x[None, :])


def initial_state(modes: Modes, tl: Timeline) -> np.ndarray:
    """:math:`z_n(0)` after the history of the background stress (module docstring), (n,)."""
    lam, hist = modes.lam, tl.history
    if hist == 0.0 or tl.sigma_out == 0.0:
        return np.zeros(lam.size)
    pos = lam > 0
    if math.isinf(hist):
        if not pos.all():
            msg = "history_s = inf needs a steady state: every mode must relax (lambda > 0)"
            raise ValueError(msg)
        phi = 1.0 / lam
    else:
        phi = np.where(pos, -np.expm1(-lam * hist) / np.where(pos, lam, 1.0), hist)
    return modes.beta * modes.p * tl.sigma_out * phi


def coefficients(
    modes: Modes, tl: Timeline, need_integral: bool, need_rate: bool = True
) -> dict[str, np.ndarray]:
    """Mode coefficients at the times of ``tl`` (see :func:`coefficients_general`).

    Columns with a rate :math:`\\lambda_n` well apart from every rate of the protocol take
    the separable fast path (:func:`coefficients_fast`); the others (λ within a relative 1e-4
    of a protocol rate) the general one.
    """
    t, lam = tl.t, modes.lam
    ok = apart(lam, tl.rates)
    if ok.all():
        return coefficients_fast(modes, tl, need_integral, need_rate)
    if not ok.any():
        return coefficients_general(modes, tl, need_integral)
    fast = coefficients_fast(modes.subset(ok), tl, need_integral, need_rate)
    slow = coefficients_general(modes.subset(~ok), tl, need_integral)
    out = {}
    for key in fast:
        if fast[key] is None or slow[key] is None:
            out[key] = None
            continue
        val = np.empty((t.size, lam.size))
        val[:, ok], val[:, ~ok] = fast[key], slow[key]
        out[key] = val
    return out


def apart(lam: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """Which rates lam are apart from every rate of the protocol (relative gap > 1e-4): the
    columns :func:`coefficients_fast` can take."""
    if not rates.size:
        return np.ones(lam.size, dtype=bool)
    gap = np.abs(lam[:, None] - rates[None, :]) / np.maximum(lam[:, None], rates[None, :])
    return (gap > 1e-4).all(axis=1)


def coefficients_fast(
    modes: Modes, tl: Timeline, need_integral: bool, need_rate: bool = True
) -> dict[str, np.ndarray]:
    """Vectorised form of :func:`coefficients_general` for λ_n apart from the protocol's rates.

    :math:`s_n = p_n\\sigma_{out} + q_n\\sigma_0(t)` and its integral are closed forms of the
    protocol. For :math:`z_n`, with :math:`e = \\mathrm{expm1}(-\\lambda T)`,
    :math:`\\Phi_0 = -e/\\lambda` (T for λ = 0) and
    :math:`d_m = \\beta q\\,c_m/(\\lambda - \\mu_m)` over a segment's exponentials,
    :math:`z = z_0 + e\\,(z_0 - \\sum_m d_m) + \\beta c\\,\\Phi_0 + \\sum_m
    \\mathrm{expm1}(-\\mu_m T)\\, d_m`. All output times and all segment ends are evaluated
    in one pass from a zero state; the segment-start states then follow from the short
    recurrence :math:`z_{k+1} = e^{-\\lambda L_k} z_k + w_k`.
    """
    t, segs = tl.t, tl.segs
    nseg = len(segs)
    starts = np.array([sg.t0 for sg in segs])
    r = max(1, max(len(sg.rates) for sg in segs))
    MU = np.ones((nseg, r))
    AM = np.zeros((nseg, r))
    for k, sg in enumerate(segs):
        MU[k, : len(sg.rates)] = sg.rates
        AM[k, : len(sg.rates)] = sg.amplitudes
    C0 = np.array([sg.constant for sg in segs])
    seg_of = np.minimum(np.maximum(np.searchsorted(starts, t, side="left") - 1, 0), nseg - 1)
    rows = np.concatenate([seg_of, np.arange(nseg - 1)])
    T = np.concatenate([t - starts[seg_of], np.diff(starts)])[:, None]
    lam, beta, B = modes.lam[None, :], modes.beta[None, :], modes.B[None, :]
    taus, A, p, q = modes.taus[None, :], modes.A[None, :], modes.p[None, :], modes.q[None, :]
    pos = lam > 0
    inv_lam = np.where(pos, 1.0 / np.where(pos, lam, 1.0), 0.0)
    em = np.expm1(-lam * T)
    phi0 = em * -inv_lam
    if not pos.all():
        phi0[:, ~pos[0]] = T  # lam = 0: int_0^T dr
    bconst = (beta * p * tl.sigma_out) + C0[rows][:, None] * (beta * q)
    # d_m per segment (nseg, r, n); the sums over a row's exponentials become one product
    # with a block matrix that holds expm1(-mu T) in the row's segment block
    # (the padding of segments with fewer exponentials has amplitude 0: it adds 0, also
    # when a rate lambda equals the padding's rate 1, which would give 0/0)
    D = np.divide(
        (beta * q)[None, :, :] * AM[:, :, None],
        lam[None, :, :] - MU[:, :, None],
        out=np.zeros((nseg, r, lam.shape[1])),
        where=AM[:, :, None] != 0.0,
    )
    Dsum = D.sum(axis=1)[rows]
    D = D.reshape(nseg * r, -1)
    em_mu = np.expm1(-MU[rows] * T)
    cols = rows[:, None] * r + np.arange(r)[None, :]
    blk = np.zeros((rows.size, nseg * r))
    at = (np.arange(rows.size)[:, None], cols)  # the row's segment block
    blk[at] = em_mu
    w = bconst * phi0 - em * Dsum + blk @ D
    if need_integral:
        x = lam * T
        series = x < _SMALL
        psi0 = np.where(series, 0.0, (T - phi0) * inv_lam)  # series also covers lam = 0
        if series.any():
            ri, ci = np.nonzero(series)  # x has the full shape, T one column
            xs, Ts = x[ri, ci], T[ri, 0]
            # sum_j (-x)^j / (j + 2)! by Horner, to rounding for x < 0.1 (the five terms
            # used before left a relative error of x^5/2520, 4e-9 at x = 0.1: found by the
            # compiled kernel, confirmed against the Laplace reference)
            poly = np.zeros_like(xs)
            for j in range(11, -1, -1):
                poly = 1.0 / math.factorial(j + 2) - xs * poly
            psi0[ri, ci] = Ts**2 * poly
        blk[at] = -em_mu / MU[rows]  # int_0^T e^{-mu r} dr
        y = bconst * psi0 - phi0 * Dsum + blk @ D
    # states at the segment starts
    m = t.size
    n = lam.shape[1]
    Z = np.zeros((nseg, n))
    Z[0] = initial_state(modes, tl)
    IZ = np.zeros((nseg, n))
    for k in range(nseg - 1):
        e = m + k
        Z[k + 1] = (1.0 + em[e]) * Z[k] + w[e]
        if need_integral:
            IZ[k + 1] = IZ[k] + phi0[e] * Z[k] + y[e]
    z = (1.0 + em[:m]) * Z[seg_of] + w[:m]
    s = p * tl.sigma_out + q * tl.sig0[:, None]
    a = (taus * s + z) / B
    out = {"a": a, "da": None, "Ia": None}
    if need_rate:
        out["da"] = (s - A * a + taus * (q * tl.dsig0[:, None])) / B
    if need_integral:
        Is = p * (tl.sigma_out * t[:, None]) + q * tl.isig0[:, None]
        Iz = IZ[seg_of] + phi0[:m] * Z[seg_of] + y[:m]
        out["Ia"] = (taus * Is + Iz) / B
    return out


def coefficients_general(modes: Modes, tl: Timeline, need_integral: bool) -> dict[str, np.ndarray]:
    """Mode coefficients at times ``t``.

    ``a``: :math:`a_n`; ``da``: :math:`a_n'`; ``Ia``: :math:`\\int_0^t a_n` (if
    ``need_integral``). A time that falls on a break point (t > 0) is evaluated at the end of
    the segment before it: :math:`a_n` and its integral are continuous there, and ``da`` is
    the left derivative. (The flow velocity is continuous in time; its right-hand series
    carries the jump of :math:`s_n'`, which decays only like 1/k.) One pass over the
    segments: each evaluates its output times and the state at its end together.
    """
    t, segs = tl.t, tl.segs
    starts = np.array([sg.t0 for sg in segs])
    lam, beta, B = modes.lam[None, :], modes.beta[None, :], modes.B[None, :]
    taus, A = modes.taus[None, :], modes.A[None, :]
    p, q = modes.p[None, :], modes.q[None, :]
    pos = lam > 0
    lam_safe = np.where(pos, lam, 1.0)
    s_out = tl.sigma_out
    n = modes.k.size
    seg_of = np.clip(np.searchsorted(starts, t, side="left") - 1, 0, len(segs) - 1)
    a = np.empty((t.size, n))
    da = np.empty((t.size, n))
    Ia = np.empty((t.size, n)) if need_integral else None
    z0 = initial_state(modes, tl)[None, :]
    Is0 = np.zeros((1, n))
    Iz0 = np.zeros((1, n))
    for k, seg in enumerate(segs):
        rows = np.flatnonzero(seg_of == k)
        last = k == len(segs) - 1
        if rows.size == 0 and last:
            break
        T = np.concatenate([t[rows] - seg.t0, [] if last else [seg.t1 - seg.t0]])[:, None]
        lT = lam * T
        em = np.expm1(-lT)
        E = 1.0 + em
        phi0 = np.where(pos, -em / lam_safe, T)  # int_0^T e^{-lam r} dr
        const = p * s_out + q * seg.constant
        z = E * z0 + beta * const * phi0
        s = const + np.zeros_like(z)
        ds = np.zeros_like(z)
        Is = Is0 + const * T
        if need_integral:
            direct = lT > _SMALL
            psi0 = np.where(direct, (T - phi0) / lam_safe, 0.0)
            if not direct.all():
                close = ~direct
                Tb = np.broadcast_to(T, close.shape)[close]
                psi0[close] = Tb**2 * _simplex(0.0 * Tb, np.broadcast_to(lT, close.shape)[close])
            Iz = Iz0 + z0 * phi0 + beta * const * psi0
        for mu, c in zip(seg.rates, seg.amplitudes, strict=True):
            amp = q * c
            emu = np.exp(-mu * T)
            phi = _conv(lam, mu, T, E)
            z = z + beta * amp * phi
            s = s + amp * emu
            ds = ds - (amp * mu) * emu
            F = T * _h(mu * T)
            Is = Is + amp * F
            if need_integral:
                Iz = Iz + beta * amp * _conv2(lam, mu, T, F, phi)
        m = rows.size
        a[rows] = (taus * s[:m] + z[:m]) / B
        # the left rate: at t = 0 (T = 0) a pulse that starts there has not yet risen
        ds[:m][T[:m, 0] == 0.0] = 0.0
        da[rows] = (s[:m] - A * a[rows] + taus * ds[:m]) / B
        if need_integral:
            Ia[rows] = (taus * Is[:m] + Iz[:m]) / B
        if not last:
            z0, Is0 = z[m:], Is[m:]
            if need_integral:
                Iz0 = Iz[m:]
    return {"a": a, "da": da, "Ia": Ia}
