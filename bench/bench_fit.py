"""Run time of one cell's fit (multistart, profiles, total) and its evaluations, per scene.

Run by hand (not a test):  python bench/bench_fit.py [--cells 3T3_k01,3T3_s01,...] [--repeats 1]
                           [--smoke]
Fits cells of the shipped cohort with the config's fit options and prints a markdown table
of medians per scene: multistart time, profile time, total, objective evaluations, and the
cost of one evaluation. The machine is shared and noisy: compare two versions of the code in
one run (``PYTHONPATH=<other tree>/src python bench/bench_fit.py``), as ratios. ``--smoke``
fits one cell per scene (3T3_k01, 3T3_s01) with one short start and profiles of 2 steps a
side (the test suite runs it, so the script cannot rot).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics

from _cohort import shipped  # bench/_cohort.py
from rhofit.fit.cell import fit_cell
from rhofit.io.cells import read_cell_data

DEFAULT = "3T3_k01,zyxin_null_k02,rescue_k03,3T3_s01,3T3_s02"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", default=DEFAULT)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--smoke", action="store_true", help="two cells, a short fit")
    args = ap.parse_args()
    table, options, cells = shipped()
    if args.smoke:  # the code paths (multistart, profiles), not the cost
        args.cells, args.repeats = "3T3_k01,3T3_s01", 1
        options = dataclasses.replace(options, n_starts=1, maxfev_per_dim=20, profile_max_steps=2)
    rows = {}
    for cid in args.cells.split(","):
        record = read_cell_data(cells[cid]).record
        for _ in range(args.repeats):
            m = fit_cell(record, table, options).meta
            rows.setdefault(record.scene, []).append(m)
            print(f"{cid}: {m['status']}, {m['time_fit_s']:.2f} + {m['time_profiles_s']:.2f} s, "
                  f"{m['nfev']} evaluations", flush=True)  # fmt: skip
    print("\n| scene | cells | multistart s | profiles s | total s | evaluations | ms/eval |")
    print("|---|---|---|---|---|---|---|")
    for scene, ms in rows.items():

        def med(key, ms=ms):
            return statistics.median(m[key] for m in ms)

        per = statistics.median(1e3 * m["time_total_s"] / m["nfev"] for m in ms)
        print(f"| {scene} | {len(ms)} | {med('time_fit_s'):.2f} | {med('time_profiles_s'):.2f} "
              f"| {med('time_total_s'):.2f} | {med('nfev'):.0f} | {per:.2f} |")  # fmt: skip


if __name__ == "__main__":
    main()
