"""The seed's Fig. 3e,f: fibres in a passive versus a contractile background (thin)."""

from rhofit.io.tables import write_parquet
from rhofit.models.network import NetworkParameters
from rhofit.models.protocol import Pulse
from rhofit.pipeline.scripting import logged
from rhofit.plots import save
from rhofit.plots.network import background_figure
from rhofit.studies.network import background_contraction

snakemake = globals()["snakemake"]  # injected by Snakemake

with logged(snakemake.log[0]):
    cfg = dict(snakemake.params.background)
    params = NetworkParameters(
        cfg["E_Pa"], cfg["eta_Pa_s"], cfg["gamma_Pa_s_per_um2"],
        background_E=cfg["background_E"], background_eta=cfg["background_eta"],
        links=cfg["links"],
    )  # fmt: skip
    pulse = Pulse(**cfg["pulse"])
    region = tuple(cfg["region_um"])
    vertices, summary = background_contraction(
        params, pulse, cfg["record_s"], cfg["Lx_um"], cfg["Ly_um"], tuple(cfg["fibres_y_um"]),
        region, cfg["spacing_um"], cfg["record_every_s"],
    )  # fmt: skip
    write_parquet(vertices, snakemake.output.vertices, {"background": cfg})
    write_parquet(summary, snakemake.output.summary, {"background": cfg})
    save(background_figure(vertices, summary, pulse.t_off_s, region), snakemake.output.png)
    print(summary.to_string())
