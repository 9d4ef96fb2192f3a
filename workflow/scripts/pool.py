"""Pool the per-cell fits (thin: logging, then rhofit)."""

import json

import pandas as pd

from rhofit.fit.optimize import scale_choice
from rhofit.io.tables import write_parquet, write_text
from rhofit.pipeline.provenance import provenance
from rhofit.pipeline.scripting import logged
from rhofit.studies.pool import pool_meta, pool_parameters
from rhofit.studies.report_text import fits_markdown

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    truth = pd.read_parquet(snakemake.params.truth) if snakemake.params.truth else None
    scale = scale_choice(snakemake.params.scale)
    params = pool_parameters(snakemake.input.fits, truth, scale, snakemake.params.conditions)
    meta = pool_meta(snakemake.input.fits)
    note = {
        "scale": {k: list(v) for k, v in scale.items()},
        "truth": snakemake.params.truth or None,
    }
    write_parquet(params, snakemake.output.parameters, note)
    write_parquet(meta, snakemake.output.fits, note)
    write_text(snakemake.output.summary, fits_markdown(meta))
    record = provenance(dict(snakemake.params.fit), meta)
    write_text(snakemake.output.provenance, json.dumps(record, indent=1, sort_keys=True) + "\n")
    print(f"pooled {meta.shape[0]} cells, {params.shape[0]} rows")
