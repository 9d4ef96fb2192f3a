"""Fit one cell: multistart, profiles, identifiability, and the tables that record it.

Tables of a cell fit (:class:`CellFit`):

* ``parameters``: one row per physical parameter and identifiable combination:
  ``cell_id, condition, scene, parameter, kind, value, ci_low, ci_high, identifiability,
  unit, interval, bound, widening`` (the sandwich widening of a misfit's interval,
  :mod:`rhofit.fit.robust`; NaN where none). Physical parameters are named as the keys
  of ``rhofit simulate``'s P.yaml (pulse-numbered in the strain-energy scene, e.g.
  ``tau_act_s_2``); combinations as ``tau_s``, ``ell_um``,
  ``sigma_act_over_gamma_um2_per_s``, ``sigma_act_sq_over_E_Pa_1``...;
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
quantities not profiled in time are ``not_profiled`` with open intervals); ``misfit`` or
``misfit (where)`` (:mod:`rhofit.fit.misfit`); notes after a semicolon (too few points, a
better optimum a later stage met and the fit did not adopt, :mod:`rhofit.fit.repair`; an
outlying point excluded or kept).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from rhofit.fit.budget import Budget, Budgeted
from rhofit.fit.coords import EnergyCoords, KymographCoords
from rhofit.fit.energy import EnergyObjective

# importable from here as before the fit was split into estimate, intervals and nuisance
from rhofit.fit.estimate import _at_bounds, _bound_sides, _Estimate, _estimate, _loglik, _refit_ar1  # noqa: F401
from rhofit.fit.intervals import (  # noqa: F401
    _log_gradient,
    _null_directions,
    _open_at_bounds,
    _profile_combination,
    _profile_targets,
    _Profiles,
    _targets,
    combination_range,
    coordinate_hessian,
)
from rhofit.fit.kymograph import KymographObjective
from rhofit.fit.locate import findings, outliers
from rhofit.fit.misfit import (
    degraded,
    finding_rows,
    finding_text,
    outlier_note,
    trace_outliers,
    without_outliers,
)
from rhofit.fit.nuisance import _profile_nuisance, _test_term
from rhofit.fit.objective import Objective
from rhofit.fit.optimize import FitOptions
from rhofit.fit.profiles import interval_threshold
from rhofit.fit.record import CellRecord
from rhofit.fit.repair import REPAIR_TOL, better_note, repair
from rhofit.fit.robust import sandwich_widening
from rhofit.models.parameters import (
    NUISANCE_IDS,
    OPTIONAL_IDS,
    PULSE_IDS,
    ParameterSpec,
    base_id,
    unit_of,
)

__all__ = ["CellFit", "fit_cell", "cell_history", "coordinate_hessian"]


@dataclass(frozen=True, eq=False)
class CellFit:
    record: CellRecord
    parameters: pd.DataFrame
    curves: pd.DataFrame
    starts: pd.DataFrame
    residuals: pd.DataFrame
    profiles: pd.DataFrame
    meta: dict
    diagnostics: pd.DataFrame | None = None


def cell_history(record: CellRecord, options: FitOptions) -> float:
    """The record's history_s, or the config's default for its scene."""
    if record.history_s is not None:
        return record.history_s
    return float(options.history_s.get(record.scene, 0.0))


def _objective(record: CellRecord, specs: dict, options: FitOptions) -> Objective:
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
    if options.outliers not in ("exclude", "keep"):
        msg = f"fit.outliers must be exclude or keep, got {options.outliers!r}"
        raise ValueError(msg)
    if options.widen not in ("misfit", "always", "never"):
        msg = f"fit.widen must be misfit, always or never, got {options.widen!r}"
        raise ValueError(msg)
    t_start = time.perf_counter()
    alpha = options.misfit_alpha
    budget = Budget(options.time_budget_s, options.evaluation_budget_s, progress)

    def estimated(record):
        raw = _objective(record, specs, options)
        obj = Budgeted(raw, budget)
        return raw, obj, _estimate(raw, obj, budget, record, options, progress)

    # a trace's bad frames, from the data alone: left out before the multistart
    first = trace_outliers(record, alpha)
    record, excluded = without_outliers(record, first, record.table.reset_index(drop=True), options)
    raw, obj, est = estimated(record)
    if record.scene == "kymograph":  # marks far off their path: fitted again without them
        res0 = obj.residual_table(est.ev)
        first = [f for f in outliers(res0, alpha) if f.kind in ("outlier", "tails")]
        record, excluded = without_outliers(record, first, res0, options)
        if len(excluded):
            if progress:
                progress(f"{len(excluded)} outlying mark(s) excluded: fitting again")
            raw, obj, est = estimated(record)
    t_prof = time.perf_counter()
    prof = _profile_all(raw, obj, est, specs[record.scene], options, progress)
    while len(est.repairs) < options.max_repairs and not prof.timed_out:
        if not prof.lowest.below(est.ev.f, REPAIR_TOL):
            break
        moved = repair(raw, obj, est, prof.lowest, options, progress)
        if moved is None:
            break
        est = moved
        prof = _profile_all(raw, obj, est, specs[record.scene], options, progress)
    note = better_note(prof.lowest, est.ev.f)
    if note:
        prof.notes.append(note)
    # where the residuals keep structure: a located misfit is a misfit, named
    res = obj.residual_table(est.ev)
    diag, found, located_p = findings(res, record.pulses, est.rho, alpha)
    located_misfit = located_p < alpha or any(f.kind == "tails" for f in found)
    est.misfit = est.misfit or located_misfit
    kept = (
        "kept (fit.outliers: keep)"
        if options.outliers == "keep"
        else "kept (found after the exclusion)"
    )
    notes = (outlier_note(first, "excluded") if len(excluded) else None, outlier_note(found, kept))
    tail = [n for n in notes if n]
    status, bounds_hit = _classify(obj, est, prof, options.bound_margin, finding_text(found))
    status = "; ".join([status, *tail])
    t_end = time.perf_counter()
    times = {"time_fit_s": est.t_fit, "time_profiles_s": t_end - t_prof,
             "time_total_s": time.perf_counter() - t_start}  # fmt: skip
    tables = _tabulate(record, raw, obj, est, prof, bounds_hit, specs[record.scene], options,
                       found, res)  # fmt: skip
    widest = tables.parameters["widening"].max()
    if widest > 1.0:  # the residuals' own correlation, where the error model's is wrong
        status = f"{status}; intervals widened up to {widest:.2g}x (sandwich)"
    tables.meta.update(status=status, located_p=located_p, **times)
    residuals = tables.residuals.assign(excluded=False)
    flagged = excluded.assign(excluded=True)
    for col in residuals.columns.difference(flagged.columns.drop(_FITTED, errors="ignore")):
        flagged[col] = np.nan  # the excluded points have data, no fit
    if len(flagged):
        residuals = pd.concat([residuals, flagged[list(residuals.columns)]], ignore_index=True)
    if len(excluded):  # the excluded points' findings (the others are the final fit's)
        gone = finding_rows([f for f in first if f.kind == "outlier"], "excluded")
        diag = pd.concat([diag, gone], ignore_index=True)
    return dataclasses.replace(tables, residuals=residuals, diagnostics=diag)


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
        "time_limit" in est.status, lowest=obj.watch(ev.f),
    )  # fmt: skip
    run = options.profiles and not out.timed_out and not est.no_signal
    if run:
        _profile_targets(obj, est, out, options, progress)
    if run and not out.timed_out:
        _null_directions(obj, ev, out, progress)
    for term in raw.terms.values():  # the optional terms, in the registry's order
        if term.nuisance:  # solved inside: its own profile, then its test
            _profile_nuisance(raw, obj, est, out, options, progress, term)
        elif not out.timed_out:  # a coordinate: its interval is its profile
            _test_term(raw, obj, est, out, options, progress, term)
    return out


def _classify(obj, est: _Estimate, prof: _Profiles, margin: float, where: str = ""):
    """The cell's status (the estimate's, the profiles' notes, bounds hit, misfit and
    ``where`` it is) and which reported quantity lies at which bound."""
    status = est.status
    for note in prof.notes:
        status = _with_note(status, note) if note.startswith("time_limit") else f"{status}; {note}"
    bounds_hit = _bounds_hit(obj, est, prof, margin)
    if bounds_hit and status == "converged":
        status = "at_bound"
    if est.misfit:
        word = f"misfit ({where})" if where else "misfit"
        status = word if status == "converged" else f"{status}; {word}"
    for note in prof.late_notes:
        status = _with_note(status, note)
    return status, bounds_hit


def _bounds_hit(obj, est: _Estimate, prof: _Profiles, margin: float) -> dict[str, str]:
    """Which reported quantity lies at which bound: physical parameters at their table
    bounds, coordinates at their boxes."""
    hit = _physical_bounds_hit(prof.phys, prof.pspecs, margin)
    return hit | _bound_sides(obj.coords.names, est.at_lo, est.at_hi)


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


def _tabulate(
    record, raw, obj, est, prof, bounds_hit, scene_specs, options, found, residuals
) -> CellFit:
    """The tables and the meta of the fit (its status, run times, diagnostics and excluded
    points are the caller's; ``residuals``: the residual table at the estimate)."""
    coords, ev, theta = obj.coords, est.ev, est.ev.theta
    rows = _rows(record, obj, theta, prof, scene_specs)
    for row in rows:
        row["bound"] = bounds_hit.get(row["parameter"], "")
        if (row["bound"] or est.no_signal) and row["identifiability"] == "identifiable":
            row["identifiability"] = "practically_non_identifiable"
    weights = _weights(coords, theta, prof, rows)
    wide = options.widen == "always" or (options.widen == "misfit" and est.misfit)
    factors = _widenings(ev, residuals, prof, weights) if wide else {}
    degraded(rows, weights, prof.jacobian, found, est.misfit, factors,
             options.identifiable_max_ratio)  # fmt: skip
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
        "scale": {"parameter": coords.scale_id, "value": coords.scale_value},
        "null_directions": {"parameters": list(prof.pspecs), "vectors": prof.null.T.tolist()},
        "truncation": ev.extra.get("truncation", 0.0),
        "coordinates": coords.names,
        "repairs": est.repairs,
    }
    starts_df = pd.DataFrame(
        [
            dict(
                start=s.index,
                origin="multistart",
                f=s.f,
                delta_f=s.f - est.f_starts,
                nfev=s.nfev,
                status=s.status,
            )  # fmt: skip
            for s in est.starts
        ]
        + [
            dict(
                start=len(est.starts) + k,
                origin=r["origin"],
                f=r["f"],
                delta_f=r["f"] - r["f_before"],
                nfev=r["nfev"],
                status=r["status"],
            )  # fmt: skip
            for k, r in enumerate(est.repairs)
        ],
        columns=["start", "origin", "f", "delta_f", "nfev", "status"],
    )
    return CellFit(
        record,
        pd.DataFrame(rows),
        obj.curves(ev),
        starts_df,
        residuals,
        pd.DataFrame(prof_rows),
        meta,
    )


