"""The 2D solver's error against run time (thin)."""

from rhofit.io.tables import write_parquet
from rhofit.pipeline.scripting import logged
from rhofit.plots import save
from rhofit.plots.twod import work_precision_2d_figure
from rhofit.verification.twod import work_precision_2d

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    df = work_precision_2d(quick=snakemake.params.quick, repeats=snakemake.params.repeats)
    write_parquet(df, snakemake.output.table, {"quick": snakemake.params.quick})
    save(work_precision_2d_figure(df), snakemake.output.png)
    print(df.to_string())
