r"""P1 finite elements with backward differences for the stress PDE (``fe-bdf1``, ``fe-bdf2``).

Weak form of the stress PDE of :mod:`rhofit.models.bar` on :math:`V_h` (P1 on [0, L], node at
:math:`l_0`, :math:`\Sigma_h(L) = 0` for a free end): with mass and stiffness matrices
:math:`M, K`, :math:`C = M + l_p^2 K`, :math:`A = M + \ell^2 K` and the load
:math:`b_i(t) = \int \sigma_m \varphi_i` (exact: :math:`\sigma_m` is piecewise constant with a
node at :math:`l_0`),

.. math::

    \tau\, \frac{d}{dt} Z = b - A\Sigma, \qquad Z = C\Sigma - b, \qquad Z(0) = 0 .

After a history :math:`t_h` of the background stress alone (``StressProtocol.history_s``),
the run starts instead from the semi-discrete state it reaches, exactly in time: with the
generalised eigenpairs :math:`A v_j = w_j C v_j` (:math:`V^T C V = I`),

.. math::

    \Sigma(0) = \Sigma_\infty + V e^{-W t_h/\tau} V^T C\,(C^{-1} b_{out} - \Sigma_\infty),
    \qquad A\,\Sigma_\infty = b_{out},

(:math:`\Sigma_\infty` alone for ``inf``), and the displacements are counted from it.

Writing the time derivative on :math:`Z` (not on :math:`\Sigma`) keeps the source's
derivative :math:`\tau\partial_t\sigma_m` out of the scheme, so the stress step of
:math:`\sigma_{out}` at t = 0 and step-like activations need no special treatment. Each step
solves, fully implicitly (A-stable, L-stable, for every Δt/τ),

.. math::

    (\tfrac{\tau a_0}{\Delta t} C + A)\,\Sigma^{n} = (1 + \tfrac{\tau a_0}{\Delta t})\, b^{n}
        + \tfrac{\tau}{\Delta t}\left(c_1 Z^{n-1} - c_2 Z^{n-2}\right),

with :math:`(a_0, c_1, c_2) = (1, 1, 0)` for BDF1 and the variable-step BDF2 coefficients
:math:`((1 + 2\omega)/(1 + \omega), 1 + \omega, \omega^2/(1 + \omega))`,
:math:`\omega = \Delta t_n/\Delta t_{n-1}`. The matrix is symmetric positive definite and
tridiagonal; it is factorised (LAPACK ``dpttrf``) once per distinct step size, so a step
costs O(N). The time grid passes through every break point of the protocol and every output
time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh, lapack, solve

from rhofit.models.bar import PJ_PER_PA_UM3, MaxwellBar
from rhofit.models.protocol import StressProtocol
from rhofit.solvers.base import (
    NonFiniteSolutionError,
    Request,
    Solution,
    SolverOptions,
    check_history,
    motor_stress_integrals,
    solution_from,
)
from rhofit.solvers.grid import (
    BarSetup,
    Mesh,
    Tridiagonal,
    integration_matrix,
    interpolation_matrix,
    load_vectors,
    make_time_grid,
    output_rows,
    set_up_bar,
    signed_points,
)

__all__ = ["solve_fe"]

_MAX_RATIO = 2.0  # variable-step BDF2 is zero-stable for step ratios below 1 + sqrt(2)


class _Factor:
    """LDL^T factors of an SPD tridiagonal matrix."""

    def __init__(self, m: Tridiagonal) -> None:
        d, e, info = lapack.dpttrf(m.d, m.e)
        if info != 0:
            msg = f"tridiagonal system is not positive definite (LAPACK dpttrf info = {info})"
            raise np.linalg.LinAlgError(msg)
        self.d, self.e = d, e

    def solve(self, b: np.ndarray) -> np.ndarray:
        x, info = lapack.dpttrs(self.d, self.e, b)
        if info != 0:
            msg = f"LAPACK dpttrs failed (info = {info})"
            raise np.linalg.LinAlgError(msg)
        return x


def _dense(m: Tridiagonal) -> np.ndarray:
    return np.diag(m.d) + np.diag(m.e, 1) + np.diag(m.e, -1)


def _background_state(C: Tridiagonal, A: Tridiagonal, b_out: np.ndarray, tau: float, history):
    """Sigma(0) after ``history`` s of the background load alone (module docstring)."""
    Cd, Ad = _dense(C), _dense(A)
    steady = solve(Ad, b_out, assume_a="pos")
    if np.isinf(history):
        return steady
    w, V = eigh(Ad, Cd)
    start = solve(Cd, b_out, assume_a="pos") - steady  # elastic response at -history+
    return steady + V @ (np.exp(-w * history / tau) * (V.T @ (Cd @ start)))


@dataclass(frozen=True, eq=False)
class _StressSystem:
    r"""The semi-discrete stress PDE on the free nodes: :math:`C = M + l_p^2 K`,
    :math:`A = M + \ell^2 K` and the loads :math:`\int\varphi_i` over [0, L] and [0, l0]."""

    C: Tridiagonal
    A: Tridiagonal
    f_out: np.ndarray
    f_in: np.ndarray

    @classmethod
    def of(cls, bar: MaxwellBar, setup: BarSetup) -> _StressSystem:
        mesh = setup.mesh
        f_out, f_in = load_vectors(mesh)
        lp2 = bar.penetration_length_um**2
        ell2 = bar.ell_um**2
        nfree = mesh.x.size - 1 if bar.end == "free" else mesh.x.size
        Mr, Kr = setup.M.restrict(nfree), setup.K.restrict(nfree)
        C = Mr.combine(1.0, Kr, lp2)
        A = Mr.combine(1.0, Kr, ell2)
        return cls(C, A, f_out[:nfree], f_in[:nfree])

    @property
    def nfree(self) -> int:
        return self.f_out.size


class _StepFactors:
    r"""Factors of :math:`\tfrac{\tau a_0}{\Delta t} C + A`, one per distinct coefficient;
    a few recent ones are kept, so uniform runs reuse one. ``count`` includes C's factor."""

    def __init__(self, system: _StressSystem) -> None:
        self.system = system
        self.factors: dict[float, _Factor] = {}
        self.count = 1

    def __call__(self, coef: float) -> _Factor:
        key = float(f"{coef:.13g}")
        fac = self.factors.get(key)
        if fac is None:
            if len(self.factors) >= 8:
                self.factors.clear()
            self.count += 1
            fac = self.factors[key] = _Factor(self.system.C.combine(coef, self.system.A, 1.0))
        return fac


