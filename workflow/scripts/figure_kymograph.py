"""Kymograph of one cell with its marked and fitted paths (thin)."""

import pandas as pd

from rhofit.io.cells import read_cell_data
from rhofit.io.sheet import Cell
from rhofit.io.tables import read_metadata
from rhofit.pipeline.scripting import logged
from rhofit.plots import save
from rhofit.plots.cells import kymograph_figure

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    cell = Cell.from_params(snakemake.params.cell, snakemake.config["cells"])
    cid = cell.cell_id
    marks = read_cell_data(cell).table
    curves = pd.read_parquet(snakemake.input.curves)
    fig = kymograph_figure(
        cell.image,
        cell.pixel_size_um,
        cell.frame_interval_s,
        cell.center_x if cell.coord_units == "pixel" else None,
        marks,
        curves,
        cell.l0_um,
        cell.pulses,
        f"{cid} ({cell.condition})",
        fit=pd.read_parquet(snakemake.input.fit),
        time_axis=cell.time_axis,
        residuals=pd.read_parquet(snakemake.input.residuals),
        meta=read_metadata(snakemake.input.fit),
    )
    save(fig, snakemake.output.png)
