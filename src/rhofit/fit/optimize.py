"""Bounded Nelder–Mead in log10 coordinates with a seeded multistart.

Each start runs ``scipy.optimize.minimize(method="Nelder-Mead")`` with bounds, the adaptive
coefficients (Gao and Han, better in several dimensions), an explicit initial simplex
(edges of ``simplex_step`` decades, turned inwards at a bound) and the tolerances
``xatol`` (decades) and ``fatol`` (chi-square units of f = n log(RSS/n)); the best start is
restarted once from a fresh simplex, the usual cure for a collapsed simplex. Starts: the
nominal point, then points drawn uniformly within ``start_spread`` decades of it (clipped to
the bounds) from the cell's own :class:`numpy.random.SeedSequence` child.
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

__all__ = ["FitOptions", "StartResult", "multistart", "nelder_mead", "cell_seed"]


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


def multistart(
    fun: Callable[[np.ndarray], float],
    nominal: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    options: FitOptions,
    seed: np.random.SeedSequence,
    progress: Callable[[str], None] | None = None,
) -> tuple[list[StartResult], StartResult, float]:
    """All starts (sorted by f), the best (restarted once) and the wall time in s."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    starts = [np.clip(nominal, lo, hi)]
    for _ in range(options.n_starts - 1):
        a = np.maximum(lo, nominal - options.start_spread)
        b = np.minimum(hi, nominal + options.start_spread)
        starts.append(rng.uniform(a, b))
    results = []
    for i, x0 in enumerate(starts):
        x, f, nfev, status, msg = nelder_mead(fun, x0, lo, hi, options)
        results.append(StartResult(i, x0, x, f, nfev, status, msg))
        if progress:
            progress(f"start {i + 1}/{len(starts)}: f = {f:.4f} ({status}, {nfev} evaluations)")
    results.sort(key=lambda r: r.f)
    best = results[0]
    x, f, nfev, status, msg = nelder_mead(
        fun, best.x, lo, hi, options, step=0.5 * options.simplex_step
    )
    if f <= best.f:
        best = StartResult(best.index, best.x0, x, f, best.nfev + nfev, status, msg)
    else:
        best = StartResult(
            best.index, best.x0, best.x, best.f, best.nfev + nfev, best.status, best.message
        )
    if progress:
        progress(f"best: f = {best.f:.4f} ({best.status})")
    return results, best, time.perf_counter() - t0
