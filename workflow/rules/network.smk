# The seed's discrete cable-Maxwell network: a fibre driven by a 3T3 cell's fit against the
# continuum paths (Fig. 4h), fibres in a passive versus a contractile background (Fig. 3e,f),
# the calibration against the 2D twin (Fig. 3d); its error against run time is in
# verification.smk.


rule network_kymograph:
    input:
        fit=f"results/fits/{NETWORK_CELL}.parquet",
        curves=f"results/fits/{NETWORK_CELL}.curves.parquet",
    output:
        paths="results/network/kymograph.parquet",
        vertices="results/network/kymograph_vertices.parquet",
        flow="results/network/fibre_flow.parquet",
        summary="results/network/kymograph_summary.parquet",
        png=report("results/figures/network_kymograph.png",
                   caption="../report/network_kymograph.rst", category="Network"),
        svg="results/figures/network_kymograph.svg",
    params:
        network=config["network"],
        cell=CELLS[NETWORK_CELL].to_params(Path.cwd()) if NETWORK_CELL else {},
        code=CODE["network"],
    log:
        "logs/network_kymograph.log",
    benchmark:
        "benchmarks/network_kymograph.tsv"
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/network_kymograph.py"


rule network_background:
    output:
        vertices="results/network/background.parquet",
        summary="results/network/background_summary.parquet",
        png=report("results/figures/network_background.png",
                   caption="../report/network_background.rst", category="Network"),
        svg="results/figures/network_background.svg",
    params:
        code=CODE["network"],
        background=config["network"]["background"],
    log:
        "logs/network_background.log",
    benchmark:
        "benchmarks/network_background.tsv"
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/network_background.py"


rule network_calibration:
    output:
        flow="results/network/calibration.parquet",
        summary="results/network/calibration_summary.parquet",
        png=report("results/figures/network_calibration.png",
                   caption="../report/network_calibration.rst", category="Network"),
        svg="results/figures/network_calibration.svg",
    params:
        code=CODE["network"],
        twod=config["twod"],
        calibration=config["network"]["calibration"],
    log:
        "logs/network_calibration.log",
    benchmark:
        "benchmarks/network_calibration.tsv"
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/network_calibration.py"
