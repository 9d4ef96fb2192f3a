"""Fit one cell: multistart, profiles, identifiability, and the tables that record it.

Tables of a cell fit (:class:`CellFit`):

* ``parameters``: one row per physical parameter and identifiable combination:
  ``cell_id, condition, scene, parameter, kind, value, ci_low, ci_high, identifiability,
  unit, bound``. Physical parameters are named as the keys of ``rhofit simulate``'s P.yaml
  (pulse-numbered in the strain-energy scene, e.g. ``tau_act_s_2``); combinations as
  ``tau_s``, ``ell_um``, ``sigma_act_over_gamma_um2_per_s``, ``sigma_act_sq_over_E_Pa_1``...;
  values in the unit of the name. Intervals: 95 % profile-likelihood intervals for the
  fitted coordinates (``-inf``/``inf`` where open); for physical parameters the data do not
  identify, the interval is conditional on the scale choice (Wald, from the coordinates'
  covariance).
* ``curves``: the fitted model (kymograph: ``path_id, t_s, X_um, x_um, v_um_per_s``;
  strain energy: ``t_s, strain_energy_pJ``).
* ``starts``: the multistart waterfall (``start, f, delta_f, nfev, status``).
* ``residuals``: per mark (kymograph: ``path_id, t_s, x_um, fit_um, residual_um,
  whitened_um``) or sample (strain energy: ``t_s, strain_energy_pJ, fit_pJ, residual_pJ,
  whitened_pJ``): the residuals and their values under the error model's whitening.
* ``profiles``: ``parameter, value, delta_f`` of every profile point.
* ``meta``: objective, noise, evaluations, status, seed, run times, scale choice.

Bounds: an estimate within ``fit.bound_margin`` decades of a bound (of its coordinate's box,
or a physical parameter of its table bounds) is at the bound: the row's ``bound`` says which
(``lower``/``upper``), the cell's status is ``at_bound``, the interval of every quantity the
bound stops is open on that side (0 or inf) and none of them is ``identifiable``. The
data then bound the quantity from one side only (e.g. no creep over the record: tau is
bounded from below).

Statuses: ``converged``; ``at_bound``; ``max_evaluations`` (Nelder–Mead ran out of
evaluations); ``time_limit (...)`` (the fit's or one evaluation's time budget ran out,
``fit.time_budget_s``/``fit.evaluation_budget_s``: the best point seen is reported, and
quantities not profiled in time are ``not_profiled`` with open intervals); notes after a
semicolon (too few points, a better optimum found by a profile).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd
from scipy.special import chdtrc, fdtrc  # chi2.sf, f.sf of scipy.stats, without its import

from rhofit.fit.budget import Budget, Budgeted, FitTimeLimit
from rhofit.fit.coords import EnergyCoords, KymographCoords
from rhofit.fit.energy import EnergyObjective
from rhofit.fit.kymograph import KymographObjective
from rhofit.fit.noise import AR1, diagnostics
from rhofit.fit.optimize import FitOptions, StartResult, cell_seed, multistart, nelder_mead
from rhofit.fit.profiles import (
    flat_profile,
    gauss_newton_hessian,
    interval_threshold,
    null_directions,
    profile,
)
from rhofit.fit.record import CellRecord
from rhofit.models.parameters import (
    NUISANCE_IDS,
    OPTIONAL_IDS,
    PULSE_IDS,
    ParameterSpec,
    base_id,
    unit_of,
)

__all__ = ["CellFit", "fit_cell"]


@dataclass(frozen=True, eq=False)
class CellFit:
    record: CellRecord
    parameters: pd.DataFrame
    curves: pd.DataFrame
    starts: pd.DataFrame
    residuals: pd.DataFrame
    profiles: pd.DataFrame
    meta: dict


def cell_history(record: CellRecord, options: FitOptions) -> float:
    """The record's history_s, or the config's default for its scene."""
    if record.history_s is not None:
        return record.history_s
    return float(options.history_s.get(record.scene, 0.0))


def _objective(record: CellRecord, specs: dict, options: FitOptions):
    history = cell_history(record, options)
    if record.scene == "kymograph":
        coords = KymographCoords(specs["kymograph"], options.scale["kymograph"])
        return KymographObjective(record, coords, options.solver_tol, history)
    coords = EnergyCoords(
        specs["strain_energy"], options.scale["strain_energy"], len(record.pulses), lp=options.lp
    )
    return EnergyObjective(record, coords, options.solver_tol, history, options.strain_energy)


def _physical_specs(obj, specs: dict[str, ParameterSpec]) -> dict[str, ParameterSpec]:
    """Specs per physical id (strain energy: one per pulse)."""
    return {pid: specs[base_id(pid)] for pid in obj.coords.physical_ids}


def fit_cell(
    record: CellRecord,
    specs: dict[str, dict[str, ParameterSpec]],
    options: FitOptions | None = None,
    progress: Callable[[str], None] | None = None,
) -> CellFit:
    """Fit one cell's record (see the module docstring for what is returned).

    ``specs``: the parameter table, ``{scene: {parameter_id: ParameterSpec}}``
    (:func:`rhofit.io.parameter_table.read_parameter_table`). Four stages: estimate
    (multistart, error model, signal and adequacy tests), profile (intervals, null
    directions of the physical parameters, nuisance terms), classify (bounds, misfit:
    the status) and tabulate.
    """
    options = options or FitOptions()
    if options.error_model not in ("ar1", "iid"):
        msg = f"fit.error_model must be ar1 or iid, got {options.error_model!r}"
        raise ValueError(msg)
    t_start = time.perf_counter()
    raw = _objective(record, specs, options)
    budget = Budget(options.time_budget_s, options.evaluation_budget_s, progress)
    obj = Budgeted(raw, budget)
    est = _estimate(raw, obj, budget, record, options, progress)
    t_prof = time.perf_counter()
    prof = _profile_all(raw, obj, est, specs[record.scene], options, progress)
    status, bounds_hit = _classify(obj, est, prof, options.bound_margin)
    t_end = time.perf_counter()
    times = {"time_fit_s": est.t_fit, "time_profiles_s": t_end - t_prof,
             "time_total_s": time.perf_counter() - t_start}  # fmt: skip
    tables = _tabulate(record, raw, obj, est, prof, bounds_hit, specs[record.scene], options)
    tables.meta.update(status=status, **times)
    return tables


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


def _estimate(raw, obj, budget, record, options, progress) -> _Estimate:
    """Multistart Nelder–Mead, the AR(1) refinement, the signal test, residual diagnostics
    and the coordinates at their bounds."""
    allc = obj.coords.coords
    lo = np.array([c.lower for c in allc])
    hi = np.array([c.upper for c in allc])
    nom = np.array([c.nominal for c in allc])
    nl = obj.nl_pos
    seed = cell_seed(options.seed, record.cell_id)

    def f_nl(theta_nl):
        return obj.evaluate(theta_nl).f

    try:
        if getattr(raw, "profiles_amplitudes", False):  # strain energy: amplitudes inside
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
    if status == "time_limit":
        status = f"time_limit ({budget.exceeded})"
    no_signal = signal_p > options.signal_alpha
    if no_signal:
        status = "no_signal" if status == "converged" else f"no_signal; {status}"
    adequacy = diagnostics(raw.noise, ev.residuals)
    at_lo, at_hi = _at_bounds(ev.theta, lo, hi, options.bound_margin)
    if np.any(at_lo | at_hi) and status == "converged":
        status = "at_bound"
    return _Estimate(
        best, starts, ev, f_starts, status, signal_p, no_signal, rho, adequacy,
        bool(adequacy["misfit_p"] < options.misfit_alpha), at_lo, at_hi, lo, hi, seed, t_fit,
    )  # fmt: skip


@dataclass(eq=False)
class _Profiles:
    """What the profile stage found: intervals, covariance, null directions, nuisance terms."""

    threshold: float
    n_par: int
    targets: dict
    profiles: dict
    cov: np.ndarray
    phys: dict
    pspecs: dict
    structural: set
    flat: dict
    null: np.ndarray
    nuisance: dict
    nuisance_tests: dict
    notes: list  # appended to the status (time limits, too few points, a better optimum)
    timed_out: bool
    late_notes: list = field(default_factory=list)  # appended after bounds and misfit (drift)


def _targets(coords, theta) -> dict[str, np.ndarray]:
    """Every coordinate and every combination of them that the tables report, as the
    weights a of c = a . theta (log10)."""
    targets = {name: np.eye(theta.size)[i] for i, name in enumerate(coords.names)}
    for name in coords.combinations(coords.to_physical(theta)):
        if name in targets or name in coords.physical_ids:
            continue
        grad = _log_gradient(
            lambda th, name=name: coords.combinations(coords.to_physical(th))[name], theta
        )
        if grad is not None:
            targets[name] = grad
    return targets


def _profile_all(raw, obj, est, scene_specs, options, progress) -> _Profiles:
    """Profile intervals of every target, the null directions of the physical parameters
    and the nuisance terms, as far as the budget allows."""
    coords, theta, ev = obj.coords, est.ev.theta, est.ev
    n_par = len(coords.names) + obj.n_nuisance
    notes: list[str] = []
    if obj.n > n_par:
        threshold = interval_threshold(options.level, obj.n, n_par)
    else:  # no residual degrees of freedom: the data bound nothing, every interval is open
        threshold = math.inf
        notes.append(f"{obj.n} points for {n_par} fitted values: intervals open")
    phys = coords.to_physical(theta)
    pspecs = _physical_specs(obj, scene_specs)
    out = _Profiles(
        threshold, n_par, _targets(coords, theta), {}, np.full((theta.size, theta.size), np.nan),
        phys, pspecs, set(), {}, np.zeros((len(pspecs), 0)), {}, {}, notes,
        "time_limit" in est.status,
    )  # fmt: skip
    run = options.profiles and not out.timed_out and not est.no_signal
    if run:
        _profile_targets(obj, est, out, options, progress)
    better = min((p.better for p in out.profiles.values()), default=0.0)
    if better < -0.05:
        notes.append(f"a profile found a better optimum (delta f = {better:.3g})")
    if run and not out.timed_out:
        _null_directions(obj, ev, out, progress)
    if getattr(raw, "drift", False):
        _profile_nuisance(raw, obj, est, out, options, progress)
    if coords.lag_fitted and not out.timed_out:
        _test_lag(raw, obj, est, out, options, progress)
    return out


def _profile_targets(obj, est, out: _Profiles, options, progress) -> None:
    """Gauss–Newton covariance, then the profile of every target (coordinates and the
    reported combinations of them)."""
    theta, lo, hi = est.ev.theta, est.lo, est.hi
    try:
        if progress:
            progress("Gauss-Newton Hessian of the coordinates")
        H = coordinate_hessian(obj, theta, lo, hi)
        out.cov = 2.0 * np.linalg.pinv(H)
        for i, (name, a) in enumerate(out.targets.items()):
            if progress:
                progress(f"profile {i + 1}/{len(out.targets)}: {name}")
            prof = _profile_combination(
                obj, a, name, theta, est.ev.f, lo, hi, out.cov, options, out.threshold
            )
            if np.count_nonzero(a) == 1:  # the coordinate itself; combinations of it
                _open_at_bounds(prof, a, est.at_lo, est.at_hi)  # keep what their profile found
            out.profiles[name] = prof
    except FitTimeLimit as exc:
        out.timed_out = True
        out.notes.append(f"time_limit (profiles: {exc})")


def coordinate_hessian(obj, theta: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The Gauss–Newton Hessian of f in every coordinate (log10), the linear ones included
    (held at their values rather than solved inside), at ``theta`` moved 1e-3 decades
    inside its bounds (:func:`~rhofit.fit.profiles.gauss_newton_hessian`); symmetric.
    2 evaluations per coordinate. Half the inverse is the coordinates' covariance."""
    nl, lin = obj.nl_pos, obj.lin_pos

    def res_full(th):
        fixed = {name: 10.0 ** th[pos] for name, pos in zip(obj.linear, lin, strict=True)}
        return obj.evaluate(th[nl], fixed=fixed).residuals

    H = gauss_newton_hessian(res_full, np.clip(theta, lo + 1e-3, hi - 1e-3))
    return 0.5 * (H + H.T)


