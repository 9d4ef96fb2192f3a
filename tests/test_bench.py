"""The benchmark scripts cannot rot: every one imports and runs at a smoke size.

The benchmarks (bench/) are run by hand and their numbers go into docs/; here they run with
tiny sizes (``--smoke``: a cell or two, short fits, coarse lattices) so that a renamed
function or a changed interface fails the suite, not the next person who measures. The
smoke sizes measure nothing: the tests check the shape and sense of the output.
"""

import ast
import importlib.util
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"
SCRIPTS = sorted(p for p in BENCH.glob("bench_*.py"))


def _run(script: str, *args: str) -> str:
    res = subprocess.run(
        [sys.executable, str(BENCH / script), *args], capture_output=True, text=True, timeout=600
    )
    assert res.returncode == 0, res.stderr[-3000:]
    return res.stdout


def _table(out: str) -> list[list[str]]:
    """The body rows of the markdown table in ``out``, as lists of stripped cells."""
    lines = [line.strip() for line in out.splitlines() if line.startswith("|")]
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in lines]
    return [r for r in rows[1:] if not all(set(c) <= {"-"} for c in r)]


def _number(cell: str) -> float:
    """The leading number of a table cell ("0.26 ms", "37%", "+0.77")."""
    m = re.match(r"[-+]?\d+(\.\d*)?(e[-+]?\d+)?", cell)
    assert m, f"not a number: {cell!r}"
    return float(m.group(0))


@pytest.mark.parametrize("path", SCRIPTS, ids=[p.name for p in SCRIPTS])
def test_every_bench_script_imports(path, monkeypatch):
    """Its module loads (the names it imports from rhofit exist) and it has a main."""
    monkeypatch.syspath_prepend(str(BENCH))  # bench/_cohort.py
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert callable(module.main)


@pytest.mark.slow
def test_bench_engine_smoke():
    """Every row of the engine benchmark is measured (the kernel with derivatives is not
    built: its row says so), each in s and R."""
    out = _run("bench_engine.py", "--smoke")
    rows = {line.split("|")[1].strip(): line for line in out.splitlines()[2:] if "|" in line}
    assert set(rows) == {
        "R", "forward solve", "forward solve, NumPy path", "compiled kernel",
        "kernel with derivatives", "kymograph fit (3T3_k01)", "energy fit (3T3_s01)",
    }  # fmt: skip
    for name, line in rows.items():
        if name not in ("R", "kernel with derivatives"):
            assert " R |" in line, line
    assert "—" in rows["kernel with derivatives"]


@pytest.mark.slow
def test_bench_objectives_smoke():
    """The objectives' walk: an md5 of f and a time per evaluation for each objective."""
    out = _run("bench_objectives.py", "--points", "3", "--repeats", "1")
    assert out.count("|") > 10 and "kymograph" in out


@pytest.mark.slow
def test_bench_energy_multistart_smoke():
    """Both multistarts on 3T3_s01: evaluations, seconds and their ratios, best f and the
    spread of the starts, every one finite and the ratios those of the columns."""
    out = _run("bench_energy_multistart.py", "--smoke")
    (row,) = _table(out)
    assert row[0] == "3T3_s01" and len(row) == 11, row
    n11, n7, ratio, s11, s7, s_ratio, f11, f7, d11, d7 = map(float, row[1:])
    assert all(math.isfinite(v) for v in (ratio, s_ratio, f11, f7, d11, d7))
    assert n11 > 0 and n7 > 0 and n11 == int(n11) and n7 == int(n7)
    assert ratio == pytest.approx(n11 / n7, abs=0.051)
    assert s11 >= 0 and s7 >= 0 and s_ratio > 0 and d11 >= 0 and d7 >= 0  # s: to 0.1


@pytest.mark.slow
def test_bench_fit_smoke():
    """One cell per scene fitted, its profiles run, and a row per scene in the table whose
    total holds the multistart and the profiles."""
    out = _run("bench_fit.py", "--smoke")
    for cid in ("3T3_k01", "3T3_s01"):
        assert re.search(rf"^{cid}: .+, [\d.]+ \+ [\d.]+ s, \d+ evaluations$", out, re.M), out
    rows = {r[0]: [float(c) for c in r[1:]] for r in _table(out)}
    assert set(rows) == {"kymograph", "strain_energy"}
    for cells, fit_s, profiles_s, total_s, nfev, ms in rows.values():
        assert cells == 1 and nfev > 0 and fit_s > 0 and profiles_s > 0
        assert total_s >= fit_s + profiles_s - 0.02  # rounding to 0.01 s
        assert ms == pytest.approx(1e3 * total_s / nfev, rel=0.1, abs=0.01)  # total to 0.01 s


