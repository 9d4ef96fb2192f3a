r"""Which rheology do the data support? The same cell fitted with each rheology of the bar.

Every rheology of :mod:`rhofit.models.rheology` (elastic, Kelvin–Voigt, standard linear
solid, Maxwell, Burgers) is fitted to the same record with the same error model, the same
multistart and the same nuisance terms as the Maxwell fit of :mod:`rhofit.fit.cell`; the
Maxwell row of a comparison is that fit itself (its log-likelihood and number of fitted
values). Per model:

* ``loglik``: the Gaussian log-likelihood at the optimum, the noise variance profiled out
  (and, with ``fit.error_model: ar1``, the AR(1) correlation estimated from the model's own
  residuals, then the optimum refined under it, as in the Maxwell fit);
* ``n_params``: every fitted value, the reference positions of the paths (kymograph), the
  noise variance and ρ (``ar1``) included — the same count for every model, so that
  differences are the models' own;
* ``aicc = -2 loglik + 2k + 2k(k+1)/(n-k-1)``, ``bic = -2 loglik + k ln n``, Akaike weights
  :math:`w_m = e^{-\Delta_m/2}/\sum e^{-\Delta/2}` of the AICc differences, and ``best``.

Nested pairs are also compared by the likelihood ratio: elastic ⊂ Kelvin–Voigt ⊂ standard
linear solid, Maxwell ⊂ standard linear solid (:math:`E_\infty \to 0`, for a finite history
only: after an infinite one the solid is at rest and the fluid in steady contraction),
Maxwell ⊂ Burgers;
the p-value is :math:`\chi^2` with the difference of fitted values as degrees of freedom.
A boundary limit (:math:`E_\infty = 0`) makes that p conservative (a 50:50 mixture of
:math:`\chi^2_0` and :math:`\chi^2_1` would halve it).

**Coordinates.** Glass (kymographs): scaling every modulus, viscosity, the friction γ and
every stress by one factor changes no path (the Maxwell fit's scale choice), so each model
is fitted in the units of γ: its moduli and viscosities over γ (µm²/s and µm²), the stresses
over γ (µm²/s, linear: solved inside the objective, as in the Maxwell fit) and the time
constants of the light; the physical values follow from γ fixed at the parameter table's
nominal value. Substrate (strain energy): the energy is unchanged when moduli and
viscosities scale by k and the stresses by √k (with the springs' stiffness kN held), so E is
fixed at the config's scale value, kN is that of the Maxwell fit (:math:`cE/l_p^2`) for every
model, and the rest are fitted in log10.

**Intervals.** The Maxwell rows keep the intervals of :mod:`rhofit.fit.cell`. The
other models' parameters (:func:`model_parameters`, under the config's scale choice like the
Maxwell fit's, with the same scale-free combinations) get intervals at the same level and
threshold by ``comparison.intervals`` (:func:`_intervals`): ``wald`` (default; from the
Gauss–Newton Hessian of the coordinates, 2 evaluations per coordinate), ``profile`` (the
Maxwell fit's profiles: exact where the log-likelihood is far from quadratic, about the
cost of the fit again) or ``none`` (estimates only, ``not_profiled``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pandas as pd
from scipy.special import chdtrc  # chi2.sf of scipy.stats, without its import

from rhofit.fit.budget import Budget, Budgeted, FitTimeLimit
from rhofit.fit.cell import (
    _at_bounds,
    _bound_sides,
    _loglik,
    _open_at_bounds,
    _profile_combination,
    _refit_ar1,
    cell_history,
    combination_range,
    coordinate_hessian,
)
from rhofit.fit.coords import (
    STRESSES,
    Coordinate,
    LagCoordinate,
    energy_name,
    friction_name,
    glass_combinations,
    rate_name,
    substrate_combinations,
)
from rhofit.fit.energy import EnergyObjective
from rhofit.fit.kymograph import KymographObjective
from rhofit.fit.optimize import FitOptions, StartResult, cell_seed, multistart
from rhofit.fit.profiles import Profile, classify, interval_threshold
from rhofit.fit.record import CellRecord
from rhofit.models.bar import lame_factor
from rhofit.models.parameters import ParameterSpec, build_model, rescaled, unit_of
from rhofit.models.rheology import RHEOLOGIES, RHEOLOGY_PARAMETERS, make_bar
from rhofit.solvers import AtRestField, modal_field

__all__ = [
    "RHEOLOGY_PARAMETERS",
    "NESTED",
    "INTERVALS",
    "ModelFit",
    "fit_rheology",
    "model_parameters",
    "parameter_rows",
    "comparison_table",
    "likelihood_ratios",
    "backflow_ratio",
    "maxwell_row",
    "compare_cell",
    "Comparison",
]

#: (smaller, larger) nested pairs tested by the likelihood ratio
NESTED = (
    ("elastic", "kelvin_voigt"),
    ("kelvin_voigt", "sls"),
    ("maxwell", "sls"),
    ("maxwell", "burgers"),
)
#: how the other models' intervals are computed (config ``comparison.intervals``)
INTERVALS = ("wald", "profile", "none")
#: the parameter table's rows the new moduli and viscosities take their bounds from
_BOUNDS_FROM = {"E_inf_Pa": "E_Pa", "E2_Pa": "E_Pa", "eta2_Pa_s": "eta_Pa_s"}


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


class _Coords(LagCoordinate):
    """Log10 coordinates of one rheology's fit (module docstring), the stresses linear."""

    def __init__(self, rheology: str, scene: str, specs: dict, n_pulses: int, scale: float):
        self.rheology, self.scene, self.specs, self.n = rheology, scene, specs, n_pulses
        self.c = lame_factor()
        self.scale_value = scale  # gamma (glass) or E (substrate), physical units
        self.free_stresses = [s for s in STRESSES if specs[s].estimate]
        if any(not specs[s].estimate and specs[s].nominal != 0.0 for s in STRESSES):
            msg = "the rheology comparison needs every stress fitted or fixed at 0"
            raise ValueError(msg)
        coords = []
        moduli = RHEOLOGY_PARAMETERS[rheology]
        for pid in moduli:
            if scene == "strain_energy" and pid == "E_Pa":
                continue  # the scale
            spec = specs[_BOUNDS_FROM.get(pid, pid)]
            lo, hi, nom = (math.log10(v) for v in (spec.lower, spec.upper, spec.nominal))
            if pid == "E_inf_Pa":  # a solid part well below E to start from (near Maxwell)
                nom -= 1.0
            if scene == "kymograph":  # over gamma
                g = math.log10(scale)
                coords.append(Coordinate(f"{pid}/gamma", "", lo - g, hi - g, nom - g))
            else:
                coords.append(Coordinate(pid, unit_of(pid), lo, hi, nom))
        per = range(1, n_pulses + 1) if scene == "strain_energy" else [None]
        for base in ("tau_act_s", "tau_rel_s"):
            spec = specs[base]
            if spec.estimate:
                lo, hi, nom = (math.log10(v) for v in (spec.lower, spec.upper, spec.nominal))
                for i in per:
                    name = base if i is None else f"{base}_{i}"
                    coords.append(Coordinate(name, "s", lo, hi, nom))
        if scene == "strain_energy":
            for sid in ("sigma_out_Pa", *(f"sigma_act_Pa_{i}" for i in per)):
                spec = specs["sigma_out_Pa" if sid == "sigma_out_Pa" else "sigma_act_Pa"]
                if spec.estimate:
                    lo, hi, nom = (math.log10(v) for v in (spec.lower, spec.upper, spec.nominal))
                    coords.append(Coordinate(sid, "Pa", lo, hi, nom))
        else:  # the linear stresses over gamma, solved inside the objective
            g = math.log10(scale)
            for s in self.free_stresses:
                spec = specs[s]
                lo, hi, nom = (math.log10(v) for v in (spec.lower, spec.upper, spec.nominal))
                coords.append(Coordinate(friction_name(s), "um^2/s", lo - g, hi - g, nom - g))
        self._set_up_lag(specs, coords)
        self.coords = coords
        self.names = [c.name for c in coords]
        self.physical_ids = self.names

    def to_physical(self, theta: np.ndarray) -> dict[str, float]:
        v = dict(zip(self.names, (10.0 ** np.asarray(theta, dtype=float)).tolist(), strict=True))
        out: dict[str, float] = {}
        for base in ("tau_act_s", "tau_rel_s", "sigma_rel_Pa"):
            out[base] = self.specs[base].nominal
        if self.scene == "kymograph":
            g = self.scale_value
            out["gamma_Pa_s_per_um2"] = g
            for pid in RHEOLOGY_PARAMETERS[self.rheology]:
                out[pid] = v[f"{pid}/gamma"] * g
            for s in STRESSES:
                name = friction_name(s)
                out[s] = v[name] * g if name in v else self.specs[s].nominal
            out |= {k: x for k, x in v.items() if k.startswith("tau_")}
            return self._add_lag(out, v)
        out["E_Pa"] = self.scale_value
        out |= {k: x for k, x in v.items()}
        for i in range(1, self.n + 1):
            for base in ("tau_act_s", "tau_rel_s", "sigma_act_Pa"):
                out.setdefault(f"{base}_{i}", self.specs[base].nominal)
            out[f"sigma_rel_Pa_{i}"] = self.specs["sigma_rel_Pa"].nominal
        out.setdefault("sigma_out_Pa", self.specs["sigma_out_Pa"].nominal)
        return self._add_lag(out, v)


