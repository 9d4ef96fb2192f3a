"""Can the seed's design tell the rheologies apart? A confusion table of the comparison.

Run by hand (not a test):  python bench/bench_model_confusion.py [--cells 6] [--jobs 2] [--smoke]
Synthetic kymograph cells are drawn from each rheology with the seed's design (10 marked
paths x 13 points over 2700 s, light 600-1500 s, marking errors 0.1 um = 1 px, L 20-30 um,
l0 2.5 um) and the seed's 3T3 values around which each cell's parameters scatter by 0.15
decades, after the history of the config's kymograph cells (infinite: long adhered); every
cell is fitted with every model (rhofit.fit.compare) with the config's fit options (2 starts,
no profiles) and that same history, and the winner by AICc is counted. Prints the confusion
table (rows: the model drawn from; columns: the share of cells each model wins) and the
median Akaike weight of the true model. ``--record-s``, ``--points`` and ``--history-s``
change the design (a longer record, more marks per path, a finite history). ``--smoke`` draws
one cell per rheology and fits it with one short start (the test suite runs it, so the
script cannot rot).
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from rhofit.fit.cell import fit_cell
from rhofit.fit.compare import compare_cell
from rhofit.fit.optimize import fit_options
from rhofit.fit.record import CellRecord
from rhofit.io.parameter_table import read_parameter_table
from rhofit.models.protocol import Pulse, StressProtocol
from rhofit.models.rheology import make_bar
from rhofit.solvers import Request, SolverOptions, simulate
from rhofit.studies.synth import ar1_errors

ROOT = Path(__file__).resolve().parents[1]
MODELS = ("elastic", "kelvin_voigt", "sls", "maxwell")
#: the seed's 3T3 values; the solids' viscosities give retardation times of ~10 min
TRUTH = {
    "elastic": {"E_Pa": 2300.0},
    "kelvin_voigt": {"E_Pa": 2300.0, "eta_Pa_s": 1.4e6},
    "sls": {"E_Pa": 2300.0, "eta_Pa_s": 6.8e6, "E_inf_Pa": 700.0},
    "maxwell": {"E_Pa": 2300.0, "eta_Pa_s": 6.8e6},
}


def draw_cell(
    rheology: str, i: int, seed: int, record_s: float = 2700.0, points: int = 13,
    history_s: float = math.inf,
) -> CellRecord:  # fmt: skip
    """One synthetic kymograph cell drawn from ``rheology`` (module docstring)."""
    return draw_cell_and_truth(rheology, i, seed, record_s, points, history_s)[0]


def draw_cell_and_truth(
    rheology: str, i: int, seed: int, record_s: float = 2700.0, points: int = 13,
    history_s: float = math.inf, rho: float = 0.0,
) -> tuple[CellRecord, dict]:  # fmt: skip
    """:func:`draw_cell` and the physical parameters it was drawn with; ``rho``: the AR(1)
    correlation of the marking errors along each path (0: independent, the same draws)."""
    rng = np.random.default_rng([seed, MODELS.index(rheology), i])
    moduli = {k: v * 10 ** rng.normal(0, 0.15) for k, v in TRUTH[rheology].items()}
    L = float(np.round(rng.uniform(20.0, 30.0), 1))
    bar = make_bar(rheology, "glass", gamma_Pa_s_per_um2=3e4, L_um=L, l0_um=2.5, **moduli)
    sa = 5000.0 * 10 ** rng.normal(0, 0.15)
    prot = StressProtocol(0.1 * sa, (Pulse(600.0, 1500.0, sa, 60.0, 120.0),), history_s)
    half = 5
    d = 3.5 + (L - 5.5) * (np.arange(half) + rng.uniform(0.1, 0.9, half)) / half
    X = np.concatenate([-d[::-1], d])
    t = np.unique(np.round(np.linspace(0.0, record_s, points) / 10.0) * 10.0)
    u = simulate(bar, prot, Request(t_s=t, x_um=X), "exact", SolverOptions(tol=1e-9))
    rows = [
        pd.DataFrame({"path_id": f"p{j:02d}", "t_s": t,
                      "x_um": X[j] + u.displacement_um[:, j] + ar1_errors(rng, t.size, 0.1, rho)})
        for j in range(X.size)
    ]  # fmt: skip
    table = pd.concat(rows, ignore_index=True)
    record = CellRecord(
        f"{rheology}_{i:02d}", rheology, "kymograph", L, 2.5, ((600, 1500),), table,
        history_s=history_s,
    )  # fmt: skip
    truth = moduli | {"gamma_Pa_s_per_um2": 3e4, "sigma_act_Pa": sa, "sigma_out_Pa": 0.1 * sa,
                      "sigma_rel_Pa": 0.0, "tau_act_s": 60.0, "tau_rel_s": 120.0}  # fmt: skip
    return record, truth


#: the fit options of ``one`` beyond the config's
FIT = {"n_starts": 2, "profiles": False}
#: those of ``--smoke``: the code paths, not the confusion
SMOKE_FIT = {"n_starts": 1, "profiles": False, "maxfev_per_dim": 20}


def one(args) -> pd.DataFrame:
    rheology, i, seed, record_s, points, history_s, fit = args
    specs = read_parameter_table(ROOT / "config" / "parameters.tsv")
    rec = draw_cell(rheology, i, seed, record_s, points, history_s)
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["fit"]
    opts = replace(fit_options(cfg), **fit)
    mx = fit_cell(rec, specs, opts)
    table = compare_cell(
        rec, specs, opts, mx.meta, mx.curves, MODELS, maxwell_parameters=mx.parameters
    ).table
    return table.assign(truth=rheology)


def run_cells(fun, tasks: list, jobs: int = 1, out: Path | None = None) -> pd.DataFrame:
    """``fun`` of every task (one cell's table each), on ``jobs`` processes, concatenated;
    written to ``out`` (parquet) if given."""
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as pool:
            tables = list(pool.map(fun, tasks))
    else:
        tables = [fun(t) for t in tasks]
    df = pd.concat(tables, ignore_index=True)
    if out:
        df.to_parquet(out)
    return df


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=6, help="cells per rheology")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None, help="parquet of every cell's table")
    ap.add_argument("--record-s", type=float, default=2700.0, help="record length (s)")
    ap.add_argument("--points", type=int, default=13, help="marks per path")
    ap.add_argument("--history-s", type=float, default=math.inf,
                    help="history of the background stress before the record (s)")  # fmt: skip
    ap.add_argument("--models", default=",".join(MODELS), help="rheologies drawn from")
    ap.add_argument("--smoke", action="store_true", help="one cell per rheology, short fits")
    args = ap.parse_args()
    fit = SMOKE_FIT if args.smoke else FIT
    if args.smoke:
        args.cells = 1
    tasks = [
        (m, i, args.seed, args.record_s, args.points, args.history_s, fit)
        for m in args.models.split(",") for i in range(args.cells)
    ]  # fmt: skip
    df = run_cells(one, tasks, args.jobs, args.out)
    wins = df[df.best].groupby(["truth", "model"]).size().unstack(fill_value=0)
    drawn = [m for m in MODELS if m in set(df.truth)]
    share = wins.div(wins.sum(axis=1), axis=0).reindex(index=drawn, columns=MODELS).fillna(0)
    own = df[df.model == df.truth].groupby("truth").weight.median().reindex(drawn)
    print("confusion (rows: drawn from; columns: share of cells won, by AICc)")
    print(share.round(2).to_string())
    print("\nmedian Akaike weight of the true model:")
    print(own.round(3).to_string())


if __name__ == "__main__":
    main()
