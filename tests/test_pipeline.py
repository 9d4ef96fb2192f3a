"""The pipeline end to end on the tiny .test configuration, plus a dry run and the lint of the
full configuration. Checks the produced tables, not only that files exist."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rhofit.fit.profiles import interval_threshold

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = [sys.executable, "-m", "snakemake"]


def _tiny(tmp_path: Path) -> Path:
    """A copy of .test/ with its paths made absolute (the run happens in tmp_path)."""
    (tmp_path / "config").mkdir()
    cfg = (ROOT / ".test/config/config.yaml").read_text().replace("../", f"{ROOT}/")
    (tmp_path / "config/config.yaml").write_text(cfg)
    sheet = (ROOT / ".test/config/cells.tsv").read_text().replace("../", f"{ROOT}/")
    (tmp_path / "config/cells.tsv").write_text(sheet)
    return tmp_path


def _run(workdir: Path, *args: str) -> subprocess.CompletedProcess:
    cmd = SNAKEMAKE + ["-s", str(ROOT / "Snakefile"), "--directory", str(workdir), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=1800)


def test_the_tiny_sheet_is_a_subset_of_the_shipped_one():
    """.test/config/cells.tsv copies rows of the shipped sheet (paths relative to .test/)."""

    def rows(path, prefix=""):
        lines = [ln for ln in path.read_text().splitlines() if not ln.startswith("#")]
        return {ln.split("\t")[0]: ln.replace(prefix, "") for ln in lines[1:]}

    full = rows(ROOT / "data/synthetic/cells.tsv")
    tiny = rows(ROOT / ".test/config/cells.tsv", prefix="../")
    assert len(tiny) == 8
    for cell_id, line in tiny.items():
        assert line == full[cell_id], cell_id


def test_lint_and_dry_run_of_the_full_configuration():
    lint = subprocess.run(SNAKEMAKE + ["--lint"], cwd=ROOT, capture_output=True, text=True)
    assert lint.returncode == 0, lint.stdout + lint.stderr
    dry = subprocess.run(SNAKEMAKE + ["-n", "--forceall"], cwd=ROOT, capture_output=True, text=True)
    assert dry.returncode == 0, dry.stdout + dry.stderr
    for rule in ("fit", "pool", "figure_boxplots", "recovery"):
        assert rule in dry.stdout


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    work = _tiny(tmp_path_factory.mktemp("pipeline"))
    proc = _run(work, "--cores", "2")
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    return work


def test_parameters_table(tiny_run):
    df = pd.read_parquet(tiny_run / "results/parameters.parquet")
    cols = [
        "cell_id",
        "condition",
        "scene",
        "parameter",
        "value",
        "ci_low",
        "ci_high",
        "identifiability",
        "unit",
        "truth",
    ]
    assert set(cols) <= set(df.columns)
    assert df.cell_id.nunique() == 8
    assert set(df.condition) == {"3T3", "zyxin_null", "rescue", "kv_control"}
    kym = df[df.scene == "kymograph"]
    e = kym[kym.parameter == "E_Pa"]
    assert (e.identifiability == "structurally_non_identifiable").all()
    s = kym[kym.parameter == "sigma_act_Pa"]
    np.testing.assert_allclose(s.value, 5000.0)  # the scale choice of the config
    assert df.value.notna().all()
    assert ((df.value > 0) | (df.identifiability == "fixed")).all()  # sigma_rel = 0, fixed
    ident = df[df.identifiability == "identifiable"]
    assert len(ident) > 20
    assert ((ident.ci_low <= ident.value) & (ident.value <= ident.ci_high)).all()
    energy = df[(df.scene == "strain_energy") & (df.parameter == "tau_s")].iloc[0]
    assert energy.ci_low <= energy.truth <= energy.ci_high


def test_fits_recovery_and_figures(tiny_run):
    fits = pd.read_parquet(tiny_run / "results/fits.parquet")
    assert len(fits) == 8 and fits.status.str.len().gt(0).all()
    # the marking noise of the cohort is one pixel, 0.1 um
    assert (fits.noise_sd.between(0.07, 0.14) | (fits.scene == "strain_energy")).all()
    # the profiles' small-sample threshold, from each cell's points and fitted values
    for row in fits.itertuples():
        expected = interval_threshold(0.95, row.n_points, row.n_parameters)
        assert row.interval_threshold == pytest.approx(expected) and expected > 3.84
    assert {"error_model", "rho", "misfit", "signal_p", "loglik"} <= set(fits.columns)
    assert (tiny_run / "results/fits.md").read_text().startswith("# How the fits ended")
    res = pd.read_parquet(tiny_run / "results/fits/3T3_k01.residuals.parquet")
    assert {"path_id", "t_s", "residual_um", "whitened_um"} <= set(res.columns)
    rec = pd.read_parquet(tiny_run / "results/recovery.parquet")
    assert {"median_rel_error", "coverage", "coverage_all", "n_cells"} <= set(rec.columns)
    assert "(unconditional)" in (tiny_run / "results/recovery.md").read_text()
    for name in (
        "boxplots_parameters",
        "boxplots_combinations",
        "flow",
        "zyxin_null_stiffening",
        "kymographs/3T3_k01",
        "strain_energy/3T3_s01",
    ):
        png = tiny_run / "results/figures" / f"{name}.png"
        assert png.stat().st_size > 20_000, name
        assert png.with_suffix(".svg").is_file()
    flow = pd.read_parquet(tiny_run / "results/flow.parquet")
    after = flow[(flow.window == "after") & (flow.source == "fit")]
    wt = after[after.condition != "zyxin_null"].inflow_nm_per_s
    mut = after[after.condition == "zyxin_null"].inflow_nm_per_s
    assert wt.mean() < 0 < mut.mean()  # reversal in wild type, none in zyxin-null
    assert (tiny_run / "results/verification/summary.md").is_file()
    # the boxplots' tests as a table: three condition pairs per quantity, Holm corrected
    tests = pd.read_parquet(tiny_run / "results/condition_tests.parquet")
    assert {"parameter", "condition_a", "condition_b", "U", "p", "p_holm"} <= set(tests.columns)
    assert (tests.groupby("parameter").size() == 3).all()
    assert (tests.p_holm >= tests.p).all() and (tests.p_holm <= 1).all()


def test_the_rheology_comparison_and_its_control(tiny_run):
    """The comparison's tables, report and figures; the Kelvin-Voigt control (a synthetic
    cell drawn from a solid) is won by its own model, which finds its truth, while its
    Maxwell fit carries no truth into the recovery and stays out of the conditions' tests."""
    res = tiny_run / "results"
    table = pd.read_parquet(res / "model_comparison.parquet")
    assert set(table.model) == {"elastic", "kelvin_voigt", "maxwell"}
    assert table.cell_id.nunique() == 7  # the kymograph cells
    best = table[table.best].set_index("cell_id").model
    assert best["kv_control_k01"] == "kelvin_voigt"
    conf = pd.read_parquet(res / "model_comparison_confusion.parquet").set_index(
        ["truth_model", "model"]
    )
    assert conf.loc[("kelvin_voigt", "kelvin_voigt"), "share"] == 1.0
    assert conf.loc[("maxwell", "maxwell"), "cells"] == 6
    params = pd.read_parquet(res / "model_parameters.parquet")
    kv = params[params.cell_id == "kv_control_k01"]
    own = kv[(kv.model == "kelvin_voigt") & (kv.parameter == "tau_s")].iloc[0]
    assert own.truth == pytest.approx(own.truth_unscaled) and 0.5 < own.value / own.truth < 2
    assert kv[kv.model != "kelvin_voigt"].truth.isna().all()
    # the control's own model has Wald intervals (comparison.intervals), the Maxwell rows the
    # profiles of its fit; every interval holds its estimate
    fitted = kv[kv.interval != ""]
    assert set(fitted[fitted.model != "maxwell"].interval) == {"wald"}
    # the Maxwell fit's profiled quantities; its scale-fixed moduli from their covariance
    mx = fitted[fitted.model == "maxwell"].set_index("parameter").interval
    assert mx.tau_s == "profile" and mx.E_Pa == "wald"
    assert ((fitted.ci_low <= fitted.value) & (fitted.value <= fitted.ci_high)).all()
    assert own.interval == "wald" and own.ci_low < own.value < own.ci_high
    assert params[(params.cell_id == "3T3_k01") & (params.model == "maxwell")].truth.notna().any()
    text = (res / "model_comparison.md").read_text()
    assert "| kymograph | kv_control | 1 | kelvin_voigt |" in text
    maxwell = pd.read_parquet(res / "parameters.parquet")
    assert maxwell[maxwell.cell_id == "kv_control_k01"].truth.isna().all()
    tests = pd.read_parquet(res / "condition_tests.parquet")  # the conditions', not controls'
    assert "kv_control" not in set(tests.condition_a) | set(tests.condition_b)
    for name in ("model_comparison", "model_comparison_cells"):
        assert (res / "figures" / f"{name}.png").stat().st_size > 20_000


