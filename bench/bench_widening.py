"""Do the sandwich-widened intervals of a misfit hold where the error model is wrong?

Run by hand (not a test; about 2.5 min on two cores with the defaults):

    python bench/bench_widening.py --jobs 2
    python bench/bench_widening.py --jobs 2 --widen always
    python bench/bench_widening.py --smoke

Draws fresh cells with the shipped design and another seed (``rhofit.studies.synth``) and
gives their data errors that the fitted error model (AR(1) along each series) cannot
describe, each added to the cell's own noise:

* kymograph ``hand``: every path's marks also wander, a random walk of ``--size`` px per
  mark (a hand drifting off the fibre: long-range correlation, not AR(1));
* trace ``wander``: the strain energy also carries a slow baseline, AR(1) with a
  correlation of 0.97 per frame and an sd of ``--size`` × 6 % of the trace's peak, over
  the white noise.

Each cell is fitted as it is (``own``: the model's own errors) and with its scene's
error. Prints, per scene and variant, the cells, how many the fit calls a misfit and how
many of those it locates, and over the misfit cells' widened quantities with a known
truth: the coverage of the truth by the model's interval (the widening undone) and by
the widened one, the median widening and the classes; then the other cells' identifiable
quantities and their coverage (what the misfit test lets through). A
coverage well below 95 % under the model's intervals and near it widened is what the
widening is for (``rhofit.fit.robust``). ``--smoke`` fits one cell of each scene with
short fits (the test suite runs it).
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

from _cohort import ROOT, shipped, smoke_options
from rhofit.fit.cell import fit_cell
from rhofit.io.cells import read_cell_data
from rhofit.io.sheet import read_cell_sheet
from rhofit.studies.synth import CohortSpec, make_cohort

VARIANTS = {"kymograph": "hand", "strain_energy": "wander"}


def _edit(record, variant: str, seed: int, pixel_um: float, size: float):
    rng = np.random.default_rng(seed)
    table = record.table.copy().reset_index(drop=True)
    if variant == "hand":
        for _, idx in table.groupby("path_id").groups.items():
            idx = table.loc[idx].sort_values("t_s").index
            table.loc[idx, "x_um"] += np.cumsum(rng.normal(0.0, size * pixel_um, len(idx)))
    elif variant == "wander":
        w = table.sort_values("t_s")
        e = np.empty(len(w))
        e[0] = rng.normal()
        for k in range(1, len(w)):
            e[k] = 0.97 * e[k - 1] + np.sqrt(1 - 0.97**2) * rng.normal()
        table.loc[w.index, "strain_energy_pJ"] += size * 0.06 * float(w.strain_energy_pJ.max()) * e
    return dataclasses.replace(record, table=table)


def _fit(args) -> tuple[dict, pd.DataFrame]:
    cell, table, options, variant, seed, pixel_um, size = args
    record = read_cell_data(cell).record
    if variant != "own":
        record = _edit(record, variant, seed, pixel_um, size)
    t0 = time.perf_counter()
    fit = fit_cell(record, table, options)
    located = bool(fit.meta["located_p"] < options.misfit_alpha)
    row = {"cell_id": cell.cell_id, "scene": cell.scene, "variant": variant,
           "misfit": bool(fit.meta["misfit"]), "located": located,
           "status": fit.meta["status"], "time_s": time.perf_counter() - t0}  # fmt: skip
    return row, fit.parameters.assign(variant=variant)


def _coverage(p: pd.DataFrame) -> dict:
    """Coverage of the truth by the widened and by the model's (unwidened) intervals."""
    k = p.widening.fillna(1.0).to_numpy()
    v, lo, hi, t = (p[c].to_numpy() for c in ("value", "ci_low", "ci_high", "truth"))
    lo_m, hi_m = v * (lo / v) ** (1 / k), v * (hi / v) ** (1 / k)
    return {
        "n": len(p),
        "model": float(np.mean((lo_m <= t) & (t <= hi_m))) if len(p) else np.nan,
        "widened": float(np.mean((lo <= t) & (t <= hi))) if len(p) else np.nan,
        "kappa": float(np.median(k)) if len(p) else np.nan,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=5150)
    ap.add_argument("--kymograph-cells", type=int, default=16)
    ap.add_argument("--energy-cells", type=int, default=12)
    ap.add_argument("--size", type=float, default=0.5, help="of the added errors (see above)")
    ap.add_argument(
        "--widen",
        choices=["misfit", "always", "never"],
        default="misfit",
        help="fit.widen (default: the config's default)",
    )
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--smoke", action="store_true", help="1 cell per scene, short fits")
    args = ap.parse_args()
    if args.smoke:
        args.kymograph_cells, args.energy_cells = 1, 1
    table, options, _ = shipped()
    options = dataclasses.replace(options, widen=args.widen)
    if args.smoke:
        options = smoke_options(options)
    out = Path(tempfile.mkdtemp(prefix="rhofit-widening-"))
    spec = CohortSpec(seed=args.seed, kymograph_cells={"3T3": args.kymograph_cells},
                      control_cells={}, strain_energy_cells=args.energy_cells)  # fmt: skip
    truth = make_cohort(out / "data", out / "cells.tsv", spec, root="/")
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    cells = read_cell_sheet(out / "cells.tsv", tuple(cfg["conditions"]), root="/")
    jobs = [(c, table, options, v, args.seed + i, spec.pixel_size_um, args.size)
            for i, c in enumerate(cells) for v in ("own", VARIANTS[c.scene])]  # fmt: skip
    t0 = time.perf_counter()
    with Pool(args.jobs) as pool:
        fits = pool.map(_fit, jobs, chunksize=1)
    wall = time.perf_counter() - t0
    df = pd.DataFrame([r for r, _ in fits])
    pars = pd.concat([p for _, p in fits], ignore_index=True).merge(
        truth[["cell_id", "parameter", "value"]].rename(columns={"value": "truth"}),
        on=["cell_id", "parameter"],
    )
    pars = pars.merge(df[["cell_id", "variant", "misfit"]], on=["cell_id", "variant"])
    df.to_parquet(out / "fits.parquet")
    pars.to_parquet(out / "parameters.parquet")
    print(
        f"seed {args.seed}: {len(cells)} cells under {out}, {len(df)} fits, added errors "
        f"x{args.size:g}, fit.widen {args.widen}, wall {wall:.0f} s\n"
    )
    print("| scene | variant | cells | misfit | located | quantities widened "
          "| coverage, model | coverage, widened | widening, median | classes "
          "| other cells: identifiable, coverage |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for (scene, variant), g in df.groupby(["scene", "variant"], sort=False):
        p = pars[(pars.scene == scene) & (pars.variant == variant) & pars.misfit
                 & pars.widening.notna()]  # fmt: skip
        c = _coverage(p)
        rest = pars[(pars.scene == scene) & (pars.variant == variant) & ~pars.misfit
                    & (pars.identifiability == "identifiable")]  # fmt: skip
        hit = (rest.ci_low <= rest.truth) & (rest.truth <= rest.ci_high)
        classes = ", ".join(f"{k} {n}" for k, n in p.identifiability.value_counts().items())
        print(f"| {scene} | {variant} | {len(g)} | {int(g.misfit.sum())} "
              f"| {int((g.misfit & g.located).sum())} | {c['n']} | {c['model']:.0%} "
              f"| {c['widened']:.0%} | {c['kappa']:.2f} | {classes} "
              f"| {len(rest)}, {hit.mean():.0%} |")  # fmt: skip
    for r in df[df.misfit].itertuples():
        print(f"  {r.cell_id} {r.variant}: {r.status}")


if __name__ == "__main__":
    main()