class _Kymograph(KymographObjective):
    """The Maxwell kymograph objective (paths, X and the stresses solved inside) with the
    unit responses of another rheology."""

    def __init__(self, record, rheology, coords, tol, history_s):
        self.rheology = rheology
        super().__init__(record, coords, tol, history_s)

    def _unit_bar(self, v: dict[str, float]):
        args = {pid: v[f"{pid}/gamma"] for pid in RHEOLOGY_PARAMETERS[self.rheology]}
        r = self.record
        return make_bar(
            self.rheology, "glass", gamma_Pa_s_per_um2=1.0, L_um=r.L_um, l0_um=r.l0_um, **args
        )

    def _field(self, bar, protocol, probe, opts):
        return modal_field(bar, protocol, self.t, probe, opts)

    def unit_fields(self, theta_nl: np.ndarray) -> dict:
        fields = super().unit_fields(theta_nl)
        # a solid at rest under the background stress: its s_out moves nothing, the data
        # cannot see it, and it is no fitted value (n_params)
        self.unseen = {name for name, fld in fields.items() if isinstance(fld, AtRestField)}
        return fields

    def model(self, phys: dict[str, float]):
        r = self.record
        return build_model(
            phys, "kymograph", r.L_um, r.l0_um, r.pulses, self.history_s, rheology=self.rheology
        )