def test_the_2d_half_cell_outputs(tiny_run):
    flow = pd.read_parquet(tiny_run / "results/twod/flow.parquet")
    piv = flow.pivot(index="t_s", columns="source", values="flow_nm_per_s")
    scale = piv["1d"].abs().max()
    assert scale > 1.0  # nm/s
    assert (piv["2d strip"] - piv["1d"]).abs().max() < 0.02 * scale  # the same problem
    during = piv.loc[(piv.index > 400) & (piv.index < 1200), "2d"]
    assert (during < 0).all()  # towards the activation region
    wp = pd.read_parquet(tiny_run / "results/verification/twod_work_precision.parquet")
    assert set(wp.order) == {1, 2} and (wp.error < 5e-3).all()
    assert (tiny_run / "results/figures/twod_flow.png").stat().st_size > 20_000


def test_the_network_outputs(tiny_run):
    res = tiny_run / "results"
    kym = pd.read_parquet(res / "network/kymograph_summary.parquet").set_index("source")
    cable, off = "network (cable)", "network (cable, remeshing off)"
    assert set(kym.index) == {cable, off, "network (spring)"}
    # the linear twin follows the continuum; the cables with their fitted dipole too, outside
    # the activation region, and remeshing conserves the fibre: on and off agree
    assert kym.loc["network (spring)", "rms_relative"] < 0.3
    assert kym.loc[cable, "F0_fitted"] and kym.loc[cable, "rms_outside_um"] <= 0.3
    flow = pd.read_parquet(res / "network/fibre_flow.parquet")
    assert set(flow.source) == {"continuum", cable, "network (spring)"}
    paths = pd.read_parquet(res / "network/kymograph.parquet")
    assert set(paths.source) == {"continuum", cable, off, "network (spring)"}
    on_off = paths[paths.source.isin([cable, off])].pivot_table(
        index=["path", "t_s"], columns="source", values="x_um"
    )
    assert (on_off[cable] - on_off[off]).abs().max() < 0.1
    bg = pd.read_parquet(res / "network/background_summary.parquet").set_index("case")
    only, both = bg.loc["fibres only"], bg.loc["fibres and background"]
    assert both.pinch_um > 3 * only.pinch_um  # pinched when the background contracts too
    assert only.background_over_fibre_speed < 0.5 < both.background_over_fibre_speed
    cal = pd.read_parquet(res / "network/calibration_summary.parquet").set_index("source")
    assert cal.loc["network (spring)", "p90_difference_relative"] < 0.2  # Fig. 3d twin
    wp = pd.read_parquet(res / "verification/network_work_precision.parquet")
    assert set(wp.links) == {"cable", "spring"} and set(wp.sweep) == {"spacing", "dt"}
    assert np.isfinite(wp.kymograph_error_um).all()
    for name in ("network_kymograph", "network_background", "network_calibration"):
        assert (res / f"figures/{name}.png").stat().st_size > 20_000


