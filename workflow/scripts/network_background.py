"""The seed's Fig. 3e,f: fibres in a passive versus a contractile background (thin)."""

from rhofit.io.tables import write_parquet
from rhofit.models.network import NetworkParameters
from rhofit.models.protocol import Pulse
from rhofit.pipeline.scripting import from_config, logged
from rhofit.plots import save
from rhofit.plots.network import background_figure
from rhofit.studies.network import background_contraction

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    cfg = dict(snakemake.params.background)
    # background_E, background_eta, links by name; the continuum values under the seed's names
    params = from_config(
        NetworkParameters,
        cfg,
        E_c_Pa=cfg["E_Pa"],
        eta_c_Pa_s=cfg["eta_Pa_s"],
        gamma_c_Pa_s_per_um2=cfg["gamma_Pa_s_per_um2"],
    )
    pulse = Pulse(**cfg["pulse"])
    region = tuple(cfg["region_um"])
    vertices, summary = background_contraction(
        params,
        pulse,
        t_end_s=cfg["record_s"],
        Lx_um=cfg["Lx_um"],
        Ly_um=cfg["Ly_um"],
        fibres_y_um=tuple(cfg["fibres_y_um"]),
        region_um=region,
        spacing_um=cfg["spacing_um"],
        record_every_s=cfg["record_every_s"],
    )
    write_parquet(vertices, snakemake.output.vertices, {"background": cfg})
    write_parquet(summary, snakemake.output.summary, {"background": cfg})
    save(background_figure(vertices, summary, pulse.t_off_s, region), snakemake.output.png)
    print(summary.to_string())