class _Energy(EnergyObjective):
    """The Maxwell strain-energy objective with another rheology on the same springs."""

    def __init__(self, record, rheology, coords, tol, history_s, observable, kN):
        self.rheology, self.kN = rheology, kN
        super().__init__(record, coords, tol, history_s, observable)

    def model(self, phys: dict[str, float]):
        r = self.record
        springs = {"kN_Pa_per_um2": self.kN}  # the Maxwell fit's, for every rheology
        return build_model(
            phys | springs, "strain_energy", r.L_um, r.l0_um, r.pulses, self.history_s,
            r.width_um, self.rheology,
        )  # fmt: skip


def _n_params(obj, options: FitOptions) -> int:
    """Fitted values: coordinates, nuisance terms, the noise variance and rho (ar1), less the
    stresses the data cannot see (a solid at rest under the background stress)."""
    seen = len(obj.coords.names) - len(getattr(obj, "unseen", ()))
    return seen + obj.n_nuisance + 1 + int(options.error_model == "ar1")


#: how a nested model's optimum starts a larger model: the larger model's extra elements set
#: where it reduces to the smaller one (factors of the smaller model's E; 1 s: a time far
#: below the frames')
_NESTED_STARTS = {
    ("elastic", "kelvin_voigt"): lambda p: {"eta_Pa_s": p["E_Pa"] * 1.0},
    ("maxwell", "sls"): lambda p: {"E_inf_Pa": p["E_Pa"] * 1e-3},
    ("kelvin_voigt", "sls"): lambda p: {"E_inf_Pa": p["E_Pa"], "E_Pa": p["E_Pa"] * 1e3},
    ("maxwell", "burgers"): lambda p: {"E2_Pa": p["E_Pa"] * 1e3, "eta2_Pa_s": p["E_Pa"] * 1e3},
}


