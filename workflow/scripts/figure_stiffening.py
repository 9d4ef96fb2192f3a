"""A zyxin-null cell with wild-type parameters and E -> inf, against its own fit (thin)."""

import pandas as pd

from rhofit.fit.output import fit_options
from rhofit.fit.parameters import read_parameter_table
from rhofit.io.sheet import Cell
from rhofit.pipeline.scripting import logged
from rhofit.plots import save
from rhofit.plots.cells import stiffening_figure
from rhofit.studies.stiffening import stiffening

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    sheet = snakemake.config["cells"]
    cells = {cid: Cell.from_params(p, sheet) for cid, p in snakemake.params.cells.items()}
    params = pd.read_parquet(snakemake.input.parameters)
    table = read_parameter_table(snakemake.input.params)
    options = fit_options(snakemake.params.fit)
    res = stiffening(params, cells, table, options, mutant="zyxin_null", wild="3T3")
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
