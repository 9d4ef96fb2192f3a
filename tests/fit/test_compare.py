"""The rheology comparison: information criteria, likelihood ratios, backflow, and fits of
cells drawn from another rheology than the one fitted."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rhofit.fit.cell import fit_cell
from rhofit.fit.compare import (
    ModelFit,
    _rescaled,
    _wald,
    backflow_ratio,
    compare_cell,
    comparison_table,
    fit_rheology,
    likelihood_ratios,
    model_parameters,
)
from rhofit.fit.optimize import FitOptions
from rhofit.fit.record import CellRecord
from rhofit.io.parameter_table import read_parameter_table
from rhofit.models.protocol import Pulse, StressProtocol
from rhofit.models.rheology import make_bar
from rhofit.solvers import Request, SolverOptions, simulate

ROOT = Path(__file__).resolve().parents[2]
TABLE = read_parameter_table(ROOT / "config" / "parameters.tsv")


def test_information_criteria_and_weights_by_hand():
    rows = [
        dict(model="a", loglik=-10.0, n_params=3, n_points=20),
        dict(model="b", loglik=-8.0, n_params=4, n_points=20),
    ]
    t = comparison_table(rows).set_index("model")
    aicc_a = 20.0 + 6 + 2 * 3 * 4 / 16
    aicc_b = 16.0 + 8 + 2 * 4 * 5 / 15
    assert t.aicc.a == pytest.approx(aicc_a) and t.aicc.b == pytest.approx(aicc_b)
    assert t.bic.a == pytest.approx(20.0 + 3 * math.log(20))
    d = aicc_a - aicc_b
    assert t.weight.b == pytest.approx(1 / (1 + math.exp(-d / 2)))
    assert t.weight.sum() == pytest.approx(1.0) and bool(t.best.b) and not bool(t.best.a)


def test_nested_pairs_by_the_likelihood_ratio():
    table = pd.DataFrame(
        dict(model=["elastic", "kelvin_voigt", "maxwell"], loglik=[-20.0, -15.0, -16.0],
             n_params=[5, 6, 6])
    )  # fmt: skip
    lr = likelihood_ratios(table).set_index(["smaller", "larger"])
    assert lr.loc[("elastic", "kelvin_voigt"), "lr"] == pytest.approx(10.0)
    assert lr.loc[("elastic", "kelvin_voigt"), "p"] == pytest.approx(0.0015654, rel=1e-4)
    assert ("maxwell", "sls") not in lr.index  # only the pairs present


def test_backflow_ratio_counts_what_comes_back():
    t = np.array([0.0, 100.0, 200.0, 300.0])
    back = pd.DataFrame({"path_id": "a", "t_s": t, "x_um": [10.0, 10.0, 8.0, 10.0]})
    kept = pd.DataFrame({"path_id": "b", "t_s": t, "x_um": [-10.0, -10.0, -8.0, -8.0]})
    half = pd.DataFrame({"path_id": "c", "t_s": t, "x_um": [6.0, 6.0, 4.0, 5.0]})
    assert backflow_ratio(back, 100.0, 200.0, 300.0) == pytest.approx(1.0)
    assert backflow_ratio(kept, 100.0, 200.0, 300.0) == pytest.approx(0.0)
    both = pd.concat([back, kept, half])
    assert backflow_ratio(both, 100.0, 200.0, 300.0) == pytest.approx(
        3.0 / 6.0
    )  # back 2 + 0 + 1 of in 2 + 2 + 2
    still = pd.DataFrame({"path_id": "d", "t_s": t, "x_um": 3.0})
    assert math.isnan(backflow_ratio(still, 100.0, 200.0, 300.0))


def _cell(rheology, rng, noise=0.05, history=np.inf, **moduli):
    bar = make_bar(rheology, "glass", gamma_Pa_s_per_um2=3e4, L_um=25.0, l0_um=2.5, **moduli)
    prot = StressProtocol(500.0, (Pulse(600.0, 1500.0, 5000.0, 60.0, 120.0),), history)
    X = np.array([-18.0, -9.0, -4.0, 4.5, 10.0, 17.0])
    t = np.linspace(0.0, 2700.0, 12)
    u = simulate(bar, prot, Request(t_s=t, x_um=X), "exact", SolverOptions(tol=1e-9))
    rows = [
        pd.DataFrame({"path_id": f"p{j}", "t_s": t,
                      "x_um": X[j] + u.displacement_um[:, j] + rng.normal(0, noise, t.size)})
        for j in range(X.size)
    ]  # fmt: skip
    table = pd.concat(rows, ignore_index=True)
    return CellRecord("k1", "3T3", "kymograph", 25.0, 2.5, ((600.0, 1500.0),), table)


@pytest.mark.slow
def test_a_kelvin_voigt_cell_is_told_from_maxwell_and_elastic():
    """Drawn from Kelvin–Voigt, the Kelvin–Voigt fit wins against elastic and Maxwell by
    AICc (by a factor > 10 in the weights), its backflow ratio is the data's, and no larger
    model ends below a model nested in it (the nested optima start the larger fits)."""
    rec = _cell("kelvin_voigt", np.random.default_rng(3), E_Pa=2300.0, eta_Pa_s=2e6)
    # fitted with the history the data were drawn with (the solid at rest at t = 0)
    opts = FitOptions(n_starts=2, profiles=False, history_s={"kymograph": math.inf})
    mx = fit_cell(rec, TABLE, opts)
    models = ("elastic", "kelvin_voigt", "sls", "maxwell")
    table, lr, curves, params = compare_cell(
        rec, TABLE, opts, mx.meta, mx.curves, models, maxwell_parameters=mx.parameters
    )
    t = table.set_index("model")
    assert t.best.kelvin_voigt, t[["loglik", "aicc", "weight"]]
    assert t.weight.kelvin_voigt > 10 * max(t.weight.elastic, t.weight.maxwell)
    assert abs(t.backflow_ratio.kelvin_voigt - t.backflow_ratio_data.kelvin_voigt) < 0.1
    assert set(curves.model) == {"data", *models}
    ll = t.loglik  # after an infinite history Maxwell is no limit of the SLS (module doc)
    assert ll.kelvin_voigt >= ll.elastic - 0.01 and ll.sls >= ll.kelvin_voigt - 0.01
    assert lr.set_index("smaller").loc["elastic", "p"] < 0.01
    # every model's parameters; the Maxwell rows are the Maxwell fit's own
    assert list(params.model.unique()) == list(models)
    assert "tau_s" not in set(params[params.model == "elastic"].parameter)  # no viscosity
    maxwell = params[params.model == "maxwell"]
    pd.testing.assert_frame_equal(maxwell.drop(columns="model").reset_index(drop=True),
                                  mx.parameters)  # fmt: skip
    assert set(maxwell.interval) == {""}  # not profiled here (profiles=False)
    kv = params[params.model == "kelvin_voigt"]
    assert set(kv.interval) == {"wald", ""} and set(t.interval) == {"none", "wald"}


def test_a_models_parameters_are_reported_under_the_scale_choice():
    """A quiet Kelvin-Voigt cell: its fit, reported with sigma_act fixed at the truth's 5 kPa
    (the config's scale choice, as the Maxwell fit), finds E, eta, gamma and the retardation
    time; the background stress of the solid at rest, which moves nothing, is unseen."""
    rec = _cell("kelvin_voigt", np.random.default_rng(3), noise=0.005, E_Pa=2300.0, eta_Pa_s=2e6)
    opts = FitOptions(n_starts=2, profiles=False, history_s={"kymograph": math.inf})
    fit = fit_rheology(rec, TABLE, "kelvin_voigt", opts, intervals="none")
    kv = model_parameters(rec, fit, opts).set_index("parameter")
    assert set(kv.model) == {"kelvin_voigt"}
    fitted = kv[kv.identifiability == "not_profiled"]
    assert fitted.ci_low.isna().all() and (fitted.interval == "").all() and fit.nfev_intervals == 0
    assert fit.status == "converged" and (kv.bound == "").all()
    assert kv.value.sigma_act_Pa == pytest.approx(5000.0)
    assert kv.identifiability.sigma_act_Pa == kv.identifiability.sigma_rel_Pa == "fixed"
    for name, truth in (("E_Pa", 2300.0), ("eta_Pa_s", 2e6), ("gamma_Pa_s_per_um2", 3e4),
                        ("tau_s", 2e6 / 2300.0), ("tau_act_s", 60.0)):  # fmt: skip
        assert kv.value[name] == pytest.approx(truth, rel=0.1), name
        assert kv.identifiability[name] == "not_profiled"
    for name in ("sigma_out_Pa", "sigma_out_over_gamma_um2_per_s", "sigma_out_over_c_eta_per_s"):
        assert np.isnan(kv.value[name]) and kv.identifiability[name] == "unseen"
    # the fit's own values are in the units of gamma at its table value
    assert fit.phys["gamma_Pa_s_per_um2"] == TABLE["kymograph"]["gamma_Pa_s_per_um2"].nominal
    k = 5000.0 / fit.phys["sigma_act_Pa"]
    assert kv.value.E_Pa == pytest.approx(fit.phys["E_Pa"] * k)


def test_a_strain_energy_models_parameters_and_combinations():
    """The substrate scene: E is the scale (fixed), the rest as fitted, each stress squared
    over E and tau = eta/E as combinations (a ModelFit by hand: no solve needed)."""
    phys = {"E_Pa": 2300.0, "eta_Pa_s": 2300.0 * 600.0, "sigma_out_Pa": 3000.0, "lag_s": 0.0}
    for i in (1, 2):
        phys |= {f"sigma_act_Pa_{i}": 6000.0 * i, f"tau_act_s_{i}": 60.0,
                 f"tau_rel_s_{i}": 150.0, f"sigma_rel_Pa_{i}": 0.0}  # fmt: skip
    fitted = ("eta_Pa_s", "tau_act_s_1", "tau_rel_s_1", "tau_act_s_2", "tau_rel_s_2",
              "sigma_out_Pa", "sigma_act_Pa_1", "sigma_act_Pa_2")  # fmt: skip
    fit = ModelFit("kelvin_voigt", 0.0, 10, 300, 0.0, 0.0, "at_bound", 1, phys,
                   pd.DataFrame(), fitted, bounds={"tau_rel_s_2": "lower"})  # fmt: skip
    rec = CellRecord(
        "s1",
        "3T3",
        "strain_energy",
        25.0,
        8.0,
        ((300, 600), (1500, 1800)),
        pd.DataFrame({"t_s": [10.0], "strain_energy_pJ": [1.0]}),
        width_um=30.0,
    )
    out = model_parameters(rec, fit, FitOptions()).set_index("parameter")
    assert out.identifiability.E_Pa == "fixed" and out.value.E_Pa == 2300.0
    assert (out.drop(index="E_Pa").identifiability == "not_profiled").all()
    assert out.value.tau_s == pytest.approx(600.0)
    assert out.value.sigma_act_sq_over_E_Pa_2 == pytest.approx(12000.0**2 / 2300.0)
    assert out.value.sigma_out_sq_over_E_Pa == pytest.approx(3000.0**2 / 2300.0)
    assert "lag_s" not in out.index  # held at 0: no row, as in the Maxwell tables
    assert out.bound.tau_rel_s_2 == "lower" and (out.drop(index="tau_rel_s_2").bound == "").all()
    # sigma_out held at its table value: it and its combination are fixed
    held = ModelFit("kelvin_voigt", 0.0, 10, 300, 0.0, 0.0, "converged", 1, phys,
                    pd.DataFrame(), tuple(f for f in fitted if f != "sigma_out_Pa"))  # fmt: skip
    out = model_parameters(rec, held, FitOptions()).set_index("parameter").identifiability
    assert out.sigma_out_Pa == out.sigma_out_sq_over_E_Pa == "fixed"
    assert out.sigma_act_sq_over_E_Pa_1 == "not_profiled"


def test_rescaling_to_the_scale_choice_and_without_a_scale():
    """Every modulus, viscosity and gamma goes with the scale (k), times and scale-free
    combinations do not; a model without a positive value of the scale parameter, or with
    one the data cannot see, reports the scaled quantities as NaN, never unscaled."""
    phys = {"E_Pa": 100.0, "eta_Pa_s": 1e4, "E_inf_Pa": 30.0, "gamma_Pa_s_per_um2": 1.0,
            "sigma_act_Pa": 2.0, "sigma_out_Pa": 0.5, "tau_act_s": 60.0}  # fmt: skip
    out = _rescaled(phys, "kymograph", ("sigma_act_Pa", 5000.0))
    k = 2500.0
    for name in ("E_Pa", "eta_Pa_s", "E_inf_Pa", "gamma_Pa_s_per_um2", "sigma_out_Pa"):
        assert out[name] == pytest.approx(phys[name] * k), name
    assert out["tau_act_s"] == 60.0 and out["sigma_act_Pa"] == pytest.approx(5000.0)
    by_out = _rescaled(phys, "kymograph", ("sigma_out_Pa", 5000.0), unseen={"sigma_out_Pa"})
    assert np.isnan(by_out["E_Pa"]) and by_out["tau_act_s"] == 60.0
    no_scale = _rescaled(phys | {"sigma_act_Pa": 0.0}, "kymograph", ("sigma_act_Pa", 5000.0))
    assert np.isnan(no_scale["E_Pa"])


@pytest.mark.slow
def test_a_maxwell_cell_is_not_taken_for_a_solid():
    rec = _cell("maxwell", np.random.default_rng(4), E_Pa=2300.0, eta_Pa_s=6.8e6)
    opts = FitOptions(n_starts=2, profiles=False)
    mx = fit_cell(rec, TABLE, opts)
    kv = fit_rheology(rec, TABLE, "kelvin_voigt", opts)
    el = fit_rheology(rec, TABLE, "elastic", opts)
    assert mx.meta["loglik"] > kv.loglik + 5 and mx.meta["loglik"] > el.loglik + 5


def test_the_comparison_refuses_maxwell_and_unknown_models():
    rec = _cell("elastic", np.random.default_rng(5), E_Pa=2300.0)
    with pytest.raises(ValueError, match="but maxwell"):
        fit_rheology(rec, TABLE, "maxwell")
    with pytest.raises(ValueError, match="rheology must be one of"):
        fit_rheology(rec, TABLE, "plastic")


def test_a_solid_at_rest_is_not_charged_for_the_background_stress_it_cannot_show():
    """After an infinite history a solid under the background stress does not move, so its
    sigma_out/gamma is no fitted value of the comparison (AICc, BIC, likelihood ratios)."""
    rec = _cell("elastic", np.random.default_rng(6), E_Pa=2300.0)
    counts = {}
    for history in (0.0, math.inf):
        opts = FitOptions(
            n_starts=1, profiles=False, history_s={"kymograph": history, "strain_energy": 0.0}
        )
        counts[history] = fit_rheology(rec, TABLE, "elastic", opts).n_params
    assert counts[math.inf] == counts[0.0] - 1


def test_wald_intervals_by_hand():
    """c = a . theta with H = diag(w): half-width z sqrt(2 sum a_i^2 / w_i); a direction H
    does not see, or a side beyond the coordinates' bounds, leaves the interval open."""
    w, V = np.array([8.0, 2.0]), np.eye(2)
    lo, hi = np.array([-5.0, -5.0]), np.array([5.0, 5.0])
    a = np.array([1.0, 1.0])
    prof = _wald("c", a, 0.5, w, V, 2.0, lo, hi, 1e5)
    half = 2.0 * math.sqrt(2 * (1 / 8 + 1 / 2))
    assert prof.ci == pytest.approx((0.5 - half, 0.5 + half)) and prof.closed == (True, True)
    assert prof.identifiability == "identifiable"  # 2 x 2.24 decades: within a factor 1e5
    narrow = _wald("c", a, 0.5, w * 1e4, V, 2.0, lo, hi, 2.0)
    assert narrow.identifiability == "identifiable"
    wide = _wald("c", a, 0.5, w, V, 2.0, lo, hi, 2.0)
    assert wide.identifiability == "practically_non_identifiable" and all(wide.closed)
    blind = _wald("c", a, 0.5, np.array([8.0, 0.0]), V, 2.0, lo, hi, 100.0)
    assert blind.ci == (-math.inf, math.inf) and blind.identifiability != "identifiable"
    unseen = _wald("c", np.array([1.0, 0.0]), 0.5, np.array([8.0, 0.0]), V, 2.0, lo, hi, 100.0)
    assert all(unseen.closed)  # the blind direction is not c's
    edge = _wald("c", a, 9.5, w, V, 2.0, lo, hi, 100.0)  # c's range within the bounds: +-10
    assert edge.closed == (True, False) and edge.ci[1] == math.inf


@pytest.mark.slow
def test_wald_and_profile_intervals_of_a_kelvin_voigt_cell_cover_its_truth():
    """The two interval methods of comparison.intervals on a quiet Kelvin-Voigt cell: both
    cover the truth of E, eta, gamma and tau = eta/E (under the scale choice sigma_act = 5
    kPa, the truth's), agree where the profile is near quadratic, and the Wald intervals
    cost 2 evaluations per coordinate."""
    rec = _cell("kelvin_voigt", np.random.default_rng(3), noise=0.02, E_Pa=2300.0, eta_Pa_s=2e6)
    opts = FitOptions(n_starts=2, profiles=False, history_s={"kymograph": math.inf})
    out = {}
    for method in ("wald", "profile"):
        fit = fit_rheology(rec, TABLE, "kelvin_voigt", opts, intervals=method)
        out[method] = model_parameters(rec, fit, opts).set_index("parameter")
        assert fit.interval == method
        if method == "wald":
            assert fit.nfev_intervals == 2 * len(fit.fitted) + 1  # and the centre
        else:
            assert fit.nfev_intervals > 10 * len(fit.fitted)
    truth = {"E_Pa": 2300.0, "eta_Pa_s": 2e6, "gamma_Pa_s_per_um2": 3e4, "tau_s": 2e6 / 2300.0}
    for method, kv in out.items():
        assert (kv.interval[kv.identifiability != "fixed"].drop(
            index=kv.index[kv.identifiability == "unseen"]) == method).all()  # fmt: skip
        for name, value in truth.items():
            assert kv.ci_low[name] < value < kv.ci_high[name], (method, name)
            assert kv.ci_low[name] < kv.value[name] < kv.ci_high[name], (method, name)
    wald, prof = out["wald"], out["profile"]
    for name in ("E_Pa", "gamma_Pa_s_per_um2"):
        width = math.log10(prof.ci_high[name] / prof.ci_low[name])
        for side in ("ci_low", "ci_high"):
            assert abs(math.log10(wald[side][name] / prof[side][name])) < 0.3 * width, name


@pytest.mark.slow
def test_profiles_of_a_stress_over_another_hold_both():
    """From rest (history 0) a solid shows its background stress; under the scale choice
    sigma_act = 5 kPa the reported sigma_out_Pa is 5 kPa x (sigma_out/gamma)/(sigma_act/gamma),
    two linear coordinates. Its profile holds both (the other one is not solved inside, which
    would profile another quantity and close the interval within one step), so it agrees
    with the Wald interval, and both cover the truth (500 Pa)."""
    rec = _cell("kelvin_voigt", np.random.default_rng(8), noise=0.05, history=0.0,
                E_Pa=2300.0, eta_Pa_s=2e6)  # fmt: skip
    opts = FitOptions(n_starts=1, profiles=False)
    out = {}
    for method in ("wald", "profile"):
        fit = fit_rheology(rec, TABLE, "kelvin_voigt", opts, intervals=method)
        out[method] = model_parameters(rec, fit, opts).set_index("parameter").loc["sigma_out_Pa"]
    for method, row in out.items():
        assert row.ci_low < 500.0 < row.ci_high, (method, row)
    widths = {m: math.log10(r.ci_high / r.ci_low) for m, r in out.items()}
    assert 0.5 < widths["profile"] / widths["wald"] < 2.0, widths
