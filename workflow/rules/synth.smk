# The synthetic cohort and its cell sheet, all under data/synthetic/ (the workflow writes
# nothing into config/). Not part of the default target: the shipped data are not rewritten.
# Regenerate with:  snakemake --cores 1 --forcerun synthetic_cohort -- synthetic_cohort


rule synthetic_cohort:
    output:
        truth="data/synthetic/truth.parquet",
        sheet="data/synthetic/cells.tsv",
    params:
        seed=config["synthetic"]["seed"],
        paths=config["synthetic"]["paths_per_kymograph"],
        points=config["synthetic"]["points_per_path"],
    log:
        "logs/synthetic_cohort.log",
    conda:
        "../envs/rhofit.yaml"
    shell:
        "rhofit synth --out data/synthetic --sheet {output.sheet} --seed {params.seed} "
        "--paths {params.paths} --points {params.points} > {log} 2>&1"
