"""Markdown summaries for the report and the README."""

from __future__ import annotations

import math

import pandas as pd

__all__ = ["recovery_markdown"]


def recovery_markdown(rec: pd.DataFrame, coverage: float) -> str:
    """The recovery table: median relative error and coverage per condition and quantity."""
    lines = ["# Recovery of the synthetic truth", ""]
    lines.append(
        f"95 % intervals cover the truth in {coverage:.1%} of the (cell, quantity) "
        "pairs classified identifiable."
    )
    lines.append("")
    lines.append(
        "| scene | quantity | condition | identifiable in | median rel. error | "
        "coverage | classes |"
    )
    lines.append("|---|---|---|---|---|---|---|")
    for _, r in rec.sort_values(["scene", "parameter", "condition"]).iterrows():
        err = "" if math.isnan(r.median_rel_error) else f"{r.median_rel_error:.1%}"
        cov = "" if math.isnan(r.coverage) else f"{r.coverage:.0%}"
        lines.append(
            f"| {r.scene} | {r.parameter} | {r.condition} | {r.n_cells}/{r.n_total} | "
            f"{err} | {cov} | {r.classes} |"
        )
    return "\n".join(lines) + "\n"
