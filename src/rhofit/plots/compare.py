"""Figures of the rheology comparison: per condition the Akaike weights of each cell and the
pooled verdict; per cell the data with each model's fit."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

__all__ = ["weights_figure", "cells_figure", "MODEL_COLOURS"]

MODEL_COLOURS = {
    "elastic": "#999999",
    "kelvin_voigt": "#0072B2",
    "sls": "#009E73",
    "maxwell": "#D55E00",
    "burgers": "#CC79A7",
}


def weights_figure(table: pd.DataFrame, pooled: pd.DataFrame, conditions=None):
    """Stacked Akaike weights per cell, one panel per condition and scene (in the order of
    ``conditions``, the config's conditions then its controls; default: alphabetical); the
    title gives the pooled verdict (the model of largest pooled weight, and how many cells it
    wins)."""
    order = {c: i for i, c in enumerate(conditions or ())}
    groups = sorted(
        table.groupby(["scene", "condition"], sort=True),
        key=lambda g: (g[0][0], order.get(g[0][1], len(order))),
    )
    fig, axes = plt.subplots(1, max(len(groups), 1), figsize=(3.2 * max(len(groups), 1), 3.4),
                             squeeze=False, sharey=True)  # fmt: skip
    models = [m for m in MODEL_COLOURS if m in set(table.model)]
    for ax, ((scene, cond), grp) in zip(axes.flat, groups, strict=False):
        w = grp.pivot_table(index="cell_id", columns="model", values="weight").reindex(
            columns=models
        )
        bottom = np.zeros(len(w))
        for m in models:
            vals = w[m].fillna(0.0).to_numpy()
            ax.bar(range(len(w)), vals, bottom=bottom, color=MODEL_COLOURS[m], label=m)
            bottom += vals
        ax.set_xticks(range(len(w)), [c.split("_")[-1] for c in w.index], rotation=90,
                      fontsize=7)  # fmt: skip
        p = pooled[(pooled.condition == cond) & (pooled.scene == scene)]
        best = p[p.best]
        verdict = (f"{best.model.iloc[0]} (wins {best.wins.iloc[0]}/{best.of_cells.iloc[0]})"
                   if len(best) else "")  # fmt: skip
        ax.set_title(f"{cond}, {scene}\npooled: {verdict}", fontsize=8)
    axes.flat[0].set_ylabel("Akaike weight (AICc)")
    axes.flat[0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return fig


def cells_figure(table: pd.DataFrame, curves: pd.DataFrame, max_cells: int = 6):
    """Each model's fitted paths (kymograph) or trace (strain energy) for a few cells."""
    cells = list(dict.fromkeys(table.cell_id))[:max_cells]
    fig, axes = plt.subplots(1, max(len(cells), 1), figsize=(3.2 * max(len(cells), 1), 3.2),
                             squeeze=False)  # fmt: skip
    for ax, cid in zip(axes.flat, cells, strict=False):
        cur = curves[curves.cell_id == cid]
        t = table[table.cell_id == cid].set_index("model")
        for m, g in cur.groupby("model", sort=False):
            if m == "data":
                y = g.x_um if "x_um" in g else g.strain_energy_pJ
                ax.plot(g.t_s, y, "k.", ms=2.5, label="data")
                continue
            colour = MODEL_COLOURS.get(m, "k")
            label = f"{m} (w {t.weight.get(m, np.nan):.2f})"
            if "x_um" in g:
                for j, (_, p) in enumerate(g.groupby("path_id", sort=False)):
                    ax.plot(p.t_s, p.x_um, color=colour, lw=0.8, label=label if j == 0 else None)
            else:
                ax.plot(g.t_s, g.strain_energy_pJ, color=colour, lw=1.0, label=label)
        ax.set_title(cid, fontsize=8)
        ax.set_xlabel("t (s)")
        ax.legend(fontsize=6)
    fig.tight_layout()
    return fig
