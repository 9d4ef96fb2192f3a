"""Build the verification report (thin: logging, then rhofit)."""

import contextlib
from pathlib import Path

from rhofit.verification.report import build_report

snakemake = globals()["snakemake"]  # injected by Snakemake

with (
    open(snakemake.log[0], "w") as log,
    contextlib.redirect_stdout(log),
    contextlib.redirect_stderr(log),
):
    out = Path(snakemake.output.summary).parent
    build_report(out, quick=snakemake.params.quick, repeats=snakemake.params.repeats)
    print(f"verification report written to {out}")
