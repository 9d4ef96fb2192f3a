# rhofit: fit active Maxwell models of stress fibres to optogenetic RhoA experiments.
# Thin entry point: the rules live in workflow/rules, the code in src/rhofit.
from snakemake.utils import min_version

min_version("8.20")


configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/verification.smk"
include: "workflow/rules/synth.smk"


rule all:
    input:
        verification_outputs(),
    default_target: True
