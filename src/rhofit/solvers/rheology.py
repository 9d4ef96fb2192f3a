r"""The closed-form modal solution of the bar for every rheology (solver ``exact``).

The Maxwell bar keeps its own solver (:mod:`rhofit.solvers.exact`); this module solves the
other rheologies of :mod:`rhofit.models.rheology` (and the Maxwell bar too, as a cross-check)
by the same method. With :math:`\Sigma = \sum_n a_n(t)\cos k_n x` and the strain
:math:`\partial_x u = \sum_n \varepsilon_n(t)\cos k_n x`, each mode is a small linear system
driven by the projection :math:`s_n(t) = p_n\sigma_{out} + q_n\sigma_0(t)` of the motor
stress, with transfer functions :math:`H_n = J/(J + \varphi_n)` and
:math:`G_n = -\varphi_n H_n/c` (:mod:`rhofit.solvers.transfer`; one state for elastic,
Kelvin–Voigt and Maxwell, two for the SLS and Burgers where both friction and a series
spring act). In partial fractions

.. math::

    a_n = h_{\infty} s_n + \sum_j h_j z_j, \qquad
    \varepsilon_n = g_\infty s_n + g_{int}\int_0^t s_n + \sum_j g_j z_j, \qquad
    z_j' = -\lambda_j z_j + s_n,

and every :math:`z_j` is the exact convolution of the piecewise-exponential protocol, from
its state after the history (:func:`rhofit.solvers.modal.coefficients`, the functions of
the Maxwell solver). The displacement series :math:`\sum \varepsilon_n \sin(k_n x)/k_n`
converges slowly (:math:`\varepsilon_n \to -J s_n/c` for large k); its tail is the creep
of the motor stress, summed in closed form:

.. math::

    u(x, t) = \sum_{n<N} \varepsilon_n \frac{\sin k_n x}{k_n}
        + \frac{J}{c} * \bigl(M_N - M\bigr), \qquad
    M = \sigma_{out}\,x + \sigma_0(t)\min(x, l_0), \quad
    M_N = \sum_{n<N} s_n \frac{\sin k_n x}{k_n},

with :math:`J * \sigma = j_1\sigma + f_1\int\sigma + \eta_2^{-1} e^{-(E_2/\eta_2)t} * \sigma`,
so the terms left in the sum fall like :math:`k^{-4}`, as in the Maxwell solver.
Displacements are counted from the record's start (after a history, less their value at
t = 0). Truncation rule, tolerances and errors as in :mod:`rhofit.solvers.exact`.
"""

from __future__ import annotations

import math

import numpy as np

from rhofit.models.bar import PJ_PER_PA_UM3
from rhofit.models.protocol import StressProtocol
from rhofit.models.rheology import compliance
from rhofit.solvers.base import Request, Solution, SolverOptions, field_request
from rhofit.solvers.exact import (
    TruncationError,
    _stress_at_rest_start,
    _with_start,
    compiled_observables,
    sorted_times,
)
from rhofit.solvers.kernel_rheology import rheology_solve
from rhofit.solvers.modal import Modes, Timeline, coefficients, sin_over_k
from rhofit.solvers.transfer import mode_transfer, wavenumbers

__all__ = ["solve_rheology", "RheologyField", "AtRestField", "at_rest", "check_rheology_history"]

_N0 = 64
_CHUNK = 1 << 20  # at most this many (time, mode) pairs in memory at once


def check_rheology_history(bar, protocol: StressProtocol) -> None:
    """Refuse ``history_s = inf`` for a fluid without friction (no steady state exists).

    Solids (elastic, Kelvin–Voigt, SLS) reach a steady state in every scene; fluids
    (Maxwell, Burgers) on springs alone creep for ever (docs/model.md, item 6).
    """
    if math.isinf(protocol.history_s) and not bar.has_friction and compliance(bar).fluid:
        msg = (
            "history_s = inf asks for the steady state of the background stress, but the "
            f"{bar.scene} scene of the {bar.rheology} bar has none (a fluid on springs creeps "
            "for ever: the strain energy keeps growing); give a finite history_s in s"
        )
        raise ValueError(msg)


