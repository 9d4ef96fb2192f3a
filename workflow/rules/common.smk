# Helpers shared by the rules (and only helpers: no rules here).
from snakemake.utils import validate


validate(config, "../schemas/config.schema.yaml")

VERIFICATION_DIR = "results/verification"
VERIFICATION_TABLES = ("work_precision", "stiff_cases", "stability")


def verification_outputs():
    """Figures and tables of the verification report."""
    out = [f"{VERIFICATION_DIR}/{name}.parquet" for name in VERIFICATION_TABLES]
    out += [f"{VERIFICATION_DIR}/{name}.png" for name in VERIFICATION_TABLES]
    out.append(f"{VERIFICATION_DIR}/summary.md")
    return out
