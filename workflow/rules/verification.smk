# Verification of the solvers, one rule per model: the 1D bar against its exact solution
# (error against run time, stiff and extreme cases, the seed scheme's stability bound), the
# 2D half cell's and the network's error against run time.


rule verification_report:
    output:
        tables=expand("results/verification/{name}.parquet", name=VERIFICATION_TABLES),
        svg=expand("results/verification/{name}.svg", name=VERIFICATION_TABLES),
        work_precision=report(
            "results/verification/work_precision.png",
            caption="../report/work_precision.rst",
            category="Verification",
        ),
        stiff=report(
            "results/verification/stiff_cases.png",
            caption="../report/stiff_cases.rst",
            category="Verification",
        ),
        stability=report(
            "results/verification/stability.png",
            caption="../report/stability.rst",
            category="Verification",
        ),
        summary="results/verification/summary.md",
    params:
        code=CODE["verification"],
        quick=config["verification"]["quick"],
        repeats=config["verification"]["repeats"],
    log:
        "logs/verification.log",
    benchmark:
        "benchmarks/verification.tsv"
    threads: 1
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/verification.py"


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


rule verification_network:
    output:
        table=f"{VERIFICATION_DIR}/network_work_precision.parquet",
        png=report(f"{VERIFICATION_DIR}/network_work_precision.png",
                   caption="../report/network_work_precision.rst", category="Verification"),
        svg=f"{VERIFICATION_DIR}/network_work_precision.svg",
    params:
        code=CODE["network"],
        quick=config["verification"]["quick"],
    log:
        "logs/verification_network.log",
    benchmark:
        "benchmarks/verification_network.tsv"
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/verification_network.py"
