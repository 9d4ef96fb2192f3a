"""Cost of one objective evaluation, and a checksum of its values, per objective.

Run by hand (not a test):  python bench/bench_objectives.py [--points 300] [--repeats 3]
Evaluates, along a fixed random walk from the nominal point (seeded, steps of 0.05 decades
in every non-linear coordinate), the kymograph objective of 3T3_k01, the strain-energy
objective of 3T3_s01 and the Kelvin–Voigt comparison objective of 3T3_k01, and prints the
median over the repeats of the time per evaluation and an md5 of the values of f. Two
versions of the code compared in one run (``PYTHONPATH=<other tree>/src python
bench/bench_objectives.py``, interleaved) give the speed-up as a ratio; the same checksum
means the same f to the last bit. The machine is shared and noisy: quote ratios of one run.
"""

from __future__ import annotations

import argparse
import hashlib
import statistics
import time

import numpy as np

from _cohort import shipped  # bench/_cohort.py
from rhofit.fit.cell import _objective, cell_history
from rhofit.fit.compare import _Coords, _Kymograph
from rhofit.io.cells import read_cell_data


def walk(nominal: np.ndarray, n: int, step: float = 0.05, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    x, points = nominal.copy(), []
    for _ in range(n):
        x = x + rng.normal(0.0, step, x.size)
        points.append(x.copy())
    return points


def bench(obj, n: int, repeats: int) -> tuple[float, str]:
    nominal = np.array([c.nominal for c in obj.coords.coords])[obj.nl_pos]
    points = walk(nominal, n)
    times, f = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f = [obj.evaluate(p).f for p in points]
        times.append((time.perf_counter() - t0) / n * 1e3)
    return statistics.median(times), hashlib.md5(np.array(f).tobytes()).hexdigest()[:8]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    table, options, cells = shipped()
    kym = read_cell_data(cells["3T3_k01"]).record
    energy = read_cell_data(cells["3T3_s01"]).record
    specs = table["kymograph"]
    kv = _Coords("kelvin_voigt", "kymograph", specs, len(kym.pulses),
                 specs["gamma_Pa_s_per_um2"].nominal)  # fmt: skip
    objectives = {
        "kymograph 3T3_k01": _objective(kym, table, options),
        "strain energy 3T3_s01": _objective(energy, table, options),
        "Kelvin-Voigt 3T3_k01": _Kymograph(
            kym, "kelvin_voigt", kv, options.solver_tol, cell_history(kym, options)
        ),
    }
    print("| objective | ms/eval | md5 of f |")
    print("|---|---|---|")
    for name, obj in objectives.items():
        ms, digest = bench(obj, args.points, args.repeats)
        print(f"| {name} | {ms:.3f} | {digest} |", flush=True)


if __name__ == "__main__":
    main()
