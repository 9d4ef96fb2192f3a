r"""The seed's own scheme (solver ``seed``), kept only for comparison.

The seed solves for the displacement with P1 elements and backward differences (its eq.
1.19–1.24) and advances the stress at the activation boundary with eq. 1.25,

.. math::

    E(\lambda + 2\mu)\left(\partial_x u^m - \partial_x u^{m-1}\right)
        = \sigma^{m+1} - \left(1 - \frac{\Delta t}{\tau}\right)\sigma^m ,

the Maxwell law with its relaxation term :math:`\sigma/\tau` taken explicitly (forward
Euler). Read literally, with :math:`\sigma` the prescribed :math:`\sigma_0(t)`, eq. 1.25 is
plain Neumann data and cannot go unstable; the stress is a state of the scheme only if the
update is the constitutive law of the material, which is how we implement it: every element
carries its passive stress :math:`P_e` and

.. math::

    P_e^m = (1 - \Delta t/\tau)\, P_e^{m-1} + cE\,(\varepsilon_e^m - \varepsilon_e^{m-1}),
    \qquad \Sigma_e = P_e + \sigma_{m,e},

while force balance (springs and friction in series) is implicit:
:math:`\alpha M (u^m - u_\gamma^{m-1}) = -G^T H \Sigma^m` with
:math:`\alpha = (1/kN + \Delta t/\gamma)^{-1}`.

Stability: a Fourier mode of wave number k is multiplied per step by

.. math::

    g_{glass} = \frac{1 - r}{1 + \ell^2 k^2 r}, \qquad
    g_{substrate} = 1 - \frac{r}{1 + l_p^2 k^2}, \qquad r = \Delta t/\tau .

With the lowest mode :math:`k_1 = \pi/(2L)` (free end) the scheme diverges for
:math:`\Delta t > 2\tau/(1 - \ell^2 k_1^2)` on glass (only when :math:`\ell k_1 < 1`) and
for :math:`\Delta t > 2\tau(1 + l_p^2 k_1^2)` on a substrate: beyond about 2τ in the stiff,
nearly viscous cases (E → ∞, τ → 0). The implicit solvers (``fe-bdf1``, ``fe-bdf2``) are
stable for every Δt. A diverging run raises :class:`~rhofit.solvers.base.NonFiniteSolutionError`.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from rhofit.models.bar import PJ_PER_PA_UM3, MaxwellBar
from rhofit.models.protocol import StressProtocol
from rhofit.solvers.base import (
    NonFiniteSolutionError,
    Request,
    Solution,
    SolverOptions,
    require_maxwell,
)
from rhofit.solvers.grid import (
    GRADING,
    default_resolution,
    interpolation_matrix,
    make_mesh,
    make_time_grid,
    p1_matrices,
)

__all__ = ["solve_seed"]

_BLOWUP = 1e8  # a stress this many times the largest applied stress means divergence


def solve_seed(
    bar: MaxwellBar,
    protocol: StressProtocol,
    request: Request,
    options: SolverOptions | None = None,
) -> Solution:
    """Run the seed's semi-explicit scheme; see the module docstring."""
    require_maxwell(bar, "seed")
    options = options or SolverOptions()
    request.check_against(bar)
    if not protocol.starts_at_rest:
        msg = (
            "the seed's scheme starts from rest (seed eq. 1.15-1.16) and takes no history; "
            f"history_s = {protocol.history_s:g} s needs the exact, fe-bdf1 or fe-bdf2 solver"
        )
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
    h_e = mesh.h
    tau = bar.tau_s
    cE = bar.c * bar.E_Pa
    kN = bar.kN
    gamma = bar.gamma_Pa_s_per_um2 if bar.has_friction else np.inf
    # unknowns: u at nodes 1..N (u(0) = 0), and u(L) = 0 too for a fixed end
    lo, hi = 1, (mesh.x.size if bar.end == "free" else mesh.x.size - 1)
    Mr, Kr = M.restrict(hi), K.restrict(hi)
    Mr = type(Mr)(Mr.d[lo:], Mr.e[lo:])
    Kr = type(Kr)(Kr.d[lo:], Kr.e[lo:])
    inside = np.arange(mesh.n_elements) < mesh.i_l0  # elements in the activation region

    def grad(u_full: np.ndarray) -> np.ndarray:
        return np.diff(u_full) / h_e

    def div(x_e: np.ndarray) -> np.ndarray:
        """:math:`G^T H x`: (G^T H x)_i = x_{i-1} - x_i over the free nodes."""
        f = np.zeros(mesh.x.size)
        f[:-1] -= x_e
        f[1:] += x_e
        return f[lo:hi]

    def embed(u_r: np.ndarray) -> np.ndarray:
        u = np.zeros(mesh.x.size)
        u[lo:hi] = u_r
        return u

    grid, out_idx = make_time_grid(protocol, t_out, dt, grade=False)
    s0 = protocol.sigma_0(grid)
    s_out = protocol.sigma_out_Pa
    scale = max(s_out + max((p.sigma_act_Pa for p in protocol.pulses), default=0.0), 1.0)

    def motor(i: int) -> np.ndarray:
        return s_out + np.where(inside, s0[i], 0.0)

    def alpha(h: float) -> float:
        inv = (1.0 / kN if np.isfinite(kN) else 0.0) + (h / gamma if np.isfinite(gamma) else 0.0)
        return np.inf if inv == 0.0 else 1.0 / inv

    def factor(d: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        df, ef, info = lapack.dpttrf(d, e)
        if info != 0:
            msg = f"seed scheme: singular system (LAPACK dpttrf info = {info})"
            raise np.linalg.LinAlgError(msg)
        return df, ef

    def solve(fac: tuple[np.ndarray, np.ndarray], b: np.ndarray) -> np.ndarray:
        return lapack.dpttrs(fac[0], fac[1], b[:, None])[0][:, 0]

    mass = factor(Mr.d, Mr.e)
    cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def step(h: float, u_prev, ug_prev, P_prev, sig_m):
        """One step of size h (h = 0: the instantaneous elastic response)."""
        r = h / tau
        a = alpha(h)
        if not np.isfinite(a):  # glass, h = 0: friction holds every node
            u_new = u_prev.copy()
        else:
            key = float(f"{h:.13g}")
            if key not in cache:
                if len(cache) >= 8:
                    cache.clear()
                cache[key] = factor(a * Mr.d + cE * Kr.d, a * Mr.e + cE * Kr.e)
            rhs = a * (Mr @ ug_prev[lo:hi]) + cE * (Kr @ u_prev[lo:hi])
            rhs = rhs - div((1.0 - r) * P_prev + sig_m)
            u_new = embed(solve(cache[key], rhs))
        P_new = (1.0 - r) * P_prev + cE * (grad(u_new) - grad(u_prev))
        f = -div(P_new + sig_m)  # nodal force (consistent): M (kN u_k) = f
        uk = embed(solve(mass, f) / kN) if bar.has_springs else np.zeros_like(u_new)
        ug_new = u_new - uk
        return u_new, ug_new, P_new, f

    nodes = mesh.x.size
    u = np.zeros(nodes)
    ug = np.zeros(nodes)
    P = np.zeros(mesh.n_elements)
    u, ug, P, f = step(0.0, u, ug, P, motor(0))
    want = {int(i): r for r, i in enumerate(np.unique(out_idx))}
    n_rows = len(want)
    U = np.zeros((n_rows, nodes))
    V = np.zeros((n_rows, nodes))
    SIG = np.zeros((n_rows, mesh.n_elements))
    W = np.zeros(n_rows)

    def record(row: int, u, P, f, v, sig_m) -> None:
        U[row] = u
        V[row] = v
        SIG[row] = P + sig_m
        if bar.has_springs:  # W = w h kN u_k^T M u_k = (w h / kN) f^T M^{-1} f
            W[row] = bar.width_um * bar.height_um * float(f @ solve(mass, f)) / kN

    if 0 in want:
        record(want[0], u, P, f, np.zeros(nodes), motor(0))
    for n in range(1, grid.size):
        h = grid[n] - grid[n - 1]
        sig_m = motor(n)
        u_new, ug, P, f = step(h, u, ug, P, sig_m)
        v = (u_new - u) / h
        u = u_new
        if not (np.all(np.isfinite(P)) and np.max(np.abs(P)) < _BLOWUP * scale):
            msg = (
                f"seed scheme diverged at t = {grid[n]:g} s (step {n}, dt = {h:g} s, "
                f"tau = {tau:g} s): its explicit stress relaxation is unstable for dt beyond "
                "about 2 tau; use fe-bdf1 or fe-bdf2, which are stable for every dt"
            )
            raise NonFiniteSolutionError(msg)
        if n in want:
            record(want[n], u, P, f, v, sig_m)

    rows = np.array([want[int(i)] for i in out_idx])
    res: dict[str, np.ndarray] = {}
    if request.wants_u:
        xs = np.abs(request.x_um)
        sign = np.where(request.x_um < 0, -1.0, 1.0)[None, :]
        Pm = interpolation_matrix(mesh, xs)
        res["u"] = sign * (U[rows] @ Pm.T)
        if request.velocity:
            res["v"] = sign * (V[rows] @ Pm.T)
    if request.profile_x_um.size:
        e, _ = mesh.locate(np.abs(request.profile_x_um))
        res["stress"] = SIG[rows][:, e]
    if request.strain_energy:
        res["W"] = W[rows] * PJ_PER_PA_UM3
    info = {
        "n_elements": mesh.n_elements,
        "dt_s": dt,
        "steps": grid.size - 1,
        "resolution": f"{mesh.n_elements} elements, dt = {dt:g} s, {grid.size - 1} steps",
    }
    return Solution(
        solver="seed",
        t_s=t_out,
        x_um=request.x_um,
        profile_x_um=request.profile_x_um,
        displacement_um=res.get("u"),
        velocity_um_per_s=res.get("v"),
        stress_Pa=res.get("stress"),
        strain_energy_pJ=res.get("W"),
        info=info,
    )
