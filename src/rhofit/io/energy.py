"""Strain-energy traces from traction force microscopy: CSV ``t_s, strain_energy_pJ``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from rhofit.io.errors import InputError
from rhofit.io.tables import read_csv_checked

__all__ = ["read_strain_energy", "ENERGY_COLUMNS"]

ENERGY_COLUMNS = ("t_s", "strain_energy_pJ")
MIN_SAMPLES = 3
#: a cell's strain energy on a soft substrate is ~0.01-10 pJ; outside these bounds the trace
#: is in another unit (J, fJ, ...), not pJ
PLAUSIBLE_PJ = (1e-6, 1e4)


def _check_magnitude(path: Path, df: pd.DataFrame) -> None:
    """InputError if no energy, or any, is of a plausible size in pJ (the unit asked for)."""
    w = df["strain_energy_pJ"].abs()
    low, high = PLAUSIBLE_PJ
    if (w > high).any():
        row = df[w > high].iloc[0]
        raise InputError(
            path,
            f"strain_energy_pJ = {row.strain_energy_pJ:g}: implausible for pJ (a cell's "
            f"strain energy is ~0.01-10 pJ, none above {high:g}): in which unit was the "
            "trace saved (fJ = 1e-3 pJ, aJ = 1e-6 pJ)? convert it to pJ",
            row.line,
        )
    if (w < low).all():
        raise InputError(
            path,
            f"every strain_energy_pJ is below {low:g} (largest {w.max():g}): implausible for "
            "pJ (a cell's strain energy is ~0.01-10 pJ): in which unit was the trace saved "
            "(J = 1e12 pJ, nJ = 1e3 pJ)? convert it to pJ",
            df["line"].iloc[0],
        )


def read_strain_energy(path: str | Path) -> pd.DataFrame:
    """Read and validate a trace: increasing times >= 0, energies >= 0 and plausible in pJ."""
    path = Path(path)
    df = read_csv_checked(path, {"t_s": float, "strain_energy_pJ": float})
    if len(df) < MIN_SAMPLES:
        raise InputError(path, f"{len(df)} sample(s); at least {MIN_SAMPLES} are needed")
    t = df["t_s"].to_numpy()
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0)) + 1
        raise InputError(
            path, f"time does not increase (t_s = {t[i]:g} after {t[i - 1]:g})", df["line"].iloc[i]
        )
    if t[0] < 0:
        raise InputError(
            path, f"t_s = {t[0]:g} is before the start of the record (t = 0)", df["line"].iloc[0]
        )
    neg = df[df["strain_energy_pJ"] < 0]
    if len(neg):
        row = neg.iloc[0]
        raise InputError(
            path,
            f"strain_energy_pJ = {row.strain_energy_pJ:g} is negative "
            "(a strain energy is >= 0; do not subtract a baseline)",
            row.line,
        )
    _check_magnitude(path, df)
    return df.reset_index(drop=True)
