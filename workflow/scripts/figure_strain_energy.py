"""Strain-energy trace of one cell with its fit (thin)."""

from pathlib import Path

import pandas as pd

from rhofit.io.cells import read_cell_data
from rhofit.io.sheet import read_cell_sheet
from rhofit.io.tables import read_metadata
from rhofit.plots import save
from rhofit.plots.cells import strain_energy_figure
from rhofit.scripting import logged

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    cid = snakemake.wildcards.ecell
    cells = {
        c.cell_id: c
        for c in read_cell_sheet(
            snakemake.input.sheet, tuple(snakemake.params.conditions), root=Path.cwd()
        )
    }
    cell = cells[cid]
    fig = strain_energy_figure(
        read_cell_data(cell).table,
        pd.read_parquet(snakemake.input.curves),
        cell.pulses,
        f"{cid} ({cell.condition})",
        residuals=pd.read_parquet(snakemake.input.residuals),
        meta=read_metadata(snakemake.input.fit),
    )
    save(fig, snakemake.output.png)
