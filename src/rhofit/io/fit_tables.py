"""The files a cell fit (:class:`rhofit.fit.cell.CellFit`) is written to.

``write_fit(fit, "FIT.parquet")`` writes

* ``FIT.parquet``: the parameters (schema in :mod:`rhofit.fit.cell`), with the fit's
  ``meta`` (objective, noise, status, evaluations, seed, run times, scale choice, null
  directions) in the parquet metadata (:func:`rhofit.io.tables.read_metadata`);
* ``FIT.curves.parquet``, ``FIT.starts.parquet``, ``FIT.residuals.parquet``,
  ``FIT.profiles.parquet``, ``FIT.diagnostics.parquet`` (where a misfit is:
  :mod:`rhofit.fit.locate`).

Every file is written atomically, so an interrupted run leaves no partial output.
"""

from __future__ import annotations

from pathlib import Path

from rhofit.io.tables import write_parquet

__all__ = ["write_fit", "sibling"]


def sibling(out: str | Path, kind: str) -> Path:
    """``FIT.parquet`` -> ``FIT.<kind>.parquet``."""
    out = Path(out)
    return out.with_name(f"{out.stem}.{kind}{out.suffix}")


def write_fit(
    fit, out: str | Path | dict[str, str | Path], extra_meta: dict | None = None
) -> list[Path]:
    """Write a cell's tables; ``out``: ``FIT.parquet`` (the others beside it, by
    :func:`sibling`) or every file by name (``parameters, curves, starts, residuals,
    profiles, diagnostics``), as a workflow declares them."""
    meta = dict(fit.meta) | (extra_meta or {})
    names = ("curves", "starts", "residuals", "profiles", "diagnostics")
    if isinstance(out, dict):
        paths = {key: Path(out[key]) for key in ("parameters", *names)}
    else:
        paths = {"parameters": Path(out)} | {key: sibling(out, key) for key in names}
    tag = {"cell_id": fit.record.cell_id}
    written = [write_parquet(getattr(fit, key), paths[key], tag) for key in names]
    written.append(write_parquet(fit.parameters, paths["parameters"], meta))  # last: done
    return written
