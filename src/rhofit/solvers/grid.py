"""Meshes, time grids and the set-up shared by the finite-element solvers of the bar.

``seed``, ``fe-bdf1`` and ``fe-bdf2`` start alike (:func:`set_up_bar`): the request's
checks, the default resolution, the graded P1 mesh of the half bar [0, L] with a node at
l0, and its mass and stiffness matrices; they end alike too (:func:`output_rows`,
:func:`signed_points`, :meth:`BarSetup.info`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rhofit.models.bar import MaxwellBar
from rhofit.models.protocol import StressProtocol
from rhofit.solvers.base import Request, SolverOptions, require_maxwell

__all__ = [
    "Mesh",
    "make_mesh",
    "make_time_grid",
    "default_resolution",
    "Tridiagonal",
    "BarSetup",
    "set_up_bar",
    "output_rows",
    "signed_points",
]

_LAYER_ELEMENTS = 32.0  # smallest element = thinnest boundary layer / this
GRADING = 1.04  # growth of the elements away from a layer: keeps (h/δ)² e^{-d/δ} < 1e-4


@dataclass(frozen=True, eq=False)
class Mesh:
    """P1 mesh of the half bar [0, L] with a node at l0."""

    x: np.ndarray  # node positions, 0 = x_0 < ... < x_N = L
    i_l0: int  # index of the node at l0

    @property
    def h(self) -> np.ndarray:
        return np.diff(self.x)

    @property
    def n_elements(self) -> int:
        return self.x.size - 1

    def locate(self, xq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Element index and local coordinate in [0, 1] of points ``xq`` in [0, L]."""
        e = np.clip(np.searchsorted(self.x, xq, side="right") - 1, 0, self.n_elements - 1)
        s = (xq - self.x[e]) / self.h[e]
        return e, np.clip(s, 0.0, 1.0)


def _graded(length: float, h_max: float, h_min: float, left: bool, right: bool, ratio: float):
    """Element sizes on an interval: h_min at refined ends, growing by ``ratio`` to h_max."""
    if h_min >= h_max or not (left or right):
        n = max(1, math.ceil(length / h_max - 1e-9))
        return np.full(n, length / n)
    ramp = []
    h = h_min
    while h < h_max:
        ramp.append(h)
        h *= ratio
    ramp = np.array(ramp)
    sides = int(left) + int(right)
    if sides * ramp.sum() >= length:  # too short for the full ramps: grade to the middle
        cum = np.cumsum(ramp)
        ramp = ramp[: max(1, int(np.searchsorted(cum, length / sides)))]
    mid = length - sides * ramp.sum()
    n_mid = max(0, math.ceil(mid / h_max - 1e-9)) if mid > 0 else 0
    parts = [ramp[::-1]] if right else []
    middle = np.full(n_mid, mid / n_mid) if n_mid else np.empty(0)
    sizes = np.concatenate(([ramp] if left else []) + [middle] + parts)
    return sizes * (length / sizes.sum())


def make_mesh(
    L: float,
    l0: float,
    n_elements: int | None = None,
    h_max: float | None = None,
    h_min: float | None = None,
    refine_end: bool = True,
    ratio: float = 1.2,
) -> Mesh:
    """P1 mesh with a node at l0.

    With ``n_elements``: uniform elements in [0, l0] and in [l0, L], about ``n_elements`` in
    all. Otherwise elements of at most ``h_max``, graded geometrically (``ratio``) down to
    ``h_min`` at l0 (both sides) and, with ``refine_end``, at L: the boundary layers of width
    ℓ or l_p sit there.
    """
    if n_elements is not None:
        n_in = max(1, round(n_elements * l0 / L))
        n_out = max(1, n_elements - n_in)
        x = np.concatenate([np.linspace(0.0, l0, n_in + 1), np.linspace(l0, L, n_out + 1)[1:]])
        return Mesh(x=x, i_l0=n_in)
    if h_max is None:
        msg = "make_mesh needs n_elements or h_max"
        raise ValueError(msg)
    h_min = h_max if h_min is None else h_min
    inner = _graded(l0, h_max, h_min, left=False, right=True, ratio=ratio)
    outer = _graded(L - l0, h_max, h_min, left=True, right=refine_end, ratio=ratio)
    x = np.concatenate([[0.0], np.cumsum(inner), l0 + np.cumsum(outer)])
    x[inner.size] = l0
    x[-1] = L
    return Mesh(x=x, i_l0=inner.size)


