"""Fit one cell (thin: logging, then rhofit)."""

import time
from pathlib import Path

from rhofit.fit.cell import fit_cell
from rhofit.fit.output import fit_options, write_fit
from rhofit.fit.parameters import read_parameter_table
from rhofit.io.sheet import read_cell_sheet
from rhofit.scripting import logged

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    cid = snakemake.wildcards.get("kcell") or snakemake.wildcards.get("ecell")
    cells = {
        c.cell_id: c
        for c in read_cell_sheet(
            snakemake.input.sheet, tuple(snakemake.params.conditions), root=Path.cwd()
        )
    }
    table = read_parameter_table(snakemake.input.params)
    options = fit_options(snakemake.params.fit)
    t0 = time.perf_counter()
    fit = fit_cell(
        cells[cid],
        table,
        options,
        progress=lambda m: print(f"[{time.perf_counter() - t0:6.1f} s] {m}", flush=True),
    )
    write_fit(
        fit,
        snakemake.output.parameters,
        {"parameters_file": snakemake.input.params, "sheet": snakemake.input.sheet},
    )
    print(f"{cid}: {fit.meta['status']}, {fit.meta['time_total_s']:.1f} s")