def _columns(p: np.ndarray, q: np.ndarray, lam: np.ndarray) -> Modes:
    """First-order filters :math:`z' = -\\lambda z + p\\sigma_{out} + q\\sigma_0` as modes."""
    cols = object.__new__(Modes)
    n = lam.size
    cols.k, cols.p, cols.q, cols.lam = np.zeros(n), p, q, lam
    cols.A, cols.B, cols.taus, cols.beta = np.zeros(n), np.ones(n), np.zeros(n), np.ones(n)
    cols.n = n
    return cols


class _Problem:
    """What a solve shares over the mode blocks: the bar's constants and the protocol."""

    def __init__(self, bar, protocol: StressProtocol, t: np.ndarray) -> None:
        self.bar, self.protocol, self.t = bar, protocol, t
        self.comp = compliance(bar)
        self.c = bar.c
        self.tl = Timeline(protocol, t)
        self.rest = protocol.starts_at_rest
        if not self.rest and t[0] != 0.0:
            msg = "internal: a solve after a history must include t = 0"
            raise RuntimeError(msg)
        kN = bar.kN
        gamma = bar.gamma_Pa_s_per_um2 if bar.has_friction else math.inf
        self.a_factor = self.c / kN  # alpha_n = c k^2 / kN
        self.b_factor = self.c / gamma  # beta_n = c k^2 / gamma
        comp = self.comp
        f1, w, rho = comp.f1, 0.0, 0.0
        if comp.eta2 is not None:
            if comp.E2 > 0.0:
                w, rho = 1.0 / comp.eta2, comp.E2 / comp.eta2
            else:
                f1 = f1 + 1.0 / comp.eta2
        self._f1, self._w, self._rho = f1, w, rho
        self._creep_pair: tuple[np.ndarray, np.ndarray] | None = None
        if w == 0.0:  # no retarded element: no filter to solve
            self._set_creep(None)

    def _creep_columns(self) -> Modes | None:
        """The filters of the retarded element (rate rho) driven by sigma_out and sigma_0,
        while the creep is not yet known (the first block solves them with its modes)."""
        if self._creep_pair is not None:
            return None
        return _columns(np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.full(2, self._rho))

    def _set_creep(self, z: np.ndarray | None) -> None:
        r"""(J/c) * sigma_out and (J/c) * sigma_0 since the record's start, and their rates;
        ``z``: the two filters of :meth:`_creep_columns` (None without a retarded element)."""
        tl, t = self.tl, self.t
        f1, w, rho, j1 = self._f1, self._w, self._rho, self.comp.j1
        sig = np.stack([np.full(t.size, tl.sigma_out), tl.sig0], axis=1)
        isig = np.stack([tl.sigma_out * t, tl.isig0], axis=1)
        dsig = np.stack([np.zeros(t.size), tl.dsig0], axis=1)
        val = j1 * sig + f1 * isig
        rate = j1 * dsig + f1 * sig
        if w > 0.0:
            val = val + w * z
            rate = rate + w * (sig - rho * z)
        if not self.rest:
            val = val - val[:1]
        self._creep_pair = (val / self.c, rate / self.c)  # (n_t, 2): out, in

    def _known_creep(self) -> tuple[np.ndarray, np.ndarray]:
        if self._creep_pair is None:  # no block solved yet: the filters alone
            z = coefficients(self._creep_columns(), self.tl, need_integral=False, need_rate=False)
            self._set_creep(z["a"])
        return self._creep_pair

    @property
    def creep(self) -> np.ndarray:
        """(J/c) * sigma_out and (J/c) * sigma_0 since the record's start, (n_t, 2)."""
        return self._known_creep()[0]

    @property
    def creep_rate(self) -> np.ndarray:
        """The rates of :attr:`creep`, (n_t, 2)."""
        return self._known_creep()[1]

    def block(self, n0: int, n1: int, request: Request) -> dict[str, np.ndarray]:
        """Mode coefficients of the modes n0 <= n < n1: k, p, q, a, eps, deps.

        The first call also solves the retarded element's creep filters (:attr:`creep`), in
        one call of :func:`coefficients` with this block's filters.
        """
        bar, tl, t = self.bar, self.tl, self.t
        k, p, q = wavenumbers(bar.L_um, bar.l0_um, bar.end, n0, n1)
        k2 = k**2
        tr = mode_transfer(self.comp, self.a_factor * k2, self.b_factor * k2, self.c)
        rows, which = np.nonzero(tr.pole)
        Z = np.zeros((t.size, k.size, 2))
        extra = self._creep_columns()  # solved with the first block's filters, in one call
        if rows.size or extra is not None:
            cols = _columns(p[rows], q[rows], tr.lam[rows, which])
            if extra is not None:
                cols = _columns(*(np.concatenate([getattr(cols, a), getattr(extra, a)])
                                  for a in ("p", "q", "lam")))  # fmt: skip
            z = coefficients(cols, tl, need_integral=False, need_rate=False)["a"]
            Z[:, rows, which] = z[:, : rows.size]
            if extra is not None:
                self._set_creep(z[:, rows.size :])
        s = p[None, :] * tl.sigma_out + q[None, :] * tl.sig0[:, None]
        out = {"k": k, "p": p, "q": q}
        out["a"] = tr.h_inf[None, :] * s + np.einsum("tnj,nj->tn", Z, tr.h)
        if request.wants_u:
            Is = p[None, :] * (tl.sigma_out * t[:, None]) + q[None, :] * tl.isig0[:, None]
            eps = tr.g_inf * s + tr.g_int * Is + np.einsum("tnj,nj->tn", Z, tr.g)
            if not self.rest:
                eps = eps - eps[:1]
            out["eps"] = eps
            if request.velocity:
                ds = q[None, :] * tl.dsig0[:, None]
                relax = s[:, :, None] - tr.lam[None, :, :] * Z
                out["deps"] = tr.g_inf * ds + tr.g_int * s + np.einsum("tnj,nj->tn", relax, tr.g)
        return out

    @property
    def exact_start(self) -> np.ndarray:
        """Rows known exactly: glass at 0+ from rest (the series converge only in L2 there)."""
        return _exact_start(self.bar, self.protocol, self.t)[0]

    @property
    def instant_spring(self) -> bool:
        """A series spring: on glass at 0+ the stress is sigma_m and nothing moves."""
        return self.comp.j1 > 0.0


