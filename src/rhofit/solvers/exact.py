r"""The closed-form modal solution of the 1D active Maxwell bar (solver ``exact``).

With :math:`\varphi_n = \cos(k_n x)`, :math:`k_n = (n + \tfrac12)\pi/L` (free end) or
:math:`k_n = n\pi/L` (fixed end), the stress :math:`\Sigma = \sum_n a_n(t)\varphi_n(x)` and each
coefficient obeys the scalar ODE (spec, "Exact solution")

.. math::

    B_n a_n' = -A_n a_n + s_n + \tau s_n', \qquad A_n = 1 + \ell^2 k_n^2,\quad
    B_n = \tau(1 + l_p^2 k_n^2),

with :math:`s_n(t) = p_n \sigma_{out} + q_n \sigma_0(t)` the projection of the motor stress
(:math:`p_n, q_n` the projections of 1 and of :math:`H(l_0 - x)`). The substitution
:math:`z_n = B_n a_n - \tau s_n` removes the derivative of the source:

.. math::

    z_n' = -\lambda_n z_n + (1 - \lambda_n\tau)\, s_n, \qquad \lambda_n = A_n/B_n,
    \qquad z_n(0) = 0,

and :math:`z_n` stays continuous when :math:`\sigma_{out}` is switched on at t = 0. Between
break points :math:`s_n` is a constant plus exponentials, so :math:`z_n`, its time integral
and the integral of :math:`s_n` are exact convolutions, written with the stable functions
:math:`h(x) = (1 - e^{-x})/x` and the simplex integral
:math:`G(a, b) = \iint_{s_1 + s_2 \le 1} e^{-a s_1 - b s_2}` (divided differences of the
exponential). Observables:

.. math::

    \Sigma = \sum a_n \cos k_n x,\quad
    S = \int_0^x \Sigma = \sum a_n \frac{\sin k_n x}{k_n},\quad
    W = \frac{w h}{kN}\sum_n a_n^2 k_n^2 \int_0^L \sin^2 k_n x\,dx,

and :math:`u = [\tau(S - M) + \int_0^t (S - M)]/(c\eta)` (see :mod:`rhofit.solvers.base`).

Truncation rule: the series is evaluated with N modes and with its first N/2; N is accepted
when, for every requested observable, the two differ by at most ``tol`` times the largest
magnitude of that observable, and doubled otherwise (from 64 up to ``max_modes``; each
doubling only adds the new modes, in chunks of bounded memory). The
coefficients of S and W decay like :math:`k^{-4}` once t > 0, so their tails fall like
:math:`N^{-3}` and the accepted error is about ``tol``/7. The rule fails loudly
(:class:`TruncationError`) rather than return a result short of ``tol``.
"""

from __future__ import annotations

import math

import numpy as np

from rhofit.model import PJ_PER_PA_UM3, MaxwellBar
from rhofit.protocol import StressProtocol
from rhofit.solvers.base import Request, Solution, SolverOptions, motor_stress_integrals
from rhofit.solvers.elastic import ElasticShapes

__all__ = ["solve_exact", "TruncationError"]

_N0 = 64
_CHUNK = 1 << 20  # at most this many (time, mode) pairs in memory at once
_SMALL = 0.1  # below this argument the direct formulas lose digits: use the stable ones


class TruncationError(RuntimeError):
    """The modal series did not reach the requested tolerance within ``max_modes``."""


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
    if np.any(small):
        x, y = -a[small], -b[small]
        acc = np.zeros(x.shape)
        for order in range(5):
            f = 1.0 / math.factorial(order + 2)
            term = sum(x**j * y ** (order - j) for j in range(order + 1))
            acc = acc + f * term
        out[small] = acc
    rest = ~small
    if np.any(rest):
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
    if not np.all(direct):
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
    if not np.all(direct):
        lamb = np.broadcast_to(lam, out.shape)
        Tb = np.broadcast_to(T, out.shape)
        close = ~direct
        lc, Tc = lamb[close], Tb[close]
        out[close] = Tc**2 * _simplex(mu * Tc, lc * Tc)
    return out


