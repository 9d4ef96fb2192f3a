"""The synthetic cohort: 3T3, zyxin-null and rescue cells with known truth.

No data of the seed are available, so rhofit ships a cohort that looks like its experiments
(Oakes et al. 2017, Fig. 4 and Suppl. Note Fig. 3, 4; Fig. 2f) and whose parameters are
known. Per condition, each parameter is drawn log-normally around a median
(:data:`CONDITIONS`):

* 3T3 near the seed's kymograph fit: E = 2.3 kPa, eta = 6.8 MPa s, gamma = 0.03 kg/(s um^3)
  = 3e4 Pa s/um^2 (tau = 2957 s, ell = 35 um);
* zyxin-null stiffer and more fluid, as the seed concludes: E x 8, eta x 0.26, gamma x 0.43
  (tau ~ 100 s): the fibres flow in during activation and do not flow back (with E x 3, or a
  Maxwell time above ~200 s, the elastic recoil still reverses the flow near the activation
  region for a while);
* rescue close to 3T3;
* and a positive control of the rheology comparison, ``kv_control`` (:data:`CONTROLS`):
  cells drawn from a Kelvin-Voigt solid (E = 2.3 kPa, eta = 1.4 MPa s, retardation time
  ~10 min), whose paths flow back to where they were before the light (in the long run).

Kymograph cells (glass scene): a fibre of half length L in [20, 30] um, activation region
5 um wide, light on from 600 s to 1500 s (900 s, as the seed), 10 s frames to 2700 s. A
person marks 10 bright features (5 on each side, at stratified distances) at 13 frames
spread over the record, with about a pixel (0.1 um, a 60x objective) of marking noise.
Written as a calibrated ImageJ TIFF (bright features along the true paths of 30 material
points), the marked paths as an ImageJ ROI zip, and the same paths as a tidy CSV.

Strain-energy cells (substrate scene, 3T3 only): cell half length L in [20, 30] um, width
in [20, 40] um, activated area 8-15 % of the cell (l0 = L sqrt(A_act/A_cell), seed eq. 1.18
made dimensional), l_p = 13.6 um, Maxwell time ~ 5454 s (seed Table 2), three 300 s pulses,
a sample every 10 s for an hour, 2 % measurement noise.

Everything is drawn from one :class:`numpy.random.SeedSequence`, one child per cell in a
fixed order, so the cohort is regenerated bit for bit.
"""

from __future__ import annotations

import io
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from rhofit.io.tables import write_parquet
from rhofit.models.parameters import build_model, unit_of
from rhofit.solvers import Request, SolverOptions, simulate

__all__ = ["CohortSpec", "CONDITIONS", "CONTROLS", "make_cohort", "combinations"]


@dataclass(frozen=True)
class LogNormal:
    """Median and standard deviation of the natural log."""

    median: float
    log_sd: float

    def draw(self, rng: np.random.Generator) -> float:
        return float(self.median * math.exp(self.log_sd * rng.standard_normal()))


@dataclass(frozen=True)
class ConditionTruth:
    E_Pa: LogNormal
    eta_Pa_s: LogNormal
    gamma_Pa_s_per_um2: LogNormal
    sigma_act_Pa: LogNormal = LogNormal(5000.0, 0.15)
    sigma_out_fraction: LogNormal = LogNormal(0.1, 0.2)  # of sigma_act
    # of sigma_act; None: sigma_rel = 0, the default model (the active stress relaxes back to
    # the background, the seed's 7 parameters)
    sigma_rel_fraction: LogNormal | None = None
    tau_act_s: LogNormal = LogNormal(60.0, 0.25)
    tau_rel_s: LogNormal = LogNormal(120.0, 0.25)
    # the rheology of the bar the cells are drawn from (rhofit.models.rheology); for a solid
    # (kelvin_voigt) E and eta are its modulus and its parallel viscosity
    rheology: str = "maxwell"


#: per-condition truth of the kymograph cells
CONDITIONS = {
    "3T3": ConditionTruth(LogNormal(2300.0, 0.2), LogNormal(6.8e6, 0.2), LogNormal(3.0e4, 0.2)),
    "zyxin_null": ConditionTruth(
        LogNormal(18400.0, 0.15), LogNormal(1.8e6, 0.15), LogNormal(1.3e4, 0.2)
    ),
    "rescue": ConditionTruth(LogNormal(2600.0, 0.2), LogNormal(6.2e6, 0.2), LogNormal(2.8e4, 0.2)),
}

