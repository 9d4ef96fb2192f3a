# One fit per cell, in the cell's own scene (kymograph: glass; strain energy: substrate). Each
# job writes the parameters, curves, multistart, residuals, profiles and diagnostics (where a
# misfit is) of its cell; it gets
# the cell's sheet row as a parameter (editing another row does not rerun it) and the hash of
# the code it runs (a change of the fit, the solvers or the readers reruns it).


rule fit:
    input:
        checked="results/checked/{cell}.txt",
        params=config["fit"]["parameters"],
        data=cell_data,
    output:
        parameters="results/fits/{cell}.parquet",
        curves="results/fits/{cell}.curves.parquet",
        starts="results/fits/{cell}.starts.parquet",
        residuals="results/fits/{cell}.residuals.parquet",
        profiles="results/fits/{cell}.profiles.parquet",
        diagnostics="results/fits/{cell}.diagnostics.parquet",
    params:
        cell=cell_params,
        fit=config["fit"],
        code=CODE["fit"],
    log:
        "logs/fit/{cell}.log",
    benchmark:
        "benchmarks/fit/{cell}.tsv"
    threads: 1
    resources:
        runtime=10,
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/fit_cell.py"