class _Modes:
    """Wave numbers, rates and projections of the modes ``n0 <= n < n1``."""

    def __init__(self, bar: MaxwellBar, n0: int, n1: int) -> None:
        L, l0 = bar.L_um, bar.l0_um
        idx = np.arange(n0, n1, dtype=float)
        if bar.end == "free":
            k = (idx + 0.5) * math.pi / L
            norm = np.full(idx.size, L / 2)
        else:
            k = idx * math.pi / L
            norm = np.where(idx == 0, L, L / 2)
        kk = np.where(k > 0, k, 1.0)
        self.k = k
        self.norm = norm
        # int_0^L cos(kx) = sin(kL)/k ; int_0^l0 cos(kx) = sin(k l0)/k  (k = 0: L, l0)
        self.p = np.where(k > 0, np.sin(k * L) / kk, L) / norm
        self.q = np.where(k > 0, np.sin(k * l0) / kk, l0) / norm
        tau = bar.tau_s
        self.A = 1.0 + (bar.ell_um * k) ** 2
        self.B = tau * (1.0 + (bar.penetration_length_um * k) ** 2)
        self.lam = self.A / self.B
        self.beta = 1.0 - self.lam * tau
        self.tau = tau

    def sin_over_k(self, x: np.ndarray) -> np.ndarray:
        """Matrix (n_modes, n_x) of :math:`\\sin(k_n x)/k_n` (x for k = 0)."""
        k = self.k[:, None]
        kk = np.where(k > 0, k, 1.0)
        return np.where(k > 0, np.sin(k * x[None, :]) / kk, x[None, :])


def _coefficients(
    modes: _Modes,
    protocol: StressProtocol,
    t: np.ndarray,
    need_integral: bool,
) -> dict[str, np.ndarray]:
    """Mode coefficients at times ``t``.

    ``a``: :math:`a_n`; ``da``: :math:`a_n'`; ``Ia``: :math:`\\int_0^t a_n` (if
    ``need_integral``). A time that falls on a break point (t > 0) is evaluated at the end of
    the segment before it: :math:`a_n` and its integral are continuous there, and ``da`` is
    the left derivative. (The flow velocity is continuous in time; its right-hand series
    carries the jump of :math:`s_n'`, which decays only like 1/k.)
    """
    t_end = float(t.max())
    segs = protocol.segments(t_end) if t_end > 0 else protocol.segments(1.0)[:1]
    starts = np.array([s.t0 for s in segs])
    lam, beta, tau, B = modes.lam[None, :], modes.beta[None, :], modes.tau, modes.B[None, :]
    p, q = modes.p[None, :], modes.q[None, :]
    s_out = protocol.sigma_out_Pa
    n = modes.k.size

    def advance(seg, T, z0, Is0, Iz0):
        """Values at T (column, s) after the start of ``seg`` given the state there."""
        T = T[:, None]
        em = np.expm1(-lam * T)
        E = 1.0 + em
        const = p * s_out + q * seg.constant  # (1, n)
        phi0 = T * _h(lam * T)  # int_0^T e^{-lam r} dr (lam = 0 allowed)
        z = E * z0 + beta * const * phi0
        s = const + np.zeros_like(z)
        ds = np.zeros_like(z)
        Is = Is0 + const * T
        Iz = None
        if need_integral:
            psi0 = _conv2(lam, 0.0, T, T + 0.0 * lam, phi0)
            Iz = Iz0 + z0 * phi0 + beta * const * psi0
        for mu, c in zip(seg.rates, seg.amplitudes, strict=True):
            amp = q * c
            emu = np.exp(-mu * T)
            phi = _conv(lam, mu, T, E)
            z = z + beta * amp * phi
            s = s + amp * emu
            ds = ds - amp * mu * emu
            F = T * _h(mu * T)
            Is = Is + amp * F
            if need_integral:
                Iz = Iz + beta * amp * _conv2(lam, mu, T, F, phi)
        return z, s, ds, Is, Iz

    # state at each segment start
    nseg = len(segs)
    z0 = np.zeros((nseg, n))
    Is0 = np.zeros((nseg, n))
    Iz0 = np.zeros((nseg, n))
    for k in range(nseg - 1):
        T = np.array([segs[k].t1 - segs[k].t0])
        z, _, _, Is, Iz = advance(segs[k], T, z0[k], Is0[k], Iz0[k])
        z0[k + 1], Is0[k + 1] = z[0], Is[0]
        if need_integral:
            Iz0[k + 1] = Iz[0]

    seg_of = np.clip(np.searchsorted(starts, t, side="left") - 1, 0, nseg - 1)
    a = np.empty((t.size, n))
    da = np.empty((t.size, n))
    Ia = np.empty((t.size, n)) if need_integral else None
    for k in np.unique(seg_of):
        rows = np.flatnonzero(seg_of == k)
        T = t[rows] - segs[k].t0
        z, s, ds, Is, Iz = advance(segs[k], T, z0[k], Is0[k], Iz0[k])
        a[rows] = (tau * s + z) / B
        da[rows] = (s - modes.A[None, :] * a[rows] + tau * ds) / B
        if need_integral:
            Ia[rows] = (tau * Is + Iz) / B
    return {"a": a, "da": da, "Ia": Ia}