def _null_directions(obj, ev, out: _Profiles, progress) -> None:
    """Directions of the physical parameters the data do not see (a scale choice, a
    structural non-identifiability), and the flat profiles along them."""
    if progress:
        progress("null directions of the physical parameters")
    phys, pspecs = out.phys, out.pspecs
    pids = list(pspecs)
    psi = np.log10([phys[p] for p in pids])
    plo = np.log10([max(pspecs[p].lower, 1e-300) for p in pids])
    phi = np.log10([pspecs[p].upper for p in pids])

    def res_phys(x):
        return obj.evaluate_physical(phys | dict(zip(pids, (10.0**x).tolist(), strict=True)))

    def f_phys(x):
        r = res_phys(x)
        return r.size * math.log(max(float(r @ r), 1e-300) / r.size)

    try:
        null = null_directions(gauss_newton_hessian(res_phys, psi))
        for k in range(null.shape[1]):
            v = null[:, k]
            for j in np.flatnonzero(np.abs(v) > 0.1):
                pts = flat_profile(f_phys, psi, ev.f, j, v, plo - 3, phi + 3)
                out.flat[pids[j]] = pts
                if pts and max(abs(d) for _, d in pts) < 0.05:
                    out.structural.add(pids[j])
        out.null = null
    except FitTimeLimit as exc:
        out.timed_out = True
        out.notes.append(f"time_limit (null directions: {exc})")
        out.structural, out.flat = set(), {}


