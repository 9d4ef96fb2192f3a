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


def read_strain_energy(path: str | Path) -> pd.DataFrame:
    """Read and validate a trace: increasing times >= 0, energies >= 0 (pJ)."""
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
    return df.reset_index(drop=True)
