# One fit per cell, in its scene: kymograph cells never run the strain-energy rule and the
# reverse. Each job writes the parameters, curves, multistart, residuals and profiles of
# its cell.


rule fit_kymograph:
    input:
        checked="results/checked/{kcell}.txt",
        sheet=config["cells"],
        params=config["fit"]["parameters"],
        data=cell_data,
    output:
        parameters="results/fits/{kcell}.parquet",
        curves="results/fits/{kcell}.curves.parquet",
        starts="results/fits/{kcell}.starts.parquet",
        residuals="results/fits/{kcell}.residuals.parquet",
        profiles="results/fits/{kcell}.profiles.parquet",
    params:
        fit=config["fit"],
        conditions=config["conditions"],
    log:
        "logs/fit/{kcell}.log",
    benchmark:
        "benchmarks/fit/{kcell}.tsv"
    threads: 1
    resources:
        runtime=10,
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/fit_cell.py"


rule fit_strain_energy:
    input:
        checked="results/checked/{ecell}.txt",
        sheet=config["cells"],
        params=config["fit"]["parameters"],
        data=cell_data,
    output:
        parameters="results/fits/{ecell}.parquet",
        curves="results/fits/{ecell}.curves.parquet",
        starts="results/fits/{ecell}.starts.parquet",
        residuals="results/fits/{ecell}.residuals.parquet",
        profiles="results/fits/{ecell}.profiles.parquet",
    params:
        fit=config["fit"],
        conditions=config["conditions"],
    log:
        "logs/fit/{ecell}.log",
    benchmark:
        "benchmarks/fit/{ecell}.tsv"
    threads: 1
    resources:
        runtime=10,
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/fit_cell.py"
