"""Do the other rheologies' intervals cover their truth? Wald against profile intervals.

Run by hand (not a test):  python bench/bench_model_intervals.py [--cells 12] [--jobs 2] [--smoke]
Synthetic kymograph cells are drawn from a rheology with the seed's design
(:func:`bench_model_confusion.draw_cell_and_truth`: 10 paths x 13 marks over 2700 s, marking
errors 0.1 um, AR(1) along a path with ``--rho``, parameters scattered by 0.15 decades
around the seed's 3T3 values) and fitted with that same rheology
(rhofit.fit.compare.fit_rheology, the config's fit options), once with each interval method
of ``comparison.intervals``. Prints, per method and reported quantity, the share of the
cells whose interval covers the truth (the truth under the scale choice, computed by the
same code as the table), the median width (decades) and the share classified identifiable;
and the cost of the intervals (evaluations and seconds per cell). ``--smoke`` fits 2 cells
with one short start and profiles of 6 steps a side (the test suite runs it, so the script
cannot rot).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_model_confusion import draw_cell_and_truth, run_cells  # noqa: E402
from rhofit.fit.compare import fit_rheology, model_parameters, parameter_rows  # noqa: E402
from rhofit.fit.optimize import fit_options  # noqa: E402
from rhofit.io.parameter_table import read_parameter_table  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


#: the fit options of ``--smoke`` beyond the config's: the code paths, not the coverage
SMOKE_FIT = {"n_starts": 1, "maxfev_per_dim": 40, "profile_max_steps": 6}


def one(args) -> pd.DataFrame:
    rheology, i, seed, methods, rho, fit = args
    specs = read_parameter_table(ROOT / "config" / "parameters.tsv")
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["fit"]
    opts = replace(fit_options(cfg), **fit)
    rec, truth = draw_cell_and_truth(rheology, i, seed, rho=rho)
    out = []
    for method in methods:
        t0 = time.perf_counter()
        fit = fit_rheology(rec, specs, rheology, opts, intervals=method)
        seconds = time.perf_counter() - t0
        table = model_parameters(rec, fit, opts)
        true = {r["parameter"]: r["value"] for r in
                parameter_rows(rec, rheology, truth, fit.fitted, fit.unseen, opts)}  # fmt: skip
        table = table.assign(truth=table.parameter.map(true), method=method, seconds=seconds,
                             nfev=fit.nfev, nfev_intervals=fit.nfev_intervals,
                             status=fit.status)  # fmt: skip
        out.append(table)
    return pd.concat(out, ignore_index=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=12)
    ap.add_argument("--seed", type=int, default=2027)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--model", default="kelvin_voigt", help="the rheology drawn and fitted")
    ap.add_argument("--methods", default="wald,profile")
    ap.add_argument("--rho", type=float, default=0.0,
                    help="AR(1) correlation of the marking errors along a path")  # fmt: skip
    ap.add_argument("--out", type=Path, default=None, help="parquet of every row")
    ap.add_argument("--smoke", action="store_true", help="2 cells, short fits")
    args = ap.parse_args()
    fit = SMOKE_FIT if args.smoke else {}
    if args.smoke:
        args.cells = 2
    methods = tuple(args.methods.split(","))
    tasks = [(args.model, i, args.seed, methods, args.rho, fit) for i in range(args.cells)]
    df = run_cells(one, tasks, args.jobs, args.out)
    rows = df[df.interval != ""].copy()
    rows["covers"] = (rows.ci_low <= rows.truth) & (rows.truth <= rows.ci_high)
    rows["width"] = np.log10(rows.ci_high / rows.ci_low).replace(np.inf, np.nan)
    rows["identifiable"] = rows.identifiability == "identifiable"
    summary = rows.groupby(["parameter", "method"]).agg(
        cells=("covers", "size"), coverage=("covers", "mean"),
        median_width=("width", "median"), identifiable=("identifiable", "mean"),
    )  # fmt: skip
    pd.set_option("display.width", 200)
    print(f"{args.model}: {args.cells} cells, seed {args.seed}, marking rho {args.rho}")
    print(summary.round(2).unstack("method").to_string())
    cost = df.drop_duplicates(["cell_id", "method"]).groupby("method")[
        ["seconds", "nfev", "nfev_intervals"]].median()  # fmt: skip
    print("\nper cell (median):")
    print(cost.round(1).to_string())
    pooled = rows.groupby("method").covers.mean()
    print("\ncoverage of every interval pooled:", pooled.round(3).to_dict())
    print("statuses:", df.drop_duplicates(["cell_id", "method"]).status.value_counts().to_dict())


if __name__ == "__main__":
    main()