def _bdf_coefficients(order: int, n: int, omega: float) -> tuple[float, float, float]:
    """:math:`(a_0, c_1, c_2)` of step n: BDF1, or variable-step BDF2 for step ratio omega."""
    if order == 2 and n >= 2 and omega <= _MAX_RATIO:
        return (1 + 2 * omega) / (1 + omega), 1 + omega, omega**2 / (1 + omega)
    return 1.0, 1.0, 0.0


def _start(system: _StressSystem, Cf: _Factor, protocol: StressProtocol, b0, tau: float):
    r""":math:`\Sigma` and :math:`Z` at 0+: the elastic response from rest (:math:`C\Sigma =
    b(0+)`, Z continuous through t = 0, Z(0-) = 0), or the state the history leaves."""
    if protocol.starts_at_rest:
        sig = Cf.solve(b0[:, None])[:, 0]
        z1 = np.zeros(system.nfree)
    else:
        s_out = protocol.sigma_out_Pa
        sig = _background_state(system.C, system.A, s_out * system.f_out, tau, protocol.history_s)
        z1 = system.C @ sig - b0
    return sig, z1


def _march(system, Cf, protocol, grid, out_idx, tau: float, order: int):
    r"""BDF steps through ``grid`` (module docstring): :math:`\Sigma` and
    :math:`\int_0^t\Sigma` at the output times, :math:`\Sigma(0)` and the factorisations."""
    C, f_out, f_in = system.C, system.f_out, system.f_in
    s0 = protocol.sigma_0(grid)
    s_out = protocol.sigma_out_Pa

    def load(i: int) -> np.ndarray:
        return s_out * f_out + s0[i] * f_in

    factors = _StepFactors(system)
    row_of, rows = output_rows(out_idx)
    sig_store = np.zeros((len(row_of), system.nfree))
    int_store = np.zeros((len(row_of), system.nfree))
    sig, z1 = _start(system, Cf, protocol, load(0), tau)
    sig_start = sig.copy()
    integ = np.zeros(system.nfree)
    if 0 in row_of:
        sig_store[row_of[0]] = sig
    z2 = np.zeros(system.nfree)
    h_prev = None
    check_every = 64
    for n in range(1, grid.size):
        h = grid[n] - grid[n - 1]
        omega = h / h_prev if h_prev else np.inf
        a0, c1, c2 = _bdf_coefficients(order, n, omega)
        coef = tau * a0 / h
        fac = factors(coef)
        b = load(n)
        rhs = (1.0 + coef) * b + (tau / h) * (c1 * z1 - c2 * z2)
        sig_new = fac.solve(rhs[:, None])[:, 0]
        integ += 0.5 * h * (sig + sig_new)
        sig = sig_new
        z2, z1 = z1, C @ sig - b
        h_prev = h
        if n in row_of:
            r = row_of[n]
            sig_store[r] = sig
            int_store[r] = integ
        if n % check_every == 0 and not np.all(np.isfinite(sig)):
            msg = f"fe-bdf{order} produced a non-finite stress at t = {grid[n]:g} s"
            raise NonFiniteSolutionError(msg)
    return sig_store[rows], int_store[rows], sig_start, factors.count