#: positive controls of the rheology comparison (rhofit.fit.compare): kymograph cells drawn
#: from a Kelvin-Voigt solid with the seed's E and friction and a retardation time eta/E of
#: ~10 min, the values of bench/bench_model_confusion.py (their paths flow back towards
#: where they were before the light, all the way in the long run; a Maxwell fluid keeps part
#: of its inflow). Not a biological condition: the config lists it under controls
CONTROLS = {
    "kv_control": ConditionTruth(
        LogNormal(2300.0, 0.2), LogNormal(1.4e6, 0.2), LogNormal(3.0e4, 0.2),
        rheology="kelvin_voigt",
    ),
}  # fmt: skip


@dataclass(frozen=True)
class EnergyTruth:
    """Truth of the strain-energy cells (substrate scene)."""

    E_Pa: LogNormal = LogNormal(2300.0, 0.2)
    tau_s: LogNormal = LogNormal(5454.0, 0.15)
    lp_um: float = 13.6
    sigma_out_Pa: LogNormal = LogNormal(3000.0, 0.2)
    sigma_act_Pa: LogNormal = LogNormal(6000.0, 0.2)
    tau_act_s: LogNormal = LogNormal(60.0, 0.3)
    tau_rel_s: LogNormal = LogNormal(150.0, 0.3)


@dataclass(frozen=True)
class CohortSpec:
    """Everything that defines the cohort (the defaults are the shipped one)."""

    seed: int = 20170619
    kymograph_cells: dict = field(default_factory=lambda: {"3T3": 8, "zyxin_null": 8, "rescue": 8})
    strain_energy_cells: int = 6
    # kymograph cells of the controls (CONTROLS), drawn after every other cell so that
    # adding or removing them leaves the other cells bit for bit
    control_cells: dict = field(default_factory=lambda: {"kv_control": 3})
    n_paths: int = 10
    n_points: int = 13
    # where the marks go along a path: "uniform" over the record, or "bends", denser where
    # the path bends (after light on and light off), as a person clicking a segmented line
    marking: str = "uniform"
    pixel_size_um: float = 0.1
    frame_interval_s: float = 10.0
    record_s: float = 2700.0
    pulse_s: tuple[float, float] = (600.0, 1500.0)
    l0_um: float = 2.5
    L_range_um: tuple[float, float] = (20.0, 30.0)
    marking_noise_px: float = 1.0
    # realistic marking (0: independent errors, the shipped cohort): AR(1) correlation of
    # the errors along a path, in the order of its marks, and the sd of a per-path offset
    marking_rho: float = 0.0
    marking_offset_px: float = 0.0
    features: int = 30
    energy: EnergyTruth = EnergyTruth()
    energy_pulses: tuple = ((300.0, 600.0), (1500.0, 1800.0), (2700.0, 3000.0))
    energy_record_s: float = 3600.0
    energy_dt_s: float = 10.0
    energy_noise: float = 0.02  # of the largest energy of the trace
    # a linear baseline drift of the traces, as a fraction of their mean per hour (0: none,
    # the shipped cohort); a realistic record runs down by a few per cent an hour
    energy_drift_per_h: float = 0.0
    # the stress's delay behind the light in the traces (s; 0: none, the shipped cohort)
    energy_lag_s: float = 0.0
    width_range_um: tuple[float, float] = (20.0, 40.0)
    area_fraction: tuple[float, float] = (0.08, 0.15)
    # how long the background stress has acted before each record (s; written to the sheet):
    # kymograph cells long adhered on glass (its steady state), strain-energy cells 6 h on
    # the gel (about 4 Maxwell times of the seed's fit; a substrate has no steady state)
    kymograph_history_s: float = math.inf
    energy_history_s: float = 21600.0


