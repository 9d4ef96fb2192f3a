"""The parameter tables of the comparison's other rheologies and their intervals
(:func:`model_parameters`, :func:`_intervals`): one row per physical parameter and
combination, under the config's scale choice, as the Maxwell fit's tables.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from rhofit.fit.coords import (
    STRESSES,
    energy_name,
    friction_name,
    glass_combinations,
    rate_name,
    substrate_combinations,
)
from rhofit.fit.estimate import _at_bounds
from rhofit.fit.intervals import (
    _open_at_bounds,
    _profile_combination,
    combination_range,
    coordinate_hessian,
)
from rhofit.fit.optimize import FitOptions
from rhofit.fit.profiles import Profile, classify, interval_threshold
from rhofit.fit.record import CellRecord
from rhofit.models.bar import lame_factor
from rhofit.models.parameters import rescaled, unit_of
from rhofit.models.rheology import RHEOLOGY_PARAMETERS

__all__ = ["INTERVALS", "ModelFit", "model_parameters", "parameter_rows"]


@dataclass(eq=False)
class ModelFit:
    """One rheology's fit of one cell: its optimum, likelihood and fitted curves."""

    model: str
    loglik: float
    n_params: int
    n_points: int
    f: float
    rho: float
    status: str
    nfev: int
    phys: dict
    curves: pd.DataFrame
    #: the fit's coordinates, and those the data cannot see (a solid at rest's background)
    fitted: tuple = ()
    unseen: frozenset = frozenset()
    #: coordinates within ``fit.bound_margin`` decades of a bound: ``lower`` or ``upper``
    bounds: dict = field(default_factory=dict)
    #: intervals of the fitted quantities of :func:`model_parameters`: name -> (log10 low,
    #: log10 high, identifiability), by ``interval`` (:data:`INTERVALS`)
    intervals: dict = field(default_factory=dict)
    interval: str = "none"
    nfev_intervals: int = 0


#: how the other models' intervals are computed (config ``comparison.intervals``)
INTERVALS = ("wald", "profile", "none")


def _rescaled(
    phys: dict[str, float], scene: str, scale: tuple[str, float], unseen=frozenset()
) -> dict:
    """``phys`` under the config's scale choice (``fit.scale`` of the scene), as the Maxwell
    fit reports it (:func:`~rhofit.models.parameters.rescaled`). A model fitted in the units
    of gamma thus reports sigma_act = 5 kPa like the Maxwell fit, and moduli and viscosities
    that compare with its. A scale parameter the data cannot see (``unseen``) fixes no scale:
    every quantity that goes with it is NaN, as without a positive value of it."""
    if scale[0] in unseen:
        phys = phys | {scale[0]: math.nan}
    return rescaled(phys, scene, scale)


def _combinations(phys: dict[str, float], scene: str, stresses: list[str]) -> dict:
    """The scale-free combinations of a model's optimum, named and computed as in the
    Maxwell tables (:func:`~rhofit.fit.coords.glass_combinations`,
    :func:`~rhofit.fit.coords.substrate_combinations`)."""
    if scene == "kymograph":
        return glass_combinations(phys, stresses, lame_factor())
    return substrate_combinations(phys, stresses)


def _stress_combinations(stress: str) -> tuple[str, ...]:
    """The names of the combinations of one stress (:func:`_combinations`)."""
    return friction_name(stress), rate_name(stress), energy_name(stress)


