"""The fit engine's costs in one run: R, the forward solve, the compiled kernel, two fits.

Run by hand:  python bench/bench_engine.py [--against ../base] [--rounds 3]
Prints, each in µs or s and in the unit R (the median time of np.exp over 1e6 float64
values, measured in the same process; ../shared/tools/refunit.py), the medians of:
the public forward solve of the benchmark case (``simulate(..., "exact")`` of the glass
kymograph problem with 4 points x 8 times, tol 1e-5), the same through the NumPy path
(``SolverOptions(kernel=False)``), the compiled kernel called on prepared arrays, the
kernel with derivatives (not built yet: says so), and the whole fit of a seed-design
kymograph cell (3T3_k01: 10 paths x 13 marks, profiles included) and of a three-pulse
strain-energy cell (3T3_s01), reading excluded. ``--against DIR`` runs the same
measurements with the code of another checkout (``DIR/src``, e.g. a ``git worktree`` of
the commit an issue names) in alternating subprocesses, ``--rounds`` times each, and
prints both with their ratio (the machine is shared and noisy: compare ratios of one run).
``--smoke`` runs every row at a tiny size (the test suite runs it, so the script cannot rot).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def unit_r(repeats: int = 60) -> float:
    """R in s: the median time of np.exp over 1e6 float64 values (refunit.py)."""
    x = np.linspace(-5.0, 5.0, 1_000_000)
    y = np.empty_like(x)
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        np.exp(x, out=y)
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def _median_time(fn, repeats: int) -> float:
    fn()  # warm: compile or load the kernel, fill caches
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def measure(repeats: int, fits: bool, smoke: bool) -> dict[str, float | None]:
    """Seconds per row (None: not available in this version of the code)."""
    from rhofit.solvers import SolverOptions, simulate
    from rhofit.verification.bar import kymograph_problem

    pb = kymograph_problem(4, 8)
    opts = SolverOptions(tol=1e-5)
    out: dict[str, float | None] = {"R": unit_r(10 if smoke else 60)}

    def solve(o=opts):
        simulate(pb.bar, pb.protocol, pb.request, "exact", o)

    out["forward solve"] = _median_time(solve, repeats)
    try:
        from rhofit.solvers.exact import _at_rest_start, _with_start
        from rhofit.solvers.kernel import compiled, parameters
    except ImportError:  # a version without the kernel
        out["forward solve, NumPy path"] = out["forward solve"]
        out["compiled kernel"] = None
    else:
        numpy_opts = SolverOptions(tol=1e-5, kernel=False)
        out["forward solve, NumPy path"] = _median_time(lambda: solve(numpy_opts), repeats)
        t, _ = _with_start(pb.protocol, np.unique(pb.request.t_s))
        later = ~_at_rest_start(pb.bar, pb.protocol, t)
        g, pulses = parameters(pb.bar, pb.protocol)
        x, xp, kern = np.abs(pb.request.x_um), np.empty(0), compiled().bar_solve
        shp = (np.zeros((2, x.size)), np.zeros((2, 0)), np.zeros((2, 2)))
        out["compiled kernel"] = _median_time(
            lambda: kern(g, pulses, t, later, x, xp, shp, False, False, 1e-5, 1 << 18, False),
            repeats,
        )
    out["kernel with derivatives"] = None  # not built yet (issue: the fit engine, item 2)
    if fits:
        out.update(_fits(smoke))
    return out


def _fits(smoke: bool) -> dict[str, float]:
    import dataclasses

    sys.path.insert(0, str(HERE))
    from _cohort import shipped  # bench/_cohort.py
    from rhofit.fit.cell import fit_cell
    from rhofit.io.cells import read_cell_data

    table, options, cells = shipped()
    if smoke:  # one short start, no profiles: the code path, not the cost
        options = dataclasses.replace(options, n_starts=1, maxfev_per_dim=20, profiles=False)
    out = {}
    for label, cid in (("kymograph fit (3T3_k01)", "3T3_k01"), ("energy fit (3T3_s01)", "3T3_s01")):
        record = read_cell_data(cells[cid]).record
        t0 = time.perf_counter()
        fit_cell(record, table, options)
        out[label] = time.perf_counter() - t0
    return out


def _child(src: Path | None, args) -> dict:
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = str(src)
    cmd = [sys.executable, __file__, "--json", "--repeats", str(args.repeats)]
    cmd += ["--smoke"] if args.smoke else []
    cmd += [] if args.fits else ["--no-fits"]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def _fmt(sec: float | None, r: float) -> str:
    if sec is None:
        return "—"
    value = f"{sec * 1e6:.1f} µs" if sec < 0.1 else f"{sec:.2f} s"
    return f"{value} = {sec / r:.3g} R"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", type=Path, help="another checkout, run alternately")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--no-fits", dest="fits", action="store_false")
    ap.add_argument("--smoke", action="store_true")
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.smoke:
        args.repeats, args.rounds = 3, 1
    if args.json:
        print(json.dumps(measure(args.repeats, args.fits, args.smoke)))
        return
    here = HERE.parent / "src"
    runs: dict[str, list[dict]] = {"this": []}
    if args.against is not None:
        runs["other"] = []
    for _ in range(args.rounds):  # alternate the two versions, each in a fresh process
        runs["this"].append(_child(here, args))
        if args.against is not None:
            runs["other"].append(_child(args.against.resolve() / "src", args))

    def med(rows: list[dict], key: str) -> float | None:
        vals = [r[key] for r in rows if r.get(key) is not None]
        return statistics.median(vals) if vals else None

    keys = list(runs["this"][0])
    head = "| row | this |" + (" other | this/other |" if "other" in runs else "")
    print(head)
    print("|---" * (head.count("|") - 1) + "|")
    r_this = med(runs["this"], "R")
    r_other = med(runs["other"], "R") if "other" in runs else None
    for key in keys:
        a = med(runs["this"], key)
        line = f"| {key} | {_fmt(a, r_this) if key != 'R' else f'{a * 1e3:.3f} ms'} |"
        if "other" in runs:
            b = med(runs["other"], key)
            ratio = "—" if a is None or b is None else f"{a / b:.3f}"
            line += f" {_fmt(b, r_other) if key != 'R' else f'{b * 1e3:.3f} ms'} | {ratio} |"
        print(line)


if __name__ == "__main__":
    main()
