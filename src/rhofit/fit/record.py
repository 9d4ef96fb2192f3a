"""What a fit consumes: one cell's record as values (no files, no sheet).

The reading happens in :mod:`rhofit.io` (``rhofit.io.cells.read_cell_data(cell).record``) or
in a caller that has the numbers already (a simulation, a notebook, another format).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from rhofit.models.parameters import SCENES

__all__ = ["CellRecord"]

_COLUMNS = {"kymograph": ("path_id", "t_s", "x_um"), "strain_energy": ("t_s", "strain_energy_pJ")}


@dataclass(frozen=True, eq=False)
class CellRecord:
    """One cell: its identity, geometry, light protocol, history and measured table.

    ``scene``: ``kymograph`` (``table``: ``path_id, t_s, x_um``, µm and s) or
    ``strain_energy`` (``table``: ``t_s, strain_energy_pJ``). ``L_um``: half length of the
    fibre or cell; ``l0_um``: half width of the activation region; ``width_um``: the
    fibre's width (strain energy only); ``pulses``: ``(t_on_s, t_off_s)`` per light pulse;
    ``history_s``: how long the background stress acted before the record (s, ``inf``: a
    steady state; None: the fit's default for the scene).
    """

    cell_id: str
    condition: str
    scene: str
    L_um: float
    l0_um: float
    pulses: tuple[tuple[float, float], ...]
    table: pd.DataFrame
    width_um: float | None = None
    history_s: float | None = None

    def __post_init__(self) -> None:
        if self.scene not in SCENES:
            known = ", ".join(SCENES)
            msg = f"cell {self.cell_id}: scene must be one of {known}, got {self.scene!r}"
            raise ValueError(msg)
        missing = [c for c in _COLUMNS[self.scene] if c not in self.table.columns]
        if missing:
            msg = f"cell {self.cell_id}: the {self.scene} table lacks {', '.join(missing)}"
            raise ValueError(msg)
        if not np.isfinite(self.table[list(_COLUMNS[self.scene][1:])].to_numpy(float)).all():
            msg = f"cell {self.cell_id}: the {self.scene} table holds non-finite numbers"
            raise ValueError(msg)
        pulses = tuple((float(a), float(b)) for a, b in self.pulses)
        object.__setattr__(self, "pulses", pulses)

    @classmethod
    def of(cls, cell, table: pd.DataFrame) -> CellRecord:
        """The record of a sheet row (any object with the sheet's fields) and its table."""
        return cls(
            cell_id=cell.cell_id,
            condition=cell.condition,
            scene=cell.scene,
            L_um=cell.L_um,
            l0_um=cell.l0_um,
            pulses=cell.pulses,
            table=table,
            width_um=cell.width_um,
            history_s=cell.history_s,
        )
