"""Check one cell's input (thin: logging, then rhofit)."""

from pathlib import Path

from rhofit.io.cells import describe, read_cell_data
from rhofit.io.sheet import read_cell_sheet
from rhofit.io.tables import write_text
from rhofit.scripting import logged

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    cid = snakemake.wildcards.cell
    cells = {
        c.cell_id: c
        for c in read_cell_sheet(
            snakemake.input.sheet, tuple(snakemake.config["conditions"]), root=Path.cwd()
        )
    }
    line = describe(read_cell_data(cells[cid]))
    print(line)
    write_text(snakemake.output[0], line + "\n")
