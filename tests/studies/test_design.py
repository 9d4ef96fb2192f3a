"""Design advice: less marking noise gives narrower intervals, on the same synthetic cell."""

from pathlib import Path

import numpy as np
import pytest

from rhofit.fit.optimize import FitOptions
from rhofit.io.parameter_table import read_parameter_table
from rhofit.studies.design import design_markdown, design_study

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_halving_the_noise_narrows_the_intervals():
    table = read_parameter_table(ROOT / "config" / "parameters.tsv")
    variants = (("1 px", 10, 13, 1.0, "uniform"), ("quarter px", 10, 13, 0.25, "uniform"))
    df = design_study(table, FitOptions(n_starts=1), variants=variants)
    w = df.pivot(index="parameter", columns="variant", values="width_decades")
    both = w[np.isfinite(w["1 px"]) & np.isfinite(w["quarter px"])]
    assert len(both) >= 3
    # widths scale with the noise: a quarter of the noise, about a quarter of the width
    ratio = (both["quarter px"] / both["1 px"]).median()
    assert 0.1 < ratio < 0.5, ratio
    text = design_markdown(df)
    assert "| quantity | 1 px | quarter px |" in text
    row = next(ln for ln in text.splitlines() if ln.startswith("| sigma_act_over_gamma"))
    assert row.count("|") == 4
