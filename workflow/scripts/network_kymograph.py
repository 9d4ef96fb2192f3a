"""The seed's Fig. 4h: a fibre of the discrete network driven by a 3T3 cell's fit (thin)."""

import pandas as pd

from rhofit.io.sheet import Cell
from rhofit.io.tables import write_parquet
from rhofit.pipeline.scripting import logged
from rhofit.plots import save
from rhofit.plots.network import network_kymograph_figure
from rhofit.studies.network import (
    bar_from_fit,
    fibre_flow,
    fibre_kymograph,
    kymograph_summary,
)

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    cfg = dict(snakemake.params.network)
    cell = Cell.from_params(snakemake.params.cell, snakemake.config["cells"])
    cid = cell.cell_id
    bar, protocol = bar_from_fit(pd.read_parquet(snakemake.input.fit), cell)
    curves = pd.read_parquet(snakemake.input.curves)
    X = curves.groupby("path_id").X_um.first().to_numpy()
    paths, vertices, runs = fibre_kymograph(
        bar,
        protocol,
        X,
        float(curves.t_s.max()),
        width_um=cfg["width_um"],
        spacing_um=cfg["spacing_um"],
        background_E=cfg["background_E"],
        background_eta=cfg["background_eta"],
        record_every_s=cfg["record_every_s"],
    )
    t_off = max(b for _, b in cell.pulses)
    summary = kymograph_summary(paths, bar.l0_um, t_off)
    meta = {"network": cfg, "cell": cid}
    write_parquet(paths, snakemake.output.paths, meta)
    write_parquet(vertices, snakemake.output.vertices, meta)
    write_parquet(fibre_flow(bar, protocol, vertices), snakemake.output.flow, meta)
    # one row per network run: distance to the continuum, the dipole F0 (fitted for cables)
    write_parquet(summary.merge(runs, on="source"), snakemake.output.summary, meta)
    title = f"fibre kymograph, network vs continuum, fit of {cid}"
    save(network_kymograph_figure(paths, summary, cell.pulses, title), snakemake.output.png)
    print(summary.to_string())
    print(runs.to_string())
