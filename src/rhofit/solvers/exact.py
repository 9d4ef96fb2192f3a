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
"""

from __future__ import annotations

import dataclasses
import types

import numpy as np

from rhofit.models.bar import PJ_PER_PA_UM3, MaxwellBar
from rhofit.models.protocol import StressProtocol, pulse_curves
from rhofit.solvers.base import (
    Request,
    Solution,
    SolverOptions,
    check_history,
    motor_stress_integrals,
)
from rhofit.solvers.elastic import ElasticShapes
from rhofit.solvers.kernel import bar_solve
from rhofit.solvers.kernel import parameters as kernel_parameters
from rhofit.solvers.kernel_gram import gram_add, gram_layout, gram_sources
from rhofit.solvers.modal import (
    Modes,
    Timeline,
    apart,
    coefficients,
    initial_state,
    sin_over_k,
)
from rhofit.solvers.transfer import wavenumbers

__all__ = [
    "solve_exact",
    "EnergyGram",
    "ModalField",
    "SteadyFlowField",
    "TruncationError",
]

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
    t, inv = np.unique(request.t_s, return_inverse=True)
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
    full = {}
    if xp.size:
        if at0.any():
            stress[at0] = _stress_at_rest_start(bar, protocol, xp)
        full["stress"] = stress
    if x.size:
        sign = np.where(x < 0, -1.0, 1.0)[None, :]
        for key, val in (("u", u), ("v", v)) if request.velocity else (("u", u),):
            val[at0] = 0.0  # glass at 0+: no displacement, a flat stress away from l0 and L
            full[key] = sign * val
    if request.strain_energy:
        full["W"] = W
    return full, n, worst


class EnergyGram:
    r"""The strain energy as a quadratic form in the protocol's stresses.

    The sources are :math:`\sigma_{out}` and each pulse's :math:`\sigma_{act}`, in this order
    (the pulses in the protocol's order); each pulse's ``sigma_rel_Pa`` must be 0, so that
    the motor stress is linear in them. The stress is linear in the motor stress, so for
    amplitudes c (the protocol's own stresses, or any others) the energy is

    .. math::

        W(t) = \sum_{ij} c_i c_j\, G_{ij}(t), \qquad
        G_{ij} = \frac{w h}{kN}\Big[\sum_n \frac{L k_n^2}{2}
        (r^i_n r^j_n + r^i_n e^j_n + e^i_n r^j_n) + g^i\cdot\Gamma g^j\Big],

    with :math:`a^i_n = r^i_n + e^i_n` the coefficients of the unit source i and its
    closed-form part (:class:`_ElasticPart`, :math:`\Gamma` its gradient Gram matrix): the
    terms of :func:`_series` and :func:`_observables` for one source, so that W at the
    protocol's stresses is that of :func:`solve_exact` with the same modes (to rounding).
    All sources are solved in one pass (:func:`_source_coefficients`).

    ``G`` (S, S, n_t) holds the first :attr:`n` modes, ``half`` the first n/2: the
    truncation rule of this module applies to W at the amplitudes a caller chooses
    (:meth:`converged`), and :meth:`refine` doubles n, adding only the new modes. The first
    pass is that of :func:`solve_exact` (16 modes with springs). Used by the strain-energy
    fit, which solves the amplitudes inside each evaluation.
    """

    def __init__(
        self, bar: MaxwellBar, protocol: StressProtocol, t: np.ndarray, kernel: bool = True
    ) -> None:
        if any(p.sigma_rel_Pa != 0.0 for p in protocol.pulses):
            msg = "EnergyGram: every pulse must relax to sigma_rel_Pa = 0"
            raise ValueError(msg)
        check_history(bar, protocol)
        self.bar = bar
        self.t = np.asarray(t, dtype=float)
        self.sources = _UnitSources(protocol, self.t)
        self.factor = bar.energy_factor() * PJ_PER_PA_UM3
        #: the compiled kernel's parameters and the unit pulses (None: the NumPy path)
        self._kernel = None
        if kernel:
            units = [dataclasses.replace(p, sigma_act_Pa=1.0) for p in protocol.pulses]
            self._kernel = kernel_parameters(
                bar, StressProtocol(1.0, tuple(units), protocol.history_s)
            )
            self._compiled_first_pass()
            return
        springs = bar.has_springs
        n = _N0 // 4 if springs else _N0
        modes = Modes(bar, 0, n, extra=_ElasticPart.rate(bar) if springs else None)
        a = _source_coefficients(modes, self.sources)  # (S, n (+2), n_t)
        self.g = None
        closed = 0.0
        if springs:
            # _ElasticPart of each source: g = (sigma_out, sigma_0) + (beta_inf/tau) Phi_inf[.]
            tau, lp, ell = bar.tau_s, bar.penetration_length_um, bar.ell_um
            g = ((1.0 - ell**2 / lp**2) / tau) * a[:, n:]  # (S, 2, n_t)
            g[0, 0] += 1.0
            g[1:, 1] += self.sources.sig0[1:]
            self.g = g
            gram = ElasticShapes.of(bar.L_um, bar.l0_um, lp, bar.end).gradient_gram
            closed = np.einsum("iat,ab,jbt->ijt", g, gram, g)
        h = n // 2
        self.half = self.factor * (self._modal(modes, a, slice(0, h)) + closed)
        self.G = self.half + self.factor * self._modal(modes, a, slice(h, n))
        self.n = n

    def _modal(self, modes: Modes, a: np.ndarray, cols: slice) -> np.ndarray:
        """The modes ``cols``' part of G: w_n (r^i r^j + r^i e^j + e^i r^j) summed."""
        R = a[:, cols]
        w = (modes.k[cols] ** 2 * (self.bar.L_um / 2))[:, None]  # int_0^L sin^2(k x) = L/2
        if self.g is None:
            return np.einsum("int,jnt->ijt", R * w, R)
        g = self.g
        wB = (self.bar.tau_s / modes.B[cols])[:, None]
        E = wB * (g[:, 0:1] * modes.p[cols, None] + g[:, 1:2] * modes.q[cols, None])
        R = R - E
        Rw = R * w
        cross = np.einsum("int,jnt->ijt", Rw, E)
        return np.einsum("int,jnt->ijt", Rw, R) + cross + cross.transpose(1, 0, 2)

    def _compiled_first_pass(self) -> None:
        """G and half of the first 16 modes, and g, from the compiled kernel
        (:func:`rhofit.solvers.kernel.gram_add`: the same terms, every mode's coefficients
        by the stable forms)."""
        g, pulses = self._kernel
        self._layout = gram_layout(pulses, self.t)
        self.g = gram_sources(g, self._layout, pulses, self.t)
        lp = self.bar.penetration_length_um
        gram = ElasticShapes.of(self.bar.L_um, self.bar.l0_um, lp, self.bar.end).gradient_gram
        closed = np.einsum("iat,ab,jbt->ijt", self.g, gram, self.g)
        n = _N0 // 4
        self.half = self.factor * closed
        gram_add(g, self._layout, self.t, self.g, 0, n // 2, self.half)
        self.G = self.half.copy()
        gram_add(g, self._layout, self.t, self.g, n // 2, n, self.G)
        self.n = n

    def refine(self) -> None:
        """Double the modes (the new ones only, in chunks of bounded memory): ``half``
        becomes the present G."""
        if self._kernel is not None:
            G = self.G.copy()
            gram_add(self._kernel[0], self._layout, self.t, self.g, self.n, 2 * self.n, G)
            self.half, self.G = self.G, G
            self.n *= 2
            return
        S, m = self.G.shape[0], self.t.size
        step = max(8, _CHUNK // max(S * m, 1))
        G = self.G
        for c0 in range(self.n, 2 * self.n, step):
            modes = Modes(self.bar, c0, min(2 * self.n, c0 + step))
            a = _source_coefficients(modes, self.sources)
            G = G + self.factor * self._modal(modes, a, slice(0, modes.n))
        self.half, self.G = self.G, G
        self.n *= 2

    def converged(self, c: np.ndarray, tol: float) -> bool:
        """The truncation rule of this module for W = c.G.c: n and n/2 modes agree to
        ``tol`` of the largest magnitude of W."""
        W = np.einsum("ijt,i,j->t", self.G, c, c)
        Wh = np.einsum("ijt,i,j->t", self.half, c, c)
        scale = float(np.max(np.abs(W))) if W.size else 0.0
        return scale == 0.0 or float(np.max(np.abs(W - Wh))) <= tol * scale


class _UnitSources:
    """The unit sources of :class:`EnergyGram` at the times t: sigma_out = 1 alone, then each
    pulse with sigma_act = 1 alone, their segments between every break point (one constant
    and one exponential per pulse and segment, as :class:`~rhofit.models.protocol.Segment`)
    and each source's sigma_0(t) (S, n_t), by :func:`~rhofit.models.protocol.pulse_curves`
    with sigma_act = 1 and sigma_rel = 0."""

    def __init__(self, protocol: StressProtocol, t: np.ndarray) -> None:
        self.protocol, self.t = protocol, t
        pulses = protocol.pulses
        on, off = (np.array([getattr(p, k) for p in pulses]) for k in ("t_on_s", "t_off_s"))
        ta, tr = (np.array([getattr(p, k) for p in pulses]) for k in ("tau_act_s", "tau_rel_s"))
        s_off = -np.expm1(-(off - on) / ta)  # Pulse.sigma_off_Pa of a unit pulse
        self.rates = np.concatenate([1.0 / ta, 1.0 / tr])
        t_end = float(t.max()) if t.size else 1.0
        knots = [b for b in protocol.breakpoints if b < t_end] + [t_end]
        starts = np.array(knots[:-1])
        nseg, P = starts.size, len(pulses)
        st = starts[None, :]
        rising = (st >= on[:, None]) & (st < off[:, None])
        falling = st >= off[:, None]
        self.C0 = np.where(rising, 1.0, 0.0)
        self.MU = np.where(rising, 1.0 / ta[:, None], np.where(falling, 1.0 / tr[:, None], 1.0))
        self.AM = np.where(
            rising,
            -np.exp(-np.maximum(st - on[:, None], 0.0) * self.MU),
            np.where(
                falling, s_off[:, None] * np.exp(-np.maximum(st - off[:, None], 0.0) * self.MU), 0.0
            ),
        )
        if not t.size or (np.diff(t) <= 0).any() or t[0] < 0:
            msg = "EnergyGram needs strictly increasing times >= 0"
            raise ValueError(msg)
        # a time on a break point (t > 0) belongs to the segment before it (modal.py)
        seg_of = np.minimum(np.maximum(np.searchsorted(starts, t, side="left") - 1, 0), nseg - 1)
        self.bounds = np.searchsorted(seg_of, np.arange(nseg + 1), side="left")
        self.since = t - starts[seg_of]
        self.lengths = np.diff(starts)
        self.em_mu = np.expm1(-self.MU[:, seg_of] * self.since[None, :])  # (P, n_t)
        self.emu_end = np.expm1(-self.MU[:, :-1] * self.lengths[None, :])  # (P, nseg - 1)
        self.sig0 = np.zeros((P + 1, t.size))
        if P:
            col = (on[:, None], off[:, None], 1.0, ta[:, None], tr[:, None], 0.0, s_off[:, None])
            self.sig0[1:] = pulse_curves(t, *col, left=True)[0]
        # what initial_state reads of a Timeline: the background's history
        self.background = types.SimpleNamespace(history=protocol.history_s, sigma_out=1.0)

    def protocols(self) -> list[StressProtocol]:
        """The unit sources as protocols (for the general path)."""
        h = self.protocol.history_s
        units = [dataclasses.replace(p, sigma_act_Pa=1.0) for p in self.protocol.pulses]
        return [StressProtocol(1.0, (), h)] + [StressProtocol(0.0, (p,)) for p in units]


def _source_coefficients(modes: Modes, src: _UnitSources) -> np.ndarray:
    r"""Coefficients a_n(t) of each unit source, (S, n, n_t).

    :func:`~rhofit.solvers.modal.coefficients_fast` for the S protocols at once: they share
    the modes, the segments and the exponentials of the modes' rates, and differ in their
    constants and exponentials per segment. Time runs along the last axis. Within a
    segment, with :math:`\epsilon = \mathrm{expm1}(-\lambda T)`, :math:`\Phi_0 =
    -\epsilon/\lambda` (T for λ = 0), :math:`\epsilon_\mu = \mathrm{expm1}(-\mu T)`,
    :math:`\sigma_0 = c_0 + c_1(1 + \epsilon_\mu)`, :math:`b = \beta(p\sigma_{out} + q c_0)`
    and :math:`d = \beta q c_1/(\lambda - \mu)`, coefficients_fast's state
    :math:`z = (1 + \epsilon) Z + b\Phi_0 + (\epsilon_\mu - \epsilon) d` is
    :math:`Z + \epsilon (Z - d) + \Phi_0 b + \epsilon_\mu d`, so a = (τ s + z)/B is four
    terms of per-segment vectors, one product each with the exponentials. Near a resonance
    (a rate within 1e-4 of a pulse's) the general path, source by source.
    """
    lam = modes.lam
    if not apart(lam, src.rates).all():
        tls = [Timeline(p, src.t) for p in src.protocols()]
        return np.stack([coefficients(modes, tl, False, False)["a"].T for tl in tls])
    beta, B, taus, p, q = modes.beta, modes.B, modes.taus, modes.p, modes.q
    (P, nseg), n = src.C0.shape, lam.size
    D = np.divide(
        (beta * q)[None, None, :] * src.AM[:, :, None],
        lam[None, None, :] - src.MU[:, :, None],
        out=np.zeros((P, nseg, n)),
        where=src.AM[:, :, None] != 0.0,
    )  # (P, nseg, n)
    pos = lam > 0
    inv_lam = np.where(pos, 1.0 / np.where(pos, lam, 1.0), 0.0)[:, None]

    def exps(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        em = np.expm1(-lam[:, None] * T[None, :])
        phi0 = em * -inv_lam
        if not pos.all():
            phi0[~pos] = T  # lam = 0: int_0^T dr
        return em, phi0

    em, phi0 = exps(src.since)  # (n, n_t), every source's
    em_end, phi0_end = exps(src.lengths)  # (n, nseg - 1)
    bp, bq, tq = beta * p, beta * q, taus * q
    Z = np.zeros((P + 1, n))
    Z[0] = initial_state(modes, src.background)
    out = np.empty((P + 1, n, src.t.size))
    for s in range(nseg):
        ZD = Z.copy()
        ZD[1:] -= D[:, s]
        b = np.empty((P + 1, n))
        b[0] = bp
        b[1:] = src.C0[:, s, None] * bq
        lo, hi = src.bounds[s], src.bounds[s + 1]
        if hi > lo:
            base = Z.copy()
            base[0] += taus * p
            base[1:] += (src.C0[:, s] + src.AM[:, s])[:, None] * tq
            Dp = (D[:, s] + src.AM[:, s, None] * tq) / B
            out[:, :, lo:hi] = (
                (base / B)[:, :, None]
                + em[None, :, lo:hi] * (ZD / B)[:, :, None]
                + phi0[None, :, lo:hi] * (b / B)[:, :, None]
            )
            out[1:, :, lo:hi] += src.em_mu[:, None, lo:hi] * Dp[:, :, None]
        if s < nseg - 1:
            Z = Z + em_end[:, s] * ZD + phi0_end[:, s] * b
            Z[1:] += src.emu_end[:, s, None] * D[:, s]
    return out


class ModalField:
    """One modal solution at fixed times, evaluated at any material points.

    The coefficients depend on the parameters and the times only, so once they are known
    (truncated by the rule of this module on ``probe_x``), the displacement
    :math:`u(X, t)` and the strain :math:`\\partial_X u` at new points cost one small
    matrix product each. Used by the kymograph fit, which solves for each path's reference
    position X.

    .. math::

        c\\eta\\,\\partial_X u = \\tau(\\Sigma - \\sigma_m) + \\int_0^t (\\Sigma - \\sigma_m)\\,dt'
    """

    def __init__(
        self,
        bar: MaxwellBar,
        protocol: StressProtocol,
        t_s: np.ndarray,
        probe_x_um: np.ndarray,
        options: SolverOptions | None = None,
    ) -> None:
        options = options or SolverOptions()
        self.t = np.asarray(t_s, dtype=float)
        if (np.diff(self.t) <= 0).any():
            msg = "ModalField needs strictly increasing times"
            raise ValueError(msg)
        request = Request(t_s=self.t, x_um=probe_x_um)
        request.check_against(bar)
        check_history(bar, protocol)
        self.bar, self.protocol = bar, protocol
        t_all, self._shift = _with_start(protocol, self.t)
        if options.kernel:
            a, ia, sig0, isig0 = self._compiled(t_all, request.x_um, options)
        else:
            a, ia, sig0, isig0 = self._numpy(t_all, request, options)
        # c eta u = tau (S - M - ref) + (IS - IM) with S = a sk, IS = ia sk, M = sigma_out x
        # + sigma_0 min(x, l0), IM = sigma_out t x + int sigma_0 min(x, l0), and ref the row
        # at t = 0 after a history (r0 = 1) or 0 from rest (r0 = 0); so, formed once here,
        #   c eta u = P sk - alpha x - beta min(x, l0)  (+ G w_int(x) with springs),
        #   c eta e = P ck - alpha - beta H(l0 - x)     (+ G w(x)),
        # P = tau (a - r0 a_0) + ia, alpha = sigma_out (t + tau (1 - r0)),
        # beta = tau (sigma_0 - r0 sigma_0(0)) + int sigma_0, G likewise of the closed form
        tau = bar.tau_s
        r0 = 0.0 if protocol.starts_at_rest else 1.0
        ceta, keep = bar.c * bar.eta_Pa_s, slice(self._shift, None)
        t = t_all[:, None]
        self._P = ((tau * (a - r0 * a[:1]) + ia) / ceta)[keep]
        self._alpha = (protocol.sigma_out_Pa * (t + tau * (1.0 - r0)) / ceta)[keep]
        sig0, isig0 = sig0[:, None], isig0[:, None]
        self._beta = ((tau * (sig0 - r0 * sig0[:1]) + isig0) / ceta)[keep]
        el = self._el
        self._G = None if el is None else ((tau * (el.g - r0 * el.g[:1]) + el.ig) / ceta)[keep]
        at0 = _at_rest_start(bar, protocol, t_all)[keep]
        self._at0 = at0 if at0.any() else None

    def _numpy(self, t_all: np.ndarray, request: Request, options: SolverOptions) -> tuple:
        """a_n and their integrals over all modes, (n_t, N) each (the elastic part taken
        out), and sigma_0 with its integral at ``t_all``: the NumPy path."""
        res = _converge(self.bar, self.protocol, request, t_all, options, keep=True)
        self.modes = res.n
        self.estimated_error = res.worst
        self._el = res.elastic
        a, ia, k = [], [], []
        for modes, coef, cols in res.chunks:
            ac, iac = coef["a"][:, cols], coef["Ia"][:, cols]
            if self._el is not None:
                ac = ac - self._el.coefficients(modes, cols, "g")
                iac = iac - self._el.coefficients(modes, cols, "ig")
            a.append(ac)
            ia.append(iac)
            k.append(modes.k[cols])
        self._k = np.concatenate(k)
        return np.hstack(a), np.hstack(ia), res.tl.sig0, res.tl.isig0

    def _compiled(self, t_all: np.ndarray, x_um: np.ndarray, options: SolverOptions) -> tuple:
        """What :meth:`_numpy` gives, from the compiled kernel."""
        bar, protocol = self.bar, self.protocol
        later = ~_at_rest_start(bar, protocol, t_all)
        empty = np.empty(0)
        _, _, _, _, n, worst, a, ia, g, ig = bar_solve(
            bar, protocol, t_all, later, np.abs(x_um), empty, False, False, options.tol,
            options.max_modes, keep=True,
        )  # fmt: skip
        _check_truncation(n, worst, options)
        self.modes, self.estimated_error, self._el = n, worst, None
        if bar.has_springs:
            shapes = ElasticShapes.of(bar.L_um, bar.l0_um, bar.penetration_length_um, bar.end)
            self._el = types.SimpleNamespace(g=g, ig=ig, shapes=shapes)
        self._k = wavenumbers(bar.L_um, bar.l0_um, bar.end, 0, n)[0]
        sig0, isig0, _ = protocol.samples(t_all, left=True)
        return a, ia, sig0, isig0

    def _check_x(self, x_um) -> np.ndarray:
        x_um = np.asarray(x_um, dtype=float)
        if x_um.size and np.abs(x_um).max() > self.bar.L_um * (1 + 1e-12):
            msg = f"material points must lie in [-L_um, L_um] = +-{self.bar.L_um:g} um"
            raise ValueError(msg)
        return x_um

    def displacement(self, x_um: np.ndarray) -> np.ndarray:
        """u(X, t), shape (n_t, n_x), X signed."""
        return self.displacement_and_strain(x_um, strain=False)[0]

    def strain(self, x_um: np.ndarray) -> np.ndarray:
        """:math:`\\partial_X u(X, t)`, shape (n_t, n_x) (even in X)."""
        return self.displacement_and_strain(x_um)[1]

    def trig(self, x_um: np.ndarray, n_modes: int | None = None) -> tuple:
        """sin(k_n |X|)/k_n and cos(k_n |X|) for the first ``n_modes`` modes (default: all).

        Fields of the same bar share their wave numbers; pass the result of the field with
        the most modes to :meth:`displacement_and_strain` of the others.
        """
        x_um = self._check_x(x_um)
        xs = np.abs(x_um)
        n = n_modes or self._k.size
        k = self._k[:n] if n <= self._k.size else self._wavenumbers(n)
        kx = k[:, None] * xs[None, :]
        return x_um, sin_over_k(k, xs, kx), np.cos(kx)

    def _wavenumbers(self, n: int) -> np.ndarray:
        idx = np.arange(n, dtype=float)
        shift = 0.5 if self.bar.end == "free" else 0.0
        return (idx + shift) * np.pi / self.bar.L_um

    def displacement_and_strain(
        self, x_um: np.ndarray, strain: bool = True, trig: tuple | None = None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """u(X, t) and (with ``strain``) its derivative in X, each (n_t, n_x).

        ``trig``: the result of :meth:`trig` at the same X for at least as many modes.
        """
        x_um, sk, ck = trig if trig is not None else self.trig(x_um)
        xs = np.abs(x_um)
        nk = self._k.size
        l0 = self.bar.l0_um
        u = self._P @ sk[:nk] - self._alpha * xs[None, :] - self._beta * np.minimum(xs, l0)[None, :]
        if self._G is not None:
            u += self._G @ self._el.shapes.integral(xs)
        if self._at0 is not None:
            u[self._at0] = 0.0
        u *= np.where(x_um < 0, -1.0, 1.0)[None, :]
        if not strain:
            return u, None
        e = self._P @ ck[:nk] - self._alpha - self._beta * (xs < l0)[None, :]
        if self._G is not None:
            e += self._G @ self._el.shapes.value(xs)
        if self._at0 is not None:
            e[self._at0] = 0.0
        return u, e


class SteadyFlowField:
    r"""The steady flow of a Maxwell bar on glass under its background stress alone.

    After an infinite history of :math:`\sigma_{out}` (``history_s = inf``, no pulses) the
    glass bar (seed eq. 1.3, 1.5, 1.6 and 1.7 with :math:`\sigma_m = \sigma_{out}` on the
    whole bar) is in its steady state: the stress no longer changes, so eq. 1.6 leaves
    :math:`(\lambda + 2\mu)\eta\,\partial_{xx}v = \partial_x(\Sigma - \sigma_{out})` and
    eq. 1.3 :math:`\partial_x\Sigma = \gamma v`. With a free end (:math:`\Sigma(L) = 0`) and
    the symmetry :math:`\partial_x\Sigma(0) = 0` the solution is

    .. math::

        \Sigma = \sigma_{out}\Bigl(1 - \frac{\cosh(x/\ell)}{\cosh(L/\ell)}\Bigr), \qquad
        v = \frac{\partial_x\Sigma}{\gamma}
          = -\frac{\sigma_{out}}{\gamma\ell}\,\frac{\sinh(x/\ell)}{\cosh(L/\ell)},

    and since the record's start :math:`u(X, t) = t\,v(X)`, :math:`\partial_X u = t\,v'(X)`:
    the limit that the modal series of :class:`ModalField` reaches, summed in closed form
    (exact: no modes, no truncation). The interface of :class:`ModalField`.
    """

    modes = 0
    estimated_error = 0.0

    def __init__(self, bar: MaxwellBar, protocol: StressProtocol, t_s: np.ndarray) -> None:
        if not self.applies(bar, protocol):
            msg = (
                "SteadyFlowField: needs a Maxwell bar on glass with a free end under its "
                "background stress alone, after an infinite history"
            )
            raise ValueError(msg)
        self.bar, self.protocol = bar, protocol
        self.t = np.asarray(t_s, dtype=float)
        if (np.diff(self.t) <= 0).any():
            raise ValueError("SteadyFlowField needs strictly increasing times")
        self._ell = bar.ell_um
        self._v = -protocol.sigma_out_Pa / (bar.gamma_Pa_s_per_um2 * self._ell)
        self._cosh_L = 1.0 + np.exp(-2.0 * bar.L_um / self._ell)  # 2 cosh(L/ell) e^(-L/ell)

    @staticmethod
    def applies(bar, protocol: StressProtocol) -> bool:
        """Is the field of ``bar`` under ``protocol`` this steady flow?"""
        return (
            getattr(bar, "rheology", None) == "maxwell"
            and bar.scene == "glass"
            and bar.end == "free"
            and not protocol.pulses
            and np.isinf(protocol.history_s)
        )

    _check_x = ModalField._check_x  # points within the bar

    def trig(self, x_um: np.ndarray, n_modes: int | None = None) -> tuple:
        """No modes: the points alone (the interface of :meth:`ModalField.trig`)."""
        x_um = self._check_x(x_um)
        empty = np.zeros((0, x_um.size))
        return x_um, empty, empty

    # u(X, t) and its derivative in X alone, as ModalField's
    displacement, strain = ModalField.displacement, ModalField.strain

    def displacement_and_strain(
        self, x_um: np.ndarray, strain: bool = True, trig: tuple | None = None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """u(X, t) and (with ``strain``) its derivative in X, each (n_t, n_x).

        sinh(X/ell)/cosh(L/ell) and cosh(X/ell)/cosh(L/ell) are written with exponentials
        of arguments <= 0, so that no ratio of two large numbers is formed when L >> ell.
        """
        x_um = trig[0] if trig is not None else self._check_x(x_um)
        ell, L = self._ell, self.bar.L_um
        xs = np.abs(x_um)
        near = np.exp((xs - L) / ell) / self._cosh_L
        back = -2.0 * xs / ell  # the exponent of the image term e^(-|x|/ell) / e^(|x|/ell)
        t = self.t[:, None]
        sinh = np.where(x_um < 0, -1.0, 1.0) * near * -np.expm1(back)
        u = t * (self._v * sinh)[None, :]
        if not strain:
            return u, None
        return u, t * (self._v / ell * near * (1.0 + np.exp(back)))[None, :]