def _start_from(coords: _Coords, phys: dict) -> np.ndarray:
    """The coordinates of ``phys`` (a nested model's optimum, any scale) where it has them;
    the nominal value elsewhere."""
    out = []
    g = phys.get("gamma_Pa_s_per_um2")
    for c in coords.coords:
        name = c.name
        if name.endswith("/gamma") and g and name[: -len("/gamma")] in phys:
            out.append(math.log10(phys[name[: -len("/gamma")]] / g))
        elif name in phys and phys[name] > 0:
            out.append(math.log10(phys[name]))
        else:
            out.append(c.nominal)
    return np.array(out)


def fit_rheology(
    record: CellRecord,
    specs: dict[str, dict[str, ParameterSpec]],
    rheology: str,
    options: FitOptions | None = None,
    progress=None,
    nested: dict[str, dict] | None = None,
    intervals: str = "wald",
) -> ModelFit:
    """Fit one rheology other than the seed's Maxwell to one cell (module docstring).

    ``nested``: optima (physical parameters) of models nested in this one, by model; each
    adds a start where this model reduces to that one (:data:`_NESTED_STARTS`), so that a
    larger model is never left worse than a smaller one by a local optimum.
    ``intervals``: how the fitted quantities' intervals are computed (:func:`_intervals`,
    :data:`INTERVALS`); a fit that ran out of time has none.
    """
    options = options or FitOptions()
    if intervals not in INTERVALS:
        raise ValueError(f"intervals must be one of {', '.join(INTERVALS)}, got {intervals!r}")
    if rheology not in RHEOLOGIES or rheology == "maxwell":
        msg = f"rheology must be one of {', '.join(RHEOLOGIES)} but maxwell, got {rheology!r}"
        raise ValueError(msg)
    scene_specs = specs[record.scene]
    history = cell_history(record, options)
    if record.scene == "kymograph":
        scale = scene_specs["gamma_Pa_s_per_um2"].nominal
        coords = _Coords(rheology, "kymograph", scene_specs, len(record.pulses), scale)
        raw = _Kymograph(record, rheology, coords, options.solver_tol, history)
    else:
        pid, scale = options.scale["strain_energy"]
        if pid != "E_Pa" or options.lp != "fixed":
            msg = "the strain-energy comparison needs fit.scale E_Pa and fit.lp fixed"
            raise ValueError(msg)
        coords = _Coords(rheology, "strain_energy", scene_specs, len(record.pulses), scale)
        kN = lame_factor() * scale / scene_specs["lp_um"].nominal ** 2
        raw = _Energy(record, rheology, coords, options.solver_tol, history,
                      options.strain_energy, kN)  # fmt: skip
    budget = Budget(options.time_budget_s, options.evaluation_budget_s, progress)
    obj = Budgeted(raw, budget)
    lo = np.array([c.lower for c in coords.coords])
    hi = np.array([c.upper for c in coords.coords])
    nom = np.array([c.nominal for c in coords.coords])
    nl = obj.nl_pos
    seed = cell_seed(options.seed, f"{record.cell_id}/{rheology}")
    extra = []
    for small, phys in (nested or {}).items():
        rule = _NESTED_STARTS.get((small, rheology))
        if rule is not None:
            extra.append(_start_from(coords, phys | rule(phys))[nl])
    try:
        _, best, _ = multistart(
            lambda x: obj.evaluate(x).f,
            nom[nl],
            lo[nl],
            hi[nl],
            options,
            seed,
            progress,
            tuple(extra),
        )
    except FitTimeLimit as exc:
        best = StartResult(0, nom[nl], nom[nl], math.nan, budget.evaluations, "time_limit",
                           str(exc))  # fmt: skip
    ev = raw.evaluate(best.x)
    status, rho = best.status, 0.0
    if options.error_model == "ar1" and status != "time_limit":
        best, ev, status = _refit_ar1(raw, obj, best, ev, lo[nl], hi[nl], options, progress)
        rho = raw.noise.rho
    phys = coords.to_physical(ev.theta)
    sides = _bound_sides(coords.names, *_at_bounds(ev.theta, lo, hi, options.bound_margin))
    unseen = frozenset(getattr(raw, "unseen", ()))
    bounds = {k: v for k, v in sides.items() if k not in unseen}
    if bounds and status == "converged":  # as the Maxwell fit (fit.bound_margin)
        status = "at_bound"
    fit = ModelFit(
        rheology, _loglik(ev, raw.n, raw.noise), _n_params(raw, options), raw.n, ev.f, rho,
        status, raw.nevals, phys, raw.curves(ev), tuple(coords.names), unseen, bounds,
    )  # fmt: skip
    if intervals == "none" or status.startswith("time_limit"):
        return fit
    if progress:
        progress(f"{rheology}: {intervals} intervals")
    try:
        fit.intervals, better = _intervals(obj, record, rheology, coords, ev, lo, hi, options,
                                           intervals, unseen)  # fmt: skip
        fit.interval = intervals
        if better < -0.05:  # as the Maxwell fit: the optimum (and loglik) is not the best
            fit.status = f"{status}; a profile found a better optimum (delta f = {better:.3g})"
    except FitTimeLimit as exc:
        fit.status = f"{status}; time_limit (intervals: {exc})"
    fit.nfev_intervals = raw.nevals - fit.nfev
    return fit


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
    (:func:`~rhofit.fit.cell._profile_combination`). Both open the side of a quantity that
    a coordinate on its bound stops (:func:`~rhofit.fit.cell._open_at_bounds`).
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