def _series(prob: _Problem, request: Request, blk: dict) -> dict[str, np.ndarray]:
    """Sums over one block of modes of every requested series."""
    k, a = blk["k"], blk["a"]
    out: dict[str, np.ndarray] = {}
    if request.profile_x_um.size:
        out["stress"] = a @ np.cos(k[:, None] * np.abs(request.profile_x_um)[None, :])
    if request.wants_u:
        sk = sin_over_k(k, np.abs(request.x_um))
        out["S"] = blk["eps"] @ sk
        out["P"], out["Q"] = blk["p"] @ sk, blk["q"] @ sk
        if request.velocity:
            out["St"] = blk["deps"] @ sk
    if request.strain_energy:
        w = k**2 * (prob.bar.L_um / 2)  # int_0^L sin^2(k x) dx = L/2 for k > 0
        out["W"] = prob.bar.energy_factor() * PJ_PER_PA_UM3 * ((a * a) @ w)
    return out


def _modes_of(blk: dict, cols: slice) -> dict:
    """The modes ``cols`` of a block of :meth:`_Problem.block` (its last axis)."""
    return {key: val[..., cols] for key, val in blk.items()}


def _mode_sums(prob: _Problem, request: Request, n0: int, n1: int, blocks=None) -> dict:
    out: dict[str, np.ndarray] = {}
    step = max(8, _CHUNK // (2 * max(prob.t.size, 1)))
    for c0 in range(n0, n1, step):
        blk = prob.block(c0, min(n1, c0 + step), request)
        if blocks is not None:
            blocks.append(blk)
        for key, val in _series(prob, request, blk).items():
            out[key] = out[key] + val if key in out else val
    return out


def _observables(prob: _Problem, request: Request, raw: dict) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    bar, tl = prob.bar, prob.tl
    at0 = prob.exact_start
    if "stress" in raw:
        out["stress"] = raw["stress"].copy()
        if at0.any() and prob.instant_spring:
            out["stress"][at0] = _stress_at_rest_start(bar, tl.protocol, request.profile_x_um)
    if "S" in raw:
        xs = np.abs(request.x_um)
        sign = np.where(request.x_um < 0, -1.0, 1.0)[None, :]
        tail_out = (raw["P"] - xs)[None, :]
        tail_in = (raw["Q"] - np.minimum(xs, bar.l0_um))[None, :]
        cr, dcr = prob.creep, prob.creep_rate
        u = raw["S"] + cr[:, :1] * tail_out + cr[:, 1:] * tail_in
        u[at0] = 0.0  # glass at 0+: no instantaneous displacement without springs
        out["u"] = sign * u
        if "St" in raw:
            v = raw["St"] + dcr[:, :1] * tail_out + dcr[:, 1:] * tail_in
            if prob.instant_spring:
                v[at0] = 0.0  # glass at 0+: Sigma = sigma_m is flat away from l0 and L
            out["v"] = sign * v
    if "W" in raw:
        out["W"] = raw["W"]
    return out


def _exact_rows(prob: _Problem, key: str) -> np.ndarray:
    """Rows of an observable that :func:`_observables` sets exactly (skipped by the rule)."""
    at0 = prob.exact_start
    if key == "u" or prob.instant_spring:
        return at0
    return np.zeros_like(at0)


def _converge(prob: _Problem, request: Request, options: SolverOptions, blocks=None):
    """Double the number of modes until N and N/2 agree to ``options.tol``."""
    n = _N0
    # the first pass: the coefficients of its modes in one block (each mode's column is
    # formed on its own), summed in the two halves that the rule compares
    if n * max(prob.t.size, 1) <= _CHUNK:
        whole = prob.block(0, n, request)
        halves = [_modes_of(whole, slice(0, n // 2)), _modes_of(whole, slice(n // 2, n))]
        if blocks is not None:
            blocks.extend(halves)
        first, added = (_series(prob, request, half) for half in halves)
    else:
        first = _mode_sums(prob, request, 0, n // 2, blocks)
        added = _mode_sums(prob, request, n // 2, n, blocks)
    raw = first
    while True:
        part = _observables(prob, request, raw)
        raw = {key: raw[key] + added[key] for key in raw}
        full = _observables(prob, request, raw)
        worst = 0.0
        for key, val in full.items():
            keep = ~_exact_rows(prob, key)
            val, ref = val[keep], part[key][keep]
            scale = float(np.max(np.abs(val))) if val.size else 0.0
            if scale > 0.0:
                worst = max(worst, float(np.max(np.abs(val - ref))) / scale)
        if worst <= options.tol:
            return full, n, worst
        if 2 * n > options.max_modes:
            _check_truncation(prob.bar, n, worst, options)
            return full, n, worst
        added = _mode_sums(prob, request, n, 2 * n, blocks)
        n *= 2


def _check_truncation(bar, n: int, worst: float, options: SolverOptions) -> None:
    """Raise :class:`TruncationError` if ``n`` modes miss ``options.tol`` and it is strict."""
    if worst <= options.tol or not options.strict:
        return
    msg = (
        f"exact solver ({bar.rheology}): {n} modes reach a relative accuracy of "
        f"only {worst:.2e}, short of tol = {options.tol:.1e}; raise max_modes (now "
        f"{options.max_modes}) or avoid output times very close to a step of the "
        "stress"
    )
    raise TruncationError(msg)


def _exact_start(bar, protocol: StressProtocol, t: np.ndarray) -> tuple[np.ndarray, bool]:
    """The rows set exactly (glass at 0+ from rest) and whether a series spring makes the
    stress and the velocity exact there too."""
    if bar.scene == "glass" and protocol.starts_at_rest:
        return t == 0.0, compliance(bar).j1 > 0.0
    return np.zeros(t.size, dtype=bool), False


def _solve_compiled(bar, protocol, request: Request, t: np.ndarray, options: SolverOptions):
    """The observables of :func:`_converge` from the compiled kernel
    (:func:`rhofit.solvers.kernel_rheology.rheology_solve`: the same rule and exact rows)."""
    at0, spring = _exact_start(bar, protocol, t)
    other = ~at0 if spring else np.ones(t.size, dtype=bool)
    x, xp = request.x_um, request.profile_x_um
    u, v, stress, W, n, worst, _, _ = rheology_solve(
        bar, protocol, t, ~at0, other, np.abs(x), np.abs(xp), request.velocity,
        request.strain_energy, options.tol, options.max_modes,
    )  # fmt: skip
    _check_truncation(bar, n, worst, options)
    return compiled_observables(bar, protocol, request, at0, spring, u, v, stress, W), n, worst


def solve_rheology(
    bar,
    protocol: StressProtocol,
    request: Request,
    options: SolverOptions | None = None,
) -> Solution:
    """Evaluate the modal solution of any rheology on ``request`` to ``options.tol``."""
    options = options or SolverOptions()
    request.check_against(bar)
    check_rheology_history(bar, protocol)
    t, inv = sorted_times(request.t_s)
    t, shift = _with_start(protocol, t)
    inv = inv + shift
    if options.kernel:
        full, n, worst = _solve_compiled(bar, protocol, request, t, options)
    else:
        full, n, worst = _converge(_Problem(bar, protocol, t), request, options)
    info = {
        "modes": n,
        "estimated_error": worst,
        "resolution": f"{n} modes",
        "rheology": bar.rheology,
    }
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


class RheologyField:
    """One modal solution at fixed times, evaluated at any material points, any rheology.

    The interface of :class:`rhofit.solvers.fields.ModalField` (``displacement``, ``strain``,
    ``trig``, ``displacement_and_strain``, ``modes``, ``estimated_error``): the mode
    coefficients depend on the parameters and the times only; new points cost a small
    matrix product. The strain is

    .. math::

        \\partial_X u = \\sum_{n<N} \\varepsilon_n \\cos k_n X
            + \\frac{J}{c} * \\bigl(\\partial_X M_N - \\sigma_m\\bigr).
    """

    def __init__(
        self,
        bar,
        protocol: StressProtocol,
        t_s: np.ndarray,
        probe_x_um: np.ndarray,
        options: SolverOptions | None = None,
    ) -> None:
        options = options or SolverOptions()
        self.t, request = field_request("RheologyField", bar, t_s, probe_x_um)
        check_rheology_history(bar, protocol)
        self.bar, self.protocol = bar, protocol
        t_all, self._shift = _with_start(protocol, self.t)
        at0, _ = _exact_start(bar, protocol, t_all)  # rows set to 0 exactly (glass at 0+)
        if options.kernel:
            _, _, _, _, n, worst, eps, cr = rheology_solve(
                bar, protocol, t_all, ~at0, ~at0, np.abs(request.x_um), np.empty(0), False,
                False, options.tol, options.max_modes, keep=True,
            )  # fmt: skip
            _check_truncation(bar, n, worst, options)
            self.modes, self.estimated_error = n, worst
            self._k, p, q = wavenumbers(bar.L_um, bar.l0_um, bar.end, 0, n)
        else:
            prob = _Problem(bar, protocol, t_all)
            blocks: list = []
            _, self.modes, self.estimated_error = _converge(prob, request, options, blocks)
            eps = np.hstack([b["eps"] for b in blocks])[:, : self.modes]
            self._k = np.concatenate([b["k"] for b in blocks])[: self.modes]
            p = np.concatenate([b["p"] for b in blocks])[: self.modes]
            q = np.concatenate([b["q"] for b in blocks])[: self.modes]
            cr = prob.creep
        # u = eps sk + cr_out (p sk - x) + cr_in (q sk - min(x, l0)) (the creep's tails, seed
        # eq. 1.5 with the compliance) = P sk - cr_out x - cr_in min(x, l0), P formed once;
        # the strain likewise: P ck - cr_out - cr_in H(l0 - x)
        keep = slice(self._shift, None)
        self._P = (eps + cr[:, :1] * p[None, :] + cr[:, 1:] * q[None, :])[keep]
        self._cr_out, self._cr_in = cr[keep, :1], cr[keep, 1:]
        at0 = at0[keep]
        self._at0 = at0 if at0.any() else None

    def _check_x(self, x_um) -> np.ndarray:
        x_um = np.asarray(x_um, dtype=float)
        if x_um.size and np.abs(x_um).max() > self.bar.L_um * (1 + 1e-12):
            msg = f"material points must lie in [-L_um, L_um] = +-{self.bar.L_um:g} um"
            raise ValueError(msg)
        return x_um

    def trig(self, x_um: np.ndarray, n_modes: int | None = None) -> tuple:
        """sin(k_n |X|)/k_n and cos(k_n |X|) for the first ``n_modes`` modes (default: all)."""
        x_um = self._check_x(x_um)
        xs = np.abs(x_um)
        n = n_modes or self._k.size
        if n <= self._k.size:
            k = self._k[:n]
        else:
            k = wavenumbers(self.bar.L_um, self.bar.l0_um, self.bar.end, 0, n)[0]
        kx = k[:, None] * xs[None, :]
        return x_um, sin_over_k(k, xs, kx), np.cos(kx)

    def displacement(self, x_um: np.ndarray) -> np.ndarray:
        """u(X, t), shape (n_t, n_x), X signed."""
        return self.displacement_and_strain(x_um, strain=False)[0]

    def strain(self, x_um: np.ndarray) -> np.ndarray:
        """:math:`\\partial_X u(X, t)`, shape (n_t, n_x) (even in X)."""
        return self.displacement_and_strain(x_um)[1]

    def displacement_and_strain(
        self, x_um: np.ndarray, strain: bool = True, trig: tuple | None = None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """u(X, t) and (with ``strain``) its derivative in X, each (n_t, n_x)."""
        x_um, sk, ck = trig if trig is not None else self.trig(x_um)
        nk = self._k.size
        xs = np.abs(x_um)
        l0 = self.bar.l0_um
        u = (
            self._P @ sk[:nk]
            - self._cr_out * xs[None, :]
            - self._cr_in * np.minimum(xs, l0)[None, :]
        )
        if self._at0 is not None:
            u[self._at0] = 0.0
        u *= np.where(x_um < 0, -1.0, 1.0)[None, :]
        if not strain:
            return u, None
        e = self._P @ ck[:nk] - self._cr_out - self._cr_in * (xs < l0)[None, :]
        if self._at0 is not None:
            e[self._at0] = 0.0
        return u, e


def at_rest(bar, protocol: StressProtocol) -> bool:
    """A solid under a constant stress it has borne for ever: nothing moves during the record.

    (Its steady state is static; a fluid's is a steady flow.) The displacement and strain
    since the record's start are then 0 exactly, and a modal series would only sum rounding
    errors of that 0 (a relative test of their convergence never passes).
    """
    return not protocol.pulses and math.isinf(protocol.history_s) and not compliance(bar).fluid


class AtRestField:
    """The field of a bar :func:`at_rest`: 0 at every material point and time, exactly.

    The interface of :class:`RheologyField`; it has no modes.
    """

    modes = 0
    estimated_error = 0.0

    def __init__(self, bar, protocol: StressProtocol, t_s: np.ndarray) -> None:
        if not at_rest(bar, protocol):
            raise ValueError("AtRestField: the bar is not at rest under this protocol")
        self.bar, self.protocol = bar, protocol
        self.t = np.asarray(t_s, dtype=float)
        if (np.diff(self.t) <= 0).any():
            raise ValueError("AtRestField needs strictly increasing times")

    _check_x = RheologyField._check_x  # points within the bar

    def trig(self, x_um: np.ndarray, n_modes: int | None = None) -> tuple:
        x_um = self._check_x(x_um)
        empty = np.zeros((0, x_um.size))
        return x_um, empty, empty

    def displacement(self, x_um: np.ndarray) -> np.ndarray:
        return np.zeros((self.t.size, self._check_x(x_um).size))

    def strain(self, x_um: np.ndarray) -> np.ndarray:
        return self.displacement(x_um)

    def displacement_and_strain(
        self, x_um: np.ndarray, strain: bool = True, trig: tuple | None = None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        u = self.displacement(x_um)
        return u, (u.copy() if strain else None)
