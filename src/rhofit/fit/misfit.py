"""A misfit located, named, and carried to what it touches; isolated outliers excluded
(stages of :func:`rhofit.fit.cell.fit_cell` around the estimate and after the intervals).

* **Outliers** (:func:`without_outliers`): a trace's frames are judged from the data alone,
  before any fit (:func:`rhofit.fit.locate.outliers`: a frame far from the lines through
  both its neighbourhoods and from their medians), so that a bad frame cannot derail the
  multistart; a kymograph's marks by the raw residuals of the first estimate, which is
  then fitted again without them. With ``fit.outliers: exclude`` (default) at most
  :data:`~rhofit.fit.locate.MAX_OUTLIERS` points are left out of the fit, each named in the
  status (``one frame at 1510 s is 18.9× its neighbours (350 sd): excluded``), the
  diagnostics table and the residuals table (its ``excluded`` rows, no fit); with ``keep``
  they stay in and are named. More significant points than that are heavier tails than
  the error model (a misfit), not outliers, and nothing is excluded.
* **Where**: the diagnostics table of the fit at its final point
  (:func:`rhofit.fit.locate.findings`: per window, per path, a step, a drift); a finding
  makes the fit a misfit and is named in its status (``misfit (a step of +27% at 2000 s)``).
* **What it touches** (:func:`degraded`): a quantity the fit would call ``identifiable``
  that draws more than :data:`SHARE` of its information from the data of a finding
  (:func:`rhofit.fit.locate.information_share`) is classed ``misfit`` instead: its interval
  is that of a model the data there contradict. A misfit the test flags but no check
  locates touches every quantity: none of them is ``identifiable``.
* **Widened** (:mod:`rhofit.fit.robust`): every interval of a misfit fit is stretched by
  its sandwich widening κ ≥ 1 (the row's ``widening``), the variance the residuals' own
  correlation gives over the model's; a quantity still ``identifiable`` after it that the
  widening makes wider than ``fit.identifiable_max_ratio`` is
  ``practically_non_identifiable``, one widened by more than
  :data:`~rhofit.fit.robust.KAPPA_MAX` is ``misfit``. The widening makes the interval a
  user reads more honest; it does not make a misfit's quantities measurements (on slowly
  wandering traces it lifts the coverage from 70 % to 77 %, ``bench/bench_widening.py``).
"""

from __future__ import annotations

import dataclasses
import math

import pandas as pd

from rhofit.fit.locate import Finding, information_share, outliers
from rhofit.fit.record import CellRecord
from rhofit.fit.robust import KAPPA_MAX, widen

__all__ = ["SHARE", "without_outliers", "trace_outliers", "degraded"]

#: a quantity is touched by a finding when the finding's data hold more than this share of
#: what the record tells of it
SHARE = 0.5


def _data_table(record: CellRecord) -> pd.DataFrame:
    return record.table.reset_index(drop=True)


def without_outliers(record: CellRecord, found: list[Finding], table: pd.DataFrame, options):
    """The record without the outlying points of ``found`` (positions in ``table``, a table
    with the record's columns: its data, or a fit's residual table), and ``table``'s rows of
    those points; the record and no rows when ``fit.outliers`` keeps them or there are
    none."""
    points = [f for f in found if f.kind == "outlier"]
    if options.outliers != "exclude" or not points:
        return record, table.iloc[:0]
    gone = table.iloc[[i for f in points for i in f.rows]]
    key = ["path_id", "t_s", "x_um"] if record.scene == "kymograph" else ["t_s", "strain_energy_pJ"]
    as_str = {"path_id": str} if "path_id" in key else {}
    data = _data_table(record)
    merged = data[key].astype(as_str).merge(gone[key].astype(as_str), how="left", indicator=True)
    hit = merged["_merge"].eq("both").to_numpy()
    return dataclasses.replace(record, table=data[~hit].reset_index(drop=True)), gone


def trace_outliers(record: CellRecord, alpha: float) -> list[Finding]:
    """A trace's outlying frames, from its data (before any fit); none for kymographs."""
    if record.scene != "strain_energy":
        return []
    found = outliers(_data_table(record), alpha, record.pulses)
    return [f for f in found if f.kind in ("outlier", "tails")]


def degraded(
    rows: list[dict],
    weights: dict,
    J,
    found: list[Finding],
    misfit: bool,
    factors: dict,
    max_ratio: float,
) -> None:
    """Class ``misfit`` for the rows called identifiable that a finding of a ``misfit`` fit
    touches (all of them when nothing is located), then every row of ``factors`` widened
    by its sandwich factor (module docstring; ``fit.widen`` decides which fits have
    factors); ``weights``: each row's c = a . theta weights (None: not a power law of the
    coordinates); ``factors``: their widenings (:func:`rhofit.fit.robust.sandwich_widening`);
    ``max_ratio``: the widest interval still ``identifiable`` (``fit.identifiable_max_ratio``).
    Every row gets a ``widening``: the factor applied, NaN where none was."""
    for row in rows:
        row["widening"] = math.nan
    shaped = [f for f in found if f.kind in ("step", "drift", "window", "path") and f.rows]
    for row in rows:
        if row["identifiability"] != "identifiable" or not misfit:
            continue  # a finding below the family's threshold touches nothing
        if not shaped:  # flagged, not located: it may touch anything
            row["identifiability"] = "misfit"
            continue
        a = weights.get(row["parameter"])
        if a is None or J is None:
            continue
        for f in shaped:
            share = information_share(J, f.rows, a)
            if share > SHARE:  # NaN (not estimable from all the data): left as it is
                row["identifiability"] = "misfit"
                break
    for row in rows:  # the intervals widened by what the residuals say
        kappa = factors.get(row["parameter"], math.nan)
        if not math.isfinite(kappa):
            continue
        kappa = max(1.0, kappa)
        row["ci_low"], row["ci_high"] = widen(row["value"], row["ci_low"], row["ci_high"], kappa)
        row["widening"] = kappa
        if row["identifiability"] != "identifiable":
            continue
        if kappa > KAPPA_MAX:
            row["identifiability"] = "misfit"
        elif not row["ci_high"] <= row["ci_low"] * max_ratio:
            row["identifiability"] = "practically_non_identifiable"


def outlier_note(found: list[Finding], how: str) -> str | None:
    """The status note of the outlying points of ``found`` (``how``: what became of them)."""
    points = [f for f in found if f.kind == "outlier"]
    return "; ".join(f"{f.text}: {how}" for f in points) if points else None


def finding_text(found: list[Finding]) -> str:
    """The words of the located misfit, for the status."""
    return "; ".join(f.text for f in found if f.kind not in ("outlier",))


def finding_rows(found: list[Finding], how: str) -> pd.DataFrame:
    """Diagnostics rows of findings made outside :func:`located` (the excluded points)."""
    return pd.DataFrame(
        [
            dict(
                kind=f.kind,
                label=f"{f.text}: {how}",
                path_id=f.path_id,
                t_start_s=f.t_s,
                t_end_s=f.t_end_s,
                n=len(f.rows),
                size=f.size,
                p=f.p,
                finding=True,
            )
            for f in found
        ]  # fmt: skip
    )
