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
from typing import NamedTuple

import numpy as np
import pandas as pd
from scipy.special import chdtrc  # chi2.sf of scipy.stats, without its import

from rhofit.fit.budget import Budget, Budgeted, FitTimeLimit
from rhofit.fit.cell import cell_history
from rhofit.fit.estimate import _at_bounds, _bound_sides, _loglik, _refit_ar1
from rhofit.fit.model_tables import (  # noqa: F401 (_rescaled, _wald: importable from here)
    INTERVALS,
    ModelFit,
    _intervals,
    _rescaled,
    _wald,
    model_parameters,
    parameter_rows,
)
from rhofit.fit.objective import Objective
from rhofit.fit.optimize import FitOptions, StartResult, cell_seed, multistart
from rhofit.fit.record import CellRecord
from rhofit.fit.rheologies import _Coords, _Energy, _Kymograph
from rhofit.models.bar import lame_factor
from rhofit.models.parameters import ParameterSpec
from rhofit.models.rheology import RHEOLOGIES, RHEOLOGY_PARAMETERS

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


def _n_params(obj: Objective, options: FitOptions) -> int:
    """Fitted values: coordinates, nuisance terms, the noise variance and rho (ar1), less the
    stresses the data cannot see (a solid at rest under the background stress)."""
    seen = len(obj.coords.names) - len(obj.unseen)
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
    lo, hi, nom = raw.bounds()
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
    unseen = frozenset(raw.unseen)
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
