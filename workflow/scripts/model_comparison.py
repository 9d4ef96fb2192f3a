"""Pool the per-cell rheology comparisons: the table, the verdict per condition, figures."""

import pandas as pd

from rhofit.fit.optimize import scale_choice
from rhofit.io.tables import write_parquet, write_text
from rhofit.pipeline.scripting import logged
from rhofit.plots import save
from rhofit.plots.compare import cells_figure, weights_figure
from rhofit.studies.compare import (
    comparison_markdown,
    confusion,
    pool_model_parameters,
    pooled_verdict,
)
from rhofit.studies.pool import in_condition_order

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    table = pd.concat([pd.read_parquet(p) for p in snakemake.input.tables], ignore_index=True)
    lr = pd.concat([pd.read_parquet(p) for p in snakemake.input.lr], ignore_index=True)
    curves = pd.concat([pd.read_parquet(p) for p in snakemake.input.curves], ignore_index=True)
    truth = pd.read_parquet(snakemake.params.truth) if snakemake.params.truth else None
    scale = scale_choice(snakemake.params.scale)
    parameters = pool_model_parameters(
        [pd.read_parquet(p) for p in snakemake.input.parameters], truth, scale
    )
    # the config's conditions, then its controls
    pooled = in_condition_order(pooled_verdict(table), snakemake.params.conditions)
    conf = confusion(table, truth)
    write_parquet(table, snakemake.output.table)
    write_parquet(lr, snakemake.output.lr)
    write_parquet(pooled, snakemake.output.pooled)
    write_parquet(parameters, snakemake.output.parameters)
    write_parquet(conf, snakemake.output.confusion)
    write_text(snakemake.output.text, comparison_markdown(pooled, conf, parameters))
    save(weights_figure(table, pooled, snakemake.params.conditions), snakemake.output.png)
    save(cells_figure(table, curves), snakemake.output.cells)
    print(pooled.to_string())
    print(conf.to_string())
