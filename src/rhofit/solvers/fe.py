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
    require_maxwell,
)
from rhofit.solvers.grid import (
    GRADING,
    Tridiagonal,
    default_resolution,
    integration_matrix,
    interpolation_matrix,
    load_vectors,
    make_mesh,
    make_time_grid,
    p1_matrices,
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


def solve_fe(
    bar: MaxwellBar,
    protocol: StressProtocol,
    request: Request,
    options: SolverOptions | None = None,
    order: int = 2,
) -> Solution:
    """Solve with P1 elements and BDF of ``order`` 1 or 2; see the module docstring."""
    require_maxwell(bar, f"fe-bdf{order}")
    options = options or SolverOptions()
    request.check_against(bar)
    check_history(bar, protocol)
    if order not in (1, 2):
        msg = f"order must be 1 or 2, got {order!r}"
        raise ValueError(msg)
    t_out = request.t_s
    t_end = float(t_out.max())
    h_max, h_min, dt_def = default_resolution(bar, protocol, t_end)
    dt = options.dt_s or dt_def
    mesh = make_mesh(
        bar.L_um,
        bar.l0_um,
        options.n_elements,
        h_max,
        h_min,
        refine_end=bar.end == "free",
        ratio=GRADING,
    )
    M, K = p1_matrices(mesh)
    f_out, f_in = load_vectors(mesh)
    tau = bar.tau_s
    lp2 = bar.penetration_length_um**2
    ell2 = bar.ell_um**2
    nfree = mesh.x.size - 1 if bar.end == "free" else mesh.x.size
    Mr, Kr = M.restrict(nfree), K.restrict(nfree)
    C = Mr.combine(1.0, Kr, lp2)
    A = Mr.combine(1.0, Kr, ell2)
    f_out, f_in = f_out[:nfree], f_in[:nfree]

    fastest = min(protocol.fastest_time_s, tau)
    grid, out_idx = make_time_grid(
        protocol, t_out, dt, options.grade, options.grade_ratio, fastest=fastest
    )
    s0 = protocol.sigma_0(grid)
    s_out = protocol.sigma_out_Pa

    def load(i: int) -> np.ndarray:
        return s_out * f_out + s0[i] * f_in

    factors: dict[float, _Factor] = {}  # a few recent step sizes; uniform runs reuse one
    n_factor = 1
    want = np.zeros(grid.size, dtype=bool)
    want[out_idx] = True
    row_of = {int(i): r for r, i in enumerate(np.unique(out_idx))}
    sig_store = np.zeros((len(row_of), nfree))
    int_store = np.zeros((len(row_of), nfree))

    Cf = _Factor(C)
    if protocol.starts_at_rest:
        sig = Cf.solve(load(0)[:, None])[:, 0]  # elastic response at 0+: C Sigma = b(0+)
        z1 = np.zeros(nfree)  # Z is continuous through t = 0 (Z(0-) = 0)
    else:
        sig = _background_state(C, A, s_out * f_out, tau, protocol.history_s)
        z1 = C @ sig - load(0)
    sig_start = sig.copy()
    integ = np.zeros(nfree)
    if 0 in row_of:
        sig_store[row_of[0]] = sig
    z2 = np.zeros(nfree)
    h_prev = None
    check_every = 64
    for n in range(1, grid.size):
        h = grid[n] - grid[n - 1]
        omega = h / h_prev if h_prev else np.inf
        if order == 2 and n >= 2 and omega <= _MAX_RATIO:
            a0, c1, c2 = (1 + 2 * omega) / (1 + omega), 1 + omega, omega**2 / (1 + omega)
        else:
            a0, c1, c2 = 1.0, 1.0, 0.0
        coef = tau * a0 / h
        key = float(f"{coef:.13g}")
        fac = factors.get(key)
        if fac is None:
            if len(factors) >= 8:
                factors.clear()
            n_factor += 1
            fac = factors[key] = _Factor(C.combine(coef, A, 1.0))
        b = load(n)
        rhs = (1.0 + coef) * b + (tau / h) * (c1 * z1 - c2 * z2)
        sig_new = fac.solve(rhs[:, None])[:, 0]
        integ += 0.5 * h * (sig + sig_new)
        sig = sig_new
        z2, z1 = z1, C @ sig - b
        h_prev = h
        if want[n]:
            r = row_of[n]
            sig_store[r] = sig
            int_store[r] = integ
        if n % check_every == 0 and not np.all(np.isfinite(sig)):
            msg = f"fe-bdf{order} produced a non-finite stress at t = {grid[n]:g} s"
            raise NonFiniteSolutionError(msg)

    rows = np.array([row_of[int(i)] for i in out_idx])
    sig_out = sig_store[rows]
    int_out = int_store[rows]
    nodes = mesh.x.size

    def pad(a: np.ndarray) -> np.ndarray:
        if a.shape[1] == nodes:
            return a
        return np.concatenate([a, np.zeros((a.shape[0], nodes - a.shape[1]))], axis=1)

    res: dict[str, np.ndarray] = {}
    if request.profile_x_um.size:
        P = interpolation_matrix(mesh, np.abs(request.profile_x_um))
        res["stress"] = pad(sig_out) @ P.T
    if request.wants_u:
        xs = np.abs(request.x_um)
        sign = np.where(request.x_um < 0, -1.0, 1.0)[None, :]
        Q = integration_matrix(mesh, xs)
        S = pad(sig_out) @ Q.T
        IS = pad(int_out) @ Q.T
        m, im, mt = motor_stress_integrals(protocol, bar.l0_um, xs, t_out, left=True)
        ceta = bar.c * bar.eta_Pa_s
        ref = 0.0  # (S - M) just before the record's start: 0 from rest
        if not protocol.starts_at_rest:
            ref = pad(sig_start[None, :]) @ Q.T - s_out * xs[None, :]
        u = (tau * (S - m - ref) + (IS - im)) / ceta
        if bar.scene == "glass" and protocol.starts_at_rest:
            u[t_out == 0.0] = 0.0  # exact: no instantaneous displacement without springs
        res["u"] = sign * u
        if request.velocity:
            # dSigma/dt = C^{-1}(Z' + b'), Z' = (b - A Sigma)/tau; left derivative at break
            # points (on a substrate the rate jumps with the motor stress rate)
            b_out = s_out * f_out[None, :] + protocol.sigma_0(t_out)[:, None] * f_in[None, :]
            db = protocol.sigma_0_rate(t_out, left=True)[:, None] * f_in[None, :]
            a_sig = np.stack([A @ row for row in sig_out]) if sig_out.size else sig_out
            dsig = Cf.solve(((b_out - a_sig) / tau + db).T).T
            St = pad(dsig) @ Q.T
            res["v"] = sign * (tau * (St - mt) + (S - m)) / ceta
    if request.strain_energy:
        ds = np.diff(pad(sig_out), axis=1)
        res["W"] = bar.energy_factor() * PJ_PER_PA_UM3 * np.sum(ds**2 / mesh.h[None, :], axis=1)
    info = {
        "n_elements": mesh.n_elements,
        "dt_s": dt,
        "steps": grid.size - 1,
        "factorisations": n_factor,
        "resolution": f"{mesh.n_elements} elements, dt = {dt:g} s, {grid.size - 1} steps",
    }
    return Solution(
        solver=f"fe-bdf{order}",
        t_s=t_out,
        x_um=request.x_um,
        profile_x_um=request.profile_x_um,
        displacement_um=res.get("u"),
        velocity_um_per_s=res.get("v"),
        stress_Pa=res.get("stress"),
        strain_energy_pJ=res.get("W"),
        info=info,
    )
