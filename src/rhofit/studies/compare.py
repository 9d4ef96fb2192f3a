"""The rheology comparison pooled per condition (rhofit.fit.compare gives the per-cell rows).

Per condition and scene and model: the pooled log-likelihood (the sum over cells: the cells
are independent), the pooled AICc (sum of the cells' AICc), its Akaike weight among the
models, how many cells each model wins, and the median backflow ratio of the data and of
each model (kymographs).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["pooled_verdict"]


def pooled_verdict(table: pd.DataFrame) -> pd.DataFrame:
    """``condition, scene, model, n_cells, loglik, aicc, weight, wins, best`` (+ backflow)."""
    rows = []
    for (cond, scene), grp in table.groupby(["condition", "scene"], sort=True):
        cells = grp.cell_id.nunique()
        wins = grp[grp.best].groupby("model").size()
        for model, g in grp.groupby("model", sort=False):
            row = {"condition": cond, "scene": scene, "model": model, "n_cells": len(g),
                   "loglik": float(g.loglik.sum()), "aicc": float(g.aicc.sum()),
                   "wins": int(wins.get(model, 0)), "of_cells": cells}  # fmt: skip
            if "backflow_ratio" in g:
                row["backflow_ratio_median"] = float(g.backflow_ratio.median())
                row["backflow_ratio_data_median"] = float(g.backflow_ratio_data.median())
            rows.append(row)
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    complete = out.n_cells == out.of_cells  # a model fitted to every cell of the group
    out["weight"] = 0.0
    for _, idx in out[complete].groupby(["condition", "scene"]).groups.items():
        a = out.loc[idx, "aicc"]
        w = np.exp(-0.5 * (a - a.min()))
        out.loc[idx, "weight"] = w / w.sum()
    out["best"] = out.groupby(["condition", "scene"]).weight.transform("max") == out.weight
    return out
