# Verification of the solvers against the exact solution: error against run time, stiff and
# extreme cases, and the seed scheme's stability bound.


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
