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

with :math:`z_n(0) = 0` from rest, or the state after the protocol's history of the
background stress (:func:`rhofit.solvers.modal.initial_state`; ``inf``: its steady state);
:math:`z_n` stays continuous when :math:`\sigma_{out}` is switched on. Between
break points :math:`s_n` is a constant plus exponentials, so :math:`z_n`, its time integral
and the integral of :math:`s_n` are exact convolutions, written with the stable functions
:math:`h(x) = (1 - e^{-x})/x` and the simplex integral
:math:`G(a, b) = \iint_{s_1 + s_2 \le 1} e^{-a s_1 - b s_2}` (divided differences of the
exponential). Observables:

.. math::

    \Sigma = \sum a_n \cos k_n x,\quad
    S = \int_0^x \Sigma = \sum a_n \frac{\sin k_n x}{k_n},\quad
    W = \frac{w h}{kN}\sum_n a_n^2 k_n^2 \int_0^L \sin^2 k_n x\,dx,

and :math:`u = [\tau(S - M) + \int_0^t (S - M)]/(c\eta)` (see :mod:`rhofit.solvers.base`;
after a history, less :math:`\tau (S - M)(0)/(c\eta)`: displacements since the record's start).

Truncation rule: the series is evaluated with N modes and with its first N/2; N is accepted
when, for every requested observable, the two differ by at most ``tol`` times the largest
magnitude of that observable, and doubled otherwise (from 64 up to ``max_modes``; each
doubling only adds the new modes, in chunks of bounded memory). The
coefficients of S and W decay like :math:`k^{-4}` once t > 0, so their tails fall like
:math:`N^{-3}` and the accepted error is about ``tol``/7. The rule fails loudly
(:class:`TruncationError`) rather than return a result short of ``tol``.

:func:`solve_exact` runs the compiled kernel of :mod:`rhofit.solvers.kernel` (the same
series, rule and exact rows, in scalar loops) unless ``SolverOptions(kernel=False)`` asks
for the NumPy path of this module, its test oracle. The fits' fields are in
:mod:`rhofit.solvers.fields`, the strain energy's quadratic form in :mod:`rhofit.solvers.gram`.
"""

from __future__ import annotations

import numpy as np

from rhofit.models.bar import PJ_PER_PA_UM3, MaxwellBar
from rhofit.models.protocol import StressProtocol
from rhofit.solvers.base import (
    Request,
    Solution,
    SolverOptions,
    check_history,
    motor_stress_integrals,
)
from rhofit.solvers.elastic import ElasticShapes
from rhofit.solvers.kernel import bar_solve
from rhofit.solvers.modal import (
    Modes,
    Timeline,
    coefficients,
)

__all__ = ["solve_exact", "TruncationError"]

_N0 = 64
_CHUNK = 1 << 20  # at most this many (time, mode) pairs in memory at once


class TruncationError(RuntimeError):
    """The modal series did not reach the requested tolerance within ``max_modes``."""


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

    def __init__(self, bar: MaxwellBar, tl: Timeline, conv: dict) -> None:
        tau, lp, ell = bar.tau_s, bar.penetration_length_um, bar.ell_um
        lam = self.rate(bar)
        beta = 1.0 - ell**2 / lp**2
        phi, psi = conv["a"], conv["Ia"]  # columns: sigma_out H(t), sigma_0(t); psi may be None
        t = tl.t
        sig = np.stack([np.full_like(t, tl.sigma_out), tl.sig0], axis=1)
        isig = np.stack([tl.sigma_out * t, tl.isig0], axis=1)
        dsig = np.stack([np.zeros_like(t), tl.dsig0], axis=1)
        k = beta / tau
        self.g = sig + k * phi  # (n_t, 2): g_out, g_in
        self.ig = None if psi is None else isig + k * psi
        self.dg = dsig + k * (sig - lam * phi)
        self.shapes = ElasticShapes.of(bar.L_um, bar.l0_um, lp, bar.end)
        self.tau = tau

    @staticmethod
    def rate(bar: MaxwellBar) -> float:
        return bar.ell_um**2 / (bar.tau_s * bar.penetration_length_um**2)

    def coefficients(self, modes: Modes, cols: slice, key: str) -> np.ndarray:
        """e_n (``g``), its time integral (``ig``) or derivative (``dg``) on (n_t, n_modes)."""
        g = getattr(self, key)
        w = (self.tau / modes.B[cols])[None, :]
        return w * (g[:, 0:1] * modes.p[None, cols] + g[:, 1:2] * modes.q[None, cols])


def _series(
    bar: MaxwellBar,
    request: Request,
    modes: Modes,
    coef: dict[str, np.ndarray],
    cols: slice,
    elastic: _ElasticPart | None,
) -> dict[str, np.ndarray]:
    """Sums over the modes ``cols`` of every requested series.

    With ``elastic``, the series are of the remainder r_n = a_n - e_n (the strain energy of
    2 e_n r_n + r_n^2); the closed-form part is added in :func:`_observables`.
    """
    a = coef["a"][:, cols]
    e = np.zeros_like(a)
    if elastic is not None:
        e = elastic.coefficients(modes, cols, "g")
        a = a - e
    out: dict[str, np.ndarray] = {}
    k = modes.k[cols]
    if request.profile_x_um.size:
        out["stress"] = a @ np.cos(k[:, None] * np.abs(request.profile_x_um)[None, :])
    if request.wants_u:
        ia = coef["Ia"][:, cols]
        if elastic is not None:
            ia = ia - elastic.coefficients(modes, cols, "ig")
        sk = modes.sin_over_k(np.abs(request.x_um), cols)
        out["S"] = a @ sk
        out["IS"] = ia @ sk
        if request.velocity:
            da = coef["da"][:, cols]
            if elastic is not None:
                da = da - elastic.coefficients(modes, cols, "dg")
            out["St"] = da @ sk
    if request.strain_energy:
        w = k**2 * (bar.L_um / 2)  # int_0^L sin^2(k x) dx = L/2 for k > 0
        out["W"] = bar.energy_factor() * PJ_PER_PA_UM3 * ((a * (a + 2 * e)) @ w)
    return out


def _mode_sums(
    bar: MaxwellBar,
    tl: Timeline,
    request: Request,
    n0: int,
    n1: int,
    elastic: _ElasticPart | None,
    chunks: list | None = None,
) -> dict[str, np.ndarray]:
    """Contributions of the modes n0 <= n < n1, in chunks of bounded memory.

    With ``chunks`` (a list), the coefficients of every chunk are appended to it.
    """
    out: dict[str, np.ndarray] = {}
    step = max(8, _CHUNK // max(tl.t.size, 1))
    for c0 in range(n0, n1, step):
        modes = Modes(bar, c0, min(n1, c0 + step))
        coef = coefficients(modes, tl, request.wants_u, request.velocity)
        cols = slice(0, modes.n)
        if chunks is not None:
            chunks.append((modes, coef, cols))
        part = _series(bar, request, modes, coef, cols, elastic)
        for key, val in part.items():
            out[key] = out[key] + val if key in out else val
    return out


def _observables(
    bar: MaxwellBar,
    tl: Timeline,
    request: Request,
    raw: dict,
    elastic: _ElasticPart | None,
) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    t = tl.t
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
            gram = sh.gradient_gram
            we = np.einsum("ti,ij,tj->t", elastic.g, gram, elastic.g)
            raw["W"] = raw["W"] + bar.energy_factor() * PJ_PER_PA_UM3 * we
    at0 = _at_rest_start(bar, tl.protocol, t)
    if "stress" in raw:
        out["stress"] = raw["stress"]
        if at0.any():
            out["stress"][at0] = _stress_at_rest_start(bar, tl.protocol, request.profile_x_um)
    if "S" in raw:
        xs = np.abs(request.x_um)
        sign = np.where(request.x_um < 0, -1.0, 1.0)[None, :]
        m, im, mt = motor_stress_integrals(
            tl.protocol, bar.l0_um, xs, t, left=True, samples=(tl.sig0, tl.isig0, tl.dsig0)
        )
        ceta = bar.c * bar.eta_Pa_s
        ref = _reference(tl.protocol, t, raw["S"] - m)
        u = (bar.tau_s * (raw["S"] - m - ref) + (raw["IS"] - im)) / ceta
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


def _at_rest_start(bar: MaxwellBar, protocol: StressProtocol, t: np.ndarray) -> np.ndarray:
    """Rows set exactly: glass at 0+ when starting from rest (the series converges only in L2)."""
    if bar.scene == "glass" and protocol.starts_at_rest:
        return t == 0.0
    return np.zeros(t.size, dtype=bool)


def _stress_at_rest_start(bar: MaxwellBar, protocol: StressProtocol, x: np.ndarray) -> np.ndarray:
    """Glass at 0+ from rest: Sigma = sigma_m exactly (the series converges only in L2)."""
    xp = np.abs(x)
    s = np.full(xp.shape, protocol.sigma_out_Pa)  # sigma_0(0) = 0: pulses rise from 0
    if bar.end == "free":
        s = np.where(xp >= bar.L_um, 0.0, s)
    return s


def sorted_times(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct times in increasing order and where each of ``t`` is among them
    (``np.unique(t, return_inverse=True)``, without its sort when t already increases)."""
    if t.size and (t[1:] > t[:-1]).all():
        return t, np.arange(t.size)
    return np.unique(t, return_inverse=True)


def _with_start(protocol: StressProtocol, t: np.ndarray) -> tuple[np.ndarray, int]:
    """The sorted times with t = 0 added after a history (the displacements' reference)."""
    if protocol.starts_at_rest or (t.size and t[0] == 0.0):
        return t, 0
    return np.concatenate([[0.0], t]), 1


def _reference(protocol: StressProtocol, t: np.ndarray, s_minus_m: np.ndarray) -> np.ndarray:
    """(S - M) just before the record's start: 0 from rest, the row at t = 0 otherwise."""
    if protocol.starts_at_rest:
        return np.zeros((1, s_minus_m.shape[1]))
    if t[0] != 0.0:
        msg = "internal: a solve after a history must include t = 0"
        raise RuntimeError(msg)
    return s_minus_m[:1]


class _Converged:
    """The outcome of the truncation loop: observables, and optionally the coefficients."""

    def __init__(self, tl, elastic, full, n, worst, chunks) -> None:
        self.tl, self.elastic, self.full = tl, elastic, full
        self.n, self.worst, self.chunks = n, worst, chunks


def _check_truncation(n: int, worst: float, options: SolverOptions) -> None:
    """Raise :class:`TruncationError` if ``n`` modes miss ``options.tol`` and it is strict."""
    if worst <= options.tol or not options.strict:
        return
    msg = (
        f"exact solver: {n} modes reach a relative accuracy of only {worst:.2e}, "
        f"short of tol = {options.tol:.1e}; raise max_modes (now {options.max_modes}) "
        "or avoid output times very close to t = 0 with an incompatible initial stress"
    )
    raise TruncationError(msg)


def _converge(
    bar: MaxwellBar,
    protocol: StressProtocol,
    request: Request,
    t: np.ndarray,
    options: SolverOptions,
    keep: bool = False,
) -> _Converged:
    """Double the number of modes until N and N/2 agree to ``options.tol`` (module doc)."""
    later = ~_at_rest_start(bar, protocol, t) if bar.scene == "glass" else np.ones(t.size, bool)
    # first pass: the first modes (and the closed-form part's time functions) at once; with
    # springs the remainder series falls like k^-5 and a quarter as many suffice to start
    n = _N0 // 4 if bar.has_springs else _N0
    extra = _ElasticPart.rate(bar) if bar.has_springs else None
    modes = Modes(bar, 0, n, extra=extra)
    tl = Timeline(protocol, t)
    coef = coefficients(modes, tl, request.wants_u, request.velocity)
    elastic = None
    if bar.has_springs:
        conv = {key: None if val is None else val[:, n:] for key, val in coef.items()}
        elastic = _ElasticPart(bar, tl, conv)
    chunks = [(modes, coef, slice(0, n))] if keep else None
    raw = _series(bar, request, modes, coef, slice(0, n // 2), elastic)
    added = _series(bar, request, modes, coef, slice(n // 2, n), elastic)
    while True:
        part = _observables(bar, tl, request, raw, elastic)
        raw = {key: raw[key] + added[key] for key in raw}
        full = _observables(bar, tl, request, raw, elastic)
        worst = 0.0
        for key, val in full.items():
            val, ref = val[later], part[key][later]  # glass at 0+ is set exactly
            scale = float(np.max(np.abs(val))) if val.size else 0.0
            if scale > 0.0:
                worst = max(worst, float(np.max(np.abs(val - ref))) / scale)
        if worst <= options.tol:
            return _Converged(tl, elastic, full, n, worst, chunks)
        if 2 * n > options.max_modes:
            _check_truncation(n, worst, options)
            return _Converged(tl, elastic, full, n, worst, chunks)
        added = _mode_sums(bar, tl, request, n, 2 * n, elastic, chunks)
        n *= 2


def solve_exact(
    bar: MaxwellBar,
    protocol: StressProtocol,
    request: Request,
    options: SolverOptions | None = None,
) -> Solution:
    """Evaluate the modal solution on ``request`` to the tolerance ``options.tol``."""
    options = options or SolverOptions()
    request.check_against(bar)
    check_history(bar, protocol)
    t, inv = sorted_times(request.t_s)
    t, shift = _with_start(protocol, t)
    inv = inv + shift
    if options.kernel:
        full, n, worst = _solve_compiled(bar, protocol, request, t, options)
    else:
        res = _converge(bar, protocol, request, t, options)
        full, n, worst = res.full, res.n, res.worst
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


def _solve_compiled(bar, protocol, request: Request, t: np.ndarray, options):
    """The observables of :func:`_converge` from the compiled kernel
    (:func:`rhofit.solvers.kernel.bar_solve`: the same rule, the same rows set exactly)."""
    at0 = _at_rest_start(bar, protocol, t)
    x, xp = request.x_um, request.profile_x_um
    u, v, stress, W, n, worst, *_ = bar_solve(
        bar, protocol, t, ~at0, np.abs(x), np.abs(xp), request.velocity,
        request.strain_energy, options.tol, options.max_modes,
    )  # fmt: skip
    _check_truncation(n, worst, options)
    return compiled_observables(bar, protocol, request, at0, True, u, v, stress, W), n, worst


def compiled_observables(bar, protocol, request: Request, at0, flat, u, v, stress, W) -> dict:
    """The observables :func:`_observables` returns, from a kernel's arrays (at |x|): the
    sign of u and v, and the rows glass at 0+ from rest has exactly (``at0``): u = 0 there,
    and with ``flat`` (a series spring, as the Maxwell bar's) the stress sigma_m and v = 0."""
    x, xp = request.x_um, request.profile_x_um
    full = {}
    if xp.size:
        if at0.any() and flat:
            stress[at0] = _stress_at_rest_start(bar, protocol, xp)
        full["stress"] = stress
    if x.size:
        sign = np.where(x < 0, -1.0, 1.0)[None, :]
        u[at0] = 0.0  # glass at 0+: no instantaneous displacement without springs
        full["u"] = sign * u
        if request.velocity:
            if flat:
                v[at0] = 0.0  # glass at 0+: Sigma = sigma_m is flat away from l0 and L
            full["v"] = sign * v
    if request.strain_energy:
        full["W"] = W
    return full
