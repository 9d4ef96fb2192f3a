# Pool the per-cell fits into the tables a person opens with pandas; recovery of the truth.
# (The design study, which refits synthetic cells rather than pooling, is in studies.smk.)


rule pool:
    input:
        fits=fit_outputs(),
    output:
        parameters="results/parameters.parquet",
        fits="results/fits.parquet",
        summary=report("results/fits.md", caption="../report/fits.rst", category="Fits"),
        provenance="results/provenance.json",
    params:
        code=CODE["pool"],
        fit=config["fit"],
        truth=TRUTH if HAS_TRUTH else "",
        scale=config["fit"]["scale"],
        conditions=list(ALL_CONDITIONS),
    log:
        "logs/pool.log",
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/pool.py"


rule recovery:
    input:
        parameters="results/parameters.parquet",
    output:
        table="results/recovery.parquet",
        text=report("results/recovery.md", caption="../report/recovery.rst",
                    category="Fits"),
    params:
        code=CODE["pool"],
    log:
        "logs/recovery.log",
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/recovery.py"
