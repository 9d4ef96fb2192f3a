"""Building a cell with stress fibres and running the network in time (seed steps 1–5).

The cell is the rectangle [-Lx, Lx] x [-Ly, Ly] of :func:`triangular_lattice`; a fibre is
the lattice row at a given y (the rows are straight). Marked points on a fibre, as in a
kymograph, are tracers carried with the fibre's velocity interpolated along it: they stay
material points of the fibre through any remeshing, which renumbers vertices.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from rhofit.models.network.mechanics import (
    Activation,
    CableNetwork,
    NetworkError,
    NetworkParameters,
)
from rhofit.models.network.mesh import TriMesh, triangular_lattice
from rhofit.models.network.remesh import remesh
from rhofit.models.protocol import StressProtocol

__all__ = ["build_cell", "NetworkRun", "run_network"]


def build_cell(
    params: NetworkParameters,
    Lx_um: float,
    Ly_um: float,
    spacing_um: float,
    fibres_y_um: tuple[float, ...] = (0.0,),
    protocol: StressProtocol | None = None,
    activation: Activation | None = None,
    fix: str = "none",
    scale_factor: float = 2.0,
) -> CableNetwork:
    """A cell with horizontal fibres at the rows nearest ``fibres_y_um``.

    ``fix``: ``"none"`` (free boundary, like the 1D bar's free end), ``"fibre_ends"`` (the
    fibres' ends held, focal adhesions) or ``"boundary"`` (every boundary vertex held).
    """
    if fix not in ("none", "fibre_ends", "boundary"):
        msg = f"fix must be 'none', 'fibre_ends' or 'boundary', got {fix!r}"
        raise ValueError(msg)
    pts, tris = triangular_lattice(Lx_um, Ly_um, spacing_um)
    mesh = TriMesh(pts, tris)
    rows = np.unique(pts[:, 1])
    chains = []
    for y in fibres_y_um:
        if abs(y) > Ly_um:
            msg = f"fibre at y = {y:g} um lies outside the cell (|y| <= {Ly_um:g} um)"
            raise ValueError(msg)
        row = rows[np.argmin(np.abs(rows - y))]
        idx = np.flatnonzero(pts[:, 1] == row)
        chains.append([int(i) for i in idx[np.argsort(pts[idx, 0])]])
    fixed = np.zeros(len(pts), dtype=bool)
    if fix == "fibre_ends":
        for c in chains:
            fixed[[c[0], c[-1]]] = True
    elif fix == "boundary":
        fixed[list(mesh.boundary_vertices())] = True
    return CableNetwork(mesh, params, chains, fixed, protocol, activation, scale_factor)


@dataclass
class NetworkRun:
    """What a run recorded. Tables are tidy (one row per vertex or tracer and time)."""

    vertices: pd.DataFrame  # t_s, vertex, x_um, y_um, fibre, vx_um_per_s, vy_um_per_s
    tracers: pd.DataFrame  # tracer, X_um, t_s, x_um, v_um_per_s
    n_steps: int
    dt_min_s: float
    dt_max_s: float
    wall_s: float
    stats: dict = field(default_factory=dict)


def _fibre_profile(net: CableNetwork, v: np.ndarray, fibre: int):
    idx = np.flatnonzero((net.fibre_vertex[: len(net.mesh.pos)] == fibre) & net.mesh.alive)
    idx = idx[np.isfinite(v[idx, 0])]
    x = net.mesh.pos[idx, 0]
    order = np.argsort(x)
    return x[order], v[idx[order], 0]


def _first_step(net: CableNetwork, t_end_s: float, dt_s, safety: float, max_steps: int) -> float:
    """The first time step (given, or ``safety`` times the stability bound), checked."""
    dt = dt_s if dt_s is not None else net.stable_dt(0.0, safety)
    if not (math.isfinite(dt) and dt > 0):
        msg = f"network: time step {dt!r} s is not a positive number"
        raise NetworkError(msg)
    if t_end_s / dt > max_steps:
        msg = (
            f"network: the stable time step is {dt:.3g} s, so {t_end_s:g} s take "
            f"{t_end_s / dt:.3g} steps (> max_steps = {max_steps}): links this stiff or drag "
            "this small need a smaller cell or a larger max_steps"
        )
        raise NetworkError(msg)
    return dt


class _Recorder:
    """The vertices' positions and velocities, and tracers carried along one fibre."""

    def __init__(self, net: CableNetwork, tracers_X_um, tracer_fibre: int, vertices: bool):
        self.net, self.fibre, self.vertices = net, tracer_fibre, vertices
        self.X = tracers_X_um
        self.x = None if tracers_X_um is None else np.asarray(tracers_X_um, float).copy()
        self.vertex_frames: list[pd.DataFrame] = []
        self.tracer_frames: list[pd.DataFrame] = []

    def advect(self, v: np.ndarray, h: float) -> None:
        """Move the tracers with the fibre's velocity over a step h."""
        if self.x is not None:
            xs, vs = _fibre_profile(self.net, v, self.fibre)
            self.x += h * np.interp(self.x, xs - h * vs, vs)

    def __call__(self, time_s: float, vel: np.ndarray) -> None:
        net = self.net
        if len(vel) < len(net.mesh.pos):  # vertices born in this step's remeshing: no velocity yet
            vel = np.vstack([vel, np.full((len(net.mesh.pos) - len(vel), 2), np.nan)])
        if self.vertices:
            alive = np.flatnonzero(net.mesh.alive)
            p = net.mesh.pos[alive]
            self.vertex_frames.append(
                pd.DataFrame(
                    {
                        "t_s": time_s,
                        "vertex": alive,
                        "x_um": p[:, 0],
                        "y_um": p[:, 1],
                        "fibre": net.fibre_vertex[alive],
                        "vx_um_per_s": vel[alive, 0],
                        "vy_um_per_s": vel[alive, 1],
                    }
                )  # fmt: skip
            )
        if self.x is not None:
            xs, vs = _fibre_profile(net, vel, self.fibre)
            self.tracer_frames.append(
                pd.DataFrame(
                    {
                        "tracer": np.arange(self.x.size),
                        "X_um": self.X,
                        "t_s": time_s,
                        "x_um": self.x.copy(),
                        "v_um_per_s": np.interp(self.x, xs, vs),
                    }
                )  # fmt: skip
            )

    def tables(self) -> tuple[pd.DataFrame, pd.DataFrame]:
        empty = pd.DataFrame()
        return (
            pd.concat(self.vertex_frames, ignore_index=True) if self.vertex_frames else empty,
            pd.concat(self.tracer_frames, ignore_index=True) if self.tracer_frames else empty,
        )


def run_network(
    net: CableNetwork,
    t_end_s: float,
    record_every_s: float = 10.0,
    dt_s: float | None = None,
    safety: float = 0.5,
    tracers_X_um: np.ndarray | None = None,
    tracer_fibre: int = 0,
    record_vertices: bool = True,
    remesh_every: int = 1,
    max_steps: int = 2_000_000,
    max_travel: float | None = 0.25,
) -> NetworkRun:
    """Euler steps to ``t_end_s``, recording every ``record_every_s``.

    ``dt_s=None`` takes ``safety`` times the stability bound (recomputed every 10 steps and
    after every remeshing); a given ``dt_s`` is used as it is. ``max_travel`` (see
    :meth:`CableNetwork.step`) shortens any step that would carry a vertex across a quarter
    of its smallest triangle height; with ``None`` a too large step inverts triangles and
    raises :class:`NetworkError`. More than ``max_steps`` steps raise before the run
    starts, and a run whose steps a sliver keeps below 1e-6 of the bound for 100 steps
    raises (naming the refusals that kept the sliver).
    """
    start = time.perf_counter()
    t = 0.0
    dt = _first_step(net, t_end_s, dt_s, safety, max_steps)
    record = _Recorder(net, tracers_X_um, tracer_fibre, record_vertices)
    rec_t = np.arange(0.0, t_end_s + 0.5 * record_every_s, record_every_s)
    n = stalled = 0
    dts = []
    next_rec = 1
    record(0.0, np.zeros_like(net.mesh.pos))
    while next_rec < rec_t.size:
        if dt_s is None and n % 10 == 0:
            dt = net.stable_dt(t, safety)
        h = min(dt, rec_t[next_rec] - t)
        v, h = net.step(t, h, n, max_travel=max_travel)
        stalled = stalled + 1 if h < 1e-6 * dt else 0
        if stalled > 100:
            msg = (
                f"network: stalled at t = {t:g} s (step {n}): a sliver triangle that "
                f"remeshing cannot remove limits the step to {h:.2g} s; refusals so far: "
                f"{net.refusals}"
            )
            raise NetworkError(msg)
        record.advect(v, h)
        t += h
        n += 1
        dts.append(h)
        if n > max_steps:
            msg = f"network: more than max_steps = {max_steps} steps before t = {t_end_s:g} s"
            raise NetworkError(msg)
        if n % remesh_every == 0 and remesh(net) and dt_s is None:
            dt = net.stable_dt(t, safety)
        if abs(t - rec_t[next_rec]) < 1e-9 * max(1.0, t):
            t = float(rec_t[next_rec])
            record(t, v)
            next_rec += 1
    vertices, tracers = record.tables()
    return NetworkRun(
        vertices,
        tracers,
        n,
        float(min(dts)) if dts else math.nan,
        float(max(dts)) if dts else math.nan,
        time.perf_counter() - start,
        dict(net.stats),
    )
