"""The 2D half cell's flow next to the activation region, with the 1D bar (thin)."""

from rhofit import Pulse, StressProtocol
from rhofit.io.tables import write_parquet
from rhofit.models.halfcell import HalfCell2D
from rhofit.pipeline.scripting import from_config, logged
from rhofit.plots import save
from rhofit.plots.twod import box_flow_figure
from rhofit.solvers.twod import Options2D
from rhofit.studies.twod_flow import flow_comparison

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    cfg = dict(snakemake.params.twod)
    cell = from_config(HalfCell2D, cfg)  # E_Pa, eta_Pa_s, gamma_Pa_s_per_um2, Lx_um, Ly_um, l0_um
    options = from_config(Options2D, cfg)  # h_um, dt_s
    pulse = Pulse(**cfg["pulse"])
    protocol = StressProtocol(0.0, (pulse,))
    df = flow_comparison(cell, protocol, cfg["record_s"], options, cfg["box_width_um"])
    write_parquet(df, snakemake.output.table, {"twod": cfg})
    title = (
        f"flow next to the activation region (box {cfg['box_width_um']:g} um wide, "
        f"cell {cell.Lx_um:g} x {2 * cell.Ly_um:g} um)"
    )
    save(box_flow_figure(df, (pulse.t_on_s, pulse.t_off_s), title), snakemake.output.png)
    print(df.groupby("source").flow_nm_per_s.agg(["min", "max"]))
