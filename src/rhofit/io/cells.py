"""A cell's data, read according to its sheet row, with the checks that need both."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from rhofit.io.energy import read_strain_energy
from rhofit.io.errors import InputError
from rhofit.io.paths import read_paths
from rhofit.io.sheet import Cell

__all__ = ["CellData", "read_cell_data", "describe"]


@dataclass(frozen=True, eq=False)
class CellData:
    """The sheet row and its table: paths (``path_id, t_s, x_um``) or a strain-energy trace."""

    cell: Cell
    table: pd.DataFrame

    @property
    def t_range(self) -> tuple[float, float]:
        t = self.table["t_s"]
        return float(t.min()), float(t.max())


def read_cell_data(cell: Cell) -> CellData:
    """Read the cell's file; pulses must lie within the record [0, last time]."""
    if cell.scene == "kymograph":
        table = read_paths(
            cell.data,
            cell.L_um,
            cell.coord_units,
            cell.center_x,
            cell.pixel_size_um,
            cell.frame_interval_s,
        )
    else:
        table = read_strain_energy(cell.data)
    t_end = float(table["t_s"].max())
    for t_on, t_off in cell.pulses:
        if t_off > t_end:
            raise InputError(
                cell.sheet,
                f"column pulses: pulse {t_on:g}:{t_off:g} of cell "
                f"{cell.cell_id} ends after the record of {cell.data.name}, which "
                f"ends at t = {t_end:g} s",
                cell.line,
            )
    return CellData(cell, table)


def describe(data: CellData) -> str:
    """One line for ``rhofit check-inputs``."""
    c, df = data.cell, data.table
    t0, t1 = data.t_range
    pulses = ", ".join(f"{a:g}-{b:g} s" for a, b in c.pulses)
    if c.scene == "kymograph":
        n = df["path_id"].nunique()
        what = (
            f"{n} paths, {len(df)} points, |x| <= {np.abs(df['x_um']).max():.1f} um "
            f"(L = {c.L_um:g})"
        )
    else:
        w = df["strain_energy_pJ"]
        what = f"{len(df)} samples, W {w.min():.3g}-{w.max():.3g} pJ"
    return (
        f"{c.cell_id:<16} {c.condition:<11} {c.scene:<14} {what}, t {t0:g}-{t1:g} s, "
        f"pulses {pulses}"
    )