def parameter_rows(
    record: CellRecord, model: str, phys: dict, fitted, unseen_coords, options: FitOptions
) -> list[dict]:
    """The rows of :func:`model_parameters` before intervals and bounds: ``parameter, kind,
    value, identifiability`` (``not_profiled``: fitted; ``fixed``; ``unseen``), values under
    the config's scale choice. A function of ``phys`` alone, so that the intervals can
    differentiate it in the coordinates."""
    scene = record.scene
    fitted, unseen = set(fitted), set()
    moduli = list(RHEOLOGY_PARAMETERS[model])
    if scene == "kymograph":
        ids = [*moduli, "gamma_Pa_s_per_um2", *STRESSES, "tau_act_s", "tau_rel_s"]
        free = {pid for pid in moduli if f"{pid}/gamma" in fitted} | {"gamma_Pa_s_per_um2"}
        for s in STRESSES:
            if friction_name(s) in unseen_coords:
                unseen.add(s)
            elif friction_name(s) in fitted:
                free.add(s)
        stresses = STRESSES
    else:
        n = len(record.pulses)
        per = [f"{b}_{i}" for i in range(1, n + 1) for b in ("sigma_act_Pa", "tau_act_s",
                                                             "tau_rel_s")]  # fmt: skip
        ids = [*moduli, "sigma_out_Pa", *per]
        free = set(fitted)
        stresses = ("sigma_out_Pa", *(f"sigma_act_Pa_{i}" for i in range(1, n + 1)))
    phys = _rescaled(phys, scene, options.scale[scene], unseen)
    # a stress fixed at 0 has no combination (as in the Maxwell tables)
    stresses = [s for s in stresses if s in free or s in unseen or phys[s] != 0.0]
    free |= {t for t in ("tau_act_s", "tau_rel_s") if t in fitted}
    free.discard(options.scale[scene][0])  # the scale choice
    if "lag_s" in fitted or phys.get("lag_s", 0.0) != 0.0:
        ids.append("lag_s")
    combos = _combinations(phys, scene, stresses)
    rows = []
    for kind, values in (("parameter", {i: phys[i] for i in ids}), ("combination", combos)):
        for name, value in values.items():
            if kind == "combination" and name in ids:
                continue
            of = [s for s in stresses if name in (s, *_stress_combinations(s))]  # its stress
            if any(s in unseen for s in of) or (kind == "parameter" and name in unseen):
                value, ident = math.nan, "unseen"
            elif kind == "parameter":
                ident = "not_profiled" if name in free else "fixed"
            elif scene == "strain_energy" and of and not set(of) & free:
                ident = "fixed"  # a fixed stress over the fixed scale E
            else:
                ident = "not_profiled"
            rows.append({"parameter": name, "kind": kind, "value": float(value),
                         "identifiability": ident})  # fmt: skip
    return rows


def model_parameters(record: CellRecord, fit: ModelFit, options: FitOptions) -> pd.DataFrame:
    """One row per physical parameter and combination of one rheology's fit of a cell.

    Columns as the Maxwell fit's parameter table (``cell_id, condition, scene, model,
    parameter, kind, value, ci_low, ci_high, identifiability, unit, bound, interval``;
    ``bound``: ``lower``/``upper`` where the parameter's coordinate ended within
    ``fit.bound_margin`` decades of its bound, the fit's status then ``at_bound``;
    ``interval``: how the interval was computed, ``wald``, ``profile`` or empty). Values
    under the config's scale choice (:func:`_rescaled`). A fitted quantity has the interval
    and identifiability of ``fit.intervals`` (:func:`_intervals`), or, without them, NaN
    intervals and ``not_profiled``; a quantity held at its table value (or the scale choice)
    is ``fixed``; a stress the data cannot see (the background stress of a solid at rest
    after an infinite history) and its combinations are NaN, ``unseen``.
    """
    model = fit.model
    rows = parameter_rows(record, model, fit.phys, fit.fitted, fit.unseen, options)
    # the parameter of each coordinate ("E_Pa/gamma" -> E_Pa, "sigma_act_over_gamma..." -> ...)
    moduli = RHEOLOGY_PARAMETERS[model]
    by_coord = {f"{pid}/gamma": pid for pid in moduli} | {friction_name(s): s for s in STRESSES}
    combos = {r["parameter"] for r in rows if r["kind"] == "combination"}
    bound = {by_coord.get(name, name): side for name, side in fit.bounds.items()}
    bound |= {name: side for name, side in fit.bounds.items() if name in combos}
    ident = {"cell_id": record.cell_id, "condition": record.condition, "scene": record.scene,
             "model": model}  # fmt: skip
    out = []
    for r in rows:
        name, value, low, high, method = r["parameter"], r["value"], math.nan, math.nan, ""
        fitted = r["identifiability"] == "not_profiled"
        if fitted and name in fit.intervals:
            lo10, hi10, r["identifiability"] = fit.intervals[name]
            low, high, method = 10.0**lo10, 10.0**hi10, fit.interval
        elif r["identifiability"] == "fixed":
            low = high = value
        out.append(ident | r | {"ci_low": float(low), "ci_high": float(high),
                                "unit": unit_of(name),
                                "bound": bound.get(name, "") if fitted else "",
                                "interval": method})  # fmt: skip
    cols = ["cell_id", "condition", "scene", "model", "parameter", "kind", "value", "ci_low",
            "ci_high", "identifiability", "unit", "bound", "interval"]  # fmt: skip
    return pd.DataFrame(out, columns=cols)


