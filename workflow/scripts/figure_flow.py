"""Average flow before, during and after activation per condition, data and fits (thin)."""

import pandas as pd

from rhofit.io.cells import read_cell_data
from rhofit.io.sheet import Cell
from rhofit.io.tables import write_parquet
from rhofit.pipeline.scripting import logged
from rhofit.plots import save
from rhofit.plots.flow import flow_figure
from rhofit.studies.flow import flow_from_curves, flow_from_marks

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    sheet = snakemake.config["cells"]
    cells = {cid: Cell.from_params(p, sheet) for cid, p in snakemake.params.cells.items()}
    rows = []
    for cid, curves_path in zip(cells, snakemake.input.curves, strict=True):
        cell = cells[cid]
        t_on, t_off = cell.pulses[0][0], cell.pulses[-1][1]
        for source, table in (
            ("data", flow_from_marks(read_cell_data(cell).table, t_on, t_off)),
            ("fit", flow_from_curves(pd.read_parquet(curves_path), t_on, t_off)),
        ):
            rows.append(table.assign(cell_id=cid, condition=cell.condition, source=source))
    flow = pd.concat(rows, ignore_index=True)
    write_parquet(
        flow,
        snakemake.output.table,
        {"windows": "before [0, t_on], during [t_on, t_off], after [t_off, t_off + 600 s]"},
    )
    conds = [c for c in snakemake.params.conditions if c in set(flow.condition)]
    save(flow_figure(flow, conds), snakemake.output.png)
