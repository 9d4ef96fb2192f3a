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
        E_Pa=twod["E_Pa"],
        eta_Pa_s=twod["eta_Pa_s"],
        gamma_Pa_s_per_um2=twod["gamma_Pa_s_per_um2"],
        Lx_um=twod["Lx_um"],
        Ly_um=twod["Ly_um"],
        l0_um=twod["l0_um"],
        pulse=pulse,
        t_end_s=twod["record_s"],
        spacing_um=cal["spacing_um"],
        record_every_s=cal["record_every_s"],
        box_width_um=twod["box_width_um"],
        h_um=twod["h_um"],
        dt_s=twod["dt_s"],
    )
    meta = {"twod": twod, "calibration": cal}
    write_parquet(flow, snakemake.output.flow, meta)
    write_parquet(summary, snakemake.output.summary, meta)
    title = (
        "flow next to the activation region: network vs continuum twin "
        f"(cell {2 * twod['Lx_um']:g} x {2 * twod['Ly_um']:g} um)"
    )
    save(
        calibration_figure(flow, summary, (pulse.t_on_s, pulse.t_off_s), title),
        snakemake.output.png,
    )
    print(summary.to_string())
