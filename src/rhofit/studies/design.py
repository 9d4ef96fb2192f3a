"""Design advice: how the intervals of a kymograph fit shrink with the marking.

For one synthetic cell of known truth, marks are drawn again with more points per path,
more paths or less marking noise, refitted with profiles, and the width of each 95 %
interval (in decades, ``inf`` where the profile does not close) is compared. The cells are
written to a scratch directory through the same generator as the shipped cohort.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from rhofit.fit.cell import fit_cell
from rhofit.fit.optimize import FitOptions
from rhofit.io.cells import read_cell_data
from rhofit.io.sheet import read_cell_sheet
from rhofit.studies.synth import CohortSpec, make_cohort

__all__ = ["VARIANTS", "design_study", "design_markdown"]

#: (label, n_paths, n_points, marking noise in pixels, where the marks go: CohortSpec.marking)
VARIANTS = (
    ("seed: 10 paths x 13 points, 1 px", 10, 13, 1.0, "uniform"),
    ("13 points where the paths bend", 10, 13, 1.0, "bends"),
    ("26 points per path", 10, 26, 1.0, "uniform"),
    ("20 paths", 20, 13, 1.0, "uniform"),
    ("half a pixel of noise", 10, 13, 0.5, "uniform"),
)


def design_study(
    table: dict, options: FitOptions, condition: str = "3T3", seed: int = 2026, variants=VARIANTS
) -> pd.DataFrame:
    """One row per variant and quantity: value, interval, width (decades), class, truth."""
    rows = []
    for label, n_paths, n_points, noise, marking in variants:
        spec = CohortSpec(
            seed=seed,
            kymograph_cells={condition: 1},
            control_cells={},
            strain_energy_cells=0,
            n_paths=n_paths,
            n_points=n_points,
            marking_noise_px=noise,
            marking=marking,
        )
        with tempfile.TemporaryDirectory() as tmp:
            root = Path(tmp)
            truth = make_cohort(root / "data", root / "cells.tsv", spec, root=root)
            (cell,) = read_cell_sheet(root / "cells.tsv", root=root)
            fit = fit_cell(read_cell_data(cell).record, table, options)
        t = truth.set_index("parameter").value
        for _, r in fit.parameters.iterrows():
            if r.kind != "combination" and r.parameter not in ("tau_act_s", "tau_rel_s"):
                continue
            width = (
                math.log10(r.ci_high) - math.log10(r.ci_low)
                if r.ci_low > 0 and np.isfinite(r.ci_high)
                else math.inf
            )
            rows.append(
                {
                    "variant": label,
                    "n_paths": n_paths,
                    "n_points": n_points,
                    "noise_px": noise,
                    "marking": marking,
                    "parameter": r.parameter,
                    "value": r.value,
                    "ci_low": r.ci_low,
                    "ci_high": r.ci_high,
                    "width_decades": width,
                    "identifiability": r.identifiability,
                    "truth": float(t.get(r.parameter, np.nan)),
                }
            )
    return pd.DataFrame(rows)


def design_markdown(df: pd.DataFrame) -> str:
    piv = df.pivot_table(
        index="parameter", columns="variant", values="width_decades", aggfunc="first", sort=False
    )
    cls = df.pivot_table(
        index="parameter", columns="variant", values="identifiability", aggfunc="first", sort=False
    )
    cols = list(dict.fromkeys(df.variant))  # in the order of the study
    lines = [
        "# Design advice: width of the 95 % intervals (decades; open: not closed)",
        "",
        "| quantity | " + " | ".join(cols) + " |",
        "|---" * (len(cols) + 1) + "|",
    ]
    for par in piv.index:
        cells = []
        for c in cols:
            w = piv.loc[par, c]
            mark = "" if cls.loc[par, c] == "identifiable" else " (n.i.)"
            cells.append("open" if not np.isfinite(w) else f"{w:.2f}{mark}")
        lines.append(f"| {par} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "n.i.: practically non-identifiable (the profile stays below the threshold on "
        "one side within the bounds, or the interval spans more than "
        "fit.identifiable_max_ratio).",
    ]
    return "\n".join(lines) + "\n"
