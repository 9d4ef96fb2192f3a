"""Fit one cell with every rheology of comparison.models (thin: logging, then rhofit)."""

import time

import pandas as pd

from rhofit.fit.compare import compare_cell
from rhofit.fit.optimize import fit_options
from rhofit.io.cells import read_cell_data
from rhofit.io.parameter_table import read_parameter_table
from rhofit.io.sheet import Cell
from rhofit.io.tables import read_metadata, write_parquet
from rhofit.pipeline.scripting import logged

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    cell = Cell.from_params(snakemake.params.cell, snakemake.config["cells"])
    record = read_cell_data(cell).record
    table = read_parameter_table(snakemake.input.params)
    options = fit_options(snakemake.params.fit)
    t0 = time.perf_counter()
    compared, lr, curves, parameters = compare_cell(
        record,
        table,
        options,
        read_metadata(snakemake.input.maxwell),
        pd.read_parquet(snakemake.input.maxwell_curves),
        tuple(snakemake.params.models),
        progress=lambda m: print(f"[{time.perf_counter() - t0:6.1f} s] {m}", flush=True),
        maxwell_parameters=pd.read_parquet(snakemake.input.maxwell),
        intervals=snakemake.params.intervals,
    )
    tag = {"cell_id": record.cell_id}
    write_parquet(curves, snakemake.output.curves, tag)
    write_parquet(lr, snakemake.output.lr, tag)
    write_parquet(compared, snakemake.output.table, tag)
    write_parquet(parameters, snakemake.output.parameters, tag)
    best = compared.loc[compared.best, "model"].tolist()
    print(f"{record.cell_id}: best {best}, {time.perf_counter() - t0:.1f} s")
