"""Time of the issue's network target: a 50 x 20 um cell at 1 um spacing for 1800 s.

Run by hand (not a test):  python bench/bench_network.py [repeats] [--smoke]
One fibre along the cell, the seed's 3T3 continuum values (E 2.3 kPa, eta 6.8 MPa s,
gamma 3e4 Pa s/um^2) with the 1D bar's factor c = 5.5, one activation of 900 s at 5 kPa,
for the seed's cable links and their spring twin. Prints the median and minimum wall time
of the repeats (one core; the machine is shared and noisy: compare ratios within one run),
the steps taken and the time per step, and how much of it the remeshing takes.
``--smoke`` runs the same cell at 2.5 um spacing, once per link type (the test suite runs
it, so the script cannot rot).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import rhofit.solvers.network as run_module
from rhofit.models.network import Activation, NetworkParameters
from rhofit.models.protocol import Pulse, StressProtocol
from rhofit.solvers.network import build_cell, run_network


def measure(repeats: int = 3, spacing_um: float = 1.0) -> None:
    """Print the table: ``repeats`` runs per link type at ``spacing_um``."""
    prot = StressProtocol(0.0, (Pulse(300.0, 1200.0, 5000.0, 70.0, 70.0),))
    print("| links | vertices | steps | wall median (s) | wall min (s) | ms/step | remesh share |")
    print("|---|---|---|---|---|---|---|")
    for links in ("cable", "spring"):
        walls, remesh_time = [], []
        for _ in range(repeats):
            params = NetworkParameters(2300.0, 6.8e6, 3e4, c=5.5, background_E=0.01,
                                       background_eta=0.001, links=links)  # fmt: skip
            net = build_cell(params, 25.0, 10.0, spacing_um, (0.0,), prot, Activation(2.5))
            spent = [0.0]
            inner = run_module.remesh

            def timed(n, _inner=inner, _spent=spent):
                t0 = time.perf_counter()
                out = _inner(n)
                _spent[0] += time.perf_counter() - t0
                return out

            run_module.remesh = timed
            try:
                run = run_network(net, 1800.0, 10.0, record_vertices=False)
            finally:
                run_module.remesh = inner
            walls.append(run.wall_s)
            remesh_time.append(spent[0] / run.wall_s)
        n_v = int(net.mesh.alive.sum())
        med = float(np.median(walls))
        print(f"| {links} | {n_v} | {run.n_steps} | {med:.1f} | {min(walls):.1f} | "
              f"{1e3 * med / run.n_steps:.2f} | {np.median(remesh_time):.0%} |")  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("repeats", type=int, nargs="?", default=3)
    ap.add_argument("--smoke", action="store_true", help="2.5 um spacing, one repeat")
    args = ap.parse_args(argv)
    if args.smoke:
        measure(1, 2.5)
    else:
        measure(args.repeats)


if __name__ == "__main__":
    main()