def _mark_frames(spec: CohortSpec, frames: np.ndarray) -> np.ndarray:
    """Frame indices (fractional) of the marks of a path, before jitter.

    ``uniform``: evenly over the record. ``bends``: the (k + 1/2)/n quantiles of a density
    that is 40 % uniform and 30 % each an exponential of 150 s after light on and 200 s
    after light off, where a fibre's path bends.
    """
    n = frames.size
    if spec.marking == "uniform":
        return np.linspace(0, n - 1, spec.n_points)
    if spec.marking != "bends":
        raise ValueError(f"marking must be 'uniform' or 'bends', got {spec.marking!r}")
    t_on, t_off = spec.pulse_s
    t = frames
    dens = 0.4 / (t[-1] - t[0]) + sum(
        w * np.where(t >= t0, np.exp(-(t - t0) / scale) / scale, 0.0)
        for w, t0, scale in ((0.3, t_on, 150.0), (0.3, t_off, 200.0))
    )
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (dens[1:] + dens[:-1]) * np.diff(t))])
    q = (np.arange(spec.n_points) + 0.5) / spec.n_points * cdf[-1]
    return np.interp(q, cdf, np.arange(n, dtype=float))


def ar1_errors(rng: np.random.Generator, n: int, sd: float, rho: float) -> np.ndarray:
    """n stationary AR(1) errors: e_1 ~ N(0, sd^2), e_k = rho e_(k-1) + sqrt(1 - rho^2) eps_k.

    The error model of :mod:`rhofit.fit.noise`; rho = 0 gives independent N(0, sd^2).
    """
    eps = rng.normal(0.0, sd, n)
    if rho == 0.0:
        return eps
    e = np.empty(n)
    e[0] = eps[0]
    for k in range(1, n):
        e[k] = rho * e[k - 1] + math.sqrt(1.0 - rho**2) * eps[k]
    return e


def _marking_errors(spec: CohortSpec, rng: np.random.Generator, n: int) -> np.ndarray:
    """Errors of n marks along a path (pixels): AR(1) with a per-path offset, as a hand marks;
    independent N(0, s^2) when both are 0 (the shipped cohort's draws)."""
    e = ar1_errors(rng, n, spec.marking_noise_px, spec.marking_rho)
    if spec.marking_rho == 0.0 and spec.marking_offset_px == 0.0:
        return e
    return e + rng.normal(0.0, spec.marking_offset_px)


def _history_text(history_s: float) -> str:
    return "inf" if math.isinf(history_s) else f"{history_s:g}"


def combinations(p: dict, c: float) -> dict:
    """Identifiable combinations of the glass kinematics, named as in the fit tables."""
    out = {
        "tau_s": p["eta_Pa_s"] / p["E_Pa"],
        "ell_um": math.sqrt(c * p["eta_Pa_s"] / p["gamma_Pa_s_per_um2"]),
        "diffusivity_um2_per_s": c * p["E_Pa"] / p["gamma_Pa_s_per_um2"],
    }
    for key in ("sigma_act_Pa", "sigma_rel_Pa", "sigma_out_Pa"):
        if p[key] == 0.0:  # fixed at 0: no combination (as in the fit tables)
            continue
        out[key.replace("_Pa", "_over_gamma_um2_per_s")] = p[key] / p["gamma_Pa_s_per_um2"]
        out[key.replace("_Pa", "_over_c_eta_per_s")] = p[key] / (c * p["eta_Pa_s"])
    return out


