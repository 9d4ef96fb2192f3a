"""Average inflow per condition before, during and after activation (seed Suppl. Fig. 5)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from rhofit.studies.flow import WINDOWS

__all__ = ["flow_figure"]


def flow_figure(flow: pd.DataFrame, conditions: list[str]):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        1, len(conditions), figsize=(4.2 * len(conditions), 3.6), sharey=True, squeeze=False
    )
    for ax, cond in zip(axes[0], conditions, strict=True):
        d = flow[flow.condition == cond]
        for source, color, dx in (("data", "0.4", -0.15), ("fit", "tab:orange", 0.15)):
            s = d[d.source == source]
            means = [s[s.window == w].inflow_nm_per_s.mean() for w in WINDOWS]
            ax.bar(
                np.arange(3) + dx,
                means,
                width=0.28,
                color=color,
                alpha=0.6,
                label=source if cond == conditions[0] else None,
            )
            for j, w in enumerate(WINDOWS):
                v = s[s.window == w].inflow_nm_per_s
                ax.plot(np.full(len(v), j + dx), v, ".", color=color, ms=4)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xticks(range(3), WINDOWS)
        ax.set(title=cond, ylabel="inflow towards the activation region (nm/s)")
    axes[0][0].legend(fontsize=8)
    fig.suptitle(
        "Average flow along the fibres; negative after activation = flow reversal", fontsize=10
    )
    fig.tight_layout()
    return fig
