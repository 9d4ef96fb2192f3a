"""The seed's Fig. 3d: the flow of the discrete network against its continuum twin (thin)."""

from rhofit.io.tables import write_parquet
from rhofit.models.protocol import Pulse
from rhofit.pipeline.scripting import logged
from rhofit.plots import save
from rhofit.plots.network import calibration_figure
from rhofit.studies.network import flow_calibration

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    twod = dict(snakemake.params.twod)
    cal = dict(snakemake.params.calibration)
    pulse = Pulse(**{**twod["pulse"], "sigma_act_Pa": cal["sigma_act_Pa"]})
    flow, summary = flow_calibration(
        twod["E_Pa"], twod["eta_Pa_s"], twod["gamma_Pa_s_per_um2"], twod["Lx_um"],
        twod["Ly_um"], twod["l0_um"], pulse, twod["record_s"], cal["spacing_um"],
        cal["record_every_s"], twod["box_width_um"], twod["h_um"], twod["dt_s"],
    )  # fmt: skip
    meta = {"twod": twod, "calibration": cal}
    write_parquet(flow, snakemake.output.flow, meta)
    write_parquet(summary, snakemake.output.summary, meta)
    title = (f"flow next to the activation region: network vs continuum twin "
             f"(cell {2 * twod['Lx_um']:g} x {2 * twod['Ly_um']:g} um)")  # fmt: skip
    save(calibration_figure(flow, summary, (pulse.t_on_s, pulse.t_off_s), title),
         snakemake.output.png)  # fmt: skip
    print(summary.to_string())