def default_resolution(
    bar: MaxwellBar, protocol: StressProtocol, t_end: float
) -> tuple[float, float, float]:
    r"""Default largest and smallest element size (µm) and time step (s) of the FE solvers.

    Elements of at most min(L/96, l0/12) in the bulk (and ℓ/8, l_p/8 where these exceed
    L/8), graded (ratio 1.04) down at l0 and at a free end to δ/32 for the thinnest layer width
    δ: δ = ℓ on glass, and on a substrate l_p and
    :math:`l_p \sqrt{\min(1, \tau/T)}`, the width the relaxed layer reaches by the end
    of the record T (with a Maxwell fluid and no friction the stress steepens there without
    bound). The step is T/600, at most 5 s and at most 1/30 of the shortest protocol
    time constant that is longer than 1 s (faster ones are resolved by the graded steps after
    each break point).
    """
    T = max(t_end, 1.0)
    L = bar.L_um
    lengths = [L / 96.0, bar.l0_um / 12.0]
    layers = []
    if bar.has_friction:
        layers.append(bar.ell_um)
    if bar.has_springs:
        lp = bar.penetration_length_um
        layers += [lp, lp * math.sqrt(min(1.0, bar.tau_s / T))]
    # a length comparable to L shapes the bulk; a short one is a layer, resolved by grading
    lengths += [lw / 8.0 for lw in layers if lw > L / 8.0]
    h_max = min(lengths)
    h_min = max(min(layers) / _LAYER_ELEMENTS, 1e-6 * L) if layers else h_max
    dt = min(5.0, T / 600.0)
    fast = [c for p in protocol.pulses for c in (p.tau_act_s, p.tau_rel_s) if c > 1.0]
    if fast:
        dt = min(dt, min(fast) / 30.0)
    return h_max, min(h_min, h_max), dt


def make_time_grid(
    protocol: StressProtocol,
    t_out: np.ndarray,
    dt: float,
    grade: bool,
    ratio: float = 1.3,
    fastest: float = math.inf,
) -> tuple[np.ndarray, np.ndarray]:
    """Time grid from 0 through every break point and output time; indices of the outputs.

    Between consecutive knots the steps are uniform and at most ``dt``. With ``grade``, after
    each protocol break point the steps start at ``min(dt, fastest / 4)`` and grow by
    ``ratio`` until they reach ``dt``.
    """
    t_out = np.asarray(t_out, dtype=float)
    t_end = float(t_out.max())
    brk = [b for b in protocol.breakpoints if b <= t_end]
    knots = np.unique(np.concatenate([[0.0], brk, t_out]))
    # merge knots closer than a round-off distance
    tol = 1e-12 * max(t_end, 1.0)
    keep = np.concatenate([[True], np.diff(knots) > tol])
    knots = knots[keep]
    brk_set = set(brk)
    h0 = min(dt, max(fastest / 4.0, 1e-9 * max(t_end, 1.0))) if grade else dt
    pts = [0.0]
    h_cur = dt
    for a, b in zip(knots[:-1], knots[1:], strict=True):
        if grade and any(abs(a - q) <= tol for q in brk_set):
            h_cur = h0
        t = a
        while h_cur < dt and t < b - tol:
            step = min(h_cur, b - t)
            t += step
            pts.append(t)
            if step == h_cur:
                h_cur = min(dt, h_cur * ratio)
        rem = b - t
        if rem > tol:
            n = max(1, math.ceil(rem / dt - 1e-9))
            pts.extend((t + rem * np.arange(1, n + 1) / n).tolist())
        pts[-1] = float(b)
    grid = np.asarray(pts)
    idx = np.searchsorted(grid, t_out - tol)
    idx = np.clip(idx, 0, grid.size - 1)
    return grid, idx


class Tridiagonal:
    """Symmetric tridiagonal matrix (diagonal ``d``, off-diagonal ``e``)."""

    __slots__ = ("d", "e")

    def __init__(self, d: np.ndarray, e: np.ndarray) -> None:
        self.d = d
        self.e = e

    def __matmul__(self, x: np.ndarray) -> np.ndarray:
        y = self.d * x
        y[:-1] += self.e * x[1:]
        y[1:] += self.e * x[:-1]
        return y

    def combine(self, a: float, other: Tridiagonal, b: float) -> Tridiagonal:
        """``a * self + b * other``."""
        return Tridiagonal(a * self.d + b * other.d, a * self.e + b * other.e)

    def restrict(self, n: int) -> Tridiagonal:
        """Leading n x n block (drops Dirichlet nodes at the end)."""
        return Tridiagonal(self.d[:n].copy(), self.e[: n - 1].copy())


