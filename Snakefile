# rhofit: fit active Maxwell models of stress fibres to optogenetic RhoA experiments.
# Thin entry point: the rules live in workflow/rules, the code in src/rhofit.
from snakemake.utils import min_version

min_version("8.20")


configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/inputs.smk"
include: "workflow/rules/fit.smk"
include: "workflow/rules/compare.smk"
include: "workflow/rules/pool.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/verification.smk"
include: "workflow/rules/twod.smk"
include: "workflow/rules/network.smk"
include: "workflow/rules/studies.smk"
include: "workflow/rules/synth.smk"


rule all:
    input:
        final_outputs(),
    default_target: True
