"""Bounded Nelder–Mead in log10 coordinates with a seeded multistart.

Each start runs ``scipy.optimize.minimize(method="Nelder-Mead")`` with bounds, the adaptive
coefficients (Gao and Han, better in several dimensions), an explicit initial simplex
(edges of ``simplex_step`` decades, turned inwards at a bound) and the tolerances
``xatol`` (decades) and ``fatol`` (chi-square units of f = n log(RSS/n)); the best start is
restarted once from a fresh simplex, the usual cure for a collapsed simplex. Starts: the
nominal point, then points drawn uniformly within ``start_spread`` decades of it (clipped to
the bounds) from the cell's own :class:`numpy.random.SeedSequence` child.

A :class:`~rhofit.fit.budget.FitTimeLimit` raised by the objective ends the multistart: the
start it interrupts keeps the best point it had seen, with the status ``time_limit``.
"""

from __future__ import annotations

import math
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from rhofit.fit.budget import FitTimeLimit

__all__ = ["FitOptions", "StartResult", "multistart", "nelder_mead", "cell_seed", "scale_choice"]


@dataclass(frozen=True)
class FitOptions:
    """Optimiser, multistart and profile settings (config ``fit``)."""

    n_starts: int = 4
    seed: int = 20170619
    start_spread: float = 1.0  # decades around the nominal point
    simplex_step: float = 0.3  # decades
    xatol: float = 1e-3
    fatol: float = 1e-3
    maxfev_per_dim: int = 400
    # the multistart stops early once two starts reach the best f within this (chi-square
    # units of f; 0: every start runs)
    starts_agree: float = 0.0
    # restarts from a better point a later stage meets (a profile, the Hessian, a test),
    # at most (rhofit.fit.repair); 0: none, the better point named in the status
    max_repairs: int = 3
    # an isolated outlying point (a bad frame of a trace, a mark far off its path): "exclude"
    # it from the fit, named in the status and the diagnostics; "keep" it, named only
    outliers: str = "exclude"
    # the sandwich widening of the intervals (rhofit.fit.robust): of a "misfit" fit only,
    # of "always" every fit, or "never"
    widen: str = "misfit"
    solver_tol: float = 1e-5
    profiles: bool = True
    level: float = 0.95
    profile_max_steps: int = 12
    # identifiable: the profile interval closes on both sides and spans at most this factor
    identifiable_max_ratio: float = 2.0
    scale: dict = field(
        default_factory=lambda: {
            "kymograph": ("sigma_act_Pa", 5000.0),
            "strain_energy": ("E_Pa", 2300.0),
        }
    )
    lp: str = "fixed"
    # every fit ends: wall-time budget of a fit and of one objective evaluation (s); a fit
    # that hits either ends with status time_limit and its best point
    time_budget_s: float = 300.0
    evaluation_budget_s: float = 30.0
    # an estimate within this many decades of a bound (of its coordinate, or of a physical
    # parameter in the table) is at the bound: status at_bound, interval open on that side
    bound_margin: float = 0.01
    # error model of the data: "ar1" (AR(1) along each path / the trace, rho estimated
    # from the residuals, generalised least squares) or "iid" (independent errors)
    error_model: str = "ar1"
    # significance levels: a fit that does not beat the model without motion / without a
    # light response (F test) is no_signal; residual runs fewer than chance (runs test, after
    # the error model) mark a misfit
    signal_alpha: float = 0.01
    misfit_alpha: float = 0.01
    # how long the background stress has acted before t = 0, per scene (s or inf), for
    # cells whose sheet row gives none; 0: the seed's start from rest
    history_s: dict = field(default_factory=lambda: {"kymograph": 0.0, "strain_energy": 0.0})
    # what a strain-energy trace measures: "coupling" (the whole coupling spring) or
    # "substrate" (its substrate share, what traction-force microscopy measures)
    strain_energy: str = "coupling"


@dataclass(frozen=True)
class StartResult:
    index: int
    x0: np.ndarray
    x: np.ndarray
    f: float
    nfev: int
    status: str
    message: str


