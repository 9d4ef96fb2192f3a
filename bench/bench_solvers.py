"""Time per forward solve of each solver at the resolution that reaches 1e-4 and 1e-6.

Run by hand (not a test):  python bench/bench_solvers.py [--smoke]
Prints a markdown table for the README: the coarsest resolution of a sweep that reaches the
target relative error on each problem, and the median and minimum of 30 timed solves there
(the machine is shared and noisy: compare ratios within one run). ``--smoke`` sweeps a few
coarse resolutions (most finite-element rows: not reached) and times 2 solves (the test
suite runs it, so the script cannot rot).
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

from rhofit.solvers import SolverOptions, simulate
from rhofit.verification.bar import kymograph_problem, relative_error, strain_energy_problem

TARGETS = (1e-4, 1e-6)
REPEATS = 30


def _time(problem, solver, opts, repeats=REPEATS):
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        simulate(problem.bar, problem.protocol, problem.request, solver, opts)
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), float(np.min(ts))


def _candidates(solver, smoke=False):
    if solver == "exact":
        return [SolverOptions(tol=10.0**-k) for k in range(3, 8 if smoke else 11)]
    ns = (24, 48) if smoke else (24, 48, 96, 192, 384, 768, 1536)
    dts = (20.0, 10.0) if smoke else (20.0, 10.0, 5.0, 2.5, 1.25, 0.625, 0.3125, 0.15625)
    return [
        SolverOptions(n_elements=n, dt_s=dt, grade=False) for n, dt in itertools.product(ns, dts)
    ]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="a short sweep, 2 timed solves")
    args = ap.parse_args(argv)
    repeats = (2, 2) if args.smoke else (REPEATS, 7)  # exact, the others
    print("| problem | solver | target | resolution | error | median | min |")
    print("|---|---|---|---|---|---|---|")
    for problem in (kymograph_problem(), strain_energy_problem()):
        ref = simulate(
            problem.bar, problem.protocol, problem.request, "exact", SolverOptions(tol=1e-11)
        )
        for solver in ("exact", "fe-bdf2", "fe-bdf1", "seed"):
            # one cheap pass to find, for each target, the fastest run that reaches it
            found = {}
            for opts in _candidates(solver, args.smoke):
                t0 = time.perf_counter()
                sol = simulate(problem.bar, problem.protocol, problem.request, solver, opts)
                cost = time.perf_counter() - t0
                err = relative_error(problem, sol, ref)
                for target in TARGETS:
                    if err <= target and (target not in found or cost < found[target][2]):
                        found[target] = (opts, err, cost, sol.info.get("resolution", ""))
                if cost > 3.0:
                    break
            for target in TARGETS:
                if target not in found:
                    print(
                        f"| {problem.name} | {solver} | {target:.0e} | not reached in the "
                        "sweep | | | |"
                    )
                    continue
                opts, err, _, res = found[target]
                med, low = _time(problem, solver, opts, repeats[solver != "exact"])
                print(
                    f"| {problem.name} | {solver} | {target:.0e} | {res} | {err:.1e} | "
                    f"{med * 1e3:.2f} ms | {low * 1e3:.2f} ms |"
                )


if __name__ == "__main__":
    main()
