"""Recovery of the synthetic truth (thin: logging, then rhofit)."""

import pandas as pd

from rhofit.io.tables import write_parquet, write_text
from rhofit.pipeline.scripting import logged
from rhofit.studies.pool import coverage_by_condition, overall_coverage, recovery
from rhofit.studies.report_text import recovery_markdown

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    params = pd.read_parquet(snakemake.input.parameters)
    rec = recovery(params)
    cond, uncond = overall_coverage(params), overall_coverage(params, conditional=False)
    by_condition = coverage_by_condition(params)
    meta = {"coverage": cond, "coverage_all": uncond}
    write_parquet(rec, snakemake.output.table, meta)
    write_text(snakemake.output.text, recovery_markdown(rec, cond, uncond, by_condition))
    print(rec.to_string())