def test_versions_and_seeds_are_recorded_next_to_the_results(tiny_run):
    import json

    record = json.loads((tiny_run / "results/provenance.json").read_text())
    assert record["environment"]["packages"]["numpy"] == np.__version__
    assert record["environment"]["packages"]["rhofit"]
    assert len(record["cells"]) == 8 and record["fit"]["n_starts"] == 2
    fits = pd.read_parquet(tiny_run / "results/fits.parquet").set_index("cell_id")
    for cell_id, c in record["cells"].items():
        assert c["seed_spawn_key"] == fits.loc[cell_id, "seed_spawn_key"]


def _dry_jobs(workdir: Path) -> list[tuple[str, str]]:
    """(rule, cell wildcard or '') of every job a dry run of ``workdir`` would run."""
    proc = _run(workdir, "-n", "--cores", "1")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    jobs, rule = [], None
    for line in proc.stdout.splitlines():
        line = line.strip()
        if line.startswith("rule ") or line.startswith("localrule "):
            rule = line.split()[1].rstrip(":")
            jobs.append((rule, ""))
        elif line.startswith("wildcards:") and jobs:
            cell = [w.split("=")[1] for w in line[10:].split(",") if "cell=" in w]
            jobs[-1] = (rule, cell[0].strip() if cell else "")
    return jobs


