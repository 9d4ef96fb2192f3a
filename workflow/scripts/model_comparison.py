"""Pool the per-cell rheology comparisons: the table, the verdict per condition, figures."""

import pandas as pd

from rhofit.io.tables import write_parquet
from rhofit.pipeline.scripting import logged
from rhofit.plots import save
from rhofit.plots.compare import cells_figure, weights_figure
from rhofit.studies.compare import pooled_verdict

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    table = pd.concat([pd.read_parquet(p) for p in snakemake.input.tables], ignore_index=True)
    lr = pd.concat([pd.read_parquet(p) for p in snakemake.input.lr], ignore_index=True)
    curves = pd.concat([pd.read_parquet(p) for p in snakemake.input.curves], ignore_index=True)
    pooled = pooled_verdict(table)
    write_parquet(table, snakemake.output.table)
    write_parquet(lr, snakemake.output.lr)
    write_parquet(pooled, snakemake.output.pooled)
    save(weights_figure(table, pooled), snakemake.output.png)
    save(cells_figure(table, curves), snakemake.output.cells)
    print(pooled.to_string())
