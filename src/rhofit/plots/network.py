"""Figures of the discrete network: the fibre kymograph against the continuum (the seed's
Fig. 4h), fibres in a passive versus a contractile background (Fig. 3e,f), and the
network's error against run time."""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = [
    "network_kymograph_figure",
    "background_figure",
    "calibration_figure",
    "work_precision_network_figure",
]

_STYLE = {
    "continuum": dict(color="black", lw=1.0, ls="-"),
    "continuum (seed's half cell)": dict(color="grey", lw=1.6, ls="-"),
    "network (cable)": dict(color="tab:red", lw=1.2, ls="--"),
    "network (cable, remeshing off)": dict(color="tab:orange", lw=0.8, ls="-."),
    "network (spring)": dict(color="tab:blue", lw=1.2, ls=":"),
}


def network_kymograph_figure(paths: pd.DataFrame, summary: pd.DataFrame, pulses, title: str):
    """Marked points of the network's fibre against the continuum (x against t, time down),
    one style per ``source``, each network labelled with its RMS distance to the continuum."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 5.0))
    for t_on, t_off in pulses:
        ax.axhspan(t_on, t_off, color="tab:blue", alpha=0.07, lw=0)
    rms = summary.set_index("source").rms_um.to_dict()
    for src, g in paths.groupby("source", sort=False):
        style = _STYLE.get(src, {})
        for i, (_, p) in enumerate(g.groupby("path")):
            label = None
            if i == 0:
                label = src if src == "continuum" else f"{src}: RMS {rms.get(src, np.nan):.2f} um"
            ax.plot(p.x_um, p.t_s, label=label, **style)
    ax.invert_yaxis()
    ax.set(xlabel="position along the fibre (um)", ylabel="time (s)", title=title)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig


def calibration_figure(flow: pd.DataFrame, summary: pd.DataFrame, pulse, title: str):
    import matplotlib.pyplot as plt

    sm = summary.set_index("source")
    rel = {
        src: f"off the twin by {r.median_difference_relative:.0%} of its peak (median), "
        f"< {r.p90_difference_relative:.0%} 90 % of the time"
        for src, r in sm.iterrows()
    }
    if "half_cell_p90_difference_relative" in sm:
        for src, r in sm.iterrows():
            rel[src] += (f"; off the half cell by {r.half_cell_median_difference_relative:.0%}"
                         f", < {r.half_cell_p90_difference_relative:.0%}")  # fmt: skip
    fig, ax = plt.subplots(figsize=(7.0, 4.8))
    ax.axvspan(*pulse, color="tab:blue", alpha=0.08, lw=0, label="activation")
    for src, g in flow.groupby("source", sort=False):
        label = src if src not in rel else f"{src}: {rel[src]}"
        style = _STYLE.get(src, _STYLE.get(src.split(" (2D")[0], {}))
        ax.plot(g.t_s, g.flow_nm_per_s, label=label, **style)
    ax.axhline(0.0, color="grey", lw=0.6)
    ax.set(xlabel="time (s)", ylabel="mean x velocity in the box (nm/s)", title=title)
    ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.16))
    fig.tight_layout()
    return fig


def background_figure(vertices: pd.DataFrame, summary: pd.DataFrame, t_show: float, region):
    """The network at ``t_show`` in both cases: fibres drawn as lines, speeds as colours."""
    import matplotlib.pyplot as plt

    cases = list(summary.case)
    fig, axes = plt.subplots(len(cases), 1, figsize=(7.5, 3.1 * len(cases)), sharex=True)
    s = summary.set_index("case")
    for ax, case in zip(np.atleast_1d(axes), cases, strict=True):
        v = vertices[(vertices.case == case)]
        times = np.unique(v.t_s)
        t = times[np.argmin(np.abs(times - t_show))]
        v = v[v.t_s == t]
        speed = 1e3 * np.hypot(v.vx_um_per_s, v.vy_um_per_s)
        sc = ax.scatter(v.x_um, v.y_um, c=speed, s=4, cmap="viridis")
        for _, f in v[v.fibre >= 0].groupby("fibre"):
            f = f.sort_values("x_um")
            ax.plot(f.x_um, f.y_um, color="tab:red", lw=1.2)
        ax.add_patch(plt.Rectangle((-region[0], -region[1]), 2 * region[0], 2 * region[1],
                                   fill=False, ls="--", color="grey"))  # fmt: skip
        ax.set_aspect("equal")
        ax.set(ylabel="y (um)", title=(
            f"{case}: pinching {s.loc[case, 'pinch_um']:.2f} um, background/fibre speed "
            f"{s.loc[case, 'background_over_fibre_speed']:.2f} (t = {t:g} s)"))  # fmt: skip
        fig.colorbar(sc, ax=ax, label="speed (nm/s)", shrink=0.8)
    np.atleast_1d(axes)[-1].set_xlabel("x (um)")
    fig.tight_layout()
    return fig


def work_precision_network_figure(df: pd.DataFrame):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.8))
    for ax, col, label in zip(
        axes, ("kymograph_error_um", "flow_error_nm_per_s"),
        ("fibre kymograph: largest error (um)", "box flow: largest error (nm/s)"), strict=True,
    ):  # fmt: skip
        for (links, sweep), g in df.groupby(["links", "sweep"]):
            g = g.sort_values("wall_s")
            ax.loglog(g.wall_s, g[col].clip(lower=1e-12), "o-" if sweep == "spacing" else "s--",
                      ms=3.5, lw=0.9, label=f"{links}: {sweep}")  # fmt: skip
        ax.set(xlabel="run time (s)", ylabel=label)
        ax.legend(fontsize=7)
    fig.suptitle(
        "network: error against the finest run of each sweep "
        "(spacing 2 ... 0.5 um; step 1 ... 1/8 of the automatic one at 1 um)"
    )
    fig.tight_layout()
    return fig
