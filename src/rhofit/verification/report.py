"""The verification report: error against run time, stiff and extreme cases, seed stability.

Writes to ``out``:

* ``work_precision.parquet``: problem, solver, n_elements, dt_s, tol, modes, error, time_s
  (minimum of the repeats) for a sweep of resolutions (``exact`` is the compiled kernel,
  ``exact (NumPy)`` its NumPy oracle); ``work_precision.png/.svg``.
* ``stiff_cases.parquet``: case, note, solver, resolution (``default`` or ``fixed`` =
  100 elements, dt = 10 s), bounded, oscillates, error, time_s, rheology;
  ``stiff_cases.png/.svg``. The Maxwell bar with every solver; the other rheologies
  (:data:`~rhofit.models.rheology.RHEOLOGIES`) with ``exact`` only, the one solver that
  solves them (its error there is its estimated truncation error; the independent check
  against the Laplace reference is in the tests).
* ``stability.parquet``: the seed scheme and the implicit solvers for steps around the seed's
  stability bound; ``stability.png/.svg``.
* ``summary.md``: the numbers the README quotes.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pandas as pd

from rhofit.io.tables import write_parquet
from rhofit.models.protocol import StressProtocol
from rhofit.models.rheology import RHEOLOGIES
from rhofit.solvers import Request, SolverOptions, TruncationError
from rhofit.verification.bar import (
    TIMING_BUDGET_S,
    Problem,
    kymograph_problem,
    observable,
    relative_error,
    stiff_cases,
    strain_energy_problem,
    timed,
)

__all__ = ["build_report", "work_precision", "stiff_table", "stability_table"]

FE_SOLVERS = ("fe-bdf1", "fe-bdf2", "seed")
#: the exact solver's rows of the work-precision sweep: (label, SolverOptions.kernel)
EXACT_ROWS = (("exact", True), ("exact (NumPy)", False))
FIXED = SolverOptions(n_elements=100, dt_s=10.0)
#: quoted from the foundation issue (legacy dolfin 2019.2, BDF1, glass), not measured here
FENICS = [
    ("kymograph", "FEniCS, re-assembled each step", 1e-3, 4.9),
    ("kymograph", "FEniCS, re-assembled each step", 1e-4, 44.0),
    ("kymograph", "FEniCS, assembled once", 1e-3, 0.024),
    ("kymograph", "FEniCS, assembled once", 1e-4, 0.150),
    ("strain_energy", "FEniCS, assembled once", 1e-3, 0.012),
    ("strain_energy", "FEniCS, assembled once", 1e-4, 0.018),
]


def _reference(problem: Problem):
    sol, _, msg = timed(problem, "exact", SolverOptions(tol=1e-11), repeats=1)
    if sol is None:
        sol, _, msg = timed(problem, "exact", SolverOptions(tol=1e-9), repeats=1)
    if sol is None:
        raise RuntimeError(f"no exact reference for {problem.name}: {msg}")
    return sol


def work_precision(quick: bool = False, repeats: int = 5) -> pd.DataFrame:
    """Error against the exact solution and run time over a sweep of resolutions."""
    rows = []
    ns = (24, 96) if quick else (12, 24, 48, 96, 192, 384)
    dts = (20.0, 5.0) if quick else (80.0, 40.0, 20.0, 10.0, 5.0, 2.5, 1.25)
    tols = (1e-4, 1e-7) if quick else tuple(10.0**-k for k in range(2, 11))
    for problem in (kymograph_problem(), strain_energy_problem()):
        ref = _reference(problem)
        # the compiled kernel (the default) and its NumPy oracle, one row each
        for (label, kernel), tol in itertools.product(EXACT_ROWS, tols):
            opts = SolverOptions(tol=tol, kernel=kernel)
            sol, t, _ = timed(problem, "exact", opts, repeats, TIMING_BUDGET_S)
            rows.append(
                dict(
                    problem=problem.name,
                    solver=label,
                    n_elements=np.nan,
                    dt_s=np.nan,
                    tol=tol,
                    modes=sol.info["modes"],
                    error=relative_error(problem, sol, ref),
                    time_s=t,
                )
            )
        for solver, n, dt in itertools.product(FE_SOLVERS, ns, dts):
            opts = SolverOptions(n_elements=n, dt_s=dt, grade=False)
            sol, t, msg = timed(problem, solver, opts, repeats, budget_s=TIMING_BUDGET_S)
            err = relative_error(problem, sol, ref) if sol is not None else np.nan
            rows.append(
                dict(
                    problem=problem.name,
                    solver=solver,
                    n_elements=n,
                    dt_s=dt,
                    tol=np.nan,
                    modes=np.nan,
                    error=err,
                    time_s=t,
                )
            )
    return pd.DataFrame(rows)


def _oscillates(problem: Problem, sol, ref) -> bool:
    """More turning points in time than the exact solution has, at any point.

    Differences below 0.1 % of the largest value do not count as turns.
    """
    a, b = observable(problem, sol), observable(problem, ref)
    if a.ndim == 1:
        a, b = a[:, None], b[:, None]
    scale = np.max(np.abs(b))

    def turns(y: np.ndarray) -> np.ndarray:
        d = np.diff(y, axis=0)
        d = np.where(np.abs(d) < 1e-3 * scale, 0.0, d)
        return np.sum(d[1:] * d[:-1] < 0, axis=0)

    return bool(np.any(turns(a) > turns(b)))


def stiff_table(
    repeats: int = 3, rheologies: tuple[str, ...] = RHEOLOGIES, tol_other: float = 1e-6
) -> pd.DataFrame:
    """Every stiff case with every solver, at the default and at a fixed resolution.

    The Maxwell bar with every solver (against the exact solver at 1e-8); the other
    ``rheologies`` with ``exact`` only, which must reach ``tol_other`` (the quick report asks
    for 1e-5: with l_p << h each tenfold costs a doubling of the modes).
    """
    tables = []
    for rheology in rheologies:
        maxwell = rheology == "maxwell"
        table = _stiff_rows(stiff_cases(rheology), repeats, maxwell, 1e-8 if maxwell else tol_other)
        table["rheology"] = rheology
        tables.append(table)
    return pd.concat(tables, ignore_index=True)


def _stiff_rows(cases: list[Problem], repeats: int, maxwell: bool, tol: float) -> pd.DataFrame:
    rows = []
    for case in cases:
        # the other rheologies have no elastic part summed in closed form: with l_p << h
        # they reach only 5e-8 (Kelvin-Voigt) to 3e-7 (Burgers) within 2^18 modes. Their row
        # is the exact solver's alone (no other solver is compared with it), so they ask for
        # what is checked (tol, 1e-6 by default) in one pass (strict=False; a failed pass at
        # 1e-8 and a second at 1e-6 cost 1.5-2x as much, and 1e-8 without strict all 2^18);
        # the Maxwell bar's strict solve raises itself short of its tol
        ref, t_ref, msg = timed(case, "exact", SolverOptions(tol=tol, strict=maxwell), repeats=1)
        if ref is not None and not ref.info["estimated_error"] <= tol:  # (NaN too)
            msg = (f"exact solver ({case.name}): {ref.info['modes']} modes reach only "
                   f"{ref.info['estimated_error']:.2e}, short of {tol:g}")  # fmt: skip
            raise TruncationError(msg)
        if ref is None:
            rows.append(
                dict(
                    case=case.name,
                    note=case.note,
                    solver="exact",
                    resolution=f"tol {tol:g}".replace("e-0", "e-"),
                    bounded=False,
                    oscillates=False,
                    error=np.nan,
                    time_s=t_ref,
                    message=msg,
                )
            )
            continue
        rows.append(
            dict(
                case=case.name,
                note=case.note,
                solver="exact",
                resolution=f"{ref.info['modes']} modes",
                bounded=True,
                oscillates=False,
                error=ref.info["estimated_error"],
                time_s=t_ref,
                message="",
            )
        )
        scale = np.max(np.abs(observable(case, ref)))
        for solver in FE_SOLVERS if maxwell else ():
            for label, opts in (("default", None), ("fixed", FIXED)):
                sol, t, msg = timed(case, solver, opts, repeats, TIMING_BUDGET_S)
                if sol is None:
                    rows.append(
                        dict(
                            case=case.name,
                            note=case.note,
                            solver=solver,
                            resolution=label,
                            bounded=False,
                            oscillates=False,
                            error=np.inf,
                            time_s=t,
                            message=msg,
                        )
                    )
                    continue
                bounded = bool(np.max(np.abs(observable(case, sol))) <= 10 * scale)
                rows.append(
                    dict(
                        case=case.name,
                        note=case.note,
                        solver=solver,
                        resolution=label,
                        bounded=bounded,
                        oscillates=_oscillates(case, sol, ref),
                        error=relative_error(case, sol, ref),
                        time_s=t,
                        message=sol.info.get("resolution", ""),
                    )
                )
    return pd.DataFrame(rows)


def stability_table() -> pd.DataFrame:
    """The seed scheme across its stability bound, against the implicit solvers.

    Substrate scene with E x 1e3 (tau = 5.5 s), the background stress only; every output
    time is a step, so the step is exactly dt. "fe-bdf2 graded" starts with small steps
    after t = 0 (its default), which resolves the initial transient.
    """
    base = strain_energy_problem()
    bar = dataclasses.replace(base.bar, E_Pa=base.bar.E_Pa * 1e3)
    k1 = math.pi / (2 * bar.L_um)
    bound = 2 * bar.tau_s * (1 + (bar.penetration_length_um * k1) ** 2)
    prot = StressProtocol(base.protocol.sigma_out_Pa)
    rows = []
    for factor in (0.25, 0.5, 0.8, 0.95, 1.05, 1.2, 2.0, 5.0):
        dt = factor * bound
        t_out = dt * np.arange(1, round(2000.0 / dt) + 1)
        problem = Problem("stability", bar, prot, Request(t_s=t_out, strain_energy=True))
        ref, _, _ = timed(problem, "exact", SolverOptions(tol=1e-10), repeats=1)
        for solver, grade in (
            ("fe-bdf1", False),
            ("fe-bdf2", False),
            ("fe-bdf2", True),
            ("seed", False),
        ):
            opts = SolverOptions(dt_s=dt, grade=grade)
            sol, t, msg = timed(problem, solver, opts, 1)
            err = relative_error(problem, sol, ref) if sol is not None else np.inf
            label = solver + (" graded" if grade else "")
            rows.append(
                dict(
                    dt_over_bound=factor,
                    dt_s=dt,
                    tau_s=bar.tau_s,
                    bound_s=bound,
                    solver=label,
                    stable=bool(err < 1.0),
                    error=err,
                    message=msg,
                )
            )
    return pd.DataFrame(rows)


def _plots(out: Path, wp: pd.DataFrame, st: pd.DataFrame, stab: pd.DataFrame) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {
        "exact": "k",
        "exact (NumPy)": "0.55",
        "fe-bdf1": "tab:blue",
        "fe-bdf2": "tab:green",
        "seed": "tab:red",
        "fe-bdf2 graded": "tab:olive",
    }
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    for ax, (name, title) in zip(
        axes,
        (
            ("kymograph", "kymograph: 10 paths x 13 points (glass)"),
            ("strain_energy", "strain energy: 3 pulses, 360 samples (substrate)"),
        ),
        strict=True,
    ):
        sub = wp[(wp.problem == name) & np.isfinite(wp.error) & (wp.error > 0)]
        for solver, grp in sub.groupby("solver"):
            grp = grp.sort_values("time_s")
            ax.scatter(grp.error, grp.time_s, s=8, alpha=0.25, color=colors[solver])
            front = grp[grp.error <= grp.error.cummin()]  # Pareto front: fastest per accuracy
            ax.plot(front.error, front.time_s, "-o", ms=3, color=colors[solver], label=solver)
        for prob, label, err, t in FENICS:
            if prob == name:
                marker = "x" if "re-assembled" in label else "+"
                ax.scatter(
                    [err], [t], marker=marker, s=60, color="tab:purple", label=f"{label} (quoted)"
                )
        ax.set(
            xscale="log",
            yscale="log",
            xlabel="relative error against exact",
            ylabel="time per forward solve (s)",
            title=title,
        )
        ax.invert_xaxis()
        ax.grid(True, which="both", alpha=0.3)
        handles, labels = ax.get_legend_handles_labels()
        uniq = dict(zip(labels, handles, strict=True))
        ax.legend(uniq.values(), uniq.keys(), fontsize=7)
    for ext in ("png", "svg"):
        fig.savefig(out / f"work_precision.{ext}", dpi=150)
    plt.close(fig)

    sub = st[(st.solver != "exact") & (st.rheology == "maxwell")].copy()
    sub["label"] = sub.solver + " / " + sub.resolution
    piv = sub.pivot_table(index="case", columns="label", values="error", aggfunc="first")
    piv = piv.reindex([c.name for c in stiff_cases()])
    vals = np.log10(np.clip(piv.to_numpy(dtype=float), 1e-8, 1e2))
    fig, ax = plt.subplots(figsize=(9, 7), constrained_layout=True)
    im = ax.imshow(vals, cmap="viridis_r", vmin=-7, vmax=0, aspect="auto")
    ax.set_xticks(range(piv.shape[1]), piv.columns, rotation=40, ha="right", fontsize=8)
    ax.set_yticks(range(piv.shape[0]), piv.index, fontsize=8)
    for (i, j), v in np.ndenumerate(piv.to_numpy(dtype=float)):
        text = "blow-up" if not np.isfinite(v) else f"{v:.0e}"
        ax.text(
            j,
            i,
            text,
            ha="center",
            va="center",
            fontsize=6,
            color="w" if np.isfinite(v) and v < 1e-3 else "k",
        )
    fig.colorbar(im, ax=ax, label="log10 relative error")
    ax.set_title("stiff and extreme cases (fixed: 100 elements, dt = 10 s)")
    for ext in ("png", "svg"):
        fig.savefig(out / f"stiff_cases.{ext}", dpi=150)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    for solver, grp in stab.groupby("solver"):
        err = np.where(grp.error < 1e3, grp.error, 1e3)
        ax.plot(grp.dt_over_bound, err, "-o", color=colors[solver], label=solver)
    ax.axvline(1.0, color="gray", ls="--")
    ax.text(1.05, 1e-6, "seed bound\n2 tau (1 + lp^2 k1^2)", fontsize=7)
    ax.set(
        xscale="log",
        yscale="log",
        xlabel="dt / stability bound of the seed scheme",
        ylabel="relative error (1e3 = diverged)",
        title="substrate, tau = 5.4 s: seed scheme vs implicit",
    )
    ax.legend(fontsize=8)
    for ext in ("png", "svg"):
        fig.savefig(out / f"stability.{ext}", dpi=150)
    plt.close(fig)


def _summary(wp: pd.DataFrame, st: pd.DataFrame, stab: pd.DataFrame) -> str:
    lines = ["# Verification summary", ""]
    lines.append("## Fastest solve reaching a relative error (time = minimum of repeats)")
    lines.append("")
    lines.append("| problem | solver | error <= 1e-3 | error <= 1e-4 | error <= 1e-6 |")
    lines.append("|---|---|---|---|---|")
    for (prob, solver), grp in wp.groupby(["problem", "solver"]):
        cells = []
        for target in (1e-3, 1e-4, 1e-6):
            ok = grp[grp.error <= target]
            cells.append(f"{ok.time_s.min() * 1e3:.2f} ms" if len(ok) else "not reached")
        lines.append(f"| {prob} | {solver} | " + " | ".join(cells) + " |")
    lines += ["", "## Stiff cases: largest error of each solver", ""]
    lines.append("| solver / resolution | cases bounded | cases oscillating | worst error |")
    lines.append("|---|---|---|---|")
    for (solver, res), grp in st[st.solver != "exact"].groupby(["solver", "resolution"]):
        worst = grp.error.replace(np.inf, np.nan).max()
        lines.append(
            f"| {solver} / {res} | {int(grp.bounded.sum())}/{len(grp)} | "
            f"{int(grp.oscillates.sum())} | {worst:.1e} |"
        )
    lines += ["", "## Stiff cases of every rheology: the exact solver", ""]
    lines.append("| rheology | cases solved | largest estimated error | most modes | slowest |")
    lines.append("|---|---|---|---|---|")
    ex = st[st.solver == "exact"]
    for rheology, grp in ex.groupby("rheology", sort=False):
        modes = grp.resolution.str.extract(r"(\d+) modes")[0].astype(float)
        lines.append(
            f"| {rheology} | {int(grp.bounded.sum())}/{len(grp)} | {grp.error.max():.1e} | "
            f"{int(modes.max())} | {grp.time_s.max() * 1e3:.0f} ms |"
        )
    lines += ["", "## Seed scheme across its stability bound (substrate, tau = 5.4 s)", ""]
    piv = stab.pivot_table(index="dt_over_bound", columns="solver", values="error")
    lines.append("| dt / bound | " + " | ".join(piv.columns) + " |")
    lines.append("|---" * (1 + piv.shape[1]) + "|")
    for f, row in piv.iterrows():
        cells = ["diverged" if not v < 1.0 else f"{v:.1e}" for v in row]
        lines.append(f"| {f:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def build_report(out: str | Path, quick: bool = False, repeats: int = 5) -> Path:
    """Compute every table and figure of the report into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    wp = work_precision(quick=quick, repeats=repeats)
    st = stiff_table(repeats=1 if quick else 3, tol_other=1e-5 if quick else 1e-6)
    stab = stability_table()
    write_parquet(wp, out / "work_precision.parquet", {"quick": quick, "repeats": repeats})
    write_parquet(st, out / "stiff_cases.parquet", {"fixed": "100 elements, dt = 10 s"})
    write_parquet(stab, out / "stability.parquet", {})
    _plots(out, wp, st, stab)
    (out / "summary.md").write_text(_summary(wp, st, stab), encoding="utf-8")
    return out
