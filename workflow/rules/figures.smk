# Figures (PNG and SVG), each in the report with its caption. A scene draws only its own.


rule figure_kymograph:
    input:
        fit="results/fits/{kcell}.parquet",
        curves="results/fits/{kcell}.curves.parquet",
        residuals="results/fits/{kcell}.residuals.parquet",
        data=cell_data,
        image=cell_image,
    output:
        png=report("results/figures/kymographs/{kcell}.png",
                   caption="../report/kymograph.rst", category="Cells",
                   subcategory="kymographs", labels={"cell": "{kcell}"}),
        svg="results/figures/kymographs/{kcell}.svg",
    params:
        cell=figure_params,
        code=CODE["figures"],
    log:
        "logs/figures/kymograph_{kcell}.log",
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/figure_kymograph.py"


rule figure_strain_energy:
    input:
        fit="results/fits/{ecell}.parquet",
        curves="results/fits/{ecell}.curves.parquet",
        residuals="results/fits/{ecell}.residuals.parquet",
        data=cell_data,
    output:
        png=report("results/figures/strain_energy/{ecell}.png",
                   caption="../report/strain_energy.rst", category="Cells",
                   subcategory="strain energy", labels={"cell": "{ecell}"}),
        svg="results/figures/strain_energy/{ecell}.svg",
    params:
        cell=cell_params,
        code=CODE["figures"],
    log:
        "logs/figures/strain_energy_{ecell}.log",
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/figure_strain_energy.py"


rule figure_boxplots:
    input:
        parameters="results/parameters.parquet",
    output:
        params_png=report("results/figures/boxplots_parameters.png",
                          caption="../report/boxplots_parameters.rst", category="Conditions"),
        params_svg="results/figures/boxplots_parameters.svg",
        comb_png=report("results/figures/boxplots_combinations.png",
                        caption="../report/boxplots_combinations.rst", category="Conditions"),
        comb_svg="results/figures/boxplots_combinations.svg",
        tests="results/condition_tests.parquet",
    params:
        code=CODE["figures"],
        conditions=config["conditions"],
        scale=config["fit"]["scale"],
    log:
        "logs/figures/boxplots.log",
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/figure_boxplots.py"


rule figure_flow:
    input:
        curves=expand("results/fits/{cell}.curves.parquet", cell=KYMOGRAPH_CELLS),
        data=[str(CELLS[c].data) for c in KYMOGRAPH_CELLS],
    output:
        png=report("results/figures/flow.png", caption="../report/flow.rst",
                   category="Conditions"),
        svg="results/figures/flow.svg",
        table="results/flow.parquet",
    params:
        conditions=config["conditions"],
        cells=cells_params(KYMOGRAPH_CELLS),
        code=CODE["figures"],
    log:
        "logs/figures/flow.log",
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/figure_flow.py"


rule figure_stiffening:
    input:
        parameters="results/parameters.parquet",
        params=config["fit"]["parameters"],
    output:
        png=report("results/figures/zyxin_null_stiffening.png",
                   caption="../report/stiffening.rst", category="Conditions"),
        svg="results/figures/zyxin_null_stiffening.svg",
    params:
        cells=cells_params(KYMOGRAPH_CELLS),
        fit=config["fit"],
        code=CODE["figures"],
    log:
        "logs/figures/stiffening.log",
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/figure_stiffening.py"
