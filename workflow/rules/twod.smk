# The seed's 2D half cell (Suppl. Note Fig. 5-6): the continuum side of Fig. 3d (the 2D
# solver's error against run time is in verification.smk).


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
