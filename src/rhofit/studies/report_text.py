"""Markdown summaries for the report and the README."""

from __future__ import annotations

import math

import pandas as pd

__all__ = ["recovery_markdown", "fits_markdown", "status_counts"]

#: the statuses a fit can end with, in the order of the summary's columns
STATUSES = ("converged", "at_bound", "max_evaluations", "time_limit", "no_signal", "misfit")


def status_counts(fits: pd.DataFrame) -> pd.DataFrame:
    """Per condition and scene: cells, how many end with each status, misfits, median rho.

    A status with notes (``at_bound; misfit``) counts for each status it names.
    """
    rows = []
    for (cond, scene), g in fits.groupby(["condition", "scene"], sort=False):
        row = {"condition": cond, "scene": scene, "cells": len(g)}
        for st in STATUSES:
            row[st] = int(g.status.str.contains(st, regex=False).sum())
        row["median_rho"] = float(g.rho.median()) if "rho" in g else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


def fits_markdown(fits: pd.DataFrame) -> str:
    """How the fits ended, per condition: a table a person reads before the parameters."""
    counts = status_counts(fits)
    lines = ["# How the fits ended", ""]
    lines.append(
        "Cells per status (a cell can count twice, e.g. at_bound and misfit). misfit: the "
        "residuals keep structure the error model does not explain, so the model does not "
        "describe the record; no_signal: the fit does not beat the model without motion or "
        "light response; time_limit: the fit's budget ran out (best point reported). "
        "docs/fitting.md says what each means."
    )
    lines.append("")
    lines.append("| scene | condition | cells | " + " | ".join(STATUSES) + " | median rho |")
    lines.append("|---|---|---|" + "---|" * len(STATUSES) + "---|")
    for r in counts.itertuples():
        cells = " | ".join(str(getattr(r, st)) for st in STATUSES)
        lines.append(f"| {r.scene} | {r.condition} | {r.cells} | {cells} | {r.median_rho:.2f} |")
    flagged = fits[fits.status != "converged"]
    if len(flagged):
        lines += ["", "| cell | status |", "|---|---|"]
        lines += [f"| {r.cell_id} | {r.status} |" for r in flagged.itertuples()]
    return "\n".join(lines) + "\n"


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