def comparison_table(fits: list[dict]) -> pd.DataFrame:
    """Information criteria and Akaike weights of one cell's models.

    ``fits``: one mapping per model with ``cell_id, condition, scene, model, loglik,
    n_params, n_points`` (and any other columns, kept). Returns those columns with ``aicc,
    bic, delta_aicc, weight, best``, one row per model.
    """
    df = pd.DataFrame(fits).copy()
    k, n, ll = df.n_params.astype(float), df.n_points.astype(float), df.loglik
    df["aicc"] = -2 * ll + 2 * k + 2 * k * (k + 1) / np.maximum(n - k - 1, 1)
    df["bic"] = -2 * ll + k * np.log(n)
    ok = np.isfinite(df.aicc)
    df["delta_aicc"] = df.aicc - df.aicc[ok].min() if ok.any() else np.nan
    w = np.where(ok, np.exp(-0.5 * df.delta_aicc.fillna(np.inf)), 0.0)
    df["weight"] = w / w.sum() if w.sum() > 0 else np.nan
    df["best"] = df.delta_aicc == 0.0
    return df


def likelihood_ratios(table: pd.DataFrame, history_s: float = 0.0) -> pd.DataFrame:
    """The nested pairs of :data:`NESTED` present in one cell's table: LR, dof and p.

    After an infinite history (``history_s = inf``) the standard linear solid starts at rest
    and the Maxwell fluid in its steady contraction under the background stress, which no
    E_inf > 0 approaches: Maxwell is then no limit of the SLS, and that pair is left out.
    """
    by = table.set_index("model")
    rows = []
    for small, large in NESTED:
        if (small, large) == ("maxwell", "sls") and math.isinf(history_s):
            continue
        if small in by.index and large in by.index:
            lr = max(2.0 * (by.loglik[large] - by.loglik[small]), 0.0)
            dof = int(by.n_params[large] - by.n_params[small])
            rows.append({"smaller": small, "larger": large, "lr": lr, "dof": dof,
                         "p": float(chdtrc(dof, lr)) if dof > 0 else math.nan})  # fmt: skip
    return pd.DataFrame(rows, columns=["smaller", "larger", "lr", "dof", "p"])


def backflow_ratio(paths: pd.DataFrame, t_on: float, t_off: float, t_end: float) -> float:
    r"""How much of the inflow during the light flows back afterwards (the seed's argument).

    Per path, the distance from the region's centre :math:`|x|` at the light's start, its
    end and ``t_end`` (linear interpolation in time): inflow :math:`|x|(t_{on}) -
    |x|(t_{off})`, backflow :math:`|x|(t_{end}) - |x|(t_{off})`; the ratio of their sums over
    the paths (1: every path comes back, 0: none does; a Maxwell fluid keeps part of its
    inflow, a solid returns it all after long enough). NaN without inflow.
    """
    inflow = backflow = 0.0
    for _, p in paths.groupby("path_id", sort=False):
        p = p.sort_values("t_s")
        t, d = p.t_s.to_numpy(), np.abs(p.x_um.to_numpy())
        if t[0] > t_on or t[-1] < t_end:
            continue
        a, b, c = np.interp([t_on, t_off, t_end], t, d)
        inflow += a - b
        backflow += c - b
    return backflow / inflow if inflow > 0 else math.nan