class _TwoShapes:
    """Two pseudo-modes (p, q) = (1, 0) and (0, 1) with one rate: convolutions of the protocol."""

    def __init__(self, lam: float) -> None:
        self.k = np.zeros(2)
        self.p, self.q = np.array([1.0, 0.0]), np.array([0.0, 1.0])
        self.lam = np.full(2, lam)
        self.beta, self.B, self.A, self.tau = np.ones(2), np.ones(2), np.zeros(2), 0.0


class _ElasticPart:
    r"""The part of the series summed in closed form (scenes with substrate springs).

    For large k, :math:`\lambda_n \to \lambda_\infty = \ell^2/(\tau l_p^2)` and
    :math:`1 - \lambda_n\tau \to \beta_\infty = 1 - \ell^2/l_p^2`. The coefficients
    :math:`e_n = (\tau/B_n)\,[s_n + (\beta_\infty/\tau)\,\Phi_\infty[s_n]]`, with
    :math:`\Phi_\infty` the convolution with :math:`e^{-\lambda_\infty t}`, are those of
    :math:`\Sigma_e = (1 - l_p^2\partial_{xx})^{-1} g`, :math:`g = \sigma_m +
    (\beta_\infty/\tau)\Phi_\infty[\sigma_m]`, known in closed form
    (:class:`~rhofit.solvers.elastic.ElasticShapes`). The remainder
    :math:`r_n = a_n - e_n` decays like :math:`k^{-5}` instead of :math:`k^{-3}`.
    """

    def __init__(self, bar: MaxwellBar, protocol: StressProtocol, t: np.ndarray) -> None:
        tau, lp, ell = bar.tau_s, bar.penetration_length_um, bar.ell_um
        lam = ell**2 / (tau * lp**2)
        beta = 1.0 - ell**2 / lp**2
        conv = _coefficients(_TwoShapes(lam), protocol, t, need_integral=True)
        phi, psi = conv["a"], conv["Ia"]  # columns: sigma_out H(t), sigma_0(t)
        sig = np.stack([protocol.sigma_out(t), protocol.sigma_0(t)], axis=1)
        isig = np.stack([protocol.sigma_out_Pa * t, protocol.sigma_0_integral(t)], axis=1)
        dsig = np.stack([np.zeros_like(t), protocol.sigma_0_rate(t, left=True)], axis=1)
        k = beta / tau
        self.g = sig + k * phi  # (n_t, 2): g_out, g_in
        self.ig = isig + k * psi
        self.dg = dsig + k * (sig - lam * phi)
        self.shapes = ElasticShapes(bar.L_um, bar.l0_um, lp, bar.end)
        self.tau = tau

    def coefficients(self, modes: _Modes, key: str) -> np.ndarray:
        """e_n (``g``), its time integral (``ig``) or derivative (``dg``) on (n_t, n_modes)."""
        g = getattr(self, key)
        w = (self.tau / modes.B)[None, :]
        return w * (g[:, 0:1] * modes.p[None, :] + g[:, 1:2] * modes.q[None, :])