def _write_zip(path: Path, rois: list) -> None:
    """An ImageJ RoiSet.zip with fixed timestamps (bit-for-bit reproducible)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for roi in rois:
            info = zipfile.ZipInfo(f"{roi.name}.roi", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, roi.tobytes())
    path.write_bytes(buf.getvalue())


def _kymograph_cell(
    cid: str, cond: str, spec: CohortSpec, rng: np.random.Generator, out: Path
) -> tuple[dict, dict]:
    import roifile
    import tifffile

    truth = (CONDITIONS | CONTROLS)[cond]
    p = {
        "E_Pa": truth.E_Pa.draw(rng),
        "eta_Pa_s": truth.eta_Pa_s.draw(rng),
        "gamma_Pa_s_per_um2": truth.gamma_Pa_s_per_um2.draw(rng),
        "sigma_act_Pa": truth.sigma_act_Pa.draw(rng),
        "tau_act_s": truth.tau_act_s.draw(rng),
        "tau_rel_s": truth.tau_rel_s.draw(rng),
    }
    p["sigma_out_Pa"] = p["sigma_act_Pa"] * truth.sigma_out_fraction.draw(rng)
    rel = truth.sigma_rel_fraction
    p["sigma_rel_Pa"] = 0.0 if rel is None else p["sigma_act_Pa"] * rel.draw(rng)
    L = float(np.round(rng.uniform(*spec.L_range_um), 1))
    l0 = spec.l0_um
    t_on, t_off = spec.pulse_s
    bar, prot = build_model(
        p, "kymograph", L, l0, (spec.pulse_s,), spec.kymograph_history_s, rheology=truth.rheology
    )
    # material points: the marked ones stratified on both sides, the others anywhere
    half = spec.n_paths // 2
    lo, hi = l0 + 1.0, L - 2.0
    d = lo + (hi - lo) * (np.arange(half) + rng.uniform(0.1, 0.9, half)) / half
    marked = np.concatenate([-d[::-1], d])[: spec.n_paths]
    others = rng.uniform(-L + 0.5, L - 0.5, spec.features - marked.size)
    X = np.concatenate([marked, others])
    dt = spec.frame_interval_s
    frames = np.arange(0.0, spec.record_s + dt / 2, dt)
    sol = simulate(bar, prot, Request(t_s=frames, x_um=X), "exact", SolverOptions(tol=1e-9))
    paths = X[None, :] + sol.displacement_um  # (n_frames, n_points)
    # marking: 13 frames per path, spread over the record with a jitter of a few frames
    n_frames = frames.size
    rows, rois = [], []
    px = spec.pixel_size_um
    width_px = int(math.ceil(2 * L / px)) + 20
    center_px = width_px / 2.0
    base = _mark_frames(spec, frames)
    for j in range(spec.n_paths):
        idx = np.clip(np.round(base + rng.uniform(-3, 3, base.size)), 0, n_frames - 1)
        idx = np.unique(idx.astype(int))
        x_mark = paths[idx, j] + _marking_errors(spec, rng, idx.size) * px
        pid = f"path_{j + 1:02d}"
        rows.append(pd.DataFrame({"path_id": pid, "t_s": frames[idx], "x_um": x_mark}))
        pts = np.column_stack([x_mark / px + center_px, idx.astype(float)])
        roi = roifile.ImagejRoi.frompoints(pts, name=pid)
        roi.roitype = roifile.ROI_TYPE.POLYLINE
        rois.append(roi)
    marks = pd.concat(rows, ignore_index=True)
    marks["x_um"] = marks["x_um"].round(4)
    cell_dir = out / cid
    cell_dir.mkdir(parents=True, exist_ok=True)
    marks.to_csv(cell_dir / "paths.csv", index=False, lineterminator="\n")
    _write_zip(cell_dir / "RoiSet.zip", rois)
    # the kymograph image: gaussian lines along every material path, camera-like noise
    xs = (np.arange(width_px) + 0.5 - center_px) * px
    amp = rng.uniform(0.4, 1.0, X.size)
    amp[: spec.n_paths] = rng.uniform(0.8, 1.0, spec.n_paths)  # the marked ones are bright
    sig = 1.5 * px
    img = np.zeros((n_frames, width_px))
    for k in range(X.size):
        img += amp[k] * np.exp(-0.5 * ((xs[None, :] - paths[:, k : k + 1]) / sig) ** 2)
    img = 200.0 + 1800.0 * img + rng.normal(0.0, 40.0, img.shape)
    img = np.clip(np.round(img), 0, 65535).astype(np.uint16)
    tifffile.imwrite(
        cell_dir / "kymograph.tif",
        img,
        imagej=True,
        compression="zlib",
        resolution=(1.0 / px, 1.0 / dt),
        metadata={
            "unit": "um",
            "yunit": "s",
            "finterval": dt,
            "axes": "YX",
            "Info": f"rhofit synthetic kymograph {cid}: x = position, y = time",
        },
    )
    row = dict(
        cell_id=cid,
        condition=cond,
        scene="kymograph",
        data=str(cell_dir / "RoiSet.zip"),
        L_um=L,
        l0_um=l0,
        pulses=f"{t_on:g}:{t_off:g}",
        width_um="",
        pixel_size_um=px,
        frame_interval_s=dt,
        coord_units="pixel",
        center_x=center_px,
        time_axis="y",  # one row per frame: the ROIs are (x = position, y = frame)
        image=str(cell_dir / "kymograph.tif"),
        history_s=_history_text(spec.kymograph_history_s),
        notes="synthetic; tidy copy in paths.csv"
        + ("" if truth.rheology == "maxwell" else f"; drawn from a {truth.rheology} bar"),
    )
    truth_vals = {**p, **combinations(p, bar.c), "L_um": L, "l0_um": l0}
    return row, truth_vals


def _energy_cell(
    cid: str, spec: CohortSpec, rng: np.random.Generator, out: Path
) -> tuple[dict, dict]:
    tr = spec.energy
    E = tr.E_Pa.draw(rng)
    tau = tr.tau_s.draw(rng)
    p = {
        "E_Pa": E,
        "eta_Pa_s": E * tau,
        "sigma_out_Pa": tr.sigma_out_Pa.draw(rng),
        "lp_um": tr.lp_um,
    }
    for i in range(1, len(spec.energy_pulses) + 1):
        sa, ta, tr_ = tr.sigma_act_Pa.draw(rng), tr.tau_act_s.draw(rng), tr.tau_rel_s.draw(rng)
        p[f"sigma_act_Pa_{i}"], p[f"tau_act_s_{i}"], p[f"tau_rel_s_{i}"] = sa, ta, tr_
    if spec.energy_lag_s:
        p["lag_s"] = spec.energy_lag_s  # build_model delays every pulse
    L = float(np.round(rng.uniform(*spec.L_range_um), 1))
    l0 = float(np.round(L * math.sqrt(rng.uniform(*spec.area_fraction)), 2))
    width = float(np.round(rng.uniform(*spec.width_range_um), 1))
    bar, prot = build_model(
        p, "strain_energy", L, l0, tuple(spec.energy_pulses), spec.energy_history_s, width
    )
    t = np.arange(spec.energy_dt_s, spec.energy_record_s + spec.energy_dt_s / 2, spec.energy_dt_s)
    sol = simulate(bar, prot, Request(t_s=t, strain_energy=True), "exact", SolverOptions(tol=1e-9))
    w = sol.strain_energy_pJ
    if spec.energy_drift_per_h:
        w = w + spec.energy_drift_per_h * float(w.mean()) * t / 3600.0
    noisy = np.maximum(w + rng.normal(0.0, spec.energy_noise * w.max(), w.size), 0.0)
    cell_dir = out / cid
    cell_dir.mkdir(parents=True, exist_ok=True)
    df = pd.DataFrame({"t_s": t, "strain_energy_pJ": np.round(noisy, 6)})
    df.to_csv(cell_dir / "strain_energy.csv", index=False, lineterminator="\n")
    row = dict(
        cell_id=cid,
        condition="3T3",
        scene="strain_energy",
        data=str(cell_dir / "strain_energy.csv"),
        L_um=L,
        l0_um=l0,
        pulses=";".join(f"{a:g}:{b:g}" for a, b in spec.energy_pulses),
        width_um=width,
        pixel_size_um="",
        frame_interval_s="",
        coord_units="",
        center_x="",
        time_axis="",
        image="",
        history_s=_history_text(spec.energy_history_s),
        notes="synthetic",
    )
    truth_vals = {**p, "tau_s": tau, "L_um": L, "l0_um": l0, "width_um": width}
    for i in range(1, len(spec.energy_pulses) + 1):
        truth_vals[f"sigma_act_sq_over_E_Pa_{i}"] = p[f"sigma_act_Pa_{i}"] ** 2 / E
    truth_vals["sigma_out_sq_over_E_Pa"] = p["sigma_out_Pa"] ** 2 / E
    return row, truth_vals


def make_cohort(
    out: str | Path, sheet: str | Path, spec: CohortSpec | None = None, root: str | Path = "."
) -> pd.DataFrame:
    """Write the cohort under ``out``, its cell sheet to ``sheet``; return the truth table.

    Paths in the sheet are relative to ``root`` (the repository root).
    """
    spec = spec or CohortSpec()
    out, sheet, root = Path(out), Path(sheet), Path(root).resolve()
    out.mkdir(parents=True, exist_ok=True)
    ids = [
        (f"{cond}_k{i:02d}", cond)
        for cond, n in spec.kymograph_cells.items()
        for i in range(1, n + 1)
    ]
    ids += [(f"3T3_s{i:02d}", "3T3") for i in range(1, spec.strain_energy_cells + 1)]
    for cond, n in spec.control_cells.items():
        if cond not in CONTROLS:
            msg = f"control_cells: unknown control {cond!r}; known: {', '.join(CONTROLS)}"
            raise ValueError(msg)
        ids += [(f"{cond}_k{i:02d}", cond) for i in range(1, n + 1)]
    seeds = np.random.SeedSequence(spec.seed).spawn(len(ids))
    rows, truth = [], []
    for (cid, cond), ss in zip(ids, seeds, strict=True):
        rng = np.random.default_rng(ss)
        if "_k" in cid:
            row, vals = _kymograph_cell(cid, cond, spec, rng, out)
            scene = "kymograph"
            model = (CONDITIONS | CONTROLS)[cond].rheology
        else:
            row, vals = _energy_cell(cid, spec, rng, out)
            scene, model = "strain_energy", "maxwell"
        for key in ("data", "image"):
            if row[key]:
                try:
                    row[key] = str(Path(row[key]).resolve().relative_to(root))
                except ValueError:
                    pass
        rows.append(row)
        for name, value in vals.items():
            truth.append(
                dict(
                    cell_id=cid,
                    condition=cond,
                    scene=scene,
                    model=model,
                    parameter=name,
                    value=float(value),
                    unit=unit_of(name),
                )
            )
    sheet.parent.mkdir(parents=True, exist_ok=True)
    header = "\t".join(rows[0].keys())
    lines = [
        "# rhofit cell sheet: one row per cell (columns: config/README.md).",
        "# Generated by `rhofit synth`; the synthetic truth is in data/synthetic/truth.parquet.",
        header,
    ]
    for r in rows:
        lines.append("\t".join(_fmt(v) for v in r.values()))
    sheet.write_text("\n".join(lines) + "\n", encoding="utf-8")
    (out / "README.md").write_text(_README, encoding="utf-8")
    truth_df = pd.DataFrame(truth)
    write_parquet(truth_df, out / "truth.parquet", {"seed": spec.seed, "generator": "rhofit synth"})
    return truth_df


_README = """# The synthetic cohort

