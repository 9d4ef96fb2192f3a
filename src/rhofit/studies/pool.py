"""Pooling per-cell fits, the truth under the scale choice, and the recovery benchmark.

``results/parameters.parquet`` (:func:`pool_parameters`): one row per cell and quantity,
``cell_id, condition, scene, parameter, kind, value, ci_low, ci_high, identifiability,
unit`` and, where the truth is known, ``truth`` (the value the fit should find *under the
scale choice*: a physical parameter the data cannot identify is scaled like the fit's, e.g.
with sigma_act fixed at 5 kPa a cell whose true sigma_act is 4 kPa should report
E_true x 5/4) and ``truth_unscaled``.

``results/fits.parquet`` (:func:`pool_meta`): one row per cell with the fit's status,
objective, noise, evaluations, seed and run times.

``results/recovery.parquet`` (:func:`recovery`): per condition, scene and quantity the
median relative error, the coverage of the intervals and the count of cells, over the
cells whose fit classified the quantity identifiable.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

import pandas as pd

from rhofit.io.tables import read_metadata
from rhofit.models.parameters import TERM_NAMES, rescaled

__all__ = [
    "pool_parameters",
    "merge_truth",
    "in_condition_order",
    "pool_meta",
    "recovery",
    "scaled_truth",
    "overall_coverage",
    "coverage_by_condition",
]


def scaled_truth(truth: pd.DataFrame, scale: dict[str, tuple[str, float]]) -> pd.DataFrame:
    """Truth table with a column ``scaled``: the values the fit should find under ``scale``.

    ``scale``: ``{scene: (parameter, value)}`` as in config ``fit.scale``.
    """
    out = []
    for (_, scene), grp in truth.groupby(["cell_id", "scene"], sort=False):
        g = grp.copy()
        g["scaled"] = g["value"]
        if scene in scale:
            pid, value = scale[scene]
            if (g.parameter == pid).any():  # each quantity as p -> p * k**power
                values = dict(zip(g.parameter, g.value.astype(float), strict=True))
                g["scaled"] = g.parameter.map(rescaled(values, scene, (pid, value)))
        out.append(g)
    return pd.concat(out, ignore_index=True) if out else truth.assign(scaled=[])


def pool_parameters(
    paths: Iterable[str | Path],
    truth: pd.DataFrame | None = None,
    scale: dict | None = None,
    conditions: Iterable[str] | None = None,
) -> pd.DataFrame:
    """Concatenate the per-cell parameter tables, with the truth where known.

    The tables are the Maxwell fits': a cell drawn from another rheology (the truth's
    ``model``, e.g. the Kelvin-Voigt controls) has no truth here (its own model's fit and
    truth are in ``results/model_parameters.parquet``).
    """
    frames = [pd.read_parquet(p) for p in paths]
    df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    if truth is not None and len(df):
        df = merge_truth(df.assign(model="maxwell"), truth, scale).drop(columns="model")
    if conditions is not None and len(df):
        df = in_condition_order(df, conditions, "cell_id")
    return df.reset_index(drop=True)


def merge_truth(df: pd.DataFrame, truth: pd.DataFrame, scale: dict | None = None) -> pd.DataFrame:
    """``df`` (rows of ``cell_id, model, parameter``) with ``truth`` (under the scale choice,
    :func:`scaled_truth`) and ``truth_unscaled`` on the rows of the model each cell was drawn
    from (the truth's ``model``; ``maxwell`` for a truth table without that column)."""
    t = scaled_truth(truth, scale or {})
    if "model" not in t:
        t = t.assign(model="maxwell")
    t = t.rename(columns={"scaled": "truth", "value": "truth_unscaled"})
    return df.merge(
        t[["cell_id", "model", "parameter", "truth", "truth_unscaled"]],
        on=["cell_id", "model", "parameter"],
        how="left",
    )


def in_condition_order(df: pd.DataFrame, conditions: Iterable[str], *then: str) -> pd.DataFrame:
    """``df`` sorted by ``conditions`` (the config's conditions, then its controls; others
    last), then by the columns ``then``; stable."""
    order = {c: i for i, c in enumerate(conditions)}
    keys = df.condition.map(order).fillna(len(order))
    return df.assign(_o=keys).sort_values(["_o", *then], kind="stable").drop(columns="_o")


#: the optional terms' tests in the pooled table: (metadata key, column prefix)
_NUISANCE_TESTS = tuple(TERM_NAMES.items())


def _nuisance_columns(tests: dict) -> dict:
    """``drift_p, drift_delta_aicc, lag_p, lag_delta_aicc``: did the term improve the fit
    (likelihood-ratio p; AICc with it minus without, < 0: it did)? NaN where not fitted."""
    out = {}
    for key, prefix in _NUISANCE_TESTS:
        t = tests.get(key, {})
        out[f"{prefix}_p"] = t.get("p", float("nan"))
        out[f"{prefix}_delta_aicc"] = t.get("delta_aicc", float("nan"))
    return out


def pool_meta(paths: Iterable[str | Path]) -> pd.DataFrame:
    """One row per cell: the fit's metadata (status, objective, noise, nfev, seed, times)."""
    rows = []
    for p in paths:
        m = read_metadata(p)
        rows.append(
            {
                "cell_id": m["cell_id"],
                "condition": m["condition"],
                "scene": m["scene"],
                "status": m["status"],
                "f": m["f"],
                "rss": m["rss"],
                "n_points": m["n_points"],
                "n_parameters": m["n_parameters"],
                "noise_sd": m["noise_sd"],
                "error_model": m.get("error_model", "iid"),
                "rho": m.get("rho", 0.0),
                "signal_p": m.get("signal_p", float("nan")),
                "misfit_p": m.get("misfit_p", float("nan")),
                "misfit": bool(m.get("misfit", False)),
                "loglik": m.get("loglik", float("nan")),
                **_nuisance_columns(m.get("nuisance_tests", {})),
                "interval_threshold": m["interval_threshold"],
                "nfev": m["nfev"],
                "seed_entropy": m["seed"]["entropy"],
                "seed_spawn_key": m["seed"]["spawn_key"][0],
                "time_fit_s": m["time_fit_s"],
                "time_profiles_s": m["time_profiles_s"],
                "time_total_s": m["time_total_s"],
                "scale": f"{m['scale'].get('parameter', '')} = {m['scale'].get('value', '')}",
            }
        )
    return pd.DataFrame(rows)


def _with_truth(parameters: pd.DataFrame) -> pd.DataFrame:
    """Pairs with a known truth and an interval (not fixed), with rel_error and covered."""
    df = parameters.dropna(subset=["truth"])
    df = df[df.identifiability != "fixed"].copy()
    df["rel_error"] = (df["value"] - df["truth"]).abs() / df["truth"].abs()
    df["covered"] = (df["ci_low"] <= df["truth"]) & (df["truth"] <= df["ci_high"])
    return df


def recovery(parameters: pd.DataFrame) -> pd.DataFrame:
    """Relative error and interval coverage per condition, scene and quantity.

    Every (cell, quantity) pair with a known truth and an interval (not ``fixed``) counts.
    ``coverage_all``: the fraction of all of them whose 95 % interval covers the truth
    (unconditional: open intervals of quantities the data do not bound cover trivially);
    ``coverage``, ``median_rel_error``: over the pairs the fit classified ``identifiable``
    (conditional on narrow intervals; ``n_cells`` of the ``n_total`` fitted).
    """
    df = _with_truth(parameters)
    if not len(df):
        return pd.DataFrame()
    rows = []
    for (cond, scene, par), g in df.groupby(["condition", "scene", "parameter"], sort=False):
        ok = g[g.identifiability == "identifiable"]
        rows.append(
            {
                "condition": cond,
                "scene": scene,
                "parameter": par,
                "kind": g.kind.iloc[0],
                "n_total": len(g),
                "n_cells": len(ok),
                "median_rel_error": float(ok.rel_error.median()) if len(ok) else math.nan,
                "coverage": float(ok.covered.mean()) if len(ok) else math.nan,
                "coverage_all": float(g.covered.mean()),
                "median_rel_error_all": float(g.rel_error.median()),
                "classes": ", ".join(
                    f"{k}: {v}" for k, v in g.identifiability.value_counts().sort_index().items()
                ),
            }
        )
    return pd.DataFrame(rows)


def overall_coverage(parameters: pd.DataFrame, conditional: bool = True) -> float:
    """Fraction of (cell, quantity) pairs whose interval covers the truth.

    ``conditional``: over the pairs classified identifiable; else over every pair with a
    known truth and an interval (unconditional coverage).
    """
    df = _with_truth(parameters)
    if conditional:
        df = df[df.identifiability == "identifiable"]
    if not len(df):
        return math.nan
    return float(df.covered.mean())


def coverage_by_condition(parameters: pd.DataFrame) -> pd.DataFrame:
    """Per condition and scene: unconditional and conditional coverage, with the counts."""
    df = _with_truth(parameters)
    rows = []
    for (cond, scene), g in df.groupby(["condition", "scene"], sort=False):
        ok = g[g.identifiability == "identifiable"]
        rows.append(
            {
                "condition": cond,
                "scene": scene,
                "n_pairs": len(g),
                "coverage_all": float(g.covered.mean()),
                "n_identifiable": len(ok),
                "coverage_identifiable": float(ok.covered.mean()) if len(ok) else math.nan,
            }
        )
    return pd.DataFrame(rows)
