# Which rheology do the data support? Each cell fitted with every rheology of the config's
# comparison.models (rhofit.fit.compare): the Maxwell row is the cell's fit of fit.smk, the
# others are fitted here with the same data, error model and nuisance terms.


rule compare:
    input:
        checked="results/checked/{cell}.txt",
        params=config["fit"]["parameters"],
        data=cell_data,
        maxwell="results/fits/{cell}.parquet",
        maxwell_curves="results/fits/{cell}.curves.parquet",
    output:
        table="results/compare/{cell}.parquet",
        lr="results/compare/{cell}.lr.parquet",
        curves="results/compare/{cell}.curves.parquet",
        parameters="results/compare/{cell}.parameters.parquet",
    params:
        cell=cell_params,
        fit=config["fit"],
        models=config["comparison"]["models"],
        intervals=config["comparison"]["intervals"],
        code=CODE["compare"],
    log:
        "logs/compare/{cell}.log",
    benchmark:
        "benchmarks/compare/{cell}.tsv"
    threads: 1
    resources:
        runtime=20,
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/compare_cell.py"


rule model_comparison:
    input:
        tables=expand("results/compare/{cell}.parquet", cell=COMPARE_CELLS),
        lr=expand("results/compare/{cell}.lr.parquet", cell=COMPARE_CELLS),
        curves=expand("results/compare/{cell}.curves.parquet", cell=COMPARE_CELLS),
        parameters=expand("results/compare/{cell}.parameters.parquet", cell=COMPARE_CELLS),
    output:
        table="results/model_comparison.parquet",
        lr="results/model_comparison_lr.parquet",
        pooled="results/model_comparison_pooled.parquet",
        parameters="results/model_parameters.parquet",
        confusion="results/model_comparison_confusion.parquet",
        text=report("results/model_comparison.md", caption="../report/model_comparison_text.rst",
                    category="Rheology"),
        png=report("results/figures/model_comparison.png", caption="../report/model_comparison.rst",
                   category="Rheology"),
        cells=report("results/figures/model_comparison_cells.png",
                     caption="../report/model_comparison_cells.rst", category="Rheology"),
    params:
        code=CODE["comparison"],
        truth=TRUTH if HAS_TRUTH else "",
        scale=config["fit"]["scale"],
        conditions=list(ALL_CONDITIONS),
    log:
        "logs/model_comparison.log",
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/model_comparison.py"
