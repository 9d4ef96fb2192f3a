"""Reading a big table of marked paths: time and memory against the number of paths.

Run by hand:  python bench/bench_inputs.py [--paths 600000] [--smoke]
Writes a tidy CSV (``path_id,t_s,x_um``) of short paths (3 points each; 600,000 paths is
about 34 MB, the issue's case) to a temporary directory, reads it with
``rhofit.io.paths.read_paths`` in a fresh process per size, and prints the file's size, the
wall time of the read, the process's peak resident memory (ru_maxrss) and that peak less the
memory of a process that only imports rhofit, as a multiple of the file. Sizes: a tenth and
the whole of ``--paths``, so that the growth with the table is seen (linear: the second
time about ten times the first). ``--smoke``: 2,000 and 20,000 paths (the test suite runs it,
so the script cannot rot). The machine is shared and noisy: compare ratios of one run.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

_CHILD = """
import json, resource, sys, time
from rhofit.io.paths import read_paths
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = time.perf_counter()
df = read_paths(sys.argv[1], 25.0) if sys.argv[1] != "-" else None
wall = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"wall": wall, "peak_kb": peak, "base_kb": base,
                  "rows": 0 if df is None else len(df)}))
"""


def write_paths(path: Path, n_paths: int, seed: int = 0) -> None:
    """A tidy CSV of ``n_paths`` paths of 3 points each (0, 10, 20 s) within +-20 um."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-20.0, 20.0, n_paths)
    with path.open("w") as fh:
        fh.write("path_id,t_s,x_um\n")
        for k in range(0, n_paths, 10000):
            chunk = range(k, min(k + 10000, n_paths))
            fh.writelines(
                f"p{p},{t:g},{x[p] + 0.1 * rng.standard_normal():.3f}\n"
                for p in chunk
                for t in (0.0, 10.0, 20.0)
            )


def _read(path: str) -> dict:
    res = subprocess.run([sys.executable, "-c", _CHILD, path], capture_output=True, text=True)
    if res.returncode:
        raise RuntimeError(res.stderr[-2000:])
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", type=int, default=600_000)
    ap.add_argument("--smoke", action="store_true", help="2,000 and 20,000 paths")
    args = ap.parse_args(argv)
    sizes = (2_000, 20_000) if args.smoke else (args.paths // 10, args.paths)
    empty = _read("-")  # the memory of a process that imports rhofit and reads nothing
    print("| paths | rows | file (MB) | read (s) | peak RSS (MB) | above imports / file |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            path = Path(tmp) / f"paths_{n}.csv"
            write_paths(path, n)
            mb = path.stat().st_size / 2**20
            r = _read(str(path))
            above = (r["peak_kb"] - empty["peak_kb"]) / 1024
            print(f"| {n} | {r['rows']} | {mb:.1f} | {r['wall']:.2f} | "
                  f"{r['peak_kb'] / 1024:.0f} | {above / mb:.1f} |")  # fmt: skip


if __name__ == "__main__":
    main()
