"""How often does the multistart miss the best point? Repairs on the shipped and held-out cohorts.

Run by hand (not a test; a few seconds per cell and core):

    python bench/bench_repairs.py --jobs 2                       # the shipped cohort
    python bench/bench_repairs.py --seed 777 --cells 8 --jobs 2  # a held-out cohort
    python bench/bench_repairs.py --seed 778 --cells 8 --marking-rho 0.5 --marking-offset-px 1
    python bench/bench_repairs.py --smoke

Fits every cell with the settings of ``config/config.yaml`` and reports, per cell that a later
stage moved (``rhofit.fit.repair``): what met the better point, by how much f fell, the
restarts it took and whether one was still left over (named in the status). Then the
totals: cells repaired, restarts, better points left, estimates outside their own
profile interval, misfit statuses (the residual test or a located misfit), and the fits'
median time; then the cells whose misfit was located or whose outliers were excluded
(``rhofit.fit.locate``: on own-model cells these are its false positives).
``--max-repairs 0`` fits as before the repairs existed (the better point only named), for
the time a repair costs.
A held-out cohort (``--seed``) is drawn with the shipped design and another seed
(``rhofit.studies.synth.CohortSpec``; strain-energy cells with ``--energy-cells``).
``--smoke`` fits two shipped cells with one short start (the test suite runs it).
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from multiprocessing import Pool
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from _cohort import ROOT, shipped
from rhofit.fit.cell import fit_cell
from rhofit.io.cells import read_cell_data
from rhofit.io.parameter_table import read_parameter_table
from rhofit.io.sheet import read_cell_sheet
from rhofit.studies.synth import CohortSpec, make_cohort


def _fit(args: tuple) -> dict:
    cell, table, options = args
    t0 = time.perf_counter()
    fit = fit_cell(read_cell_data(cell).record, table, options)
    p = fit.parameters
    closed = p[p.interval == "profile"]
    outside = closed[(closed.value < closed.ci_low * (1 - 1e-9))
                     | (closed.value > closed.ci_high * (1 + 1e-9))]  # fmt: skip
    reps = fit.meta["repairs"]
    return {
        "cell_id": cell.cell_id,
        "scene": cell.scene,
        "repairs": len(reps),
        "delta_f": sum(r["f"] - r["f_before"] for r in reps),
        "met_by": "; ".join(r["origin"].removeprefix("repair: ") for r in reps),
        "left": "better optimum" in fit.meta["status"],
        "outside": ", ".join(outside.parameter),
        "misfit": "misfit" in fit.meta["status"],
        "located": fit.meta["located_p"] < options.misfit_alpha,
        "excluded": int(fit.residuals.excluded.sum()),
        "status": fit.meta["status"],
        "time_s": time.perf_counter() - t0,
    }


def _cells(args, out: Path):
    if args.seed is None:
        table, options, cells = shipped()
        chosen = list(cells.values())
        return table, options, chosen[:: max(len(chosen) // 2, 1)][:2] if args.smoke else chosen
    conditions = args.conditions.split(",")
    spec = CohortSpec(
        seed=args.seed,
        kymograph_cells={c: args.cells for c in conditions},
        control_cells={},
        strain_energy_cells=args.energy_cells,
        marking_rho=args.marking_rho,
        marking_offset_px=args.marking_offset_px,
    )
    make_cohort(out / "data", out / "cells.tsv", spec, root="/")
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    table = read_parameter_table(ROOT / "config" / "parameters.tsv")
    _, options, _ = shipped()
    return table, options, read_cell_sheet(out / "cells.tsv", tuple(cfg["conditions"]), root="/")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=None, help="a held-out cohort of this seed")
    ap.add_argument("--cells", type=int, default=8, help="kymograph cells per condition")
    ap.add_argument("--energy-cells", type=int, default=0, help="strain-energy cells")
    ap.add_argument("--conditions", default="3T3,zyxin_null,rescue")
    ap.add_argument("--marking-rho", type=float, default=0.0, help="AR(1) marking errors")
    ap.add_argument("--marking-offset-px", type=float, default=0.0, help="per-path offset sd")
    ap.add_argument("--max-repairs", type=int, default=None, help="override fit.max_repairs")
    ap.add_argument("--n-starts", type=int, default=None, help="override fit.n_starts")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--smoke", action="store_true", help="2 cells, short fits")
    args = ap.parse_args()
    out = Path(tempfile.mkdtemp(prefix="rhofit-repairs-"))
    table, options, cells = _cells(args, out)
    over = {k: v for k, v in (("max_repairs", args.max_repairs), ("n_starts", args.n_starts))
            if v is not None}  # fmt: skip
    if args.smoke:
        over |= {"n_starts": 1, "maxfev_per_dim": 40, "profile_max_steps": 4}
    options = dataclasses.replace(options, **over)
    t0 = time.perf_counter()
    with Pool(args.jobs) as pool:
        rows = pool.map(_fit, [(c, table, options) for c in cells], chunksize=1)
    wall = time.perf_counter() - t0
    df = pd.DataFrame(rows)
    what = "shipped cohort" if args.seed is None else f"held-out cohort seed {args.seed}"
    print(
        f"{what}: {len(df)} cells, n_starts {options.n_starts}, max_repairs "
        f"{options.max_repairs}, marking rho {args.marking_rho:g}, offset "
        f"{args.marking_offset_px:g} px\n"
    )
    moved = df[(df.repairs > 0) | df.left]
    if len(moved):
        print("| cell | repairs | delta f | met by | better point left |")
        print("|---|---|---|---|---|")
        for r in moved.itertuples():
            print(f"| {r.cell_id} | {r.repairs} | {r.delta_f:.3g} | {r.met_by} | {r.left} |")
        print()
    outside = df.outside[df.outside != ""]
    repaired = df.repairs > 0
    t_repaired = np.median(df.time_s[repaired]) if repaired.any() else np.nan
    print(
        f"repaired {int(repaired.sum())}/{len(df)} cells ({int(df.repairs.sum())} "
        f"restarts); a better point left in {int(df.left.sum())}; an estimate outside its "
        f"own interval in {len(outside)} ({'; '.join(outside)}); misfit "
        f"{int(df.misfit.sum())}/{len(df)}; fit time median {np.median(df.time_s):.1f} s, "
        f"repaired cells {t_repaired:.1f} s; wall {wall:.0f} s"
    )
    print(
        f"misfit located (rhofit.fit.locate) in {int(df.located.sum())}/{len(df)}; points "
        f"excluded as outliers in {int((df.excluded > 0).sum())}/{len(df)} cells"
    )
    for r in df[df.located | (df.excluded > 0)].itertuples():
        print(f"  {r.cell_id}: {r.status}")


if __name__ == "__main__":
    main()
