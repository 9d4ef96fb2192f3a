"""Verification of the cable-Maxwell network: its observables as the spacing and the step
shrink, and its run time."""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from rhofit.models.network.mechanics import Activation, NetworkParameters
from rhofit.models.protocol import Pulse, StressProtocol
from rhofit.solvers.network import build_cell, run_network
from rhofit.studies.network import LINKS, box_flow

__all__ = ["network_work_precision"]


def network_work_precision(quick: bool = False) -> pd.DataFrame:
    """Error of the fibre kymograph and of the box flow against the finest run, and wall time.

    A 24 x 8 µm cell with one fibre, the seed's parameters, one activation of 300 s at 1 kPa
    (at 5 kPa the activated stretch of fibre implodes, strain σ/E > 1, and the observables
    jump with every remeshing event). Two sweeps, each against its own finest run: the
    spacing at the automatic step, and the step (a fraction of the automatic one) at 1 µm
    spacing. Errors: the largest distance of the tracers from the finest run's (µm), and
    the largest difference of the box flow (nm/s).
    """
    pulse = Pulse(100.0, 400.0, 1000.0, 70.0, 70.0)
    spacings = (2.0, 1.4, 1.0) if quick else (2.0, 1.4, 1.0, 0.7, 0.5)
    fractions = (1.0, 0.5, 0.25) if quick else (1.0, 0.5, 0.25, 0.125)
    X = np.array([-9.0, -6.0, -4.0, 4.0, 6.0, 9.0])
    rows = []
    for kind in LINKS:
        params = NetworkParameters(links=kind, background_E=0.05, background_eta=0.005)
        for sweep, cases in (
            ("spacing", [(h, None) for h in spacings]),
            ("dt", [(1.0, f) for f in fractions]),
        ):
            runs = []
            for h, frac in cases:
                net = build_cell(
                    params, 12.0, 4.0, h, (0.0,), StressProtocol(0.0, (pulse,)), Activation(2.0)
                )
                dt = None if frac is None else frac * net.stable_dt()
                start = time.perf_counter()
                run = run_network(net, 600.0, 10.0, dt_s=dt, tracers_X_um=X)
                runs.append((h, frac, run, time.perf_counter() - start))
            finest = runs[-1][2]
            ref_x = finest.tracers.x_um.to_numpy()
            ref_flow = box_flow(finest.vertices, 2.0).set_index("t_s").flow_nm_per_s
            for h, frac, run, wall in runs[:-1]:
                flow = box_flow(run.vertices, 2.0).set_index("t_s").flow_nm_per_s
                rows.append({
                    "links": kind, "sweep": sweep, "spacing_um": h,
                    "dt_fraction": 1.0 if frac is None else frac, "n_steps": run.n_steps,
                    "n_vertices": int(run.vertices.groupby("t_s").size().iloc[-1]),
                    "kymograph_error_um": float(
                        np.abs(run.tracers.x_um.to_numpy() - ref_x).max()),
                    "flow_error_nm_per_s": float((flow - ref_flow).abs().max()),  # common t
                    "wall_s": wall,
                })  # fmt: skip
    return pd.DataFrame(rows)
