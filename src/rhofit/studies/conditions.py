"""Between conditions: pairwise two-sided Mann–Whitney U tests of each fitted quantity,
Holm corrected over the condition pairs of that quantity (statsmodels' ``multipletests``).

The table is what the boxplots draw (``results/condition_tests.parquet``): the figure
computes nothing of it.
"""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
from scipy.stats import mannwhitneyu
from statsmodels.stats.multitest import multipletests

__all__ = ["condition_tests", "holm", "TEST_COLUMNS"]

#: the columns of the table, one row per quantity and pair of conditions
TEST_COLUMNS = (
    "scene",
    "parameter",
    "condition_a",
    "condition_b",
    "n_a",
    "n_b",
    "U",
    "p",
    "p_holm",
)


def holm(p: np.ndarray) -> np.ndarray:
    """Holm's step-down correction of the p-values of one family (none: an empty array).

    >>> holm(np.array([0.01, 0.04, 0.03])).round(6).tolist()
    [0.03, 0.06, 0.06]
    """
    p = np.asarray(p, dtype=float)
    if p.size == 0:
        return p.copy()
    return multipletests(p, method="holm")[1]


def _u_test(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """U of ``x`` and its two-sided p; all values equal: U = n_x n_y / 2 and p = 1."""
    if np.ptp(np.concatenate([x, y])) == 0:
        return len(x) * len(y) / 2.0, 1.0
    res = mannwhitneyu(x, y, alternative="two-sided")
    return float(res.statistic), float(res.pvalue)


def condition_tests(
    params: pd.DataFrame,
    names: tuple[str, ...],
    conditions: list[str],
    scene: str = "kymograph",
) -> pd.DataFrame:
    """Pairwise tests of every quantity in ``names`` between ``conditions`` (in that order).

    ``params``: the pooled table (``results/parameters.parquet``: ``scene, parameter,
    condition, value``). The values tested are those the boxplots draw: the cells of
    ``scene`` with a positive value (a stress fixed at 0 has no panel), less those classed
    ``misfit`` (:mod:`rhofit.fit.misfit`: the data that inform them contradict the model;
    the boxplots draw them, hollow and crossed). A pair enters when
    both conditions have at least two cells; ``p_holm`` is corrected over the pairs of one
    quantity (one panel). Returns one row per quantity and pair (columns ``TEST_COLUMNS``).
    """
    df = params[(params.scene == scene) & params.parameter.isin(names)]
    df = df[df.condition.isin(conditions) & (df.value > 0)]
    if "identifiability" in df:  # a quantity a located misfit touches is no measurement
        df = df[df.identifiability != "misfit"]
    rows = []
    for name in dict.fromkeys(names):  # a quantity in two lists is tested once
        d = df[df.parameter == name]
        groups = {c: d[d.condition == c].value.to_numpy(dtype=float) for c in conditions}
        pairs = [
            (a, b)
            for a, b in itertools.combinations(conditions, 2)
            if len(groups[a]) >= 2 and len(groups[b]) >= 2
        ]
        tests = [_u_test(groups[a], groups[b]) for a, b in pairs]
        adjusted = holm(np.array([p for _, p in tests]))
        for (a, b), (u, p), p_holm in zip(pairs, tests, adjusted, strict=True):
            rows.append((scene, name, a, b, len(groups[a]), len(groups[b]), u, p, float(p_holm)))
    out = pd.DataFrame(rows, columns=list(TEST_COLUMNS))
    return out.astype({"n_a": "int64", "n_b": "int64", "U": float, "p": float, "p_holm": float})