def test_editing_one_row_reruns_that_cell_and_what_pools_it(tiny_run):
    """Catalog-style dependencies: a per-cell job gets its row as a parameter, not the sheet;
    the free-text notes change no number and rerun nothing."""
    assert _dry_jobs(tiny_run) == []  # a finished run is up to date
    sheet = tiny_run / "config/cells.tsv"
    text = sheet.read_text()
    lines = text.splitlines()
    header = next(ln for ln in lines if ln.startswith("cell_id\t")).split("\t")
    i = next(k for k, ln in enumerate(lines) if ln.startswith("3T3_k02\t"))

    def edited(column, value):
        row = lines[i].split("\t")
        row[header.index(column)] = value
        return "\n".join(lines[:i] + ["\t".join(row)] + lines[i + 1 :]) + "\n"

    try:
        sheet.write_text(edited("notes", "re-marked by hand"))
        assert _dry_jobs(tiny_run) == []
        L = float(lines[i].split("\t")[header.index("L_um")])
        sheet.write_text(edited("L_um", f"{L + 0.1:g}"))
        jobs = _dry_jobs(tiny_run)
    finally:
        sheet.write_text(text)
    fits = {cell for rule, cell in jobs if rule == "fit"}
    assert fits == {"3T3_k02"}
    assert ("check_cell", "3T3_k02") in jobs and ("figure_kymograph", "3T3_k02") in jobs
    assert {"pool", "figure_flow"} <= {rule for rule, _ in jobs}
    assert not any(cell and cell != "3T3_k02" for _, cell in jobs)
    assert _dry_jobs(tiny_run) == []  # the row restored: nothing to do again


def test_a_bad_cell_fails_alone_and_names_its_file(tiny_run, tmp_path):
    work = tmp_path
    shutil.copytree(tiny_run / "config", work / "config")
    bad = work / "broken.csv"
    bad.write_text("path_id,t_s,x_um\na,0,1\na,10,nan\na,20,1\n")
    sheet = (work / "config/cells.tsv").read_text().splitlines()
    cols = sheet[3].split("\t")
    row = sheet[4].split("\t")
    row[cols.index("cell_id")] = "bad_k01"
    row[cols.index("data")] = str(bad)
    keys = ("coord_units", "center_x", "time_axis", "pixel_size_um", "frame_interval_s", "image")
    for key in keys:
        row[cols.index(key)] = ""
    (work / "config/cells.tsv").write_text("\n".join(sheet + ["\t".join(row)]) + "\n")
    proc = _run(
        work,
        "--cores",
        "2",
        "--keep-going",
        "results/checked/bad_k01.txt",
        "results/checked/3T3_k01.txt",
    )
    assert proc.returncode != 0
    log = (work / "logs/check/bad_k01.log").read_text()
    # the file as the job sees it: relative to the working directory of the run
    assert f"{bad.relative_to(work)}:3: column x_um: missing value (nan)" in log
    assert (work / "results/checked/3T3_k01.txt").is_file()
    assert not (work / "results/checked/bad_k01.txt").exists()


def _copy_run(src: Path, dst: Path, refit: tuple[str, ...]) -> None:
    """``dst``: a copy of the finished run ``src`` (config, results and Snakemake's metadata,
    modification times kept) less the fits of the cells ``refit``, so that a run of ``dst``
    redoes those fits and what pools them, and nothing else."""
    shutil.copytree(src / "config", dst / "config")
    shutil.copytree(src / "results", dst / "results")
    shutil.copytree(src / ".snakemake" / "metadata", dst / ".snakemake" / "metadata")
    for cell in refit:
        gone = list((dst / "results" / "fits").glob(f"{cell}.*parquet"))
        assert gone, cell
        for path in gone:
            path.unlink()


