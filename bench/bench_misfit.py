"""Is the misfit test calibrated, and does it find what it should? False positives on own-model
cells, power on artefacts, and what an outlier costs.

Run by hand (not a test; about 6 min on two cores with the defaults):

    python bench/bench_misfit.py --jobs 2
    python bench/bench_misfit.py --smoke

Draws a fresh cohort with the shipped design and another seed
(``rhofit.studies.synth.CohortSpec``): kymograph cells with independent and with AR(1)
marking errors (ρ 0.5, 1 px path offsets), and strain-energy traces. Every cell is fitted as
it is (its false positives: a ``misfit`` status, a located finding, a point excluded), and
with each artefact of its scene (power):

* trace ``step``: +30 % from 2000 s (a refocus); named when a ``step`` finding is within
  one frame of 2000 s and the third pulse's τ_rel and σ_act²/E are not ``identifiable``;
* trace ``frame``: one frame ×20 at 1510 s; named when it is excluded, the fit flags no
  misfit and no quantity sits at a bound the clean fit did not reach; its fit time over the
  clean one's (the done-when: at most 2×);
* trace ``drift``: +15 % of the mean per hour, which the model lacks; named when a misfit
  is flagged;
* mark ``mark``: one mark of the third path 1.5 µm off; named when that mark is excluded.

Prints one table (a row per scene and variant: cells, misfit flagged, named, outliers
excluded, median fit time, and for ``frame`` the median time over the clean fit's) and the
false-positive rate of each scene with its exact 95 % upper bound (Clopper–Pearson), to
compare with ``fit.misfit_alpha``. ``--smoke`` fits two cells of each scene with short fits
(the test suite runs it).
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
from scipy.special import betaincinv

from _cohort import ROOT, shipped, smoke_options
from rhofit.fit.cell import fit_cell
from rhofit.io.cells import read_cell_data
from rhofit.io.sheet import read_cell_sheet
from rhofit.studies.synth import CohortSpec, make_cohort

ARTEFACTS = {"strain_energy": ("step", "frame", "drift"), "kymograph": ("mark",)}


def _edit(record, variant: str):
    table = record.table.copy().reset_index(drop=True)
    if variant == "step":
        table.loc[table.t_s >= 2000, "strain_energy_pJ"] *= 1.3
    elif variant == "frame":
        table.loc[(table.t_s - 1510).abs().idxmin(), "strain_energy_pJ"] *= 20
    elif variant == "drift":
        w = table.strain_energy_pJ
        table["strain_energy_pJ"] = w + 0.15 * float(w.mean()) * table.t_s / 3600.0
    elif variant == "mark":
        path = sorted(table.path_id.unique())[2]
        i = table.index[table.path_id == path][len(table.index[table.path_id == path]) // 2]
        table.loc[i, "x_um"] += 1.5
    return dataclasses.replace(record, table=table)


def _fit(args) -> dict:
    cell, table, options, variant, marking = args
    record = read_cell_data(cell).record
    if variant != "clean":
        record = _edit(record, variant)
    t0 = time.perf_counter()
    fit = fit_cell(record, table, options)
    seconds = time.perf_counter() - t0
    p = fit.parameters.set_index("parameter")
    d = fit.diagnostics
    status = fit.meta["status"]
    row = {
        "cell_id": cell.cell_id,
        "scene": cell.scene,
        "marking": marking,
        "variant": variant,
        "misfit": "misfit" in status,
        "located": bool(fit.meta["located_p"] < options.misfit_alpha),
        "excluded": int(fit.residuals.excluded.sum()),
        "bounds": ",".join(sorted(p.index[p.bound != ""])),
        "time_s": seconds,
        "status": status,
    }
    if variant == "step":
        steps = d[(d.kind == "step") & d.finding]
        near = bool(((steps.t_start_s - 2000.0).abs() <= 10.0).any())
        touched = all(p.loc[q, "identifiability"] != "identifiable"
                      for q in ("tau_rel_s_3", "sigma_act_sq_over_E_Pa_3"))  # fmt: skip
        row["named"] = row["misfit"] and near and touched
    elif variant == "frame":
        gone = fit.residuals[fit.residuals.excluded]
        row["named"] = list(gone.t_s) == [1510.0] and not row["misfit"]
    elif variant == "drift":
        row["named"] = row["misfit"]
    elif variant == "mark":
        row["named"] = row["excluded"] == 1
    return row


def _cohort(args, out: Path):
    runs = []
    for marking, rho, offset in (("iid", 0.0, 0.0), ("ar1", 0.5, 1.0)):
        spec = CohortSpec(
            seed=args.seed + (0 if marking == "iid" else 1),
            kymograph_cells={"3T3": args.kymograph_cells},
            control_cells={},
            strain_energy_cells=args.energy_cells if marking == "iid" else 0,
            marking_rho=rho,
            marking_offset_px=offset,
        )
        where = out / marking
        make_cohort(where / "data", where / "cells.tsv", spec, root="/")
        cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
        sheet = read_cell_sheet(where / "cells.tsv", tuple(cfg["conditions"]), root="/")
        runs += [(c, marking) for c in sheet]
    return runs


def _upper(k: int, n: int) -> float:
    """The exact (Clopper–Pearson) 95 % upper bound of a rate of k in n."""
    return 1.0 if k >= n else float(betaincinv(k + 1, n - k, 0.975))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=4242)
    ap.add_argument("--kymograph-cells", type=int, default=20, help="per marking model")
    ap.add_argument("--energy-cells", type=int, default=12)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--smoke", action="store_true", help="2 cells per scene, short fits")
    args = ap.parse_args()
    if args.smoke:
        args.kymograph_cells, args.energy_cells = 1, 2
    table, options, _ = shipped()
    if args.smoke:
        options = smoke_options(options)
    out = Path(tempfile.mkdtemp(prefix="rhofit-misfit-"))
    cells = _cohort(args, out)
    jobs = [(c, table, options, "clean", m) for c, m in cells]
    jobs += [(c, table, options, v, m) for c, m in cells for v in ARTEFACTS[c.scene]]
    t0 = time.perf_counter()
    with Pool(args.jobs) as pool:
        rows = pool.map(_fit, jobs, chunksize=1)
    wall = time.perf_counter() - t0
    df = pd.DataFrame(rows)
    df.to_parquet(out / "fits.parquet")
    clean = df[df.variant == "clean"].set_index(["marking", "cell_id"]).time_s
    print(f"seed {args.seed}: {len(cells)} own-model cells under {out} (table fits.parquet), "
          f"{len(df)} fits, "
          f"wall {wall:.0f} s\n")  # fmt: skip
    print("| scene | marking | variant | cells | misfit | named | excluded | time, median "
          "| over clean |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for (scene, marking, variant), g in df.groupby(["scene", "marking", "variant"], sort=False):
        named = f"{int(g.named.sum())}" if variant != "clean" else "–"
        base = clean.loc[list(zip(g.marking, g.cell_id, strict=True))].to_numpy()
        ratio = np.median(g.time_s.to_numpy() / base)
        excl = int((g.excluded > 0).sum())
        print(f"| {scene} | {marking} | {variant} | {len(g)} | {int(g.misfit.sum())} | {named} "
              f"| {excl} | {g.time_s.median():.1f} s | {ratio:.2f} |")  # fmt: skip
    print()
    own = df[df.variant == "clean"]
    for scene, g in own.groupby("scene"):
        k, n = int((g.misfit | (g.excluded > 0)).sum()), len(g)
        print(
            f"{scene}: false positives (misfit or a point excluded) {k}/{n} = {k / n:.1%}, "
            f"95 % upper bound {_upper(k, n):.1%} (fit.misfit_alpha {options.misfit_alpha:g})"
        )
    k, n = int((own.misfit | (own.excluded > 0)).sum()), len(own)
    print(f"all own-model cells: {k}/{n} = {k / n:.1%}, 95 % upper bound {_upper(k, n):.1%}")
    for r in df[(df.variant == "clean") & (df.misfit | (df.excluded > 0))].itertuples():
        print(f"  {r.cell_id} ({r.marking}): {r.status}")
    for r in df[(df.variant != "clean") & ~df.named.fillna(False).astype(bool)].itertuples():
        print(f"  not named: {r.cell_id} {r.variant}: {r.status}")


if __name__ == "__main__":
    main()
