"""A zyxin-null cell with wild-type parameters and E -> inf, against its own fit (thin)."""

import pandas as pd

from rhofit.fit.optimize import fit_options
from rhofit.io.cells import read_cell_data
from rhofit.io.parameter_table import read_parameter_table
from rhofit.io.sheet import Cell
from rhofit.pipeline.scripting import logged
from rhofit.plots import save
from rhofit.plots.cells import stiffening_figure
from rhofit.studies.stiffening import stiffening

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    sheet = snakemake.config["cells"]
    params = pd.read_parquet(snakemake.input.parameters)
    kymograph = params[params.scene == "kymograph"]
    mutants = set(kymograph.cell_id[kymograph.condition == "zyxin_null"])
    records = {
        cid: read_cell_data(Cell.from_params(p, sheet)).record
        for cid, p in snakemake.params.cells.items()
        if cid in mutants
    }
    table = read_parameter_table(snakemake.input.params)
    options = fit_options(snakemake.params.fit)
    res = stiffening(params, records, table, options, mutant="zyxin_null", wild="3T3")
    print({k: v for k, v in res.items() if k.startswith("rms") or k == "cell_id"})
    fig = stiffening_figure(
        res["marks"],
        res["curves"]["own fit"],
        res["curves"]["wild type, E -> inf"],
        res["curves"]["wild type"],
        res["rms"],
        res["cell"].l0_um,
        res["cell"].pulses,
        f"{res['cell'].cell_id}: stiffening alone does not explain it",
    )
    save(fig, snakemake.output.png)
