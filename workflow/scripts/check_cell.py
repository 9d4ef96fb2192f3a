"""Check one cell's input (thin: logging, then rhofit)."""

from rhofit.io.cells import describe, read_cell_data
from rhofit.io.sheet import Cell
from rhofit.io.tables import write_text
from rhofit.pipeline.scripting import logged

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    cell = Cell.from_params(snakemake.params.cell, snakemake.config["cells"])
    line = describe(read_cell_data(cell))
    print(line)
    write_text(snakemake.output[0], line + "\n")
