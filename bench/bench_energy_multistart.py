"""The strain-energy multistart with the stresses solved inside, against the simplex in every
coordinate: evaluations, time and where the starts end, measured.

Run by hand (not a test):  python bench/bench_energy_multistart.py [--cells 3T3_s01,3T3_s03]
                           [--smoke]

The fit's multistart walks tau, the time constants and the lag, and solves the four
sigma^2/E inside each evaluation (``EnergyObjective.profiled``, docs/fitting.md). This
script runs, on shipped cells with the config's fit options and the cell's own seed, that
multistart and the one it replaced (Nelder–Mead in all 11 coordinates, ``evaluate``),
interleaved, and prints per cell: the evaluations and the seconds of each, their ratio, the
best f of each, and the spread of f over each one's starts (0: every start found the same
optimum). The machine is shared and noisy: read the ratios. ``--smoke`` runs both on
3T3_s01 with 2 short starts (the test suite runs it, so the script cannot rot).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from _cohort import shipped  # bench/_cohort.py
from rhofit.fit.cell import _objective
from rhofit.fit.optimize import cell_seed, multistart
from rhofit.io.cells import read_cell_data

DEFAULT = "3T3_s01,3T3_s02,3T3_s03,3T3_s04,3T3_s05,3T3_s06"


def run(obj, which: str, options, seed) -> tuple[int, float, float, float]:
    """(evaluations, seconds, best f, spread of the starts' f) of one multistart."""
    cs = obj.coords.coords
    lo, hi = np.array([c.lower for c in cs]), np.array([c.upper for c in cs])
    nom = np.array([c.nominal for c in cs])
    if which == "inside":
        pos = obj.outer_pos
        fun = lambda x: obj.profiled(x)[0]  # noqa: E731
    else:
        pos = list(range(len(cs)))
        fun = lambda x: obj.evaluate(x).f  # noqa: E731
    n0, t0 = obj.nevals, time.perf_counter()
    starts, best, _ = multistart(fun, nom[pos], lo[pos], hi[pos], options, seed)
    seconds = time.perf_counter() - t0
    fs = [r.f for r in starts]
    return obj.nevals - n0, seconds, best.f, max(fs) - min(fs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", default=DEFAULT)
    ap.add_argument("--smoke", action="store_true", help="one cell, 2 short starts")
    args = ap.parse_args()
    table, options, cells = shipped()
    if args.smoke:  # the code paths, not the cost
        args.cells = "3T3_s01"
        options = dataclasses.replace(options, n_starts=2, maxfev_per_dim=20)
    print("| cell | evaluations, 11-D | inside | ratio | s, 11-D | inside | ratio "
          "| best f, 11-D | inside | spread of starts, 11-D | inside |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for cid in args.cells.split(","):
        record = read_cell_data(cells[cid]).record
        if record.scene != "strain_energy":
            raise SystemExit(f"{cid} is a {record.scene} cell; this bench is for strain energy")
        obj = _objective(record, table, options)
        seed = cell_seed(options.seed, cid)
        n11, s11, f11, d11 = run(obj, "all", options, seed)
        n7, s7, f7, d7 = run(obj, "inside", options, seed)
        print(f"| {cid} | {n11} | {n7} | {n11 / n7:.1f} | {s11:.1f} | {s7:.1f} | {s11 / s7:.1f} "
              f"| {f11:.4f} | {f7:.4f} | {d11:.3f} | {d7:.3f} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