def _profile_nuisance(raw, obj, est, out: _Profiles, options, progress) -> None:
    """The drift's estimate, its profile interval and whether it improved the fit."""
    ev = est.ev
    b = ev.extra["drift_pJ_per_h"]
    out.nuisance["drift_pJ_per_h"] = (b, -math.inf, math.inf, "not_profiled")
    if out.timed_out:
        return
    try:
        if options.profiles and not est.no_signal:
            if progress:
                progress("profile of the drift")
            lo_b, hi_b, ident = _profile_drift(raw, obj, ev, est.lo, est.hi, options, out.threshold)
            out.nuisance["drift_pJ_per_h"] = (b, lo_b, hi_b, ident)
    except FitTimeLimit as exc:
        out.timed_out = True
        out.late_notes.append(f"time_limit (drift: {exc})")
        return
    _record_test(raw, obj, est, out, options, "drift_pJ_per_h", "drift")


def _test_lag(raw, obj, est, out: _Profiles, options, progress) -> None:
    """Whether the lag improved the fit (its interval is its coordinate's profile)."""
    if progress:
        progress("fit without the lag (its likelihood ratio)")
    _record_test(raw, obj, est, out, options, "lag_s", "lag")


def _record_test(raw, obj, est, out: _Profiles, options, term: str, label: str) -> None:
    """:func:`_nuisance_test` of ``term`` into ``out.nuisance_tests``; a time limit is noted
    in the status (the fit without the term did not end in time, or the fit's budget ran
    out)."""
    try:
        test = _nuisance_test(raw, obj, est.best, est.ev, est.lo, est.hi, options, term)
        out.nuisance_tests[term] = test
        if test.get("time_limit"):
            out.late_notes.append(f"time_limit (the {label}'s test: no fit without it in time)")
    except FitTimeLimit as exc:
        out.timed_out = True
        out.late_notes.append(f"time_limit ({label}: {exc})")


