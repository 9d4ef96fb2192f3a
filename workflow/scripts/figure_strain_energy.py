"""Strain-energy trace of one cell with its fit (thin)."""

import pandas as pd

from rhofit.io.cells import read_cell_data
from rhofit.io.sheet import Cell
from rhofit.io.tables import read_metadata
from rhofit.pipeline.scripting import logged
from rhofit.plots import save
from rhofit.plots.cells import strain_energy_figure

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    cell = Cell.from_params(snakemake.params.cell, snakemake.config["cells"])
    cid = cell.cell_id
    fig = strain_energy_figure(
        read_cell_data(cell).table,
        pd.read_parquet(snakemake.input.curves),
        cell.pulses,
        f"{cid} ({cell.condition})",
        residuals=pd.read_parquet(snakemake.input.residuals),
        meta=read_metadata(snakemake.input.fit),
    )
    save(fig, snakemake.output.png)
