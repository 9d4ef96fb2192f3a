r"""Finite elements for the 2D half cell (:mod:`rhofit.models.halfcell`), with scikit-fem.

Vector P2 (or P1) triangles on a tensor mesh with node lines at x = l0 and at the edges of
the flow box. Time: BDF2 (first step BDF1) on a uniform step, fully implicit, so the
Newtonian (viscous) region and stiff Maxwell times are stable for any step. With the BDF
derivative :math:`\dot y \approx (a_0 y^{n+1} + a_1 y^n + a_2 y^{n-1})/\Delta t`, the
constitutive laws (seed eq. 1.28–1.29) give the passive stress at every quadrature point

.. math::

    \sigma^{n+1} = s\,\frac{\eta a_0}{\Delta t} D(\epsilon^{n+1}) + h^n, \qquad
    h^n = s\left[\frac{\eta}{\Delta t} D(a_1\epsilon^n + a_2\epsilon^{n-1})
        - \frac{\tau}{\Delta t}(a_1\sigma^n + a_2\sigma^{n-1})\right],
    \qquad s = \frac{\Delta t}{\tau a_0 + \Delta t}

(τ = 0 in the Newtonian region).

**Weak form.** The force balance is :math:`\nabla\cdot\sigma + \nabla\sigma_a = \gamma\dot u`
with the passive stress σ of eq. 1.28–1.29 and the active stress
:math:`\sigma_a(x, t) = \sigma_{out}(t) + \sigma_0(t)[x < l_0]` entering as the body force
:math:`\nabla\sigma_a = \partial_x\sigma_a\,e_x` (seed eq. 1.38: the term
:math:`\int\nabla\sigma_0\cdot v`; eq. 1.31–1.32 follow from it with eq. 1.28–1.29). Tested with
:math:`v` (zero where u is held: x = L_x, eq. 1.35; y = ±L_y, eq. 1.36, or only
:math:`v_y` there with ``sides="slip"``) and integrated by parts,

.. math::

    \int_\Omega \sigma : \epsilon(v) + \gamma\int_\Omega \dot u\cdot v
    = \int_\Omega \partial_x\sigma_a\, v_x + \int_{x=0} (\sigma n)\cdot v\,ds
    = -\int_\Omega \sigma_a\,\partial_x v_x - \int_{x=0}\sigma_a v_x\,ds
      + \int_{x=0} (\sigma n)\cdot v\,ds ,

with :math:`n = -e_x` at the open cut x = 0. The seed leaves the cut "unspecified" and
writes no boundary term in eq. 1.38, so its natural condition is zero *passive* traction,
:math:`\sigma n = 0` at x = 0 (``cut="passive"``, the default): the active stress's
boundary term :math:`-\int_{x=0}\sigma_a v_x\,ds` stays, and with :math:`\sigma_a`
piecewise constant on elements (node line at l0) the right-hand side is exactly the line
force :math:`-\sigma_0\int_{x=l_0} v_x\,ds` of :math:`\nabla\sigma_0` at the edge of the
region; a uniform :math:`\sigma_{out}` exerts no force. ``cut="total"`` (the condition
rhofit used before, not the seed's) sets the *total* traction to zero,
:math:`(\sigma + \sigma_a e_x\otimes e_x)n = 0`: the boundary term is dropped, which adds a
line force :math:`+\sigma_a(0, t)` at the cut that pulls it into the cell (the passive
stress at the cut is then :math:`-\sigma_a`). With ``left="symmetric"`` the x component is
held at x = 0 and the two conditions coincide. Discretised (BDF on the time grid of eq. 1.19):

.. math::

    \int s\frac{\eta a_0}{\Delta t} D(\epsilon(u^{n+1})) : \epsilon(v)
      + \frac{\gamma a_0}{\Delta t}\int u^{n+1}\cdot v
    = -\int (h^n + \sigma_a^{n+1} e_x\otimes e_x) : \epsilon(v)
      - \frac{\gamma}{\Delta t}\int (a_1 u^n + a_2 u^{n-1})\cdot v
      - \kappa\,\sigma_a^{n+1}(0)\int_{x=0} v_x\,ds ,

:math:`\kappa = 1` for ``cut="passive"`` and 0 for ``cut="total"``; the cut integral is
assembled once on a scikit-fem :class:`~skfem.FacetBasis` of the facets at x = 0.

The matrix is the same at every step: it is assembled (``B^T W D B`` from the strain
operator ``B`` at the quadrature points, and the mass matrix) and factorised once per
scheme (two LU factorisations: the BDF1 start and BDF2); a step costs two sparse
mat-vecs, one triangular solve pair and a few vector operations.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from rhofit.models._checks import require_choice, require_positive
from rhofit.models.halfcell import HalfCell2D
from rhofit.models.protocol import StressProtocol

__all__ = ["Options2D", "Result2D", "simulate_2d", "default_box"]

_BDF = {1: (1.0, -1.0, 0.0), 2: (1.5, -2.0, 0.5)}


@dataclass(frozen=True)
class Options2D:
    """Resolution of the 2D solver.

    ``h_um``: element size (default: the smaller of l0/4, Ly/8 and Lx/40); ``dt_s``: time
    step (default: the record / 600, at most 5 s and 1/30 of the fastest protocol time);
    ``order``: 1 or 2 (P1 or P2 vector elements); ``scheme``: ``bdf2`` or ``bdf1``.
    """

    h_um: float | None = None
    dt_s: float | None = None
    order: int = 2
    scheme: str = "bdf2"

    def __post_init__(self) -> None:
        if self.h_um is not None:
            require_positive("h_um", self.h_um, "um")
        if self.dt_s is not None:
            require_positive("dt_s", self.dt_s, "s")
        if self.order not in (1, 2):
            msg = f"order must be 1 or 2 (P1 or P2 elements), got {self.order!r}"
            raise ValueError(msg)
        require_choice("scheme", self.scheme, ("bdf1", "bdf2"))


def default_box(cell: HalfCell2D, width_um: float = 3.0) -> tuple[float, float, float, float]:
    """The flow box next to the activation region: x in [l0, l0 + w], |y| <= Ly/2."""
    x1 = min(cell.l0_um + width_um, cell.Lx_um)
    return (cell.l0_um, x1, -cell.Ly_um / 2, cell.Ly_um / 2)


@dataclass
class Result2D:
    """Solution of :func:`simulate_2d`.

    ``t_s``: the time steps (from 0); ``box_flow_um_per_s``: the mean x velocity in the flow
    box at every step (negative: towards the activation region at x < l0); ``probe_u_um``:
    displacement (n_t, n_points, 2) at the probe points; ``snapshot_t_s`` and
    ``snapshot_u_um``/``snapshot_v_um_per_s``: fields at the mesh vertices, (n_snap, 2,
    n_vertices); ``vertices_um``: (2, n_vertices).
    """

    t_s: np.ndarray
    box_flow_um_per_s: np.ndarray
    box_um: tuple[float, float, float, float]
    probe_points_um: np.ndarray
    probe_u_um: np.ndarray
    snapshot_t_s: np.ndarray
    snapshot_u_um: np.ndarray
    snapshot_v_um_per_s: np.ndarray
    vertices_um: np.ndarray
    triangles: np.ndarray
    n_dofs: int
    h_um: float
    dt_s: float
    timings: dict = field(default_factory=dict)


def _nodes(a: float, b: float, h: float) -> np.ndarray:
    n = max(2, math.ceil((b - a) / h - 1e-9))
    return np.linspace(a, b, n + 1)


def _mesh(cell: HalfCell2D, h: float, box):
    from skfem import MeshTri

    xs = [0.0, cell.l0_um, cell.Lx_um, *[v for v in box[:2] if 0 < v < cell.Lx_um]]
    ys = [-cell.Ly_um, cell.Ly_um, *[v for v in box[2:] if -cell.Ly_um < v < cell.Ly_um]]
    xs, ys = sorted(set(xs)), sorted(set(ys))
    x = np.unique(np.concatenate([_nodes(a, b, h) for a, b in zip(xs, xs[1:], strict=False)]))
    y = np.unique(np.concatenate([_nodes(a, b, h) for a, b in zip(ys, ys[1:], strict=False)]))
    # scikit-fem's default boundary names: left (x = 0, the cut), right (x = Lx, the far
    # end), bottom and top (y = -Ly, Ly, the sides)
    return MeshTri.init_tensor(x, y).with_defaults()


def _strain_operator(basis):
    """B with B @ u = (eps_xx, eps_yy, eps_xy) at every quadrature point, stacked."""
    nel, nq = basis.nelems, basis.X.shape[1]
    npts = nel * nq
    point = (np.arange(nel)[:, None] * nq + np.arange(nq)[None, :]).ravel()
    rows, cols, vals = [], [], []
    for i in range(basis.Nbfun):
        g = basis.basis[i][0].grad  # (2, 2, nel, nq): d u_c / d x_d
        comps = (g[0, 0], g[1, 1], 0.5 * (g[0, 1] + g[1, 0]))
        dof = np.repeat(basis.element_dofs[i], nq)
        for k, comp in enumerate(comps):
            rows.append(k * npts + point)
            cols.append(dof)
            vals.append(comp.ravel())
    B = sp.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(3 * npts, basis.N),
    ).tocsr()
    B.sum_duplicates()
    return B


def _resolution(cell: HalfCell2D, protocol: StressProtocol, t_end_s: float, options: Options2D):
    """Element size, the uniform time step that ends on ``t_end_s``, and the steps."""
    h = options.h_um or min(cell.l0_um / 4, cell.Ly_um / 8, cell.Lx_um / 40)
    dt = options.dt_s or min(t_end_s / 600, 5.0, protocol.fastest_time_s / 30)
    n_steps = max(1, math.ceil(t_end_s / dt - 1e-9))
    dt = t_end_s / n_steps
    return h, dt, n_steps


@dataclass(eq=False)
class _Discretisation:
    r"""The half cell on its mesh (module docstring).

    ``B``: the strain operator at the quadrature points; ``Wk``: their weights for
    :math:`\sigma : \epsilon(v)`; ``inside``: points in the activation region; ``tau``:
    the Maxwell time at each (0 in a Newtonian region); ``Dsp``: the elasticity D as a
    sparse matrix; ``M``: the mass matrix; ``q_box``: the mean x velocity in the flow box as a
    row; ``f_cut``: :math:`\int_{x=0} v_x\,ds` where the cut's term is kept (else None);
    ``held``, ``free``: the held and the free dofs.
    """

    mesh: object
    basis: object
    B: sp.csr_matrix
    Wk: np.ndarray
    npts: int
    inside: np.ndarray
    tau: np.ndarray
    lam: float
    mu2: float
    Dsp: sp.spmatrix
    M: sp.spmatrix
    q_box: np.ndarray
    f_cut: np.ndarray | None
    held: np.ndarray
    free: np.ndarray

    def D(self, e: np.ndarray) -> np.ndarray:
        r""":math:`D(\epsilon)` at every point: (3, npts) -> (3, npts)."""
        lam, mu2 = self.lam, self.mu2
        c = lam + mu2
        return np.stack([c * e[0] + lam * e[1], lam * e[0] + c * e[1], mu2 * e[2]])


def _box_mean(basis, box) -> np.ndarray:
    """The row q with q @ v the mean of v_x over the flow box."""
    from skfem import LinearForm

    x0, x1, y0, y1 = box

    @LinearForm
    def box_form(v, wq):
        x, y = wq.x
        ind = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
        return ind * v[0]

    area = (x1 - x0) * (y1 - y0)
    return box_form.assemble(basis) / area


def _held_dofs(basis, cell: HalfCell2D) -> np.ndarray:
    """Held unknowns (u^1 = u_x, u^2 = u_y): far end (eq. 1.35), sides (eq. 1.36 or slip),
    u_x at a mirrored left side; the open cut is natural (see the module docstring)."""
    sides = basis.get_dofs({"bottom", "top"})
    held = [basis.get_dofs("right").all()]
    held.append(sides.all() if cell.sides == "fixed" else sides.all("u^2"))
    if cell.left == "symmetric":
        held.append(basis.get_dofs("left").all("u^1"))
    return np.concatenate(held)


def _discretise(cell: HalfCell2D, h: float, box, order: int) -> _Discretisation:
    """Mesh, vector P2 (or P1) basis, strain operator, mass matrix, loads and held dofs."""
    from skfem import (
        Basis,
        BilinearForm,
        ElementTriP1,
        ElementTriP2,
        ElementVector,
        FacetBasis,
        LinearForm,
    )

    mesh = _mesh(cell, h, box)
    elem = ElementTriP2() if order == 2 else ElementTriP1()
    basis = Basis(mesh, ElementVector(elem))
    B = _strain_operator(basis)
    nel, nq = basis.nelems, basis.X.shape[1]
    npts = nel * nq
    w = basis.dx.ravel()
    Wk = np.concatenate([w, w, 2.0 * w])  # sigma : eps(v) = sxx exx + syy eyy + 2 sxy exy
    centroid_x = mesh.p[0, mesh.t].mean(axis=0)
    inside = np.repeat(centroid_x < cell.l0_um, nq)
    tau = np.full(npts, cell.tau_s)
    if cell.activation == "newtonian":
        tau[inside] = 0.0
    lam, mu2 = cell.lam, 2.0 * cell.mu
    c = lam + mu2
    eye = sp.identity(npts, format="csr")
    Dsp = sp.bmat([[c * eye, lam * eye, None], [lam * eye, c * eye, None], [None, None, mu2 * eye]])
    M = BilinearForm(lambda u, v, _: u[0] * v[0] + u[1] * v[1]).assemble(basis)
    q_box = _box_mean(basis, box)
    # the open cut: int_{x=0} v_x ds, the boundary term of the active stress (see above)
    f_cut = None
    if cell.left == "open" and cell.cut == "passive":
        cut_basis = FacetBasis(mesh, basis.elem, facets="left")
        f_cut = LinearForm(lambda v, _: v[0]).assemble(cut_basis)
    held = _held_dofs(basis, cell)
    free = basis.complement_dofs(held)
    return _Discretisation(
        mesh, basis, B, Wk, npts, inside, tau, lam, mu2, Dsp, M, q_box, f_cut, held, free
    )


def _factorise(disc: _Discretisation, cell: HalfCell2D, dt: float, order: int):
    r"""LU of the BDF system of ``order`` (its left-hand side in the module docstring), with
    :math:`s = \Delta t/(\tau a_0 + \Delta t)` and the coefficient :math:`s\eta a_0/\Delta t`."""
    from skfem import condense

    a0 = _BDF[order][0]
    s = dt / (disc.tau * a0 + dt)
    coef = s * cell.eta_Pa_s * a0 / dt
    W = sp.diags(disc.Wk * np.tile(coef, 3))
    K = (disc.B.T @ (W @ disc.Dsp) @ disc.B + (cell.gamma_Pa_s_per_um2 * a0 / dt) * disc.M).tocsc()
    return splu(condense(K, D=disc.held, expand=False)), s, coef


@dataclass(eq=False)
class _State:
    """u, the strain and the passive stress at steps n and n - 1 (BDF2's history)."""

    u: list
    eps: list
    sig: list


def _step(disc, cell, protocol, scheme, state: _State, t: float, dt: float, order: int, n: int):
    r"""One BDF step to time t: the history term :math:`h^n` (eq. 1.28-1.29), the force
    balance (eq. 1.38) for :math:`u^{n+1}`, then the new strain, stress and velocity."""
    a0, a1, a2 = _BDF[order]
    lu, s, coef = scheme
    u, eps, sig = state.u, state.eps, state.sig
    npts, B, tau = disc.npts, disc.B, disc.tau
    hist = s * (
        (cell.eta_Pa_s / dt) * disc.D(a1 * eps[0] + a2 * eps[1])
        - (tau / dt) * (a1 * sig[0] + a2 * sig[1])
    )
    act = protocol.sigma_out(t) + protocol.sigma_0(t) * disc.inside
    total = hist.copy()
    total[0] += act
    rhs = -(B.T @ (disc.Wk * total.ravel())) - (cell.gamma_Pa_s_per_um2 / dt) * (
        disc.M @ (a1 * u[0] + a2 * u[1])
    )
    if disc.f_cut is not None:  # sigma_a at x = 0 (inside the activation region)
        rhs -= (protocol.sigma_out(t) + protocol.sigma_0(t)) * disc.f_cut
    u_new = np.zeros(disc.basis.N)
    u_new[disc.free] = lu.solve(rhs[disc.free])
    if not np.all(np.isfinite(u_new)):
        msg = f"2D solver: non-finite displacement at t = {t:g} s (step {n})"
        raise FloatingPointError(msg)
    e_new = (B @ u_new).reshape(3, npts)
    s_new = coef * disc.D(e_new) + hist
    v = (a0 * u_new + a1 * u[0] + a2 * u[1]) / dt
    state.u, state.eps, state.sig = [u_new, u[0]], [e_new, eps[0]], [s_new, sig[0]]
    return u_new, v


def simulate_2d(
    cell: HalfCell2D,
    protocol: StressProtocol,
    t_end_s: float,
    options: Options2D | None = None,
    probe_points_um: np.ndarray | None = None,
    snapshots_s: tuple[float, ...] = (),
    box_um: tuple[float, float, float, float] | None = None,
) -> Result2D:
    """Solve the half cell from rest to ``t_end_s`` (see the module docstring)."""
    options = options or Options2D()
    t_end_s = require_positive("t_end_s", t_end_s, "s")
    t0 = time.perf_counter()
    h, dt, n_steps = _resolution(cell, protocol, t_end_s, options)
    box = box_um or default_box(cell)
    disc = _discretise(cell, h, box, options.order)
    t_setup = time.perf_counter()
    order_max = 2 if options.scheme == "bdf2" else 1
    schemes = {k: _factorise(disc, cell, dt, k) for k in range(1, order_max + 1)}
    t_factor = time.perf_counter()
    t = np.linspace(0.0, t_end_s, n_steps + 1)
    recorded = _march(disc, cell, protocol, schemes, t, dt, probe_points_um, snapshots_s, t_end_s)
    t_end = time.perf_counter()
    return Result2D(
        t_s=t,
        box_um=box,
        **recorded,
        vertices_um=disc.mesh.p.copy(),
        triangles=disc.mesh.t.copy(),
        n_dofs=disc.basis.N,
        h_um=h,
        dt_s=dt,
        timings={
            "setup_s": t_setup - t0,
            "factorise_s": t_factor - t_setup,
            "steps_s": t_end - t_factor,
            "per_step_ms": 1e3 * (t_end - t_factor) / n_steps,
        },
    )


def _march(
    disc: _Discretisation,
    cell: HalfCell2D,
    protocol: StressProtocol,
    schemes: dict,
    t: np.ndarray,
    dt: float,
    probe_points_um: np.ndarray | None,
    snapshots_s: tuple[float, ...],
    t_end_s: float,
) -> dict:
    """The time loop from rest; the fields of :class:`Result2D` it records (box flow at every
    step, displacement at the probes, fields at the vertices at the snapshots)."""
    basis, npts, n_steps = disc.basis, disc.npts, t.size - 1
    order_max = max(schemes)
    probes = None
    if probe_points_um is not None:
        probe_points_um = np.atleast_2d(np.asarray(probe_points_um, dtype=float))
        probes = basis.probes(probe_points_um.T)
        probe_u = np.zeros((t.size, probe_points_um.shape[0], 2))
    else:
        probe_points_um = np.zeros((0, 2))
        probe_u = np.zeros((t.size, 0, 2))
    snap_idx = sorted({int(round(s / dt)) for s in snapshots_s if 0 <= s <= t_end_s + 1e-9})
    vert = basis.nodal_dofs  # (2, n_vertices): the dofs at the mesh vertices
    snaps_u, snaps_v = [], []
    flow = np.zeros(t.size)
    state = _State(
        [np.zeros(basis.N), np.zeros(basis.N)],  # u^n, u^{n-1}
        [np.zeros((3, npts)), np.zeros((3, npts))],
        [np.zeros((3, npts)), np.zeros((3, npts))],
    )
    v = np.zeros(basis.N)
    if 0 in snap_idx:
        snaps_u.append(state.u[0][vert].copy())
        snaps_v.append(v[vert].copy())
    for n in range(1, n_steps + 1):
        order = min(n, order_max)
        u_new, v = _step(disc, cell, protocol, schemes[order], state, t[n], dt, order, n)
        flow[n] = disc.q_box @ v
        if probes is not None:
            probe_u[n] = (probes @ u_new).reshape(2, -1).T
        if n in snap_idx:
            snaps_u.append(u_new[vert].copy())
            snaps_v.append(v[vert].copy())
    return {
        "box_flow_um_per_s": flow,
        "probe_points_um": probe_points_um,
        "probe_u_um": probe_u,
        "snapshot_t_s": t[snap_idx] if snap_idx else np.zeros(0),
        "snapshot_u_um": np.array(snaps_u).reshape(len(snaps_u), 2, vert.shape[1]),
        "snapshot_v_um_per_s": np.array(snaps_v).reshape(len(snaps_v), 2, vert.shape[1]),
    }