@pytest.mark.slow
def test_bench_interval_calibration_smoke(tmp_path):
    """A fresh cohort of 2 + 2 cells drawn, fitted and compared with its truth: the recovery
    table, a coverage line per condition and the intervals written beside the cohort."""
    out = _run("bench_interval_calibration.py", "--smoke", "--out", str(tmp_path))
    assert f"4 cells under {tmp_path}" in out
    rows = _table(out)
    assert rows and {r[0] for r in rows} <= {"3T3", "zyxin_null"}
    for r in rows:
        n, total = map(int, r[2].split("/"))
        assert 0 < n <= total == 2, r
        assert 0 <= _number(r[4]) <= 100 and math.isfinite(_number(r[3])), r
    for cond in ("3T3", "zyxin_null"):
        assert re.search(rf"^{cond}: all pairs \d+, coverage [\d.]+%", out, re.M), out
    assert re.search(r"^rho: median [\d.]+ .*misfit in \d+/4 cells", out, re.M), out
    res = pd.read_parquet(tmp_path / "intervals.parquet")
    assert set(res.condition) == {"3T3", "zyxin_null"} and res.cell_id.nunique() == 4
    assert (res.truth > 0).all() and (res.kind == "combination").all()


@pytest.mark.slow
def test_bench_model_confusion_smoke(tmp_path):
    """A cell per rheology, each fitted with every model on two processes: the confusion
    table's shares of each row sum to 1, the true model's weight is a probability, and the
    table written holds every (cell, model) once with one winner per cell."""
    models = ["elastic", "kelvin_voigt", "sls", "maxwell"]
    out = _run("bench_model_confusion.py", "--smoke", "--jobs", "2",
               "--out", str(tmp_path / "confusion.parquet"))  # fmt: skip
    confusion, weights = out.split("median Akaike weight of the true model:")
    lines = confusion.strip().splitlines()
    assert lines[1].split() == ["model", *models] and lines[2].split() == ["truth"]
    share = {ln.split()[0]: [float(v) for v in ln.split()[1:]] for ln in lines[3:]}
    assert list(share) == models
    for row in share.values():
        assert len(row) == 4 and sum(row) == pytest.approx(1.0) and min(row) >= 0
    weight = {ln.split()[0]: float(ln.split()[1]) for ln in weights.strip().splitlines()[1:]}
    assert list(weight) == models and all(0 < w <= 1 for w in weight.values())
    df = pd.read_parquet(tmp_path / "confusion.parquet")
    assert len(df) == 16 and not df.duplicated(["cell_id", "model"]).any()
    assert (df.groupby("cell_id").best.sum() == 1).all()
    assert df.groupby("cell_id").weight.sum().to_numpy() == pytest.approx(np.ones(4))


@pytest.mark.slow
def test_bench_model_intervals_smoke():
    """Two Kelvin-Voigt cells fitted with Wald and with profile intervals: a coverage and
    width per quantity and method, the cost per method (profiles take more evaluations than
    the Wald Hessian), the pooled coverage a share."""
    out = _run("bench_model_intervals.py", "--smoke")
    assert out.startswith("kelvin_voigt: 2 cells, seed 2027")
    summary, rest = out.split("per cell (median):")
    lines = summary.strip().splitlines()
    assert lines[2].split() == ["method", *["profile", "wald"] * 4]
    quantities = {ln.split()[0]: [float(v) for v in ln.split()[1:]] for ln in lines[4:]}
    assert {"E_Pa", "eta_Pa_s", "tau_s", "gamma_Pa_s_per_um2"} <= set(quantities)
    for name, (n_p, n_w, cov_p, cov_w, *_) in quantities.items():
        assert n_p == n_w == 2 and 0 <= cov_p <= 1 and 0 <= cov_w <= 1, name
    cost = {ln.split()[0]: [float(v) for v in ln.split()[1:]] for ln in
            rest.split("coverage of every")[0].strip().splitlines()[2:]}  # fmt: skip
    assert set(cost) == {"profile", "wald"}
    assert cost["profile"][2] > cost["wald"][2] > 0  # nfev_intervals
    pooled = ast.literal_eval(re.search(r"pooled: (\{.*\})", out).group(1))
    assert set(pooled) == {"profile", "wald"} and all(0 <= v <= 1 for v in pooled.values())
    assert "statuses: {" in out


