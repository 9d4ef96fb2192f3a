"""Markdown summaries for the report and the README."""

from __future__ import annotations

import math

import pandas as pd

__all__ = ["recovery_markdown"]


def _pct(x: float, digits: int = 0) -> str:
    return "" if math.isnan(x) else f"{x:.{digits}%}"


def recovery_markdown(
    rec: pd.DataFrame,
    coverage: float,
    coverage_all: float = math.nan,
    by_condition: pd.DataFrame | None = None,
) -> str:
    """The recovery table: median relative error and coverage per condition and quantity.

    ``coverage``: over the pairs classified identifiable (conditional); ``coverage_all``:
    over every pair with a truth and an interval (unconditional).
    """
    lines = ["# Recovery of the synthetic truth", ""]
    lines.append(
        f"95 % intervals cover the truth in {_pct(coverage_all, 1)} of all (cell, quantity) "
        f"pairs with an interval (unconditional) and in {_pct(coverage, 1)} of the pairs "
        "classified identifiable (conditional on a narrow interval)."
    )
    lines.append("")
    if by_condition is not None and len(by_condition):
        lines.append("| scene | condition | pairs | coverage | identifiable | coverage |")
        lines.append("|---|---|---|---|---|---|")
        for r in by_condition.itertuples():
            lines.append(
                f"| {r.scene} | {r.condition} | {r.n_pairs} | {_pct(r.coverage_all, 1)} | "
                f"{r.n_identifiable} | {_pct(r.coverage_identifiable, 1)} |"
            )
        lines.append("")
    lines.append(
        "| scene | quantity | condition | identifiable in | median rel. error | "
        "coverage (identifiable) | coverage (all) | classes |"
    )
    lines.append("|---|---|---|---|---|---|---|---|")
    for _, r in rec.sort_values(["scene", "parameter", "condition"]).iterrows():
        lines.append(
            f"| {r.scene} | {r.parameter} | {r.condition} | {r.n_cells}/{r.n_total} | "
            f"{_pct(r.median_rel_error, 1)} | {_pct(r.coverage)} | {_pct(r.coverage_all)} | "
            f"{r.classes} |"
        )
    return "\n".join(lines) + "\n"
