"""The rheology comparison pooled per condition (rhofit.fit.compare gives the per-cell rows).

* :func:`pooled_verdict`: per condition and scene and model, the pooled log-likelihood (the
  sum over cells: the cells are independent), the pooled AICc (sum of the cells' AICc), its
  Akaike weight among the models, how many cells each model wins, and the median backflow
  ratio of the data and of each model (kymographs).
* :func:`pool_model_parameters`: every model's parameters of every cell
  (``results/model_parameters.parquet``), with the synthetic truth where the cell was drawn
  from that model.
* :func:`confusion`: where the truth is known, which model wins the cells drawn from each
  rheology (the shipped cohort's Maxwell cells and its Kelvin–Voigt controls).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from rhofit.studies.pool import merge_truth

__all__ = ["pooled_verdict", "pool_model_parameters", "confusion", "comparison_markdown"]


def _truth_models(truth: pd.DataFrame) -> pd.Series:
    """The rheology each cell of the truth table was drawn from (``maxwell`` where the table
    has no ``model`` column, as tables written before the controls)."""
    if "model" not in truth:
        return pd.Series("maxwell", index=pd.Index(truth.cell_id.unique(), name="cell_id"))
    return truth.drop_duplicates("cell_id").set_index("cell_id").model


def pool_model_parameters(
    frames: list[pd.DataFrame], truth: pd.DataFrame | None = None, scale: dict | None = None
) -> pd.DataFrame:
    """Concatenate the cells' model parameter tables; ``truth`` and ``truth_unscaled`` (as in
    ``results/parameters.parquet``) on the rows of the model the cell was drawn from."""
    df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    if truth is None or df.empty:
        return df
    return merge_truth(df, truth, scale)


def confusion(table: pd.DataFrame, truth: pd.DataFrame | None) -> pd.DataFrame:
    """``scene, truth_model, model, cells, wins, share``: per rheology the cells were drawn
    from, how many of them each compared model wins by AICc (empty without a truth). A cell
    counts one win, for its lowest AICc (the simpler model of a tie, in the table's order);
    a cell whose AICc is nowhere finite counts in ``cells`` and for no model."""
    cols = ["scene", "truth_model", "model", "cells", "wins", "share"]
    if truth is None or table.empty:
        return pd.DataFrame(columns=cols)
    t = table.assign(truth_model=table.cell_id.map(_truth_models(truth))).dropna(
        subset=["truth_model"]
    )
    rows = []
    for (scene, tm), grp in t.groupby(["scene", "truth_model"], sort=True):
        cells = grp.cell_id.nunique()
        finite = grp[np.isfinite(grp.aicc.astype(float))]
        winners = finite.loc[finite.groupby("cell_id").aicc.idxmin(), "model"]
        wins = winners.value_counts()
        for model in grp.model.unique():
            n = int(wins.get(model, 0))
            rows.append(dict(scene=scene, truth_model=tm, model=model, cells=cells, wins=n,
                             share=n / cells))  # fmt: skip
    return pd.DataFrame(rows, columns=cols)


def comparison_markdown(pooled: pd.DataFrame, conf: pd.DataFrame, parameters: pd.DataFrame) -> str:
    """The comparison's report: the verdict per condition, the confusion on cells of known
    rheology, and how well the model a cell was drawn from (other than Maxwell) finds its
    truth."""
    lines = ["# Which rheology do the data support?", ""]
    if not pooled.empty:
        lines += ["| scene | condition | cells | pooled verdict | its weight | cells won by |",
                  "|---|---|---|---|---|---|"]  # fmt: skip
        for (scene, cond), g in pooled.groupby(["scene", "condition"], sort=False):
            best = g[g.best & (g.weight > 0)]  # none: no model was fitted to every cell
            verdict = (f"{best.model.iloc[0]} | {best.weight.iloc[0]:.3g}" if len(best)
                       else "none (no model fitted to every cell) | ")  # fmt: skip
            won = ", ".join(f"{r.model} {r.wins}" for r in g.itertuples() if r.wins)
            lines.append(f"| {scene} | {cond} | {g.of_cells.iloc[0]} | {verdict} | {won} |")
        lines.append("")
    if not conf.empty:
        lines += ["Cells of known rheology (synthetic truth): the share each model wins.", "",
                  "| scene | drawn from | cells | " + " | ".join(conf.model.unique()) + " |",
                  "|---|---|---|" + "---|" * conf.model.nunique()]  # fmt: skip
        for (scene, tm), g in conf.groupby(["scene", "truth_model"], sort=False):
            share = g.set_index("model").share
            vals = " | ".join(f"{share[m]:.0%}" if m in share else "–" for m in conf.model.unique())
            lines.append(f"| {scene} | {tm} | {g.cells.iloc[0]} | {vals} |")
        lines.append("")
    if "truth" in parameters:
        own = parameters[(parameters.model != "maxwell") & (parameters.kind == "combination")]
        own = own.dropna(subset=["truth", "value"])
        if len(own):
            lines += ["Scale-free combinations of the cells drawn from another rheology than "
                      "Maxwell, by their own model: the median relative error of the estimate, "
                      "and how many of the cells' intervals (comparison.intervals) cover the "
                      "truth (the Maxwell fits' recovery is results/recovery.md):", "",
                      "| scene | model | quantity | cells | median rel. error | intervals "
                      "covering the truth |",
                      "|---|---|---|---|---|---|"]  # fmt: skip
            own = own.assign(
                err=(own.value - own.truth).abs() / own.truth.abs(),
                has=own.interval.fillna("").ne("") if "interval" in own else False,
                covers=(own.ci_low <= own.truth) & (own.truth <= own.ci_high),
            )
            for (scene, model, q), g in own.groupby(["scene", "model", "parameter"]):
                has = g[g.has]
                cover = f"{int(has.covers.sum())} of {len(has)}" if len(has) else "–"
                lines.append(f"| {scene} | {model} | {q} | {len(g)} | {g.err.median():.1%} | "
                             f"{cover} |")  # fmt: skip
            lines.append("")
    return "\n".join(lines) + "\n"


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