def cell_seed(seed: int, cell_id: str) -> np.random.SeedSequence:
    """The cell's own child of the run's seed: independent of the order of the cell sheet."""
    return np.random.SeedSequence(seed, spawn_key=(zlib.crc32(cell_id.encode()),))


def _simplex(x0: np.ndarray, lo: np.ndarray, hi: np.ndarray, step: float) -> np.ndarray:
    sim = np.tile(x0, (x0.size + 1, 1))
    for i in range(x0.size):
        d = step if x0[i] + step <= hi[i] else -step
        sim[i + 1, i] = np.clip(x0[i] + d, lo[i], hi[i])
    return sim


def nelder_mead(
    fun: Callable[[np.ndarray], float],
    x0: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    options: FitOptions,
    step: float | None = None,
    maxfev: int | None = None,
    xatol: float | None = None,
    fatol: float | None = None,
) -> tuple[np.ndarray, float, int, str, str]:
    """One bounded Nelder–Mead run; returns (x, f, nfev, status, message)."""
    x0 = np.clip(np.asarray(x0, dtype=float), lo, hi)
    if x0.size == 0:
        return x0, float(fun(x0)), 1, "converged", "nothing to optimise"
    maxfev = maxfev or options.maxfev_per_dim * x0.size
    res = minimize(
        fun,
        x0,
        method="Nelder-Mead",
        bounds=list(zip(lo, hi, strict=True)),
        options={
            "initial_simplex": _simplex(x0, lo, hi, step or options.simplex_step),
            "xatol": xatol or options.xatol,
            "fatol": fatol or options.fatol,
            "maxfev": maxfev,
            "adaptive": True,
        },
    )
    at_bound = np.any((res.x - lo < 1e-3) | (hi - res.x < 1e-3))
    if not res.success:
        status = "max_evaluations"
    elif at_bound:
        status = "at_bound"
    else:
        status = "converged"
    return res.x, float(res.fun), int(res.nfev), status, str(res.message)


def _agree(results: list[StartResult], tol: float) -> bool:
    """Two starts end within ``tol`` of the lowest f (neither stopped by the budget)."""
    if tol <= 0 or len(results) < 2:
        return False
    f = sorted(r.f for r in results if r.status != "time_limit")
    return len(f) >= 2 and f[1] - f[0] <= tol


def multistart(
    fun: Callable[[np.ndarray], float],
    nominal: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    options: FitOptions,
    seed: np.random.SeedSequence,
    progress: Callable[[str], None] | None = None,
    extra_starts: tuple[np.ndarray, ...] = (),
) -> tuple[list[StartResult], StartResult, float]:
    """All starts (sorted by f), the best (restarted once) and the wall time in s.

    The starts: the nominal point, ``extra_starts`` (e.g. the optimum of a nested model),
    then ``options.n_starts - 1`` random points around the nominal one. The nominal and the
    extra starts always run; once two starts end within ``options.starts_agree`` of the
    lowest f, the remaining random ones are not run: two starts found the same lowest basin
    (a start that finds a lower one makes the two no longer the lowest, and the search goes
    on).
    """
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    starts = [np.clip(nominal, lo, hi)] + [np.clip(x, lo, hi) for x in extra_starts]
    for _ in range(options.n_starts - 1):
        a = np.maximum(lo, nominal - options.start_spread)
        b = np.minimum(hi, nominal + options.start_spread)
        starts.append(rng.uniform(a, b))
    results = []
    seen = {"x": None, "f": np.inf, "nfev": 0}

    def tracked(x):
        f = fun(x)
        seen["nfev"] += 1
        if f < seen["f"]:
            seen["x"], seen["f"] = np.array(x, dtype=float), float(f)
        return f

    for i, x0 in enumerate(starts):
        seen.update(x=np.array(x0, dtype=float), f=np.inf, nfev=0)
        try:
            x, f, nfev, status, msg = nelder_mead(tracked, x0, lo, hi, options)
        except FitTimeLimit as exc:
            if np.isfinite(seen["f"]):
                results.append(
                    StartResult(i, x0, seen["x"], seen["f"], seen["nfev"], "time_limit", str(exc))
                )
            if progress:
                progress(f"start {i + 1}/{len(starts)}: stopped, {exc}")
            break
        results.append(StartResult(i, x0, x, f, nfev, status, msg))
        if progress:
            progress(f"start {i + 1}/{len(starts)}: f = {f:.4f} ({status}, {nfev} evaluations)")
        # the nominal and the given starts always run; random ones only until two agree
        if i >= len(extra_starts) and i + 1 < len(starts) and _agree(results, options.starts_agree):
            if progress:
                progress(f"two starts agree within {options.starts_agree:g} in f: the rest skipped")
            break
    if not results:  # not one evaluation finished within the budget
        msg = "the time budget ran out before the first evaluation of the first start ended"
        raise FitTimeLimit(msg)
    results.sort(key=lambda r: r.f)
    best = results[0]
    stopped = [r for r in results if r.status == "time_limit"]
    if stopped:
        best = StartResult(
            best.index, best.x0, best.x, best.f, best.nfev, "time_limit", stopped[0].message
        )
        if progress:
            progress(f"best: f = {best.f:.4f} (time_limit)")
        return results, best, time.perf_counter() - t0
    seen.update(x=np.array(best.x, dtype=float), f=best.f, nfev=0)
    try:
        x, f, nfev, status, msg = nelder_mead(
            tracked, best.x, lo, hi, options, step=0.5 * options.simplex_step
        )
    except FitTimeLimit as exc:
        x, f, nfev, status, msg = seen["x"], seen["f"], seen["nfev"], "time_limit", str(exc)
    if f <= best.f:
        best = StartResult(best.index, best.x0, x, f, best.nfev + nfev, status, msg)
    else:
        best = StartResult(
            best.index,
            best.x0,
            best.x,
            best.f,
            best.nfev + nfev,
            "time_limit" if status == "time_limit" else best.status,
            best.message,
        )
    if progress:
        progress(f"best: f = {best.f:.4f} ({best.status})")
    return results, best, time.perf_counter() - t0


