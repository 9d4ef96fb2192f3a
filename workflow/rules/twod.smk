# The seed's 2D half cell (Suppl. Note Fig. 5-6): the continuum side of Fig. 3d, and the 2D
# solver's error against run time.


rule twod_flow:
    output:
        table="results/twod/flow.parquet",
        png=report("results/figures/twod_flow.png", caption="../report/twod_flow.rst",
                   category="2D model"),
        svg="results/figures/twod_flow.svg",
    params:
        code=CODE["twod"],
        twod=config["twod"],
    log:
        "logs/twod_flow.log",
    benchmark:
        "benchmarks/twod_flow.tsv"
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/twod_flow.py"


rule verification_2d:
    output:
        table=f"{VERIFICATION_DIR}/twod_work_precision.parquet",
        png=report(f"{VERIFICATION_DIR}/twod_work_precision.png",
                   caption="../report/twod_work_precision.rst", category="Verification"),
        svg=f"{VERIFICATION_DIR}/twod_work_precision.svg",
    params:
        code=CODE["twod"],
        quick=config["verification"]["quick"],
        repeats=min(config["verification"]["repeats"], 2),
    log:
        "logs/verification_2d.log",
    benchmark:
        "benchmarks/verification_2d.tsv"
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/verification_2d.py"