def test_a_run_killed_in_a_fit_resumes_to_the_same_results(tiny_run, tmp_path):
    """A second run of a fit and its pooling, killed mid-fit and resumed, gives the first
    run's numbers and provenance (a rerun is deterministic, and a killed job leaves nothing
    half-done). The copy of the first run keeps the other cells' fits (_copy_run)."""
    import os
    import signal
    import time

    _copy_run(tiny_run, tmp_path, ("3T3_k01",))
    for table in ("parameters.parquet", "provenance.json"):
        (tmp_path / "results" / table).unlink()
    cmd = SNAKEMAKE + ["-s", str(ROOT / "Snakefile"), "--directory", str(tmp_path)]
    target = ["--cores", "2", "results/parameters.parquet"]
    proc = subprocess.Popen(
        cmd + target, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    fit_logs = tmp_path / "logs" / "fit"
    deadline = time.monotonic() + 300
    while not (fit_logs.is_dir() and any(fit_logs.iterdir())):  # a fit has started
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.2)
    time.sleep(1.0)
    os.killpg(proc.pid, signal.SIGKILL)  # snakemake and its jobs, mid-fit
    proc.wait()
    assert not (tmp_path / "results/fits/3T3_k01.parquet").exists()  # killed before its end
    assert not (tmp_path / "results/parameters.parquet").exists()
    unlock = subprocess.run(cmd + ["--unlock"], capture_output=True, text=True)  # killed: locked
    assert unlock.returncode == 0, unlock.stderr[-3000:]
    done = subprocess.run(cmd + ["--rerun-incomplete", *target], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    log = done.stdout + done.stderr
    assert "rule fit:" in log and "wildcards: cell=3T3_k01" in log  # the killed fit, again
    a = pd.read_parquet(tiny_run / "results/parameters.parquet")
    b = pd.read_parquet(tmp_path / "results/parameters.parquet")
    pd.testing.assert_frame_equal(a, b)
    prov = "results/provenance.json"
    assert (tiny_run / prov).read_bytes() == (tmp_path / prov).read_bytes()
    assert not list((tmp_path / "results").rglob("*.tmp"))  # nothing partial left behind


def _slurm_cluster() -> str | None:
    """Why no SLURM cluster can take jobs here, or None if one can."""
    if shutil.which("sinfo") is None:
        return "sinfo not found"
    info = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True)
    if info.returncode != 0 or not {"idle", "mixed"} & set(info.stdout.split()):
        return f"no idle SLURM node ({(info.stderr or info.stdout).strip()[:200]})"
    return None


def test_slurm_run_equals_the_local_run(tiny_run, tmp_path):
    """The tiny configuration through --profile profiles/slurm on a localhost cluster.

    .ci/run starts the cluster (profiles/slurm/cluster.sh) and sets RHOFIT_REQUIRE_SLURM=1,
    so there a missing cluster fails; elsewhere the test is skipped with the reason.
    """
    import os

    why = _slurm_cluster()
    if why is not None:
        if os.environ.get("RHOFIT_REQUIRE_SLURM") == "1":
            pytest.fail(f"RHOFIT_REQUIRE_SLURM=1 but {why}")
        pytest.skip(f"{why}: start one with profiles/slurm/cluster.sh start (root)")
    # a kymograph and a strain-energy fit through SLURM, and the pooling of the tables it
    # compares; the other fits, figures, comparison, verification, 2D and network jobs are
    # the local run's (_copy_run)
    _copy_run(tiny_run, tmp_path, ("3T3_k02", "3T3_s01"))
    profile = ["--profile", str(ROOT / "profiles/slurm"), "--slurm-no-account"]
    tables = ("parameters.parquet", "fits.parquet", "flow.parquet", "recovery.parquet")
    for name in tables:
        (tmp_path / "results" / name).unlink()
    targets = [f"results/{name}" for name in tables]
    proc = _run(tmp_path, *profile, "--slurm-init-seconds-before-status-checks", "2", *targets)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "has been submitted with SLURM jobid" in proc.stdout + proc.stderr
    for name in tables:
        a = pd.read_parquet(tiny_run / "results" / name)
        b = pd.read_parquet(tmp_path / "results" / name)
        cols = [c for c in a.columns if not c.startswith("time_")]  # run times differ
        pd.testing.assert_frame_equal(a[cols], b[cols], obj=name)