def _classify(obj, est: _Estimate, prof: _Profiles, margin: float) -> tuple[str, dict]:
    """The cell's status (the estimate's, the profiles' notes, bounds hit, misfit) and which
    reported quantity lies at which bound."""
    status = est.status
    for note in prof.notes:
        status = _with_note(status, note) if note.startswith("time_limit") else f"{status}; {note}"
    bounds_hit = _bounds_hit(obj, est, prof, margin)
    if bounds_hit and status == "converged":
        status = "at_bound"
    if est.misfit:
        status = "misfit" if status == "converged" else f"{status}; misfit"
    for note in prof.late_notes:
        status = _with_note(status, note)
    return status, bounds_hit


def _bounds_hit(obj, est: _Estimate, prof: _Profiles, margin: float) -> dict[str, str]:
    """Which reported quantity lies at which bound: physical parameters at their table
    bounds, coordinates at their boxes."""
    hit = _physical_bounds_hit(prof.phys, prof.pspecs, margin)
    return hit | _bound_sides(obj.coords.names, est.at_lo, est.at_hi)


def _at_bounds(theta, lo, hi, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Which coordinates lie within ``margin`` decades of their lower and upper bounds."""
    return theta - lo < margin, hi - theta < margin


def _bound_sides(names, at_lo: np.ndarray, at_hi: np.ndarray) -> dict[str, str]:
    """``{name: "lower" | "upper"}`` of the coordinates at a bound (:func:`_at_bounds`)."""
    sides = np.where(at_hi, "upper", np.where(at_lo, "lower", ""))
    return {name: str(s) for name, s in zip(names, sides, strict=True) if s}


def _tabulate(record, raw, obj, est, prof, bounds_hit, scene_specs, options) -> CellFit:
    """The tables and the meta of the fit (its status and run times are the caller's)."""
    coords, ev, theta = obj.coords, est.ev, est.ev.theta
    rows = _rows(record, obj, theta, prof, scene_specs)
    for row in rows:
        row["bound"] = bounds_hit.get(row["parameter"], "")
        if (row["bound"] or est.no_signal) and row["identifiability"] == "identifiable":
            row["identifiability"] = "practically_non_identifiable"
    prof_rows = [
        dict(parameter=name, value=10.0**v, delta_f=d)
        for name, p in prof.profiles.items()
        for v, d in zip(p.values, p.delta, strict=True)
    ] + [
        dict(parameter=pid, value=prof.phys[pid] * 10.0**off, delta_f=d)
        for pid, pts in prof.flat.items()
        for off, d in pts
    ]
    rho, n_par = est.rho, prof.n_par
    meta = {
        "cell_id": record.cell_id,
        "condition": record.condition,
        "scene": record.scene,
        "f": ev.f,
        "rss": ev.rss,
        "n_points": obj.n,
        "n_parameters": n_par,
        # the marginal sd of the errors (the whitened residuals are the innovations)
        "noise_sd": math.sqrt(ev.rss / max(obj.n - n_par, 1) / (1.0 - rho**2)),
        "error_model": options.error_model,
        "rho": rho,
        "loglik": _loglik(ev, obj.n, raw.noise),
        "signal_p": est.signal_p,
        "residual_lag1": est.adequacy["lag1"],
        "runs_p": est.adequacy["runs_p"],
        "lag1_p": est.adequacy["lag1_p"],
        "misfit_p": est.adequacy["misfit_p"],
        "misfit": est.misfit,
        "nuisance_tests": prof.nuisance_tests,
        "interval_threshold": prof.threshold,
        "status": "",  # the caller's
        "nfev": obj.nevals,
        "time_budget_s": options.time_budget_s,
        "bounds_hit": bounds_hit,
        "seed": {"entropy": options.seed, "spawn_key": list(est.seed.spawn_key)},
        "time_fit_s": est.t_fit,
        "time_profiles_s": math.nan,  # the caller's
        "time_total_s": math.nan,
        "scale": {"parameter": coords.scale_id, "value": coords.scale_value}
        if hasattr(coords, "scale_id")
        else {},
        "null_directions": {"parameters": list(prof.pspecs), "vectors": prof.null.T.tolist()},
        "truncation": ev.extra.get("truncation", 0.0),
        "coordinates": coords.names,
    }
    starts_df = pd.DataFrame(
        [
            dict(start=s.index, f=s.f, delta_f=s.f - est.f_starts, nfev=s.nfev, status=s.status)
            for s in est.starts
        ]
    )
    return CellFit(
        record,
        pd.DataFrame(rows),
        obj.curves(ev),
        starts_df,
        obj.residual_table(ev),
        pd.DataFrame(prof_rows),
        meta,
    )


def _with_note(status: str, note: str) -> str:
    """A status with a note appended (``converged`` is replaced: the note says more)."""
    return note if status == "converged" else f"{status}; {note}"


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
    if getattr(raw, "drift", False):
        cols.append(raw._hours)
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
    seen = {"x": np.asarray(best.x, dtype=float), "f": np.inf, "n": 0}

    # strain energy: the outer coordinates, the stresses solved inside (_multistart_outer)
    out = raw.outer_pos if getattr(raw, "profiles_amplitudes", False) else None

    def tracked(x):
        if out is None:
            f = obj.evaluate(x).f
        else:
            f, x = obj.profiled(x)
        seen["n"] += 1
        if f < seen["f"]:
            seen["x"], seen["f"] = np.array(x, dtype=float), f
        return f

    x0, lo0, hi0 = (best.x, lo, hi) if out is None else (best.x[out], lo[out], hi[out])
    try:
        x, f, nfev, status, msg = nelder_mead(
            tracked, x0, lo0, hi0, options, step=0.5 * options.simplex_step
        )
        if out is not None:  # the coordinates of the best point, its stresses solved
            x = seen["x"]
    except FitTimeLimit as exc:  # keep the best point the refinement reached
        x, status, msg, nfev = seen["x"], "time_limit", str(exc), seen["n"]
    ev = raw.evaluate(x)
    best = StartResult(best.index, best.x0, x, ev.f, best.nfev + nfev, status, msg)
    return best, ev, status


def _profile_drift(raw, obj, ev, lo, hi, options, threshold) -> tuple[float, float, str]:
    """Profile interval of the drift b: b held, the other coordinates re-optimised.

    The walk runs in units of the trace's spread per hour (so its steps suit any scale);
    ``identifiable`` when it closes on both sides (a signed nuisance has no factor rule).
    """
    nl = raw.nl_pos
    b0, unit = ev.extra["drift_pJ_per_h"], max(float(np.std(raw.w)), 1e-12)
    se = ev.extra["drift_se"] / unit

    def res_of(c, o):
        raw.fixed_drift = c * unit
        try:
            return obj.evaluate(o).residuals
        finally:
            raw.fixed_drift = None

    prof = profile(
        res_of, "drift_pJ_per_h", b0 / unit, ev.theta[nl], ev.f, (-1e6, 1e6), lo[nl], hi[nl],
        3.0 * se, options, None, threshold,
    )  # fmt: skip
    lo_c, hi_c = prof.ci
    ident = "identifiable" if all(prof.closed) else "practically_non_identifiable"
    return lo_c * unit, hi_c * unit, ident


def _nuisance_test(raw, obj, best, ev, lo, hi, options, term="drift_pJ_per_h") -> dict:
    """Did a nuisance term (``drift_pJ_per_h`` or ``lag_s``) improve the fit? Likelihood
    ratio and AICc against the fit without it.

    The fit without the term (no drift; a lag of 0, its coordinate dropped) is refined from
    this one's estimate (one Nelder–Mead run under the same error model); LR = f(without) -
    f(with), p from chi2 with 1 degree of freedom. A lag of 0 is the edge of what a lag can
    be (a delay, not an advance), where the ratio follows half chi2_0 and half chi2_1: that
    p is half this one, so this p is conservative for the lag.
    """
    nl = raw.nl_pos
    x_full = np.asarray(best.x, dtype=float)
    if getattr(raw, "profiles_amplitudes", False):  # as the fit: the stresses solved inside
        out = raw.outer_pos
        names = [raw.coords.names[i] for i in out]
        x_start, lo, hi = x_full[out], lo[out], hi[out]

        def value(y):
            return obj.profiled(y)[0]
    else:
        names, x_start, lo, hi = raw.nonlinear, x_full, lo[nl], hi[nl]

        def value(y):
            return obj.evaluate(y).f

    keep = np.array([term != "lag_s" or name != "lag_s" for name in names])

    def f_without(x):
        y = x_start.copy()
        y[keep] = x
        return value(y)

    if term == "lag_s":
        raw.coords.lag_off = True
    else:
        raw.drift = False
    try:
        _, f0, *_ = nelder_mead(
            f_without, x_start[keep], lo[keep], hi[keep], options, step=0.5 * options.simplex_step
        )
    except FitTimeLimit:  # no optimum without the term in time: no test (its f at this
        # estimate only bounds that optimum from above and would inflate the ratio)
        return {"lr": math.nan, "p": math.nan, "delta_aicc": math.nan, "time_limit": True}
    finally:
        if term == "lag_s":
            raw.coords.lag_off = False
        else:
            raw.drift = True
    n, k = raw.n, len(raw.coords.names) + raw.n_nuisance
    lr = max(f0 - ev.f, 0.0)

    def aicc(f, k):
        return f + 2 * k + 2 * k * (k + 1) / max(n - k - 1, 1)

    return {
        "lr": lr,
        "p": float(chdtrc(1, lr)),
        "delta_aicc": aicc(ev.f, k) - aicc(f0, k - 1),  # < 0: the term improves the fit
    }


def _open_at_bounds(prof, a: np.ndarray, at_lo: np.ndarray, at_hi: np.ndarray) -> None:
    """An optimum on a coordinate's bound is no interior estimate: open the interval there.

    The side of the quantity c = a . theta that the bound stops is set to -inf/+inf (log10;
    0 and inf in the tables), and the quantity is not identifiable.
    """
    up = ((a > 0) & at_hi) | ((a < 0) & at_lo)  # c cannot grow: the bound stops it above
    down = ((a > 0) & at_lo) | ((a < 0) & at_hi)
    if not (np.any(up) or np.any(down)):
        return
    low, high = prof.ci
    prof.ci = (-np.inf if np.any(down) else low, np.inf if np.any(up) else high)
    prof.identifiability = "practically_non_identifiable"


def _physical_bounds_hit(phys: dict, pspecs: dict, margin: float) -> dict[str, str]:
    """Physical parameters within ``margin`` decades of (or beyond) their table bounds."""
    hit = {}
    for pid, spec in pspecs.items():
        v = phys[pid]
        if spec.scale != "log10" or not v > 0:
            continue
        if math.log10(v) > math.log10(spec.upper) - margin:
            hit[pid] = "upper"
        elif math.log10(v) < math.log10(spec.lower) + margin:
            hit[pid] = "lower"
    return hit


def combination_range(a: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
    """The range of c = a . theta over the coordinates' box [lo, hi]."""
    return float(np.sum(np.minimum(a * lo, a * hi))), float(np.sum(np.maximum(a * lo, a * hi)))


def _profile_combination(obj, a, name, theta, f_best, lo, hi, cov, options, threshold):
    """Profile of c = a . theta (log10 of a coordinate or of a combination of them).

    Every reported combination is linear in the log coordinates. One coordinate with a
    non-zero weight (a linear one if there is one, solved for inside the objective; else
    the non-linear one of largest weight) is eliminated, c is stepped, and the other
    non-linear coordinates are re-optimised, with the other linear coordinates of non-zero
    weight (a stress over another, as sigma_out_Pa under the scale choice sigma_act):
    those are held at the solver's values rather than solved inside, so that c stays the
    profiled value. The linear coordinates without weight are solved inside. The
    re-optimisation takes the objective's Jacobian where it has one (the kymograph's,
    :meth:`~rhofit.fit.kymograph.KymographObjective.jacobian`, by the chain rule through
    the pivot), and differences the residuals otherwise.
    """
    nl, lin = list(obj.nl_pos), list(obj.lin_pos)
    names = obj.coords.names
    a = np.asarray(a, dtype=float)
    c0 = float(a @ theta)
    bounds = combination_range(a, lo, hi)
    used_lin = [j for j in lin if abs(a[j]) > 1e-9]
    if used_lin:  # pivot on the linear coordinate: hold it at the value that gives c
        k, held = used_lin[0], used_lin[1:]
        pivot_name = names[k]
        o_idx = nl + held
        w = a[o_idx]

        def fixed_of(c, o):
            fixed = {names[j]: 10.0 ** o[len(nl) + i] for i, j in enumerate(held)}
            fixed[pivot_name] = 10.0 ** ((c - float(w @ o)) / a[k])
            return fixed

        def res_of(c, o):
            return obj.evaluate(o[: len(nl)], fixed=fixed_of(c, o)).residuals

        def jac_of(c, o):
            # d log10 s_held / d o: 1 for its own o, -w / a_k for the pivot (the objective
            # gives a 0 column where the bounds clip a held value)
            J_nl, J_held = obj.jacobian(o[: len(nl)], fixed_of(c, o))
            J = np.zeros((J_nl.shape[0], o.size))
            J[:, : len(nl)] = J_nl
            for name, col in J_held.items():
                if name == pivot_name:
                    J -= np.outer(col, w / a[k])
                else:
                    J[:, len(nl) + held.index(names.index(name))] += col
            return J

        start = theta[o_idx]
    else:
        k = max(nl, key=lambda j: abs(a[j]))
        others = [j for j in nl if j != k]

        def theta_of(c, o):
            th = theta.copy()
            th[others] = o
            th[k] = (c - float(a[others] @ o)) / a[k]
            inside = lo[k] <= th[k] <= hi[k]
            th[k] = float(np.clip(th[k], lo[k], hi[k]))
            return th, inside

        def res_of(c, o):
            return obj.evaluate(theta_of(c, o)[0][nl]).residuals

        def jac_of(c, o):
            # theta_nl = (o on the others, the pivot (c - a_o . o) / a_k, clipped)
            th, inside = theta_of(c, o)
            J_nl, _ = obj.jacobian(th[nl])
            col = {j: i for i, j in enumerate(nl)}
            J = J_nl[:, [col[j] for j in others]]
            if inside:
                J = J - np.outer(J_nl[:, col[k]], a[others] / a[k])
            return J

        o_idx = others
        start = theta[others]
    var = float(a @ cov @ a)
    se = math.sqrt(var) if np.isfinite(var) and var > 0 else np.inf
    slope = (cov[o_idx] @ a) / var if np.isfinite(se) else None
    jac = jac_of if _jacobian_allowed(obj) else None
    return profile(
        res_of, name, c0, start, f_best, bounds, lo[o_idx], hi[o_idx], se, options, slope,
        threshold, jac,
    )  # fmt: skip


def _jacobian_allowed(obj) -> bool:
    """The kymograph objectives give their residuals' Jacobian; the others are differenced."""
    return hasattr(getattr(obj, "unwrapped", obj), "jacobian")


def _log_gradient(fun, theta: np.ndarray, h: float = 1e-6) -> np.ndarray | None:
    """d log10 fun / d theta (theta in log10 units); None if fun does not depend on theta.

    Every quantity the tables report is a power law of the coordinates, so its weights are
    exact (0, 1/2, 1, 2, ...): entries below 1e-6 are the rounding of the differences
    (about 1e-9 where a scale factor cancels) and are set to 0. Left in, such a weight made
    a linear coordinate the profile's pivot (``_profile_combination``), whose value is then
    10^(c/1e-9): an overflow, and a profile point that failed by ~200 in f.
    """
    base = math.log10(fun(theta))
    grad = np.empty(theta.size)
    for j in range(theta.size):
        th = theta.copy()
        th[j] += h
        grad[j] = (math.log10(fun(th)) - base) / h
    grad[np.abs(grad) < 1e-6] = 0.0  # exact power laws: what is left is rounding
    return grad if np.any(grad) else None


def _wald(value: float, grad: np.ndarray, cov: np.ndarray, z: float) -> tuple[float, float]:
    var = float(grad @ cov @ grad)
    if not np.isfinite(var) or var < 0:
        return -np.inf, np.inf
    half = z * math.sqrt(var)  # decades
    if half > 300.0:  # the covariance bounds nothing (10**half would overflow a float)
        return 0.0, np.inf
    return value * 10.0**-half, value * 10.0**half


def _rows(record, obj, theta, prof: _Profiles, scene_specs):
    """One row per physical parameter (table order), fitted nuisance term and combination."""
    cell, phys, pspecs, profiles = record, prof.phys, prof.pspecs, prof.profiles
    cov, structural, threshold = prof.cov, prof.structural, prof.threshold
    targets, nuisance = prof.targets, prof.nuisance
    # Wald intervals at the profiles' level: for a quadratic f the profile rises by
    # (x - x_best)^2 / var, so the same threshold is sqrt(threshold) standard errors
    z = math.sqrt(threshold)
    coords = obj.coords
    rows = []

    def add(name, kind, value, lo_, hi_, ident, interval="profile"):
        if ident in ("fixed", "not_profiled"):
            interval = ""  # no interval: the value itself, or open
        rows.append(
            dict(
                cell_id=cell.cell_id,
                condition=cell.condition,
                scene=cell.scene,
                parameter=name,
                kind=kind,
                value=float(value),
                ci_low=float(lo_),
                ci_high=float(hi_),
                identifiability=ident,
                unit=unit_of(name),
                interval=interval,
            )
        )

    def wald(pid):
        """Interval of a physical parameter from the coordinates' covariance (scale fixed)."""
        grad = _log_gradient(lambda th: coords.to_physical(th)[pid], theta)
        if grad is None:
            return phys[pid], phys[pid]
        return _wald(phys[pid], grad, cov, z)

    # physical parameters, in table order (pulse parameters numbered)
    ids = []
    for pid in scene_specs:
        if pid in NUISANCE_IDS[cell.scene]:
            continue  # reported below, when fitted
        if pid in OPTIONAL_IDS and pid not in pspecs and scene_specs[pid].nominal == 0.0:
            continue  # an optional parameter held at 0 (no lag) adds no row
        if cell.scene == "strain_energy" and pid in PULSE_IDS:
            ids += [f"{pid}_{i}" for i in range(1, len(cell.pulses) + 1)]
        else:
            ids.append(pid)
    for pid in ids:
        value = phys[pid]
        if pid not in pspecs:
            add(pid, "parameter", value, value, value, "fixed")
        elif pid in profiles:
            p = profiles[pid]
            add(pid, "parameter", value, 10.0 ** p.ci[0], 10.0 ** p.ci[1], p.identifiability)
        elif not np.all(np.isfinite(cov)):  # no covariance: profiles off or out of time
            add(pid, "parameter", value, 0.0, math.inf, "not_profiled")
        elif pid in structural:
            lo_, hi_ = wald(pid)
            add(pid, "parameter", value, lo_, hi_, "structurally_non_identifiable", "wald")
        else:  # identified through combinations that are not coordinates (e.g. BM mode)
            lo_, hi_ = wald(pid)
            add(
                pid,
                "parameter",
                value,
                lo_,
                hi_,
                "identifiable" if np.isfinite(hi_) else "practically_non_identifiable",
                "wald",
            )
    for name in NUISANCE_IDS[cell.scene]:
        if name in nuisance:
            b, lo_b, hi_b, ident = nuisance[name]
            add(name, "nuisance", b, lo_b, hi_b, ident)
    for name, value in coords.combinations(phys).items():
        if name in ids:
            continue
        if name in profiles:
            p = profiles[name]
            add(name, "combination", value, 10.0 ** p.ci[0], 10.0 ** p.ci[1], p.identifiability)
        elif name in targets:  # depends on fitted coordinates, but was not profiled
            add(name, "combination", value, 0.0, math.inf, "not_profiled")
        else:
            add(name, "combination", value, value, value, "fixed")
    return rows