Made by `rhofit synth` (seed 20170619; see `src/rhofit/studies/synth.py` for the distributions),
listed in `cells.tsv` here, truth in `truth.parquet` (one row per cell and parameter:
`cell_id, condition, scene, model, parameter, value, unit`, where `model` is the rheology the
cell was drawn from; parameters named as the keys of
`rhofit simulate`'s P.yaml, identifiable combinations as `tau_s`, `ell_um`,
`sigma_act_over_gamma_um2_per_s`, ...; strain-energy cells number their pulses, e.g.
`tau_act_s_2`).

* `<condition>_kNN/`: a kymograph cell (glass scene): `kymograph.tif` (calibrated ImageJ
  TIFF, x = position in µm, y = time in s, 10 s per row), `RoiSet.zip` (the 10 marked paths
  as ImageJ segmented lines, in pixels; the sheet's `data`), `paths.csv` (the same paths as
  a tidy table in µm and s).
* `3T3_sNN/strain_energy.csv`: a strain-energy trace (substrate scene, three pulses).
* `kv_control_kNN/`: kymograph cells as above, drawn from a Kelvin–Voigt solid (truth
  `model` kelvin_voigt; `tau_s` is its retardation time eta/E): the positive control of the
  rheology comparison, listed under `controls` in the config, not a biological condition.

The cells' records start after a history of the background stress (the sheet's
`history_s`): the kymograph cells in its steady state (`inf`, long adhered on glass), the
strain-energy cells after 6 h on the gel (21600 s, about 4 Maxwell times; a Maxwell fluid
on springs has no steady state). The activation stress relaxes back to the background
(sigma_rel = 0, the default model).

This directory's files are regenerated bit for bit by `rhofit synth` (from the repository
root; the TIFF header records the tifffile version that wrote it).
"""


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.10g}"
    return str(v)
