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

import math

import numpy as np
from scipy.linalg import lapack

from rhofit.models.bar import PJ_PER_PA_UM3, MaxwellBar
from rhofit.models.protocol import StressProtocol
from rhofit.solvers.base import (
    NonFiniteSolutionError,
    Request,
    Solution,
    SolverOptions,
    solution_from,
)
from rhofit.solvers.grid import (
    Mesh,
    Tridiagonal,
    interpolation_matrix,
    make_time_grid,
    output_rows,
    set_up_bar,
    signed_points,
)

__all__ = ["solve_seed"]

_BLOWUP = 1e8  # a stress this many times the largest applied stress means divergence


def _require_rest(bar: MaxwellBar, protocol: StressProtocol) -> None:
    """The seed's scheme starts from rest: refuse a history."""
    if not protocol.starts_at_rest:
        msg = (
            "the seed's scheme starts from rest (seed eq. 1.15-1.16) and takes no history; "
            f"history_s = {protocol.history_s:g} s needs the exact, fe-bdf1 or fe-bdf2 solver"
        )
        raise ValueError(msg)


def _factor(d: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    df, ef, info = lapack.dpttrf(d, e)
    if info != 0:
        msg = f"seed scheme: singular system (LAPACK dpttrf info = {info})"
        raise np.linalg.LinAlgError(msg)
    return df, ef


def _solve(fac: tuple[np.ndarray, np.ndarray], b: np.ndarray) -> np.ndarray:
    return lapack.dpttrs(fac[0], fac[1], b[:, None])[0][:, 0]


class _SemiExplicitStep:
    r"""One step of the seed's scheme (module docstring): eq. 1.25 as the elements' Maxwell
    law :math:`P_e^m = (1 - \Delta t/\tau) P_e^{m-1} + cE(\varepsilon_e^m -
    \varepsilon_e^{m-1})`, with the force balance :math:`\alpha M (u^m - u_\gamma^{m-1}) =
    -G^T H \Sigma^m` implicit.

    The unknowns are u at nodes 1..N (u(0) = 0), and u(L) = 0 too for a fixed end.
    """

    def __init__(self, bar: MaxwellBar, mesh: Mesh, M: Tridiagonal, K: Tridiagonal) -> None:
        self.mesh = mesh
        self.h_e = mesh.h
        self.tau = bar.tau_s
        self.cE = bar.c * bar.E_Pa
        self.kN = bar.kN
        self.gamma = bar.gamma_Pa_s_per_um2 if bar.has_friction else np.inf
        self.has_springs = bar.has_springs
        lo, hi = 1, (mesh.x.size if bar.end == "free" else mesh.x.size - 1)
        self.lo, self.hi = lo, hi
        Mr, Kr = M.restrict(hi), K.restrict(hi)
        self.Mr = type(Mr)(Mr.d[lo:], Mr.e[lo:])
        self.Kr = type(Kr)(Kr.d[lo:], Kr.e[lo:])
        self.mass = _factor(self.Mr.d, self.Mr.e)
        self._cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def grad(self, u_full: np.ndarray) -> np.ndarray:
        return (u_full[1:] - u_full[:-1]) / self.h_e  # np.diff, without its overhead

    def div(self, x_e: np.ndarray) -> np.ndarray:
        """:math:`G^T H x`: (G^T H x)_i = x_{i-1} - x_i over the free nodes."""
        f = np.zeros(self.mesh.x.size)
        f[:-1] -= x_e
        f[1:] += x_e
        return f[self.lo : self.hi]

    def embed(self, u_r: np.ndarray) -> np.ndarray:
        u = np.zeros(self.mesh.x.size)
        u[self.lo : self.hi] = u_r
        return u

    def alpha(self, h: float) -> float:
        r""":math:`\alpha = (1/kN + h/\gamma)^{-1}`: springs and friction in series."""
        kN, gamma = self.kN, self.gamma
        springs = 1.0 / kN if math.isfinite(kN) else 0.0
        inv = springs + (h / gamma if math.isfinite(gamma) else 0.0)
        return np.inf if inv == 0.0 else 1.0 / inv

    def _system(self, h: float, a: float) -> tuple[np.ndarray, np.ndarray]:
        r"""Factors of :math:`\alpha M + cE K` (a few recent step sizes kept)."""
        key = float(f"{h:.13g}")
        if key not in self._cache:
            if len(self._cache) >= 8:
                self._cache.clear()
            Mr, Kr, cE = self.Mr, self.Kr, self.cE
            self._cache[key] = _factor(a * Mr.d + cE * Kr.d, a * Mr.e + cE * Kr.e)
        return self._cache[key]

    def __call__(self, h: float, u_prev, ug_prev, P_prev, sig_m):
        """One step of size h (h = 0: the instantaneous elastic response)."""
        lo, hi, cE = self.lo, self.hi, self.cE
        r = h / self.tau
        a = self.alpha(h)
        if not math.isfinite(a):  # glass, h = 0: friction holds every node
            u_new = u_prev.copy()
        else:
            rhs = a * (self.Mr @ ug_prev[lo:hi]) + cE * (self.Kr @ u_prev[lo:hi])
            rhs = rhs - self.div((1.0 - r) * P_prev + sig_m)
            u_new = self.embed(_solve(self._system(h, a), rhs))
        P_new = (1.0 - r) * P_prev + cE * (self.grad(u_new) - self.grad(u_prev))
        f = -self.div(P_new + sig_m)  # nodal force (consistent): M (kN u_k) = f
        uk = (
            self.embed(_solve(self.mass, f) / self.kN) if self.has_springs else np.zeros_like(u_new)
        )
        ug_new = u_new - uk
        return u_new, ug_new, P_new, f

    def force_norm(self, f: np.ndarray) -> float:
        """:math:`f^T M^{-1} f` (divided by kN and times w h: the strain energy)."""
        return float(f @ _solve(self.mass, f))


def _march(
    bar: MaxwellBar, protocol: StressProtocol, step: _SemiExplicitStep, grid, out_idx
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Step from rest through ``grid``; u, v, the stress and W at the output steps."""
    mesh = step.mesh
    inside = np.arange(mesh.n_elements) < mesh.i_l0  # elements in the activation region
    s0 = protocol.sigma_0(grid)
    s_out = protocol.sigma_out_Pa
    scale = max(s_out + max((p.sigma_act_Pa for p in protocol.pulses), default=0.0), 1.0)

    def motor(i: int) -> np.ndarray:
        return s_out + np.where(inside, s0[i], 0.0)

    nodes = mesh.x.size
    u = np.zeros(nodes)
    ug = np.zeros(nodes)
    P = np.zeros(mesh.n_elements)
    u, ug, P, f = step(0.0, u, ug, P, motor(0))
    want, _ = output_rows(out_idx)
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
            W[row] = bar.width_um * bar.height_um * step.force_norm(f) / step.kN

    if 0 in want:
        record(want[0], u, P, f, np.zeros(nodes), motor(0))
    for n in range(1, grid.size):
        h = grid[n] - grid[n - 1]
        sig_m = motor(n)
        u_new, ug, P, f = step(h, u, ug, P, sig_m)
        v = (u_new - u) / h
        u = u_new
        if not (np.isfinite(P).all() and np.abs(P).max() < _BLOWUP * scale):
            msg = (
                f"seed scheme diverged at t = {grid[n]:g} s (step {n}, dt = {h:g} s, "
                f"tau = {step.tau:g} s): its explicit stress relaxation is unstable for dt "
                "beyond about 2 tau; use fe-bdf1 or fe-bdf2, which are stable for every dt"
            )
            raise NonFiniteSolutionError(msg)
        if n in want:
            record(want[n], u, P, f, v, sig_m)
    return U, V, SIG, W


def _observables(request: Request, mesh: Mesh, U, V, SIG, W, rows) -> dict[str, np.ndarray]:
    """The requested observables from the recorded nodal and element values."""
    res: dict[str, np.ndarray] = {}
    if request.wants_u:
        xs, sign = signed_points(request.x_um)
        Pm = interpolation_matrix(mesh, xs)
        res["u"] = sign * (U[rows] @ Pm.T)
        if request.velocity:
            res["v"] = sign * (V[rows] @ Pm.T)
    if request.profile_x_um.size:
        e, _ = mesh.locate(np.abs(request.profile_x_um))
        res["stress"] = SIG[rows][:, e]
    if request.strain_energy:
        res["W"] = W[rows] * PJ_PER_PA_UM3
    return res


def solve_seed(
    bar: MaxwellBar,
    protocol: StressProtocol,
    request: Request,
    options: SolverOptions | None = None,
) -> Solution:
    """Run the seed's semi-explicit scheme (eq. 1.19-1.25); see the module docstring."""
    setup = set_up_bar(bar, protocol, request, options, "seed", _require_rest)
    step = _SemiExplicitStep(bar, setup.mesh, setup.M, setup.K)
    grid, out_idx = make_time_grid(protocol, setup.t_out, setup.dt, grade=False)
    U, V, SIG, W = _march(bar, protocol, step, grid, out_idx)
    _, rows = output_rows(out_idx)
    res = _observables(request, setup.mesh, U, V, SIG, W, rows)
    return solution_from("seed", request, res, setup.info(grid.size - 1))