@pytest.mark.slow
def test_bench_network_smoke():
    """The network target on a coarse lattice, cable and spring links: steps taken, a time
    per step, and a share of it in the remeshing (not 0: the timer still wraps the solver's
    remesh)."""
    out = _run("bench_network.py", "--smoke")
    rows = {r[0]: r[1:] for r in _table(out)}
    assert set(rows) == {"cable", "spring"}
    for vertices, steps, med, low, ms, share in rows.values():
        assert int(vertices) > 100 and int(steps) > 100
        assert float(med) >= float(low) >= 0 and float(ms) > 0
        assert 0 < _number(share) < 100


@pytest.mark.slow
def test_bench_network_flowback_smoke():
    """Issue 14's table on a coarse lattice: the dipole fitted within its bounds, every run
    a row (none failed), the continuum's own distance 0, and the remeshing comparisons."""
    out = _run("bench_network_flowback.py", "--smoke")
    m = re.search(r"fitted dipole: ([\d.]+) x sigma_act A_f = (\d+) pN \(mapping (\d+) pN\), "
                  r"RMS ([\d.]+) um, (\d+) runs", out)  # fmt: skip
    assert m, out
    scale, F0, F0_map, rms, runs = map(float, m.groups())
    assert 0.05 <= scale <= 1.5 and F0 == pytest.approx(scale * F0_map, rel=0.01, abs=1)
    assert rms > 0 and runs >= 3
    rows = {r[0]: r[1:] for r in _table(out)}
    assert len(rows) == 9 and "1D continuum, free ends" in rows
    assert not any("failed" in r[3] for r in rows.values()), out
    for name, (inward, back, rms_out, _) in rows.items():
        assert all(math.isfinite(_number(v)) for v in (inward, back, rms_out)), name
    assert _number(rows["1D continuum, free ends"][0]) > 0  # the activation pulls inwards
    assert _number(rows["1D continuum, free ends"][2]) == 0
    assert out.count("remeshing on - off") == 2


@pytest.mark.slow
def test_bench_solvers_smoke():
    """Every problem, solver and target a row; the exact solver reaches both targets on both
    problems, and a reached target's error is below it."""
    out = _run("bench_solvers.py", "--smoke")
    rows = _table(out)
    solvers = ("exact", "fe-bdf2", "fe-bdf1", "seed")
    assert [tuple(r[:3]) for r in rows] == [
        (p, s, t) for p in ("kymograph", "strain_energy") for s in solvers
        for t in ("1e-04", "1e-06")
    ]  # fmt: skip
    for _, solver, target, resolution, err, med, low in rows:
        if solver == "exact":
            assert "modes" in resolution
        if resolution != "not reached in the sweep":
            assert float(err) <= float(target) and _number(med) >= _number(low) > 0


@pytest.mark.slow
def test_bench_inputs_smoke():
    """Both sizes read, every row of the file's paths; the larger file about ten times the
    rows; the numbers finite and positive."""
    out = _run("bench_inputs.py", "--smoke")
    rows = _table(out)
    assert [int(r[0]) for r in rows] == [2000, 20000]
    assert [int(r[1]) for r in rows] == [6000, 60000]
    for r in rows:
        assert all(math.isfinite(_number(v)) and _number(v) > 0 for v in r[2:5])


@pytest.mark.slow
def test_bench_repairs_smoke():
    """Two shipped cells fitted; the totals line counts them, the restarts and the time."""
    out = _run("bench_repairs.py", "--smoke")
    assert out.startswith("shipped cohort: 2 cells, n_starts 1, max_repairs 3"), out
    assert re.search(r"^repaired \d/2 cells \(\d+ restarts\); a better point left in \d", out, re.M)
    assert re.search(r"misfit \d/2; fit time median [\d.]+ s", out), out


@pytest.mark.slow
def test_bench_misfit_smoke():
    """Own-model cells of both scenes and their artefacts fitted: a table row per scene,
    marking and variant, and the false-positive lines."""
    out = _run("bench_misfit.py", "--smoke")
    rows = _table(out)
    variants = {(r[0], r[2]) for r in rows}
    assert {("kymograph", "clean"), ("kymograph", "mark"), ("strain_energy", "step"),
            ("strain_energy", "frame"), ("strain_energy", "drift")} <= variants  # fmt: skip
    assert re.search(r"^all own-model cells: \d+/4 = [\d.]+%, 95 % upper bound", out, re.M), out


@pytest.mark.slow
def test_bench_widening_smoke():
    """Own-model cells of both scenes and the errors their model lacks fitted: a table row
    per scene and variant with the coverage columns."""
    out = _run("bench_widening.py", "--smoke")
    rows = _table(out)
    assert {(r[0], r[1]) for r in rows} == {("kymograph", "own"), ("kymograph", "hand"),
                                           ("strain_energy", "own"),
                                           ("strain_energy", "wander")}  # fmt: skip
    assert all(len(r) == 11 for r in rows), rows
