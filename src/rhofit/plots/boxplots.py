"""Boxplots of the fitted parameters per condition (the seed's Suppl. Fig. 6).

Each cell is a point with its 95 % interval over the box of its condition: filled where the
cell's data identify the quantity, hollow where they do not (practically or structurally
non-identifiable; the value of a structurally non-identifiable parameter is set by the scale
choice, stated in the title), hollow and crossed where a located misfit touches it
(class ``misfit``: drawn, left out of the tests). Between conditions: the Holm-corrected
p-values of two-sided Mann–Whitney U tests over the pairs of a panel, from the table of
:func:`rhofit.studies.conditions.condition_tests` (``results/condition_tests.parquet``).
Where the truth is known (synthetic cohort) it is drawn as a grey cross.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from rhofit.models.parameters import label_of

__all__ = ["boxplots", "PARAMETERS", "COMBINATIONS"]

PARAMETERS = (
    "E_Pa",
    "eta_Pa_s",
    "gamma_Pa_s_per_um2",
    "sigma_act_Pa",
    "sigma_rel_Pa",
    "tau_act_s",
    "tau_rel_s",
)
COMBINATIONS = (
    "tau_s",
    "ell_um",
    "sigma_act_over_gamma_um2_per_s",
    "sigma_rel_over_gamma_um2_per_s",
    "sigma_out_over_gamma_um2_per_s",
    "tau_act_s",
    "tau_rel_s",
)


def boxplots(
    params: pd.DataFrame,
    names: tuple[str, ...],
    conditions: list[str],
    title: str,
    scene: str = "kymograph",
    tests: pd.DataFrame | None = None,
):
    """One panel per quantity of ``names``; ``tests``: the condition tests of the same
    quantities (:func:`rhofit.studies.conditions.condition_tests`), written in each panel
    (none: no p-values)."""
    import matplotlib.pyplot as plt
    import seaborn as sns

    df = params[(params.scene == scene) & params.parameter.isin(names)].copy()
    ncol = 4
    nrow = int(np.ceil(len(names) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.8 * nrow), squeeze=False)
    palette = dict(zip(conditions, sns.color_palette("deep", len(conditions)), strict=False))
    for ax, name in zip(axes.flat, names, strict=False):
        d = df[df.parameter == name]
        d = d[d.condition.isin(conditions) & (d.value > 0)]  # a stress fixed at 0: no panel
        if not len(d):
            ax.set_visible(False)
            continue
        sns.boxplot(
            data=d,
            x="condition",
            y="value",
            order=conditions,
            ax=ax,
            whis=(0, 100),
            color="0.92",
            fliersize=0,
            linewidth=1,
            log_scale=True,
        )
        for k, cond in enumerate(conditions):
            g = d[d.condition == cond].reset_index(drop=True)
            xs = k + np.linspace(-0.25, 0.25, max(len(g), 1))[: len(g)]
            for x, (_, r) in zip(xs, g.iterrows(), strict=True):
                lo = r.ci_low if np.isfinite(r.ci_low) and r.ci_low > 0 else r.value / 1e3
                hi = r.ci_high if np.isfinite(r.ci_high) else r.value * 1e3
                ax.plot([x, x], [max(lo, 1e-30), hi], color=palette[cond], lw=0.8, alpha=0.7)
                ident = r.identifiability == "identifiable"
                ax.plot(
                    x,
                    r.value,
                    "o",
                    ms=5,
                    mec=palette[cond],
                    mfc=palette[cond] if ident else "white",
                    mew=1.2,
                    zorder=3,
                )
                if r.identifiability == "misfit":  # drawn, not tested (condition_tests)
                    ax.plot(x, r.value, "x", color=palette[cond], ms=5, mew=1.0, zorder=4)
                if "truth" in r and np.isfinite(r.get("truth", np.nan)):
                    ax.plot(x, r.truth, "x", color="0.35", ms=4, zorder=4)
        panel = _panel_tests(tests, scene, name)
        text = "\n".join(f"{a} vs {b}: p = {p:.2g}" for a, b, p in panel)
        ax.text(0.02, 0.98, text, transform=ax.transAxes, va="top", fontsize=6.5)
        lo_v, hi_v = d.value.min(), d.value.max()
        ax.set_ylim(lo_v / 4, hi_v * 8)
        ax.set(title=label_of(name), xlabel="", ylabel="")
    for ax in list(axes.flat)[len(names) :]:
        ax.set_visible(False)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def _panel_tests(tests: pd.DataFrame | None, scene: str, name: str) -> list[tuple[str, str, float]]:
    """The pairs of one panel with their Holm-corrected p: [(a, b, p_holm)]."""
    if tests is None:
        return []
    t = tests[(tests.scene == scene) & (tests.parameter == name)]
    return list(zip(t.condition_a, t.condition_b, t.p_holm.astype(float), strict=True))