def _wald(name, a, c0, w, V, z, lo, hi, max_ratio) -> Profile:
    r"""The Wald interval of c = a . theta (log10) from the Hessian's eigenpairs (w, V):
    :math:`c_0 \pm z\sqrt{a^T C a}`, :math:`C = 2H^{-1}` (for a quadratic f the profile rises
    by :math:`(c - c_0)^2 / a^TCa`, so ``z = sqrt(threshold)`` gives the profile's
    threshold). Open along a direction H does not see (an exact null eigenvalue that ``a``
    has a share of) and on a side that leaves the coordinates' bounds (where a profile
    would stop, open); classified as a profile (:func:`~rhofit.fit.profiles.classify`)."""
    b = V.T @ a
    null = w <= 1e-10 * max(float(w.max()), 1e-300)
    if np.any(null & (np.abs(b) > 1e-9)):
        half = math.inf
    else:
        half = z * math.sqrt(float(np.sum(2.0 * b[~null] ** 2 / w[~null])))
    c_lo, c_hi = combination_range(a, lo, hi)
    low, high = c0 - half, c0 + half
    closed = (bool(low > c_lo), bool(high < c_hi))
    prof = Profile(name, [c0], [0.0])
    prof.ci = (low if closed[0] else -math.inf, high if closed[1] else math.inf)
    prof.closed = closed
    prof.identifiability = classify(prof, max_ratio)
    return prof


def _intervals(obj, record, model, coords, ev, lo, hi, options, method, unseen):
    """Intervals of every fitted quantity of :func:`model_parameters` (name -> log10 low,
    log10 high, identifiability), at the level and threshold of the Maxwell fit's profiles
    (:func:`~rhofit.fit.profiles.interval_threshold`), and the lowest f - f_best a profile
    met (< 0: a better optimum than the fit's; 0 for Wald).

    Every reported quantity is a power law of the parameters, so linear in the log
    coordinates: log10 c = a . theta + const, a by differences of :func:`parameter_rows` (no
    solve). ``wald`` (:func:`_wald`): from the Gauss–Newton Hessian of the coordinates (2
    evaluations per coordinate); ``profile``: profiled as the Maxwell fit's quantities
    (:func:`~rhofit.fit.intervals._profile_combination`). Both open the side of a quantity that
    a coordinate on its bound stops (:func:`~rhofit.fit.intervals._open_at_bounds`).
    """
    theta = ev.theta
    n_par = len(coords.names) + obj.n_nuisance
    thr = interval_threshold(options.level, obj.n, n_par) if obj.n > n_par else math.inf
    fitted = tuple(coords.names)

    def values(th):
        rows = parameter_rows(record, model, coords.to_physical(th), fitted, unseen, options)
        return {r["parameter"]: r["value"] for r in rows if r["identifiability"] == "not_profiled"}

    base = {k: v for k, v in values(theta).items() if math.isfinite(v) and v > 0}
    names = list(base)
    c0 = np.log10([base[k] for k in names])
    h = 1e-6
    G = np.empty((len(names), theta.size))
    for j in range(theta.size):
        th = theta.copy()
        th[j] += h
        v = values(th)
        G[:, j] = (np.log10([v[k] for k in names]) - c0) / h
    G[np.abs(G) < 1e-6] = 0.0  # exact power laws: what is left is rounding
    H = coordinate_hessian(obj, theta, lo, hi)
    if method == "profile":  # the covariance sets the walks' first steps and warm starts
        cov = 2.0 * np.linalg.pinv(H)
    else:
        w, V = np.linalg.eigh(H)
    at_lo, at_hi = _at_bounds(theta, lo, hi, options.bound_margin)
    out, better = {}, 0.0
    for i, name in enumerate(names):
        a = G[i]
        if not np.any(a):
            continue  # moves with no coordinate (cannot happen for a fitted quantity)
        if method == "profile":
            prof = _profile_combination(obj, a, name, theta, ev.f, lo, hi, cov, options, thr)
            better = min(better, prof.better)
        else:
            prof = _wald(name, a, float(a @ theta), w, V, math.sqrt(thr), lo, hi,
                         options.identifiable_max_ratio)  # fmt: skip
        # a quantity of a coordinate on its bound (under the scale choice a modulus is its
        # coordinate over sigma_act's) is no interior estimate: open on that side
        _open_at_bounds(prof, a, at_lo, at_hi)
        # log10 of the quantity is a . theta up to a constant (the scale choice's units)
        offset = float(c0[i] - a @ theta)
        out[name] = (float(prof.ci[0]) + offset, float(prof.ci[1]) + offset,
                     prof.identifiability)  # fmt: skip
    return out, better