#: the residual tables' columns of the fit at a point (not the data)
_FITTED = ["fit_um", "residual_um", "whitened_um", "fit_pJ", "residual_pJ", "whitened_pJ"]


def _weights(coords, theta, prof: _Profiles, rows) -> dict:
    """c = a . theta weights of every row called identifiable (a coordinate, a combination,
    a physical parameter identified through them)."""
    out = {}
    for row in rows:
        name = row["parameter"]
        if row["identifiability"] != "identifiable":
            continue
        if name in prof.targets:
            out[name] = prof.targets[name]
        elif name in prof.phys:
            out[name] = _log_gradient(lambda th, name=name: coords.to_physical(th)[name], theta)
    return out


def _widenings(ev, residuals: pd.DataFrame, prof: _Profiles, weights: dict) -> dict[str, float]:
    """The sandwich widening of every weighted row (:mod:`rhofit.fit.robust`), from the
    Jacobian the profiles formed and the whitened residuals at the estimate (their series
    and times from the residual table); none without the Jacobian (profiles off or out of
    time)."""
    if prof.jacobian is None:
        return {}
    series = residuals["path_id"] if "path_id" in residuals else np.zeros(len(residuals))
    return sandwich_widening(prof.jacobian, ev.residuals, series, residuals["t_s"], weights)


def _with_note(status: str, note: str) -> str:
    """A status with a note appended (``converged`` is replaced: the note says more)."""
    return note if status == "converged" else f"{status}; {note}"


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
