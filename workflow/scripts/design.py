"""Design advice: interval widths for more points, more paths, less noise (thin)."""

from rhofit.fit.optimize import fit_options
from rhofit.io.parameter_table import read_parameter_table
from rhofit.io.tables import write_parquet, write_text
from rhofit.pipeline.scripting import logged
from rhofit.studies.design import design_markdown, design_study

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    table = read_parameter_table(snakemake.input.params)
    df = design_study(table, fit_options(snakemake.params.fit))
    write_parquet(df, snakemake.output.table, {})
    write_text(snakemake.output.text, design_markdown(df))
    print(design_markdown(df))
