"""The network's error against run time, for the verification report (thin)."""

from rhofit.io.tables import write_parquet
from rhofit.pipeline.scripting import logged
from rhofit.plots import save
from rhofit.plots.network import work_precision_network_figure
from rhofit.verification.network import network_work_precision

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    df = network_work_precision(quick=snakemake.params.quick)
    write_parquet(df, snakemake.output.table, {"quick": snakemake.params.quick})
    save(work_precision_network_figure(df), snakemake.output.png)
    print(df.to_string())