def p1_matrices(mesh: Mesh) -> tuple[Tridiagonal, Tridiagonal]:
    """Consistent mass and stiffness matrices of P1 elements on ``mesh``."""
    h = mesh.h
    n = mesh.x.size
    dm = np.zeros(n)
    dk = np.zeros(n)
    dm[:-1] += h / 3
    dm[1:] += h / 3
    dk[:-1] += 1 / h
    dk[1:] += 1 / h
    return Tridiagonal(dm, h / 6), Tridiagonal(dk, -1 / h)


def load_vectors(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """:math:`\\int \\varphi_i` over [0, L] and over [0, l0]."""
    h = mesh.h
    n = mesh.x.size
    full = np.zeros(n)
    full[:-1] += h / 2
    full[1:] += h / 2
    inner = np.zeros(n)
    hi = h[: mesh.i_l0]
    inner[: mesh.i_l0] += hi / 2
    inner[1 : mesh.i_l0 + 1] += hi / 2
    return full, inner


def interpolation_matrix(mesh: Mesh, xq: np.ndarray) -> np.ndarray:
    """Dense (n_q, n_nodes) matrix of P1 interpolation at ``xq`` (in [0, L])."""
    e, s = mesh.locate(xq)
    m = np.zeros((xq.size, mesh.x.size))
    rows = np.arange(xq.size)
    m[rows, e] += 1 - s
    m[rows, e + 1] += s
    return m


def integration_matrix(mesh: Mesh, xq: np.ndarray) -> np.ndarray:
    """Dense (n_q, n_nodes) matrix of :math:`\\int_0^{x_q} f_h` for P1 functions."""
    h = mesh.h
    e, s = mesh.locate(xq)
    m = np.zeros((xq.size, mesh.x.size))
    for r, (ei, si) in enumerate(zip(e, s, strict=True)):
        # trapezoid weights of int_0^{x_e} (exact for P1)
        m[r, :ei] += h[:ei] / 2
        m[r, 1 : ei + 1] += h[:ei] / 2
        # int_{x_e}^{x} (f_e (1 - r) + f_{e+1} r) dx with r = (x - x_e)/h_e
        m[r, ei] += h[ei] * (si - si**2 / 2)
        m[r, ei + 1] += h[ei] * si**2 / 2
    return m


@dataclass(frozen=True, eq=False)
class BarSetup:
    """What the P1 solvers of the bar set up alike: options, output times, step, mesh, M, K."""

    options: SolverOptions
    t_out: np.ndarray
    dt: float
    mesh: Mesh
    M: Tridiagonal
    K: Tridiagonal

    def info(self, steps: int, **extra: object) -> dict:
        """The solution's ``info``: resolution, steps and the solver's own ``extra`` entries."""
        n = self.mesh.n_elements
        return {
            "n_elements": n,
            "dt_s": self.dt,
            "steps": steps,
            **extra,
            "resolution": f"{n} elements, dt = {self.dt:g} s, {steps} steps",
        }


def set_up_bar(
    bar: MaxwellBar,
    protocol: StressProtocol,
    request: Request,
    options: SolverOptions | None,
    solver: str,
    check_protocol: Callable[[MaxwellBar, StressProtocol], None],
) -> BarSetup:
    """Check the request, choose the resolution, build the mesh and the P1 matrices.

    The checks come first, in this order: a Maxwell bar, the request against the bar, then
    ``check_protocol`` (the solver's rule on the protocol's history). The resolution is
    :func:`default_resolution` unless ``options`` gives it; the mesh is refined at a free end.
    """
    require_maxwell(bar, solver)
    options = options or SolverOptions()
    request.check_against(bar)
    check_protocol(bar, protocol)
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
    return BarSetup(options, t_out, dt, mesh, M, K)


def output_rows(out_idx: np.ndarray) -> tuple[dict[int, int], np.ndarray]:
    """Row of each distinct output step of the time grid, and the row of every output time."""
    row_of = {int(i): r for r, i in enumerate(np.unique(out_idx))}
    rows = np.array([row_of[int(i)] for i in out_idx])
    return row_of, rows


def signed_points(x_um: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|X| and the sign of X as a row: the half bar's solution is odd in X."""
    return np.abs(x_um), np.where(x_um < 0, -1.0, 1.0)[None, :]
