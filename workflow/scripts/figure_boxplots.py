"""Boxplots of the parameters and of the identifiable combinations per condition, with the
table of the condition tests they show (thin)."""

import pandas as pd

from rhofit.io.tables import write_parquet
from rhofit.pipeline.scripting import logged
from rhofit.plots import save
from rhofit.plots.boxplots import COMBINATIONS, PARAMETERS, boxplots
from rhofit.studies.conditions import condition_tests

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    params = pd.read_parquet(snakemake.input.parameters)
    conds = [c for c in snakemake.params.conditions if c in set(params.condition)]
    tests = condition_tests(params, PARAMETERS + COMBINATIONS, conds)
    write_parquet(tests, snakemake.output.tests)
    print(tests.to_string())
    sc = snakemake.params.scale["kymograph"]
    scale = f"scale choice: {sc['parameter']} = {sc['value']:g} in every kymograph cell"
    fig = boxplots(
        params,
        PARAMETERS,
        conds,
        "Kymograph fits, physical parameters ("
        + scale
        + "; hollow: not identified by the cell's data; x: synthetic truth)",
        tests=tests,
    )
    save(fig, snakemake.output.params_png)
    fig = boxplots(
        params,
        COMBINATIONS,
        conds,
        "Kymograph fits, the combinations the paths "
        "identify (independent of the scale choice; hollow: not identified)",
        tests=tests,
    )
    save(fig, snakemake.output.comb_png)
