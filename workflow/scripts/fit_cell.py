"""Fit one cell (thin: logging, then rhofit)."""

import time

from rhofit.fit.cell import fit_cell
from rhofit.fit.optimize import fit_options
from rhofit.io.cells import read_cell_data
from rhofit.io.fit_tables import write_fit
from rhofit.io.parameter_table import read_parameter_table
from rhofit.io.sheet import Cell
from rhofit.pipeline.scripting import logged

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    cell = Cell.from_params(snakemake.params.cell, snakemake.config["cells"])
    table = read_parameter_table(snakemake.input.params)
    options = fit_options(snakemake.params.fit)
    t0 = time.perf_counter()
    fit = fit_cell(
        read_cell_data(cell).record,
        table,
        options,
        progress=lambda m: print(f"[{time.perf_counter() - t0:6.1f} s] {m}", flush=True),
    )
    out = snakemake.output
    write_fit(
        fit,
        {
            "parameters": out.parameters,
            "curves": out.curves,
            "starts": out.starts,
            "residuals": out.residuals,
            "profiles": out.profiles,
            "diagnostics": out.diagnostics,
        },
        {"parameters_file": snakemake.input.params, "sheet": snakemake.config["cells"]},
    )
    print(f"{cell.cell_id}: {fit.meta['status']}, {fit.meta['time_total_s']:.1f} s")