def scale_choice(scale: dict) -> dict[str, tuple[str, float]]:
    """Config ``fit.scale`` (``{scene: {parameter, value}}``) as ``{scene: (parameter,
    value)}``, the form of :attr:`FitOptions.scale` and of the truth's scaling."""
    return {scene: (v["parameter"], float(v["value"])) for scene, v in scale.items()}


def fit_options(cfg: dict | None) -> FitOptions:
    """FitOptions from the ``fit`` section of config.yaml (missing keys: defaults)."""
    cfg = cfg or {}
    kw = {}
    simple = {
        "n_starts": "n_starts",
        "seed": "seed",
        "start_spread_decades": "start_spread",
        "simplex_step_decades": "simplex_step",
        "xatol_decades": "xatol",
        "fatol": "fatol",
        "maxfev_per_dim": "maxfev_per_dim",
        "starts_agree": "starts_agree",
        "max_repairs": "max_repairs",
        "outliers": "outliers",
        "widen": "widen",
        "solver_tol": "solver_tol",
        "profiles": "profiles",
        "level": "level",
        "lp": "lp",
        "profile_max_steps": "profile_max_steps",
        "identifiable_max_ratio": "identifiable_max_ratio",
        "strain_energy": "strain_energy",
        "bound_margin": "bound_margin",
        "time_budget_s": "time_budget_s",
        "evaluation_budget_s": "evaluation_budget_s",
        "error_model": "error_model",
        "signal_alpha": "signal_alpha",
        "misfit_alpha": "misfit_alpha",
    }
    for key, attr in simple.items():
        if key in cfg:
            kw[attr] = cfg[key]
    if "scale" in cfg:
        kw["scale"] = scale_choice(cfg["scale"])
    if "history_s" in cfg:
        kw["history_s"] = {"kymograph": 0.0, "strain_energy": 0.0} | {
            scene: float(v) for scene, v in cfg["history_s"].items()
        }
        if math.isinf(kw["history_s"]["strain_energy"]):
            msg = (
                "fit.history_s.strain_energy: .inf (a steady state) does not exist on a "
                "substrate, where a Maxwell fluid on springs creeps for ever; give seconds"
            )
            raise ValueError(msg)
    return FitOptions(**kw)
