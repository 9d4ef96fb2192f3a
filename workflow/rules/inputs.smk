# Checks of every cell's input, one job per cell; the summary of all of them.


rule check_cell:
    input:
        data=cell_data,
    output:
        "results/checked/{cell}.txt",
    params:
        cell=cell_params,
        code=CODE["inputs"],
    log:
        "logs/check/{cell}.log",
    conda:
        "../envs/rhofit.yaml"
    script:
        "../scripts/check_cell.py"


rule inputs_summary:
    input:
        expand("results/checked/{cell}.txt", cell=list(CELLS)),
    output:
        "results/inputs.txt",
    log:
        "logs/inputs_summary.log",
    conda:
        "../envs/rhofit.yaml"
    shell:
        "cat {input} > {output} 2> {log}"
