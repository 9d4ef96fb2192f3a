"""Are the kymograph fits' 95 % intervals honest? Coverage on fresh synthetic cohorts.

Run by hand (not a test; about 13 s per cell and core):

    python bench/bench_interval_calibration.py --seed 777 --cells 16 --conditions 3T3 --jobs 2
    python bench/bench_interval_calibration.py --smoke [--out DIR]

Draws a cohort with the shipped cohort's design and truth distributions but another seed
(``rhofit.studies.synth.CohortSpec``; written under ``--out``, default a temporary directory), fits
every cell with the settings of ``config/config.yaml``, and compares the intervals with the
truth. Prints, per condition and quantity, for the pairs classified identifiable: the
number, the median relative error and the coverage; then for all closed intervals the
coverage and the median |z|, z = log(value/truth) / (half width / 1.96), which is 0.67 for
calibrated intervals. The shipped 8 cells per condition are too few to tell an unlucky draw
from intervals that are too narrow; this study is how the small-sample threshold of the
profiles (``rhofit.fit.profiles.interval_threshold``) was checked. ``--smoke`` fits 2 cells
of each of two conditions with one short start and short profiles (the test suite runs it,
so the script cannot rot).
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from multiprocessing import Pool
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from _cohort import smoke_options
from rhofit.fit.cell import fit_cell
from rhofit.fit.optimize import fit_options
from rhofit.io.cells import read_cell_data
from rhofit.io.parameter_table import read_parameter_table
from rhofit.io.sheet import read_cell_sheet
from rhofit.studies.pool import overall_coverage, recovery
from rhofit.studies.synth import CohortSpec, make_cohort

ROOT = Path(__file__).resolve().parents[1]


def _fit(args: tuple) -> tuple[pd.DataFrame, dict]:
    cell, table, options = args
    fit = fit_cell(read_cell_data(cell).record, table, options)
    return fit.parameters, fit.meta


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=777)
    ap.add_argument("--cells", type=int, default=16, help="kymograph cells per condition")
    ap.add_argument("--conditions", default="3T3,zyxin_null,rescue")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--marking-rho", type=float, default=0.0, help="AR(1) marking errors")
    ap.add_argument("--marking-offset-px", type=float, default=0.0, help="per-path offset sd")
    ap.add_argument("--error-model", choices=["ar1", "iid"], default=None, help="override")
    ap.add_argument("--smoke", action="store_true", help="4 cells, short fits")
    args = ap.parse_args()
    if args.smoke:
        args.cells, args.conditions = 2, "3T3,zyxin_null"
    out = args.out or Path(tempfile.mkdtemp(prefix="rhofit-calibration-"))
    conditions = args.conditions.split(",")
    spec = CohortSpec(
        seed=args.seed,
        kymograph_cells={c: args.cells for c in conditions},
        control_cells={},
        strain_energy_cells=0,
        marking_rho=args.marking_rho,
        marking_offset_px=args.marking_offset_px,
    )
    truth = make_cohort(out / "data", out / "cells.tsv", spec, root="/")
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    options = fit_options(cfg["fit"])
    if args.error_model:
        options = dataclasses.replace(options, error_model=args.error_model)
    if args.smoke:  # the code paths, not the coverage
        options = smoke_options(options)
    table = read_parameter_table(ROOT / "config" / "parameters.tsv")
    cells = read_cell_sheet(out / "cells.tsv", tuple(cfg["conditions"]), root="/")
    with Pool(args.jobs) as pool:
        fits = pool.map(_fit, [(c, table, options) for c in cells], chunksize=1)
    res = pd.concat([p for p, _ in fits], ignore_index=True)
    metas = pd.DataFrame([m for _, m in fits])
    res = res[res.kind == "combination"].merge(
        truth[["cell_id", "parameter", "value"]].rename(columns={"value": "truth"}),
        on=["cell_id", "parameter"],
    )
    res.to_parquet(out / "intervals.parquet")
    closed = res[np.isfinite(res.ci_high) & (res.ci_low > 0)].copy()
    half = np.log(closed.ci_high / closed.ci_low) / 2
    closed["z"] = np.log(closed.value / closed.truth) / (half / 1.96)
    closed["cover"] = (closed.ci_low <= closed.truth) & (closed.truth <= closed.ci_high)
    print(
        f"cohort seed {args.seed}, {len(cells)} cells under {out}, marking rho "
        f"{args.marking_rho:g}, offset {args.marking_offset_px:g} px, error model "
        f"{options.error_model}\n"
    )
    print("| condition | quantity | identifiable in | median rel. error | coverage |")
    print("|---|---|---|---|---|")
    table = recovery(res).sort_values(["condition", "parameter"])
    for r in table[table.n_cells > 0].itertuples():
        print(
            f"| {r.condition} | `{r.parameter}` | {r.n_cells}/{r.n_total} "
            f"| {r.median_rel_error:.1%} | {r.coverage:.0%} |"
        )
    print()
    for cond, g in closed.groupby("condition"):
        ident = res[(res.condition == cond) & (res.identifiability == "identifiable")]
        gi = g[g.identifiability == "identifiable"]
        print(
            f"{cond}: all pairs {int((res.condition == cond).sum())}, coverage "
            f"{overall_coverage(res[res.condition == cond], conditional=False):.1%} "
            f"(unconditional); identifiable pairs {len(ident)}, "
            f"coverage {overall_coverage(res[res.condition == cond]):.1%}, "
            f"median |z| {np.median(np.abs(gi.z)):.2f}; all closed intervals {len(g)}, "
            f"coverage {g.cover.mean():.1%}, median |z| {np.median(np.abs(g.z)):.2f} "
            "(calibrated: 0.67)"
        )
    print(
        f"\nrho: median {metas.rho.median():.2f} (10-90 %: {metas.rho.quantile(0.1):.2f}-"
        f"{metas.rho.quantile(0.9):.2f}); misfit in {int(metas.misfit.sum())}/{len(metas)} "
        f"cells; statuses: {metas.status.str.split(';').str[0].value_counts().to_dict()}; "
        f"fit time median {metas.time_total_s.median():.1f} s"
    )


if __name__ == "__main__":
    main()
