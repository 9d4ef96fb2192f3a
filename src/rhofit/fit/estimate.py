"""The estimate of one cell's fit: multistart, the error model's refinement, the tests of
signal, and the coordinates at their bounds (stage one of :func:`rhofit.fit.cell.fit_cell`).

The multistart walks the objective's :attr:`~rhofit.fit.objective.Objective.outer_pos`: the
non-linear coordinates, or fewer where the objective
:attr:`~rhofit.fit.objective.Objective.solves_inside` (the strain energy's stresses), the
rest solved inside by :meth:`~rhofit.fit.objective.Objective.profiled`. With
``fit.error_model: ar1`` the AR(1) correlation is estimated from the residuals of the
independent-error fit and the optimum refined under it (:func:`_refit_ar1`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.special import fdtrc  # f.sf of scipy.stats, without its import

from rhofit.fit.budget import Budget, Budgeted, FitTimeLimit
from rhofit.fit.noise import AR1, diagnostics
from rhofit.fit.objective import Objective
from rhofit.fit.optimize import FitOptions, StartResult, cell_seed, multistart, nelder_mead
from rhofit.fit.record import CellRecord


@dataclass(eq=False)
class _Estimate:
    """What the estimate stage found: the optimum, its tests and its status so far."""

    best: StartResult
    starts: list
    ev: object  # Evaluation at the reported point
    f_starts: float  # the multistart's best f, under independent errors (its waterfall)
    status: str
    signal_p: float
    no_signal: bool
    rho: float
    adequacy: dict
    misfit: bool
    at_lo: np.ndarray
    at_hi: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    seed: object
    t_fit: float
    #: the restarts from better points the later stages met (:mod:`rhofit.fit.repair`)
    repairs: list = field(default_factory=list)


def _estimate(
    raw: Objective,
    obj: Budgeted,
    budget: Budget,
    record: CellRecord,
    options: FitOptions,
    progress,
) -> _Estimate:
    """Multistart Nelder–Mead, the AR(1) refinement, the signal test, residual diagnostics
    and the coordinates at their bounds."""
    lo, hi, nom = obj.bounds()
    nl = obj.nl_pos
    seed = cell_seed(options.seed, record.cell_id)

    def f_nl(theta_nl):
        return obj.evaluate(theta_nl).f

    try:
        if raw.solves_inside:  # strain energy: the stresses solved inside
            starts, best, t_fit = _multistart_outer(obj, nom, lo, hi, options, seed, progress)
        else:
            starts, best, t_fit = multistart(f_nl, nom[nl], lo[nl], hi[nl], options, seed, progress)
    except FitTimeLimit as exc:  # not one evaluation ended in time: report the nominal point
        starts, t_fit = [], budget.elapsed()
        best = StartResult(
            0, nom[nl], nom[nl], math.nan, budget.evaluations, "time_limit", str(exc)
        )
    ev = raw.evaluate(best.x)  # outside the budget: the reported point is always evaluated
    status = best.status
    f_starts = best.f
    signal_p = _signal_p(raw, ev, len(obj.coords.names) + raw.n_nuisance)
    rho = 0.0
    if options.error_model == "ar1" and status != "time_limit":
        best, ev, status = _refit_ar1(raw, obj, best, ev, lo[nl], hi[nl], options, progress)
        rho = raw.noise.rho
    est = _Estimate(
        best, starts, ev, f_starts, status, signal_p, False, rho, {}, False, lo, hi, lo, hi,
        seed, t_fit,
    )  # fmt: skip
    return _assessed(raw, budget, est, best, ev, status, options)


def _assessed(raw, budget: Budget, est: _Estimate, best, ev, status: str, options) -> _Estimate:
    """``est`` at the point ``best``/``ev`` with the optimiser's ``status``: the signal test's
    verdict (its p is the first fit's), the residual diagnostics, the misfit and the
    coordinates at their bounds."""
    if status == "time_limit":
        status = f"time_limit ({budget.exceeded})"
    no_signal = est.signal_p > options.signal_alpha
    if no_signal:
        status = "no_signal" if status == "converged" else f"no_signal; {status}"
    adequacy = diagnostics(raw.noise, ev.residuals)
    at_lo, at_hi = _at_bounds(ev.theta, est.lo, est.hi, options.bound_margin)
    if np.any(at_lo | at_hi) and status == "converged":
        status = "at_bound"
    misfit = bool(adequacy["misfit_p"] < options.misfit_alpha)
    return replace(
        est, best=best, ev=ev, status=status, no_signal=no_signal, adequacy=adequacy,
        misfit=misfit, at_lo=at_lo, at_hi=at_hi,
    )  # fmt: skip


def _signal_p(obj, ev, n_par: int) -> float:
    """F test of the fit against the model without motion (or without a light response).

    p-value of (RSS0 - RSS) / (p - p0) over RSS / (n - p), with the independent-error RSS of
    the first fit; 1 when the model explains nothing (or there is nothing to explain).
    """
    rss0, p0 = obj.null_rss()
    rss, n = ev.rss, obj.n
    if not (rss0 > 1e-300) or rss >= rss0 or n <= n_par or n_par <= p0:
        return 1.0
    if rss <= 1e-300:
        return 0.0
    F = ((rss0 - rss) / (n_par - p0)) / (rss / (n - n_par))
    return float(fdtrc(n_par - p0, n - n_par, F))


def _loglik(ev, n: int, noise: AR1) -> float:
    """Gaussian log-likelihood at the estimate, the noise variance profiled out."""
    return -0.5 * (n * math.log(max(ev.rss, 1e-300) / n) + n * (1 + math.log(2 * math.pi))) + (
        -0.5 * noise.log_term()
    )


def _fit_jacobian(raw, obj, x: np.ndarray, ev, h: float = 1e-4) -> np.ndarray:
    """Derivatives of the raw residuals at the fit in every fitted value: the non-linear
    coordinates (forward differences of the residuals with the linear values and nuisances
    solved inside), the values solved inside (the kymograph's X and s_j) and the drift."""
    r0 = ev.extra["raw_residuals"]
    cols = []
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = h
        cols.append((obj.evaluate(x + e).extra["raw_residuals"] - r0) / h)
    inner = ev.extra.get("inner_jacobian")
    if inner is not None:
        cols.extend(inner.T)
    for term in raw.terms.values():  # a nuisance solved inside: its column
        if term.nuisance:
            cols.append(term.column)
    return np.column_stack(cols) if cols else np.zeros((r0.size, 0))


def _multistart_outer(obj, nom, lo, hi, options, seed, progress):
    """The multistart over the strain-energy coordinates other than the stresses', which
    :meth:`~rhofit.fit.energy.EnergyObjective.profiled` solves inside (variable projection):
    the starts and the best in every coordinate (a start's x0 with the stresses' nominal
    values; its x with the stresses solved there, as the evaluation that gave its f)."""
    out = obj.outer_pos
    solved = {}  # every point evaluated: its coordinates with the stresses solved

    def f(x):
        value, theta = obj.profiled(x)
        solved[np.asarray(x, dtype=float).tobytes()] = theta
        return value

    starts, best, t_fit = multistart(f, nom[out], lo[out], hi[out], options, seed, progress)

    def full(r):
        x0 = nom.copy()
        x0[out] = r.x0
        x = solved.get(np.asarray(r.x, dtype=float).tobytes())
        if x is None:  # not a point of the walk (e.g. clipped by the simplex): solve it
            x = obj.unwrapped.profiled(r.x)[1]
        return replace(r, x0=x0, x=x)

    return [full(r) for r in starts], full(best), t_fit


def _refit_ar1(raw, obj, best, ev, lo, hi, options, progress):
    """Feasible GLS: rho from the independent-error fit (corrected for what the fit itself
    absorbs of the errors), then the optimum refined under it."""
    x = np.asarray(best.x, dtype=float)
    try:
        jac = _fit_jacobian(raw, obj, x, ev)
    except FitTimeLimit:  # no time for the fit's own bias: the correction for the means
        jac = None
    rho = raw.noise.estimate(ev.residuals, jac)
    ev = raw.evaluate(x)  # the differences moved the inner warm start: back to the fit
    if rho == 0.0:
        return best, ev, best.status
    raw.noise.rho = rho
    if progress:
        progress(f"error model: AR(1) with rho = {rho:.3f}; refining")
    return refine(raw, obj, best, best.x, lo, hi, options)


def refine(raw, obj, best, x, lo, hi, options):
    """One Nelder–Mead run from ``x`` (every non-linear coordinate), its simplex half the
    multistart's, over the coordinates the multistart walks (the strain energy's stresses
    solved inside, :func:`_multistart_outer`); a time limit keeps the best point reached.
    ``lo``/``hi``: the non-linear coordinates' bounds. Returns ``best`` moved there (its
    evaluations added), the evaluation and the status."""
    seen = {"x": np.asarray(x, dtype=float), "f": np.inf, "n": 0}
    out = raw.outer_pos if raw.solves_inside else None

    def tracked(y):
        if out is None:
            f = obj.evaluate(y).f
        else:
            f, y = obj.profiled(y)
        seen["n"] += 1
        if f < seen["f"]:
            seen["x"], seen["f"] = np.array(y, dtype=float), f
        return f

    x0, lo0, hi0 = (x, lo, hi) if out is None else (x[out], lo[out], hi[out])
    try:
        y, f, nfev, status, msg = nelder_mead(
            tracked, x0, lo0, hi0, options, step=0.5 * options.simplex_step
        )
        if out is not None:  # the coordinates of the best point, its stresses solved
            y = seen["x"]
    except FitTimeLimit as exc:  # keep the best point the refinement reached
        y, status, msg, nfev = seen["x"], "time_limit", str(exc), seen["n"]
    ev = raw.evaluate(y)
    best = StartResult(best.index, best.x0, y, ev.f, best.nfev + nfev, status, msg)
    return best, ev, status


def _at_bounds(theta, lo, hi, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Which coordinates lie within ``margin`` decades of their lower and upper bounds."""
    return theta - lo < margin, hi - theta < margin


def _bound_sides(names, at_lo: np.ndarray, at_hi: np.ndarray) -> dict[str, str]:
    """``{name: "lower" | "upper"}`` of the coordinates at a bound (:func:`_at_bounds`)."""
    sides = np.where(at_hi, "upper", np.where(at_lo, "lower", ""))
    return {name: str(s) for name, s in zip(names, sides, strict=True) if s}
