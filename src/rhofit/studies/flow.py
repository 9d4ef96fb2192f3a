"""Average flow along the fibres before, during and after activation (seed Suppl. Fig. 5).

Inflow speed: the velocity of a material point towards the centre of the activation
region, :math:`v_{in} = -\\operatorname{sign}(X)\\,\\dot x` (nm/s); negative values are flow
away from it, i.e. the reversal after activation. Windows: ``before`` [0, t_on], ``during``
[t_on, t_off] and ``after`` [t_off, t_off + 600 s] (the recoil is fastest right after the
light goes off).

* From the data: per path, the least-squares slope of the marked positions within a window
  (at least 2 points), averaged over a cell's paths.
* From a fit: the fitted velocity of the same material points averaged over the window.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["WINDOWS", "windows", "flow_from_marks", "flow_from_curves"]

WINDOWS = ("before", "during", "after")
AFTER_S = 600.0


def windows(t_on: float, t_off: float, t_end: float) -> dict[str, tuple[float, float]]:
    return {
        "before": (0.0, t_on),
        "during": (t_on, t_off),
        "after": (t_off, min(t_end, t_off + AFTER_S)),
    }


def flow_from_marks(marks: pd.DataFrame, t_on: float, t_off: float) -> pd.DataFrame:
    """Per window: mean inflow speed (nm/s) over paths, from the marked points."""
    t_end = float(marks.t_s.max())
    rows = []
    for name, (a, b) in windows(t_on, t_off, t_end).items():
        speeds = []
        for _, g in marks.groupby("path_id"):
            w = g[(g.t_s >= a) & (g.t_s <= b)]
            if len(w) < 2 or w.t_s.max() == w.t_s.min():
                continue
            slope = np.polyfit(w.t_s, w.x_um, 1)[0]
            speeds.append(-np.sign(g.x_um.iloc[0]) * slope * 1e3)
        rows.append(
            {
                "window": name,
                "inflow_nm_per_s": float(np.mean(speeds)) if speeds else np.nan,
                "n_paths": len(speeds),
            }
        )
    return pd.DataFrame(rows)


def flow_from_curves(curves: pd.DataFrame, t_on: float, t_off: float) -> pd.DataFrame:
    """Per window: mean fitted inflow speed (nm/s) over the paths of a fit's curves."""
    t_end = float(curves.t_s.max())
    rows = []
    for name, (a, b) in windows(t_on, t_off, t_end).items():
        w = curves[(curves.t_s >= a) & (curves.t_s <= b)]
        v = -np.sign(w.X_um) * w.v_um_per_s * 1e3
        rows.append(
            {
                "window": name,
                "inflow_nm_per_s": float(v.mean()) if len(w) else np.nan,
                "n_paths": int(w.path_id.nunique()),
            }
        )
    return pd.DataFrame(rows)
