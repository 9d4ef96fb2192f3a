# Studies that are not in the default target: the design study refits a synthetic cell
# marked in other ways (it pools nothing, so it is not in pool.smk).


rule design:
    # Design advice on a synthetic cell (not in the default target):
    #   snakemake --cores 1 results/design.md
    input:
        params=config["fit"]["parameters"],
    output:
        table="results/design.parquet",
        text=report("results/design.md", caption="../report/design.rst", category="Fits"),
    params:
        code=CODE["design"],
        fit=config["fit"],
    log:
        "logs/design.log",
    benchmark:
        "benchmarks/design.tsv"
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/design.py"
