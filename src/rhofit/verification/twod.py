"""Verification of the 2D half cell: its error against the exact 1D bar, and its run time."""

from __future__ import annotations

import numpy as np
import pandas as pd

from rhofit.models.halfcell import HalfCell2D
from rhofit.models.protocol import Pulse, StressProtocol
from rhofit.solvers import Request, SolverOptions, simulate
from rhofit.solvers.twod import Options2D, simulate_2d
from rhofit.verification.bar import TIMING_BUDGET_S, fastest

__all__ = ["work_precision_2d"]


def work_precision_2d(quick: bool = False, repeats: int = 2) -> pd.DataFrame:
    """Error of the 2D solver against the exact 1D solution, and its run time.

    The problem: the y-independent strip (30 x 4 µm, l0 = 2.5 µm, the seed's 3T3 values,
    one 600 s pulse), displacement at three material points over 1200 s; error = largest
    deviation / largest displacement. Swept over P1/P2, element size and time step. (P2 at
    h = 0.25 µm is left out: 16k unknowns, 30 s, no more accurate, the step error rules.)
    """
    cell = HalfCell2D(
        2300.0, 6.8e6, 3e4, Lx_um=30.0, Ly_um=2.0, l0_um=2.5,
        activation="maxwell", left="symmetric", sides="slip",
    )  # fmt: skip
    prot = StressProtocol(0.0, (Pulse(200.0, 800.0, 5000.0, 60.0, 120.0),))
    pts = np.array([[4.0, 0.0], [8.0, 0.0], [16.0, 0.0]])
    hs = {1: (1.0, 0.5), 2: (1.0, 0.5)} if quick else {1: (2.0, 1.0, 0.5, 0.25), 2: (2.0, 1.0, 0.5)}
    dts = (8.0, 2.0) if quick else (8.0, 4.0, 2.0, 1.0)
    t_end = 1200.0
    rows = []
    exact_cache: dict[float, np.ndarray] = {}
    for order in (1, 2):
        for h in hs[order]:
            for dt in dts:
                opts = Options2D(h_um=h, dt_s=dt, order=order)
                # the machine is shared: keep the fastest (slow runs are timed once)
                res, elapsed = fastest(
                    lambda opts=opts: simulate_2d(cell, prot, t_end, opts, pts),
                    repeats,
                    TIMING_BUDGET_S,
                )
                if dt not in exact_cache:
                    exact_cache[dt] = simulate(
                        cell.bar_1d(), prot, Request(t_s=res.t_s[1:], x_um=pts[:, 0]), "exact",
                        SolverOptions(tol=1e-10),
                    ).displacement_um  # fmt: skip
                ref = exact_cache[dt]
                err = np.abs(res.probe_u_um[1:, :, 0] - ref).max() / np.abs(ref).max()
                rows.append(
                    dict(order=order, h_um=h, dt_s=dt, n_dofs=res.n_dofs, error=err,
                         time_s=elapsed, per_step_ms=res.timings["per_step_ms"])
                )  # fmt: skip
    return pd.DataFrame(rows)