def _padded(a: np.ndarray, nodes: int) -> np.ndarray:
    """Values on the free nodes, with the held Σ(L) = 0 of a free end appended."""
    if a.shape[1] == nodes:
        return a
    return np.concatenate([a, np.zeros((a.shape[0], nodes - a.shape[1]))], axis=1)


def _displacement_and_velocity(
    bar: MaxwellBar,
    protocol: StressProtocol,
    request: Request,
    mesh: Mesh,
    system: _StressSystem,
    Cf: _Factor,
    sig_out: np.ndarray,
    int_out: np.ndarray,
    sig_start: np.ndarray,
) -> dict[str, np.ndarray]:
    r"""u from the integrated Maxwell law (:mod:`rhofit.solvers.base`), counted from the
    record's start, and v from :math:`\dot\Sigma = C^{-1}(Z' + b')`, :math:`Z' = (b -
    A\Sigma)/\tau`."""
    nodes, tau, s_out, t_out = mesh.x.size, bar.tau_s, protocol.sigma_out_Pa, request.t_s
    xs, sign = signed_points(request.x_um)
    Q = integration_matrix(mesh, xs)
    S = _padded(sig_out, nodes) @ Q.T
    IS = _padded(int_out, nodes) @ Q.T
    m, im, mt = motor_stress_integrals(protocol, bar.l0_um, xs, t_out, left=True)
    ceta = bar.c * bar.eta_Pa_s
    ref = 0.0  # (S - M) just before the record's start: 0 from rest
    if not protocol.starts_at_rest:
        ref = _padded(sig_start[None, :], nodes) @ Q.T - s_out * xs[None, :]
    u = (tau * (S - m - ref) + (IS - im)) / ceta
    if bar.scene == "glass" and protocol.starts_at_rest:
        u[t_out == 0.0] = 0.0  # exact: no instantaneous displacement without springs
    res = {"u": sign * u}
    if request.velocity:
        # left derivative at break points (on a substrate the rate jumps with the motor
        # stress rate)
        f_out, f_in, A = system.f_out, system.f_in, system.A
        b_out = s_out * f_out[None, :] + protocol.sigma_0(t_out)[:, None] * f_in[None, :]
        db = protocol.sigma_0_rate(t_out, left=True)[:, None] * f_in[None, :]
        a_sig = np.stack([A @ row for row in sig_out]) if sig_out.size else sig_out
        dsig = Cf.solve(((b_out - a_sig) / tau + db).T).T
        St = _padded(dsig, nodes) @ Q.T
        res["v"] = sign * (tau * (St - mt) + (S - m)) / ceta
    return res


def solve_fe(
    bar: MaxwellBar,
    protocol: StressProtocol,
    request: Request,
    options: SolverOptions | None = None,
    order: int = 2,
) -> Solution:
    """Solve with P1 elements and BDF of ``order`` 1 or 2; see the module docstring."""
    setup = set_up_bar(bar, protocol, request, options, f"fe-bdf{order}", check_history)
    if order not in (1, 2):
        msg = f"order must be 1 or 2, got {order!r}"
        raise ValueError(msg)
    mesh, options, tau = setup.mesh, setup.options, bar.tau_s
    system = _StressSystem.of(bar, setup)
    fastest = min(protocol.fastest_time_s, tau)
    grid, out_idx = make_time_grid(
        protocol, setup.t_out, setup.dt, options.grade, options.grade_ratio, fastest=fastest
    )
    Cf = _Factor(system.C)
    sig_out, int_out, sig_start, n_factor = _march(system, Cf, protocol, grid, out_idx, tau, order)
    res: dict[str, np.ndarray] = {}
    if request.profile_x_um.size:
        P = interpolation_matrix(mesh, np.abs(request.profile_x_um))
        res["stress"] = _padded(sig_out, mesh.x.size) @ P.T
    if request.wants_u:
        res |= _displacement_and_velocity(
            bar, protocol, request, mesh, system, Cf, sig_out, int_out, sig_start
        )
    if request.strain_energy:
        ds = np.diff(_padded(sig_out, mesh.x.size), axis=1)
        res["W"] = bar.energy_factor() * PJ_PER_PA_UM3 * np.sum(ds**2 / mesh.h[None, :], axis=1)
    info = setup.info(grid.size - 1, factorisations=n_factor)
    return solution_from(f"fe-bdf{order}", request, res, info)
