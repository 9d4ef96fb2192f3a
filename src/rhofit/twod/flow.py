"""What the pipeline asks of the 2D model: the average flow next to the activation region
(the continuum side of the seed's Fig. 3d), side by side with the 1D glass bar, and the 2D
solver's error against run time for the verification report."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pandas as pd

from rhofit.model import MaxwellBar
from rhofit.protocol import Pulse, StressProtocol
from rhofit.solvers import Request, SolverOptions, simulate
from rhofit.twod.model import HalfCell2D
from rhofit.twod.solver import Options2D, default_box, simulate_2d

__all__ = ["flow_comparison", "work_precision_2d"]


def _bar_1d(cell: HalfCell2D) -> MaxwellBar:
    return MaxwellBar(
        "glass",
        E_Pa=cell.E_Pa,
        eta_Pa_s=cell.eta_Pa_s,
        gamma_Pa_s_per_um2=cell.gamma_Pa_s_per_um2,
        L_um=cell.Lx_um,
        l0_um=cell.l0_um,
        nu=cell.nu,
        mu=cell.mu,
        end="fixed",
    )


def flow_comparison(
    cell: HalfCell2D,
    protocol: StressProtocol,
    t_end_s: float,
    options: Options2D | None = None,
    box_width_um: float = 3.0,
) -> pd.DataFrame:
    """Mean x velocity (nm/s; negative: towards the activation region) in the flow box.

    Sources: ``2d`` (the seed's half cell as given: with its defaults, Newtonian
    activation region, open cut with zero passive traction, fixed sides), ``2d slip sides``
    (the same with sliding sides: what holding the sides does), ``2d strip`` (the same cell
    with a Maxwell activation region, mirrored at x = 0 and sliding sides: y-independent)
    and ``1d`` (the glass bar with a fixed end, exact solver, averaged over the box's x
    range). The strip and the bar are the same problem, so their curves must coincide; the
    difference between ``2d`` and ``1d`` is what the seed's modifications (Newtonian
    activation region, open cut, fixed sides) change.
    """
    box = default_box(cell, box_width_um)
    seed = simulate_2d(cell, protocol, t_end_s, options, box_um=box)
    slip = simulate_2d(replace(cell, sides="slip"), protocol, t_end_s, options, box_um=box)
    strip_cell = replace(cell, activation="maxwell", left="symmetric", sides="slip")
    strip = simulate_2d(strip_cell, protocol, t_end_s, options, box_um=box)
    t = seed.t_s
    x = np.linspace(box[0], box[1], 16)
    one = simulate(
        _bar_1d(cell),
        protocol,
        Request(t_s=t[1:], x_um=x, velocity=True),
        "exact",
        SolverOptions(tol=1e-8),
    )
    v1 = np.concatenate([[0.0], one.velocity_um_per_s.mean(axis=1)])
    frames = [
        pd.DataFrame({"source": name, "t_s": t, "flow_nm_per_s": 1e3 * v})
        for name, v in (
            ("2d", seed.box_flow_um_per_s),
            ("2d slip sides", slip.box_flow_um_per_s),
            ("2d strip", strip.box_flow_um_per_s),
            ("1d", v1),
        )
    ]
    return pd.concat(frames, ignore_index=True)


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
                elapsed = np.inf
                for _ in range(repeats):  # the machine is shared: keep the fastest
                    t0 = time.perf_counter()
                    opts = Options2D(h_um=h, dt_s=dt, order=order)
                    res = simulate_2d(cell, prot, t_end, opts, pts)
                    elapsed = min(elapsed, time.perf_counter() - t0)
                if dt not in exact_cache:
                    exact_cache[dt] = simulate(
                        _bar_1d(cell), prot, Request(t_s=res.t_s[1:], x_um=pts[:, 0]), "exact",
                        SolverOptions(tol=1e-10),
                    ).displacement_um  # fmt: skip
                ref = exact_cache[dt]
                err = np.abs(res.probe_u_um[1:, :, 0] - ref).max() / np.abs(ref).max()
                rows.append(
                    dict(order=order, h_um=h, dt_s=dt, n_dofs=res.n_dofs, error=err,
                         time_s=elapsed, per_step_ms=res.timings["per_step_ms"])
                )  # fmt: skip
    return pd.DataFrame(rows)