def maxwell_row(meta: dict, options: FitOptions) -> dict:
    """The comparison row of the Maxwell fit of :mod:`rhofit.fit.cell` (its meta)."""
    k = int(meta["n_parameters"]) + 1 + int(options.error_model == "ar1")
    return {"model": "maxwell", "loglik": float(meta["loglik"]), "n_params": k,
            "n_points": int(meta["n_points"]), "rho": float(meta["rho"]),
            "status": str(meta["status"])}  # fmt: skip


class Comparison(NamedTuple):
    """One cell's comparison (:func:`compare_cell`)."""

    table: pd.DataFrame
    lr: pd.DataFrame
    curves: pd.DataFrame
    parameters: pd.DataFrame


def compare_cell(
    record: CellRecord,
    specs: dict,
    options: FitOptions,
    maxwell_meta: dict,
    maxwell_curves: pd.DataFrame,
    models: tuple[str, ...] = RHEOLOGIES,
    progress=None,
    maxwell_parameters: pd.DataFrame | None = None,
    intervals: str = "wald",
) -> Comparison:
    """Fit each of ``models`` to one cell; the Maxwell row is the given Maxwell fit.

    The models are fitted simplest first (:data:`RHEOLOGIES`), and each nested model's
    optimum starts the larger ones (the Maxwell one from ``maxwell_parameters``, the Maxwell
    fit's parameter table).

    Returns a :class:`Comparison`: the comparison table (:func:`comparison_table` columns,
    plus ``rho, status, nfev, interval, nfev_intervals``, and for kymographs
    ``backflow_ratio`` of the model and ``backflow_ratio_data``), the likelihood ratios of
    the nested pairs, every model's fitted curves with the data (a ``model`` column,
    ``data`` for the record's own table) and every model's parameters
    (:func:`model_parameters`, with ``intervals`` intervals; the Maxwell rows are
    ``maxwell_parameters`` with their intervals and ``interval`` column).
    """
    ident = {"cell_id": record.cell_id, "condition": record.condition, "scene": record.scene}
    rows, curves, optima, params = [], [], {}, []
    if maxwell_parameters is not None:
        mp = maxwell_parameters[maxwell_parameters.kind == "parameter"]
        optima["maxwell"] = dict(zip(mp.parameter, mp.value.astype(float), strict=True))
    for model in sorted(models, key=RHEOLOGIES.index):
        if model == "maxwell":
            row, cur = maxwell_row(maxwell_meta, options) | {"nfev": 0}, maxwell_curves
            row |= {"interval": "profile" if options.profiles else "none", "nfev_intervals": 0}
        else:
            if progress:
                progress(f"rheology {model}")
            fit = fit_rheology(record, specs, model, options, progress, optima, intervals)
            optima[model] = fit.phys
            params.append(model_parameters(record, fit, options))
            row = {"model": model, "loglik": fit.loglik, "n_params": fit.n_params,
                   "n_points": fit.n_points, "rho": fit.rho, "status": fit.status,
                   "nfev": fit.nfev, "interval": fit.interval,
                   "nfev_intervals": fit.nfev_intervals}  # fmt: skip
            cur = fit.curves
        if record.scene == "kymograph" and record.pulses:
            t_on, t_off = record.pulses[0]
            t_end = float(record.table.t_s.max())
            row["backflow_ratio"] = backflow_ratio(cur, t_on, t_off, t_end)
            row["backflow_ratio_data"] = backflow_ratio(record.table, t_on, t_off, t_end)
        rows.append(ident | row)
        curves.append(cur.assign(model=model))
    curves.append(record.table.assign(model="data"))
    table = comparison_table(rows)
    lr = likelihood_ratios(table, cell_history(record, options)).assign(**ident)
    if maxwell_parameters is not None and "maxwell" in models:
        params.insert(0, maxwell_parameters.assign(model="maxwell"))
    order = {m: i for i, m in enumerate(RHEOLOGIES)}
    parameters = pd.concat(params, ignore_index=True) if params else pd.DataFrame()
    if len(parameters):
        parameters = parameters.sort_values("model", key=lambda m: m.map(order), kind="stable")
    return Comparison(
        table, lr, pd.concat(curves, ignore_index=True).assign(cell_id=record.cell_id),
        parameters.reset_index(drop=True),
    )  # fmt: skip
