"""What the pipeline asks of the 2D model: the average flow next to the activation region
(the continuum side of the seed's Fig. 3d), side by side with the 1D glass bar. The 2D
solver's error against run time is in :mod:`rhofit.verification.twod`."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd

from rhofit.models.halfcell import HalfCell2D
from rhofit.models.protocol import StressProtocol
from rhofit.solvers import Request, SolverOptions, simulate
from rhofit.solvers.twod import Options2D, default_box, simulate_2d

__all__ = ["flow_comparison"]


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
        cell.bar_1d(),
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
