"""Issue 14's flow-back table: the seed-parameter fibre, network against the 1D bar.

Run by hand (not a test):  python bench/bench_network_flowback.py [--smoke]   (about 5 min,
one core)
c = 5.5, L = 25 um (a 50 x 20 um cell at 1 um spacing, background 1 % of the fibre), l0 =
2.5 um, sigma_act = 5 kPa over 300-1200 s (tau 70 s), record 1800 s, free ends. Prints, per
run, the inward displacement of the tracer at X = 3.5 um at 1200 s, its flow back between
1200 s and 1800 s (outwards positive), the RMS distance from the bar's paths of the tracers
outside the region (|X| = 3.5, 6, 10, 20 um, every 10 s) and the remeshing counts; the dipole
of the cable network fitted to the bar (rhofit.studies.network.fit_dipole); and the
largest distance between the remeshing-on and -off paths outside the region. ``--smoke``
runs every row on a 2.5 um lattice, the dipole fitted to 0.1 (the test suite runs it, so the
script cannot rot).
"""

from __future__ import annotations

import argparse

import numpy as np

from rhofit.models.bar import MaxwellBar
from rhofit.models.network import Activation, NetworkParameters
from rhofit.models.protocol import Pulse, StressProtocol
from rhofit.solvers import Request, SolverOptions, simulate
from rhofit.solvers.network import build_cell, run_network
from rhofit.studies.network import fit_dipole, mapping_dipole, outside_rms, scaled

X = np.array([-20.0, -10.0, -6.0, -3.5, 3.5, 6.0, 10.0, 20.0])
J = 4  # the tracer at X = 3.5 um


def _paths(bar, prot, links, remeshing=True, fix="none", material=False, spacing_um=1.0):
    p = NetworkParameters.from_bar(bar, background_E=0.01, background_eta=0.001, links=links)
    net = build_cell(p, bar.L_um, 10.0, spacing_um, (0.0,), prot,
                     Activation(bar.l0_um, material=material), fix=fix)  # fmt: skip
    try:
        run = run_network(net, 1800.0, 10.0, tracers_X_um=X, record_vertices=False,
                          remesh_every=1 if remeshing else 2**62)  # fmt: skip
    except Exception as err:  # noqa: BLE001 - a row of the table says why
        parts = str(err).split(":")  # "network: what happened: details"
        return None, (parts[1] if len(parts) > 1 else parts[0])[:60]
    x = run.tracers.pivot(index="t_s", columns="tracer", values="x_um").to_numpy()
    ops = {k: v for k, v in run.stats.items() if v}
    return x, ops


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="2.5 um lattice, dipole to 0.1")
    args = ap.parse_args(argv)
    spacing, xatol = (2.5, 0.1) if args.smoke else (1.0, 0.01)
    bar = MaxwellBar("glass", E_Pa=2300.0, eta_Pa_s=6.8e6, gamma_Pa_s_per_um2=3e4, L_um=25.0,
                     l0_um=2.5)  # fmt: skip
    prot = StressProtocol(0.0, (Pulse(300.0, 1200.0, 5000.0, 70.0, 70.0),))
    t = np.arange(0.0, 1805.0, 10.0)
    sol = simulate(bar, prot, Request(t_s=t[1:], x_um=X), "exact",
                   SolverOptions(tol=1e-6, max_modes=8192, strict=False))  # fmt: skip
    cont = X + np.vstack([np.zeros(len(X)), sol.displacement_um])
    i1200, i1800 = int(np.flatnonzero(t == 1200.0)[0]), int(np.flatnonzero(t == 1800.0)[0])
    fit = fit_dipole(bar, prot, X, cont, 1800.0, 20.0, spacing, 0.01, 0.001, 10.0, "cable",
                     xatol=xatol)  # fmt: skip
    F0 = mapping_dipole(bar, prot, 20.0, spacing)
    print(f"fitted dipole: {fit.scale:.3f} x sigma_act A_f = {fit.F0_pN:.0f} pN "
          f"(mapping {F0:.0f} pN), RMS {fit.rms_um:.3f} um, {fit.n_runs} runs")  # fmt: skip
    weak = scaled(prot, fit.scale)
    rows = [("1D continuum, free ends", cont, {})]
    cases = [
        ("spring network, mapping F0", prot, "spring", True, "none", False),
        ("cable, remeshing on, mapping F0", prot, "cable", True, "none", False),
        ("cable, remeshing off, mapping F0", prot, "cable", False, "none", False),
        ("cable, remeshing on, fitted F0", weak, "cable", True, "none", False),
        ("cable, remeshing off, fitted F0", weak, "cable", False, "none", False),
        ("cable, remeshing off, fibre ends held, fitted F0", weak, "cable", False, "fibre_ends",
         False),
        ("cable, material region, remeshing on, fitted F0", weak, "cable", True, "none", True),
        ("cable, material region, remeshing off, fitted F0", weak, "cable", False, "none", True),
    ]  # fmt: skip
    for name, pr, links, remeshing, fix, material in cases:
        x, ops = _paths(bar, pr, links, remeshing, fix, material, spacing)
        rows.append((name, x, ops))
    print("| run | inward at 1200 s (um) | flow-back (um) | RMS outside (um) | remeshing |")
    print("|---|---|---|---|---|")
    paths = {}
    for name, x, ops in rows:
        if x is None:
            print(f"| {name} | - | - | - | failed: {ops} |")
            continue
        paths[name] = x
        inward = X[J] - x[i1200, J]
        back = x[i1800, J] - x[i1200, J]
        rms = outside_rms(x, cont, X, bar.l0_um)
        print(f"| {name} | {inward:.2f} | {back:+.2f} | {rms:.2f} | {ops} |")
    out = np.abs(X) > bar.l0_um
    for a, b in (("mapping F0", "mapping F0"), ("fitted F0", "fitted F0")):
        on, off = f"cable, remeshing on, {a}", f"cable, remeshing off, {b}"
        if on in paths and off in paths:
            d = np.abs(paths[on] - paths[off])[:, out].max()
            print(f"remeshing on - off ({a}): largest distance outside the region {d:.3f} um")


if __name__ == "__main__":
    main()
