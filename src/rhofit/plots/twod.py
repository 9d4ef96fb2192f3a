"""Figures of the 2D half cell: flow next to the activation region (the continuum side of
the seed's Fig. 3d) and the 2D solver's error against run time."""

from __future__ import annotations

import pandas as pd

__all__ = ["box_flow_figure", "work_precision_2d_figure"]

_STYLE = {
    "2d": dict(
        color="tab:blue", lw=1.8, label="2D half cell (seed: Newtonian activation region, open cut)"
    ),
    "2d slip sides": dict(color="tab:green", lw=1.0, ls="-.", label="2D half cell, sliding sides"),
    "2d strip": dict(color="tab:orange", lw=1.2, ls="--", label="2D strip (y-independent)"),
    "1d": dict(color="black", lw=0.9, ls=":", label="1D glass bar (exact)"),
}


def box_flow_figure(df: pd.DataFrame, pulse: tuple[float, float], title: str):
    """The mean x velocity in the flow box next to the activation region against time, one
    line per ``source`` (2D half cell, strip, 1D bar), with the activation shaded."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    ax.axvspan(*pulse, color="tab:blue", alpha=0.08, lw=0, label="activation")
    for source, g in df.groupby("source", sort=False):
        ax.plot(g.t_s, g.flow_nm_per_s, **_STYLE.get(source, {"label": source}))
    ax.axhline(0.0, color="grey", lw=0.6)
    ax.set(xlabel="time (s)", ylabel="mean x velocity in the box (nm/s)", title=title)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig


def work_precision_2d_figure(df: pd.DataFrame):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    for (order, h), g in df.groupby(["order", "h_um"]):
        g = g.sort_values("time_s")
        ax.loglog(g.time_s, g.error, "o-" if order == 2 else "s--", ms=3.5, lw=0.9,
                  label=f"P{order}, h = {h:g} um")  # fmt: skip
    ax.set(xlabel="run time (s)", ylabel="relative error vs 1D exact",
           title="2D solver: error against run time (steps dt = 8 ... 1 s)")  # fmt: skip
    ax.legend(fontsize=6.5, ncol=2)
    fig.tight_layout()
    return fig
