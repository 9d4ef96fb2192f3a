"""Boxplots of the parameters and of the identifiable combinations per condition (thin)."""

import pandas as pd

from rhofit.pipeline.scripting import logged
from rhofit.plots import save
from rhofit.plots.boxplots import COMBINATIONS, PARAMETERS, boxplots

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    params = pd.read_parquet(snakemake.input.parameters)
    conds = [c for c in snakemake.params.conditions if c in set(params.condition)]
    sc = snakemake.params.scale["kymograph"]
    scale = f"scale choice: {sc['parameter']} = {sc['value']:g} in every kymograph cell"
    fig = boxplots(
        params,
        PARAMETERS,
        conds,
        "Kymograph fits, physical parameters ("
        + scale
        + "; hollow: not identified by the cell's data; x: synthetic truth)",
    )
    save(fig, snakemake.output.params_png)
    fig = boxplots(
        params,
        COMBINATIONS,
        conds,
        "Kymograph fits, the combinations the paths "
        "identify (independent of the scale choice; hollow: not identified)",
    )
    save(fig, snakemake.output.comb_png)