def _mode_sums(
    bar: MaxwellBar,
    protocol: StressProtocol,
    request: Request,
    t: np.ndarray,
    n0: int,
    n1: int,
    elastic: _ElasticPart | None,
) -> dict[str, np.ndarray]:
    """Contributions of the modes n0 <= n < n1 to every requested series.

    With ``elastic``, the series are of the remainder r_n = a_n - e_n (the strain energy of
    2 e_n r_n + r_n^2); the closed-form part is added in :func:`_observables`.
    """
    out: dict[str, np.ndarray] = {}
    step = max(8, _CHUNK // max(t.size, 1))
    for c0 in range(n0, n1, step):
        modes = _Modes(bar, c0, min(n1, c0 + step))
        coef = _coefficients(modes, protocol, t, need_integral=request.wants_u)
        a, ia, da = coef["a"], coef["Ia"], coef["da"]
        e = np.zeros_like(a)
        if elastic is not None:
            e = elastic.coefficients(modes, "g")
            a = a - e
            if request.wants_u:
                ia = ia - elastic.coefficients(modes, "ig")
                if request.velocity:
                    da = da - elastic.coefficients(modes, "dg")
        part: dict[str, np.ndarray] = {}
        if request.profile_x_um.size:
            part["stress"] = a @ np.cos(modes.k[:, None] * np.abs(request.profile_x_um)[None, :])
        if request.wants_u:
            sk = modes.sin_over_k(np.abs(request.x_um))
            part["S"] = a @ sk
            part["IS"] = ia @ sk
            if request.velocity:
                part["St"] = da @ sk
        if request.strain_energy:
            w = modes.k**2 * (bar.L_um / 2)  # int_0^L sin^2(k x) dx = L/2 for k > 0
            part["W"] = bar.energy_factor() * PJ_PER_PA_UM3 * ((a * (a + 2 * e)) @ w)
        for key, val in part.items():
            out[key] = out[key] + val if key in out else val
    return out


def _observables(
    bar: MaxwellBar,
    protocol: StressProtocol,
    request: Request,
    t: np.ndarray,
    raw: dict,
    elastic: _ElasticPart | None,
) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    raw = dict(raw)
    if elastic is not None:  # add the part summed in closed form
        sh = elastic.shapes
        if "stress" in raw:
            raw["stress"] = raw["stress"] + elastic.g @ sh.value(np.abs(request.profile_x_um))
        if "S" in raw:
            wi = sh.integral(np.abs(request.x_um))
            raw["S"] = raw["S"] + elastic.g @ wi
            raw["IS"] = raw["IS"] + elastic.ig @ wi
            if "St" in raw:
                raw["St"] = raw["St"] + elastic.dg @ wi
        if "W" in raw:
            gram = sh.gradient_gram()
            we = np.einsum("ti,ij,tj->t", elastic.g, gram, elastic.g)
            raw["W"] = raw["W"] + bar.energy_factor() * PJ_PER_PA_UM3 * we
    at0 = (t == 0.0) if bar.scene == "glass" else np.zeros(t.size, dtype=bool)
    if "stress" in raw:
        out["stress"] = raw["stress"]
        if np.any(at0):
            # glass at 0+: Sigma = sigma_m exactly (the series converges only in L2 there)
            xp = np.abs(request.profile_x_um)
            s = np.full(xp.shape, protocol.sigma_out_Pa)  # sigma_0(0) = 0: pulses rise from 0
            if bar.end == "free":
                s = np.where(xp >= bar.L_um, 0.0, s)
            out["stress"][at0] = s
    if "S" in raw:
        xs = np.abs(request.x_um)
        sign = np.where(request.x_um < 0, -1.0, 1.0)[None, :]
        m, im, mt = motor_stress_integrals(protocol, bar.l0_um, xs, t, left=True)
        ceta = bar.c * bar.eta_Pa_s
        u = (bar.tau_s * (raw["S"] - m) + (raw["IS"] - im)) / ceta
        u[at0] = 0.0  # glass at 0+: no instantaneous displacement without springs
        out["u"] = sign * u
        if "St" in raw:
            # left derivatives at break points (the velocity is continuous in time)
            v = (bar.tau_s * (raw["St"] - mt) + (raw["S"] - m)) / ceta
            v[at0] = 0.0  # glass at 0+: Sigma = sigma_m is flat away from l0 and L
            out["v"] = sign * v
    if "W" in raw:
        out["W"] = raw["W"]
    return out


def solve_exact(
    bar: MaxwellBar,
    protocol: StressProtocol,
    request: Request,
    options: SolverOptions | None = None,
) -> Solution:
    """Evaluate the modal solution on ``request`` to the tolerance ``options.tol``."""
    options = options or SolverOptions()
    request.check_against(bar)
    t, inv = np.unique(request.t_s, return_inverse=True)
    later = (t > 0) if bar.scene == "glass" else np.ones(t.size, dtype=bool)
    elastic = _ElasticPart(bar, protocol, t) if bar.has_springs else None
    n_done, n = _N0 // 2, _N0
    raw = _mode_sums(bar, protocol, request, t, 0, n_done, elastic)
    while True:
        added = _mode_sums(bar, protocol, request, t, n_done, n, elastic)
        part = _observables(bar, protocol, request, t, raw, elastic)
        raw = {key: raw[key] + added[key] for key in raw}
        full = _observables(bar, protocol, request, t, raw, elastic)
        worst = 0.0
        for key, val in full.items():
            val, ref = val[later], part[key][later]  # glass at 0+ is set exactly
            scale = float(np.max(np.abs(val))) if val.size else 0.0
            if scale > 0.0:
                worst = max(worst, float(np.max(np.abs(val - ref))) / scale)
        if worst <= options.tol:
            break
        if 2 * n > options.max_modes:
            msg = (
                f"exact solver: {n} modes reach a relative accuracy of only {worst:.2e}, "
                f"short of tol = {options.tol:.1e}; raise max_modes (now {options.max_modes}) "
                "or avoid output times very close to t = 0 with an incompatible initial stress"
            )
            raise TruncationError(msg)
        n_done, n = n, 2 * n
    info = {"modes": n, "estimated_error": worst, "resolution": f"{n} modes"}
    return Solution(
        solver="exact",
        t_s=request.t_s,
        x_um=request.x_um,
        profile_x_um=request.profile_x_um,
        displacement_um=full["u"][inv] if "u" in full else None,
        velocity_um_per_s=full["v"][inv] if "v" in full else None,
        stress_Pa=full["stress"][inv] if "stress" in full else None,
        strain_energy_pJ=full["W"][inv] if "W" in full else None,
        info=info,
    )
