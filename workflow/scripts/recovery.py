"""Recovery of the synthetic truth (thin: logging, then rhofit)."""

import pandas as pd

from rhofit.io.tables import write_parquet, write_text
from rhofit.pool import overall_coverage, recovery
from rhofit.report_text import recovery_markdown
from rhofit.scripting import logged

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    params = pd.read_parquet(snakemake.input.parameters)
    rec = recovery(params)
    write_parquet(rec, snakemake.output.table, {"coverage": overall_coverage(params)})
    write_text(snakemake.output.text, recovery_markdown(rec, overall_coverage(params)))
    print(rec.to_string())
