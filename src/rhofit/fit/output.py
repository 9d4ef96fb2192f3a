"""Fit options from the pipeline's config, and the files a cell fit is written to.

``write_fit(fit, "FIT.parquet")`` writes

* ``FIT.parquet``: the parameters (schema in :mod:`rhofit.fit.cell`), with the fit's
  ``meta`` (objective, noise, status, evaluations, seed, run times, scale choice, null
  directions) in the parquet metadata (:func:`rhofit.io.tables.read_metadata`);
* ``FIT.curves.parquet``, ``FIT.starts.parquet``, ``FIT.residuals.parquet``,
  ``FIT.profiles.parquet``.

Every file is written atomically, so an interrupted run leaves no partial output.
"""

from __future__ import annotations

import math
from pathlib import Path

from rhofit.fit.cell import CellFit
from rhofit.fit.optimize import FitOptions
from rhofit.io.tables import write_parquet

__all__ = ["write_fit", "fit_options", "sibling"]


def sibling(out: str | Path, kind: str) -> Path:
    """``FIT.parquet`` -> ``FIT.<kind>.parquet``."""
    out = Path(out)
    return out.with_name(f"{out.stem}.{kind}{out.suffix}")


def write_fit(
    fit: CellFit, out: str | Path | dict[str, str | Path], extra_meta: dict | None = None
) -> list[Path]:
    """Write a cell's tables; ``out``: ``FIT.parquet`` (the others beside it, by
    :func:`sibling`) or every file by name (``parameters, curves, starts, residuals,
    profiles``), as a workflow declares them."""
    meta = dict(fit.meta) | (extra_meta or {})
    names = ("curves", "starts", "residuals", "profiles")
    if isinstance(out, dict):
        paths = {key: Path(out[key]) for key in ("parameters", *names)}
    else:
        paths = {"parameters": Path(out)} | {key: sibling(out, key) for key in names}
    tag = {"cell_id": fit.cell.cell_id}
    written = [write_parquet(getattr(fit, key), paths[key], tag) for key in names]
    written.append(write_parquet(fit.parameters, paths["parameters"], meta))  # last: done
    return written


def fit_options(cfg: dict | None) -> FitOptions:
    """FitOptions from the ``fit`` section of config.yaml (missing keys: defaults)."""
    cfg = cfg or {}
    kw = {}
    simple = {
        "n_starts": "n_starts",
        "seed": "seed",
        "start_spread_decades": "start_spread",
        "simplex_step_decades": "simplex_step",
        "xatol_decades": "xatol",
        "fatol": "fatol",
        "maxfev_per_dim": "maxfev_per_dim",
        "solver_tol": "solver_tol",
        "profiles": "profiles",
        "level": "level",
        "lp": "lp",
        "profile_max_steps": "profile_max_steps",
        "identifiable_max_ratio": "identifiable_max_ratio",
        "strain_energy": "strain_energy",
        "bound_margin": "bound_margin",
        "time_budget_s": "time_budget_s",
        "evaluation_budget_s": "evaluation_budget_s",
        "error_model": "error_model",
        "signal_alpha": "signal_alpha",
        "misfit_alpha": "misfit_alpha",
    }
    for key, attr in simple.items():
        if key in cfg:
            kw[attr] = cfg[key]
    if "scale" in cfg:
        kw["scale"] = {
            scene: (v["parameter"], float(v["value"])) for scene, v in cfg["scale"].items()
        }
    if "history_s" in cfg:
        kw["history_s"] = {"kymograph": 0.0, "strain_energy": 0.0} | {
            scene: float(v) for scene, v in cfg["history_s"].items()
        }
        if math.isinf(kw["history_s"]["strain_energy"]):
            msg = (
                "fit.history_s.strain_energy: .inf (a steady state) does not exist on a "
                "substrate, where a Maxwell fluid on springs creeps for ever; give seconds"
            )
            raise ValueError(msg)
    return FitOptions(**kw)
