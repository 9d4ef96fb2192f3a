"""The seed's Suppl. Note Fig. 4: a zyxin-null cell with wild-type parameters and E -> inf.

For one mutant cell, the marked paths are compared with the model for (i) its own fit,
(ii) the wild-type parameters (the median over wild-type cells of each identifiable
coordinate: tau, ell, sigma/gamma, tau_act, tau_rel) and (iii) the same with E -> inf
(tau -> 0, eta and gamma unchanged). The reference positions X of the paths are solved for
each model, so each is shown at its best.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from rhofit.fit.cell import _objective
from rhofit.fit.optimize import FitOptions
from rhofit.fit.record import CellRecord

__all__ = ["stiffening"]


def stiffening(
    params: pd.DataFrame,
    records: dict[str, CellRecord],
    table: dict,
    options: FitOptions,
    mutant: str = "zyxin_null",
    wild: str = "3T3",
    cell_id: str | None = None,
    stiff_factor: float = 1e6,
) -> dict:
    kym = params[params.scene == "kymograph"]
    mutants = sorted(kym[kym.condition == mutant].cell_id.unique())
    if not mutants:
        msg = f"no {mutant} kymograph cell to compare"
        raise ValueError(msg)
    cid = cell_id or mutants[0]
    cell = records[cid]
    obj = _objective(cell, table, options)
    names = obj.coords.names

    def theta_of(rows: pd.DataFrame) -> np.ndarray:
        return np.log10([float(rows.loc[rows.parameter == n, "value"].iloc[0]) for n in names])

    own = theta_of(kym[kym.cell_id == cid])
    wt_rows = kym[kym.condition == wild]
    med = wt_rows.groupby("parameter").value.median().reset_index()
    wt = theta_of(med)
    stiff = wt.copy()
    stiff[names.index("tau_s")] -= math.log10(stiff_factor)
    curves, rms = {}, {}
    for label, th in (("own fit", own), ("wild type", wt), ("wild type, E -> inf", stiff)):
        fixed = {n: 10.0 ** th[p] for n, p in zip(obj.linear, obj.lin_pos, strict=True)}
        ev = obj.evaluate(th[obj.nl_pos], fixed=fixed)
        curves[label] = obj.curves(ev)
        rms[label] = math.sqrt(ev.rss / obj.n)
    return {
        "cell_id": cid,
        "cell": cell,
        "marks": cell.table,
        "curves": curves,
        "rms": rms,
    }
