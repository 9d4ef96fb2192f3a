"""Per-cell fits on small synthetic cells: recovery, the flat scale direction, seeded
reproducibility and the failure statuses."""

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rhofit import MaxwellBar, Pulse, StressProtocol
from rhofit.fit.cell import fit_cell
from rhofit.fit.evaluation import NonFiniteObjectiveError
from rhofit.fit.optimize import FitOptions
from rhofit.fit.record import CellRecord
from rhofit.io.parameter_table import read_parameter_table
from rhofit.solvers import Request, SolverOptions, simulate
from rhofit.studies.synth import ar1_errors

ROOT = Path(__file__).resolve().parents[2]
TABLE = read_parameter_table(ROOT / "config" / "parameters.tsv")
TRUTH = dict(
    E_Pa=2300.0,
    eta_Pa_s=6.8e6,
    gamma_Pa_s_per_um2=3e4,
    sigma_act_Pa=5000.0,
    sigma_rel_Pa=0.0,  # the default model: the active stress relaxes to the background
    sigma_out_Pa=500.0,
    tau_act_s=60.0,
    tau_rel_s=120.0,
)


def _kymograph_cell(rng, noise=0.05, n_paths=6, n_points=10, truth=TRUTH, rho=0.0, motion=True):
    bar = MaxwellBar(
        "glass",
        E_Pa=truth["E_Pa"],
        eta_Pa_s=truth["eta_Pa_s"],
        gamma_Pa_s_per_um2=truth["gamma_Pa_s_per_um2"],
        L_um=25.0,
        l0_um=2.5,
    )
    prot = StressProtocol(
        truth["sigma_out_Pa"],
        (
            Pulse(
                600.0,
                1500.0,
                truth["sigma_act_Pa"],
                truth["tau_act_s"],
                truth["tau_rel_s"],
                truth["sigma_rel_Pa"],
            ),
        ),
    )
    X = np.array([-18.0, -9.0, -4.0, 4.5, 10.0, 17.0])[:n_paths]
    t = np.linspace(0.0, 2700.0, n_points)
    u = simulate(bar, prot, Request(t_s=t, x_um=X), "exact", SolverOptions(tol=1e-9))
    rows = [
        pd.DataFrame(
            {
                "path_id": f"p{j}",
                "t_s": t,
                "x_um": X[j]
                + (u.displacement_um[:, j] if motion else 0.0)
                + ar1_errors(rng, t.size, noise, rho),
            }
        )
        for j in range(X.size)
    ]
    table = pd.concat(rows, ignore_index=True)
    return CellRecord("k1", "3T3", "kymograph", 25.0, 2.5, ((600.0, 1500.0),), table)


def _energy_cell(rng, noise=0.005, tau_s=5454.0, drift=0.0, scale=1.0, offset=0.0, lag=0.0):
    bar = MaxwellBar(
        "substrate",
        E_Pa=2300.0,
        eta_Pa_s=2300.0 * tau_s,
        lp_um=13.6,
        width_um=30.0,
        L_um=25.0,
        l0_um=8.0,
    )
    pulses = (
        Pulse(300.0 + lag, 600.0 + lag, 6000.0, 60.0, 150.0),
        Pulse(1500.0 + lag, 1800.0 + lag, 5000.0, 80.0, 200.0),
    )
    prot = StressProtocol(3000.0, pulses)
    t = np.arange(10.0, 2700.0, 10.0)
    w = simulate(bar, prot, Request(t_s=t, strain_energy=True), "exact").strain_energy_pJ
    w = offset + scale * w * (1.0 + drift * np.sin(np.pi * t / t[-1]))  # a drift the model lacks
    table = pd.DataFrame({"t_s": t, "strain_energy_pJ": w + rng.normal(0, noise, t.size)})
    pulses = ((300.0, 600.0), (1500.0, 1800.0))
    return CellRecord("s1", "3T3", "strain_energy", 25.0, 8.0, pulses, table, width_um=30.0)


@pytest.fixture(scope="module")
def kymo_fit():
    # 6 paths x 12 points: with the small-sample threshold (4.7 for 72 points and 13 fitted
    # values) 10 points per path bound ell only to a factor 2.2, not identifiable
    cell = _kymograph_cell(np.random.default_rng(7), n_points=12)
    return fit_cell(cell, TABLE, FitOptions(n_starts=2))


def _value(fit, name):
    row = fit.parameters.set_index("parameter").loc[name]
    return row.value, row.ci_low, row.ci_high, row.identifiability


def test_kymograph_recovers_the_identifiable_combinations(kymo_fit):
    g = TRUTH["gamma_Pa_s_per_um2"]
    truth = {
        "ell_um": np.sqrt(5.5 * TRUTH["eta_Pa_s"] / g),
        "sigma_act_over_gamma_um2_per_s": TRUTH["sigma_act_Pa"] / g,
        "sigma_out_over_gamma_um2_per_s": TRUTH["sigma_out_Pa"] / g,
    }
    for name, true in truth.items():
        value, lo, hi, ident = _value(kymo_fit, name)
        assert ident == "identifiable", name
        assert lo <= true <= hi, (name, lo, true, hi)
        assert abs(value - true) / true < 0.15, (name, value, true)
    assert kymo_fit.meta["noise_sd"] == pytest.approx(0.05, rel=0.3)


def test_the_scale_direction_is_found_flat_from_the_data(kymo_fit):
    meta = kymo_fit.meta
    (vec,) = meta["null_directions"]["vectors"]
    pids = meta["null_directions"]["parameters"]
    vec = np.asarray(vec) * np.sign(vec[0])
    scale = ("E_Pa", "eta_Pa_s", "gamma_Pa_s_per_um2", "sigma_act_Pa")  # sigma_rel fixed at 0
    expected = np.array([1.0 if p in (*scale, "sigma_out_Pa") else 0.0 for p in pids])
    np.testing.assert_allclose(vec, expected / np.linalg.norm(expected), atol=1e-3)
    for pid in ("E_Pa", "eta_Pa_s", "gamma_Pa_s_per_um2", "sigma_act_Pa"):
        assert _value(kymo_fit, pid)[3] == "structurally_non_identifiable"
        prof = kymo_fit.profiles[kymo_fit.profiles.parameter == pid]
        assert len(prof) == 2 and np.all(np.abs(prof.delta_f) < 0.05)  # +-1 decade: flat
    # the scale choice: sigma_act is the configured 5 kPa, the rest follows
    assert _value(kymo_fit, "sigma_act_Pa")[0] == pytest.approx(5000.0)
    # a profiled coordinate rises: tau_act's profile is not flat
    prof = kymo_fit.profiles[kymo_fit.profiles.parameter == "ell_um"]
    assert prof.delta_f.max() > 3.84


def test_waterfall_and_meta(kymo_fit):
    starts = kymo_fit.starts
    assert len(starts) == 2 and starts.delta_f.min() == pytest.approx(0.0, abs=1e-6)
    assert (starts.delta_f >= -1e-9).all()
    for key in ("f", "noise_sd", "nfev", "status", "seed", "time_fit_s", "time_profiles_s"):
        assert key in kymo_fit.meta
    assert kymo_fit.meta["status"] == "converged"


def test_same_seed_same_numbers():
    cell = _kymograph_cell(np.random.default_rng(3), n_paths=4, n_points=8)
    opts = FitOptions(n_starts=2, profiles=False, seed=11)
    a, b = fit_cell(cell, TABLE, opts), fit_cell(cell, TABLE, opts)
    pd.testing.assert_frame_equal(a.parameters, b.parameters)
    pd.testing.assert_frame_equal(a.starts, b.starts)
    c = fit_cell(cell, TABLE, FitOptions(n_starts=2, profiles=False, seed=12))
    assert (
        not np.allclose(c.starts.f.to_numpy(), a.starts.f.to_numpy(), rtol=0, atol=1e-12)
        or c.meta["seed"] != a.meta["seed"]
    )


def test_iteration_limit_is_a_status_not_a_crash():
    cell = _kymograph_cell(np.random.default_rng(4), n_paths=4, n_points=8)
    fit = fit_cell(cell, TABLE, FitOptions(n_starts=1, profiles=False, maxfev_per_dim=3))
    assert fit.meta["status"] == "max_evaluations"
    assert len(fit.parameters) > 0


def test_landing_on_a_bound_is_flagged():
    import dataclasses

    cell = _kymograph_cell(np.random.default_rng(5), n_paths=4, n_points=8)
    table = {k: dict(v) for k, v in TABLE.items()}
    spec = table["kymograph"]["tau_act_s"]
    # tau_act is 60 s in truth; allow only 200 s and more
    table["kymograph"]["tau_act_s"] = dataclasses.replace(spec, lower=200.0, nominal=300.0)
    fit = fit_cell(cell, table, FitOptions(n_starts=1, profiles=False))
    assert fit.meta["status"] == "at_bound"


def test_too_few_points_for_the_fitted_values_is_a_status_with_open_intervals():
    # 3 paths x 3 points = 9 marks for 6 coordinates (sigma_rel fixed) and 3 reference positions
    cell = _kymograph_cell(np.random.default_rng(3), n_paths=3, n_points=3)
    fit = fit_cell(cell, TABLE, FitOptions(n_starts=1, profile_max_steps=2))
    assert "9 points for 9 fitted values: intervals open" in fit.meta["status"]
    assert fit.meta["interval_threshold"] == np.inf
    assert "identifiable" not in set(fit.parameters.identifiability)


@pytest.mark.parametrize("kernel", [True, False], ids=["compiled", "numpy"])
def test_non_finite_objective_names_cell_and_parameters(monkeypatch, kernel):
    """A unit field that is not finite stops the fit with the cell and the parameters named,
    in the compiled inner problem (its finite check) as in the NumPy one."""
    cell = _kymograph_cell(np.random.default_rng(6), n_paths=4, n_points=8)
    import rhofit.fit.kymograph as kym
    import rhofit.fit.unit_fields as uf

    if kernel:
        modal = uf.UnitFieldPlan._modal

        def broken_modal(self, *args):
            arrays, err = modal(self, *args)
            return (arrays[0], np.full_like(arrays[1], np.nan), *arrays[2:]), err

        monkeypatch.setattr(uf.UnitFieldPlan, "_modal", broken_modal)
    else:

        def broken(self, x_um, strain=True, trig=None):
            n = self.t.size
            return np.full((n, len(x_um)), np.nan), np.full((n, len(x_um)), np.nan)

        monkeypatch.setattr(kym.KymographObjective, "kernel", False)
        monkeypatch.setattr(kym.ModalField, "displacement_and_strain", broken)
    with pytest.raises(
        NonFiniteObjectiveError,
        match=r"cell k1: the objective is not finite "
        r"at tau_s = .*ell_um = ",
    ):
        fit_cell(cell, TABLE, FitOptions(n_starts=1, profiles=False))


def test_strain_energy_recovers_tau_and_stress_ratios():
    cell = _energy_cell(np.random.default_rng(8))
    fit = fit_cell(cell, TABLE, FitOptions(n_starts=2))
    p = fit.parameters.set_index("parameter")
    assert p.loc["tau_s", "identifiability"] == "identifiable"
    assert p.loc["tau_s", "ci_low"] <= 5454.0 <= p.loc["tau_s", "ci_high"]
    q1 = 6000.0**2 / 2300.0
    assert p.loc["sigma_act_sq_over_E_Pa_1", "value"] == pytest.approx(q1, rel=0.1)
    assert p.loc["tau_rel_s_2", "value"] == pytest.approx(200.0, rel=0.15)
    assert p.loc["E_Pa", "identifiability"] == "structurally_non_identifiable"
    assert p.loc["E_Pa", "value"] == pytest.approx(2300.0)  # the scale choice


def test_sigma_rel_is_fixed_at_zero_by_default(kymo_fit):
    """The seed's 7 parameters: sigma_rel and sigma_out are one quantity (the active stress
    relaxes back to the background); no sigma_rel combination is reported."""
    value, lo, hi, ident = _value(kymo_fit, "sigma_rel_Pa")
    assert (value, lo, hi, ident) == (0.0, 0.0, 0.0, "fixed")
    assert not kymo_fit.parameters.parameter.str.startswith("sigma_rel_over").any()


def test_the_fit_uses_the_cells_history():
    from rhofit.fit.cell import _objective, cell_history

    cell = _kymograph_cell(np.random.default_rng(5), n_paths=3, n_points=6)
    opts = FitOptions(history_s={"kymograph": np.inf, "strain_energy": 100.0})
    assert cell_history(cell, opts) == np.inf  # the config's default for its scene
    own = dataclasses.replace(cell, history_s=3600.0)
    assert cell_history(own, opts) == 3600.0  # the record's (the sheet's column) wins
    obj = _objective(own, TABLE, opts)
    bar, prot = obj.model(obj.coords.to_physical(np.array([c.nominal for c in obj.coords.coords])))
    assert prot.history_s == 3600.0


def test_a_trace_without_creep_puts_tau_at_its_bound_and_never_calls_it_identifiable():
    """No creep over the record (tau = 1e9 s >> record): tau is bounded from below only. With
    E the scale choice, eta's table bound (1e12 Pa s) bounds tau at 1e12/2300 s."""
    cell = _energy_cell(np.random.default_rng(8), tau_s=1e9)
    fit = fit_cell(cell, TABLE, FitOptions(n_starts=2))
    params = fit.parameters.set_index("parameter")
    spec = TABLE["strain_energy"]
    for pid in ("E_Pa", "eta_Pa_s"):  # no reported parameter outside its table bounds
        assert spec[pid].lower <= params.loc[pid, "value"] <= spec[pid].upper * (1 + 1e-9)
    tau = params.loc["tau_s"]
    assert tau.bound == "upper" and fit.meta["status"].startswith("at_bound")
    assert tau.ci_high == np.inf and tau.identifiability != "identifiable"
    prof = fit.profiles[fit.profiles.parameter == "tau_s"]
    below = prof[prof.value < tau.value / 100]
    assert len(below) and (below.delta_f < 1.0).all()  # flat for decades: no creep is seen
    assert fit.meta["bounds_hit"]["tau_s"] == "upper"


def test_a_fit_ends_within_its_time_budget_with_its_best_point():
    cell = _kymograph_cell(np.random.default_rng(4), n_paths=4, n_points=8)
    # a budget the multistart alone overruns (about 0.6 s on a quiet machine): a budget
    # that ends inside the profiles instead leaves the profiles done by then
    fit = fit_cell(cell, TABLE, FitOptions(n_starts=4, time_budget_s=0.1))
    assert fit.meta["status"].startswith("time_limit") and "fit.time_budget_s" in fit.meta["status"]
    assert fit.meta["time_total_s"] < 5.0
    assert np.isfinite(fit.meta["f"]) and len(fit.parameters) > 0
    combos = fit.parameters[fit.parameters.kind == "combination"]
    assert (combos.identifiability == "not_profiled").all()
    assert (combos.ci_high == np.inf).all()


def test_one_slow_evaluation_ends_the_fit():
    cell = _kymograph_cell(np.random.default_rng(4), n_paths=4, n_points=8)
    fit = fit_cell(cell, TABLE, FitOptions(n_starts=2, evaluation_budget_s=1e-6))
    assert "fit.evaluation_budget_s" in fit.meta["status"]
    assert fit.meta["nfev"] <= 3


def test_correlated_marking_errors_are_estimated_and_not_a_misfit():
    cell = _kymograph_cell(np.random.default_rng(21), n_points=13, rho=0.7)
    fit = fit_cell(cell, TABLE, FitOptions(n_starts=2))
    assert fit.meta["error_model"] == "ar1"
    assert 0.4 < fit.meta["rho"] < 0.9
    assert fit.meta["noise_sd"] == pytest.approx(0.05, rel=0.4)
    assert not fit.meta["misfit"] and "misfit" not in fit.meta["status"]
    iid = fit_cell(cell, TABLE, FitOptions(n_starts=2, error_model="iid", profiles=False))
    assert iid.meta["rho"] == 0.0


def test_a_drift_the_model_does_not_have_is_a_misfit():
    cell = _energy_cell(np.random.default_rng(22), drift=0.15)
    fit = fit_cell(cell, TABLE, FitOptions(n_starts=1, profiles=False))
    assert fit.meta["misfit"] and "misfit" in fit.meta["status"]
    assert fit.meta["misfit_p"] < 0.01 and fit.meta["rho"] > 0.3  # AR(1) alone cannot hide it


def test_a_flat_trace_has_no_signal_and_nothing_identifiable():
    cell = _energy_cell(np.random.default_rng(23), scale=0.0, offset=0.1)
    fit = fit_cell(cell, TABLE, FitOptions(n_starts=2, time_budget_s=60))
    assert fit.meta["status"].startswith("no_signal")
    assert not (fit.parameters.identifiability == "identifiable").any()
    assert fit.meta["time_total_s"] < 60


def test_a_motionless_kymograph_has_no_signal_within_a_minute():
    cell = _kymograph_cell(np.random.default_rng(24), n_points=13, motion=False)
    fit = fit_cell(cell, TABLE, FitOptions(n_starts=4, time_budget_s=60))
    assert "no_signal" in fit.meta["status"] or "time_limit" in fit.meta["status"]
    assert not (fit.parameters.identifiability == "identifiable").any()
    assert fit.meta["time_total_s"] < 65


def test_a_baseline_drift_is_found_by_the_optional_drift_term():
    """A trace that runs down by 20 % of its mean an hour. With the drift term (the optional
    row of the parameter table) the drift is found within its profile interval and the
    likelihood ratio and AICc say it improves the fit. (Without it the Maxwell fluid's creep
    on the springs absorbs much of a linear drift: the two are confounded over one record.)"""
    from rhofit.models.parameters import ParameterSpec

    clean = _energy_cell(np.random.default_rng(31), noise=0.002)
    data = clean.table.copy()
    drift = -0.2 * data.strain_energy_pJ.mean()
    data["strain_energy_pJ"] += drift * data.t_s / 3600.0
    cell = dataclasses.replace(clean, table=data)
    spec = ParameterSpec("drift_pJ_per_h", "strain_energy", "lin", -1e3, 1e3, 0.0, True, "pJ/h")
    table = {k: dict(v) for k, v in TABLE.items()}
    table["strain_energy"]["drift_pJ_per_h"] = spec
    fit = fit_cell(cell, table, FitOptions(n_starts=1))
    row = fit.parameters.set_index("parameter").loc["drift_pJ_per_h"]
    assert row.kind == "nuisance" and row.identifiability == "identifiable"
    assert row.ci_low <= drift <= row.ci_high < 0
    test = fit.meta["nuisance_tests"]["drift_pJ_per_h"]
    assert test["p"] < 0.05 and test["delta_aicc"] < 0
    plain = fit_cell(cell, TABLE, FitOptions(n_starts=1, profiles=False))
    assert "drift_pJ_per_h" not in set(plain.parameters.parameter)  # not fitted unless asked


def _with_lag(table: dict) -> dict:
    """The parameter table with the optional light-to-stress lag fitted in both scenes."""
    from rhofit.models.parameters import ParameterSpec

    out = {k: dict(v) for k, v in table.items()}
    for scene in out:
        out[scene]["lag_s"] = ParameterSpec("lag_s", scene, "log10", 1.0, 300.0, 20.0, True, "s")
    return out


def test_a_light_to_stress_lag_is_found_by_the_optional_lag():
    """A trace whose stress follows the light 45 s late (the peak a frame or more after the
    light goes off). With the lag fitted (log10, 1-300 s) it is found within its profile
    interval, and the likelihood ratio and AICc against the fit without a lag say it improves
    the fit; a trace without a lag gives no evidence for one."""
    late = _energy_cell(np.random.default_rng(41), noise=0.002, lag=45.0)
    fit = fit_cell(late, _with_lag(TABLE), FitOptions(n_starts=1))
    row = fit.parameters.set_index("parameter").loc["lag_s"]
    assert row.kind == "parameter" and row.unit == "s"
    assert row.ci_low <= 45.0 <= row.ci_high and row.identifiability == "identifiable"
    test = fit.meta["nuisance_tests"]["lag_s"]
    assert test["p"] < 1e-3 and test["delta_aicc"] < 0
    on_time = _energy_cell(np.random.default_rng(42), noise=0.002)
    fit0 = fit_cell(on_time, _with_lag(TABLE), FitOptions(n_starts=1))
    assert fit0.meta["nuisance_tests"]["lag_s"]["p"] > 0.01
    row0 = fit0.parameters.set_index("parameter").loc["lag_s"]
    assert row0.identifiability != "identifiable" and row0.ci_high < 45.0  # bounded above
    plain = fit_cell(late, TABLE, FitOptions(n_starts=1, profiles=False))
    assert "lag_s" not in set(plain.parameters.parameter)  # not fitted unless asked


def test_the_kymograph_fit_delays_its_unit_fields_by_the_lag():
    """The unit responses at a lag of 60 s are those of a record whose light came 60 s later;
    and paths whose stress followed the light by 60 s give the lag back."""
    from rhofit.fit.coords import KymographCoords
    from rhofit.fit.kymograph import KymographObjective

    cell = _kymograph_cell(np.random.default_rng(43), n_points=13)
    scale = FitOptions().scale["kymograph"]
    lagged = KymographObjective(cell, KymographCoords(_with_lag(TABLE)["kymograph"], scale))
    later = dataclasses.replace(cell, pulses=((660.0, 1560.0),))
    plain = KymographObjective(later, KymographCoords(TABLE["kymograph"], scale))
    nominal = np.array([c.nominal for c in plain.coords.coords])[plain.nl_pos]
    assert lagged.nonlinear == [*plain.nonlinear, "lag_s"]
    with_lag = lagged.unit_fields(np.append(nominal, np.log10(60.0)))
    without = plain.unit_fields(nominal)
    X = np.array([-18.0, -4.0, 4.5, 17.0])
    for name, field in without.items():
        np.testing.assert_allclose(with_lag[name].displacement(X), field.displacement(X))
    # the light 60 s early (a draw whose 95 % interval covers; seed 43's runs 64-105 s:
    # the lag trades with the time constants, as seed 44's wide tau_act and tau_rel show)
    paths = _kymograph_cell(np.random.default_rng(44), n_points=13)
    early = dataclasses.replace(paths, pulses=((540.0, 1440.0),))
    fit = fit_cell(early, _with_lag(TABLE), FitOptions(n_starts=1))
    row = fit.parameters.set_index("parameter").loc["lag_s"]
    assert row.ci_low <= 60.0 <= row.ci_high
    assert fit.meta["nuisance_tests"]["lag_s"]["p"] < 0.01


def test_after_an_infinite_history_the_background_field_is_the_closed_form_steady_flow(
    monkeypatch,
):
    """The kymographs' default history (inf): the unit s_out field is the closed-form steady
    flow (no modes), and the objective is the one the modal series gives."""
    import rhofit.fit.kymograph as kym
    from rhofit.fit.cell import _objective
    from rhofit.solvers.fields import ModalField, SteadyFlowField

    cell = _kymograph_cell(np.random.default_rng(5), n_paths=4, n_points=8)
    opts = FitOptions(history_s={"kymograph": np.inf, "strain_energy": 100.0}, solver_tol=1e-10)
    obj = _objective(cell, TABLE, opts)
    theta = np.array([c.nominal for c in obj.coords.coords])[obj.nl_pos] + 0.1
    fields = obj.unit_fields(theta)
    out, act = (kym.friction_name(s) for s in ("sigma_out_Pa", "sigma_act_Pa"))
    assert isinstance(fields[out], SteadyFlowField) and isinstance(fields[act], ModalField)
    closed = obj.evaluate(theta)
    monkeypatch.setattr(SteadyFlowField, "applies", staticmethod(lambda bar, protocol: False))
    assert isinstance(obj.unit_fields(theta)[out], ModalField)
    obj._warm = {}
    modal = obj.evaluate(theta)
    assert closed.rss == pytest.approx(modal.rss, rel=1e-8)
    assert np.allclose(closed.theta, modal.theta, rtol=0, atol=1e-8)


@pytest.mark.parametrize("rho", [0.0, 0.6])
@pytest.mark.parametrize("k", [0, 2])
def test_the_inner_step_eliminating_each_path_is_the_joint_least_squares_step(rho, k):
    """KymographObjective._step (each X_p eliminated in closed form) against the least-squares
    solution of the whole whitened Gauss–Newton problem in (X, s)."""
    from rhofit.fit.cell import _objective

    cell = _kymograph_cell(np.random.default_rng(5), n_paths=5, n_points=9)
    obj = _objective(cell, TABLE, FitOptions())
    obj.noise.rho = rho
    rng = np.random.default_rng(11)
    n, m, p = obj.n, len(obj.path_ids), obj.p_idx
    dudx, A, r = 1.0 + 0.2 * rng.normal(size=n), rng.normal(size=(n, k)), rng.normal(size=n)
    J = np.zeros((n, m + k))
    J[np.arange(n), p] = dudx
    J[:, m:] = A
    delta, *_ = np.linalg.lstsq(obj.noise.whiten(J), obj.noise.whiten(r), rcond=None)
    dX, ds = obj._step(dudx, A, r)
    assert np.allclose(dX, delta[:m], rtol=1e-10, atol=1e-12)
    assert np.allclose(ds, delta[m:], rtol=1e-10, atol=1e-12)
    # a path whose column vanishes gets no step (the least-norm joint solution)
    dudx[p == 2] = 0.0
    J[np.arange(n), p] = dudx
    delta, *_ = np.linalg.lstsq(obj.noise.whiten(J), obj.noise.whiten(r), rcond=None)
    dX, ds = obj._step(dudx, A, r)
    assert dX[2] == 0.0
    assert np.allclose(dX, delta[:m], rtol=1e-9, atol=1e-12)
    assert np.allclose(ds, delta[m:], rtol=1e-9, atol=1e-12)


def test_the_weights_of_every_reported_combination_are_exact_powers():
    """c = a . theta: the weights of the profiled combinations have no rounding left in them.
    Under the scale choice sigma_act, gamma cancels from sigma_out/(c eta) only up to
    rounding, which left a weight of ~1e-9 on s_act; it made s_act the profile's pivot, at
    10^(c/1e-9) (kv_control_k01 of the shipped cohort: a profile point 192 above the optimum,
    a closed lower end where the estimate sits on s_out's bound)."""
    from rhofit.fit.cell import _objective, _targets

    cell = _kymograph_cell(np.random.default_rng(5), n_paths=3, n_points=6)
    obj = _objective(cell, TABLE, FitOptions())
    nom = np.array([c.nominal for c in obj.coords.coords])
    rng = np.random.default_rng(3)
    names = obj.coords.names
    for _ in range(20):
        theta = nom + rng.uniform(-1.5, 1.5, nom.size)
        targets = _targets(obj.coords, theta)
        for a in targets.values():
            nonzero = a[a != 0.0]
            assert np.all(np.abs(nonzero) > 0.1)
            assert np.allclose(nonzero * 2, np.round(nonzero * 2), atol=1e-6)  # halves
        r_out = targets["sigma_out_over_c_eta_per_s"]
        expected = {"sigma_out_over_gamma_um2_per_s": 1.0, "ell_um": -2.0}
        assert {n: w for n, w in zip(names, r_out, strict=True) if w} == pytest.approx(expected)


def _shipped_record(cell_id: str) -> CellRecord:
    from rhofit.io.cells import read_cell_data
    from rhofit.io.sheet import read_cell_sheet

    sheet = read_cell_sheet(ROOT / "data" / "synthetic" / "cells.tsv", root=ROOT)
    return read_cell_data({c.cell_id: c for c in sheet}[cell_id]).record


def test_a_stress_held_at_its_bound_leaves_the_reference_positions_optimal():
    """The inner Gauss-Newton keeps each s_j within its bounds. When a step would take one
    past its bound, the step is solved again with it held there (an active set), so that
    the X_p are the best for the s that is kept. The Kelvin-Voigt control kv_control_k03
    of the shipped cohort, at its fit: s_out sits on its lower bound. Clipping s alone
    stopped at X_p that were not optimal (a per-path gradient of 0.1 um), f 0.51 too high."""
    from rhofit.fit.cell import _objective
    from rhofit.fit.optimize import fit_options

    rec = _shipped_record("kv_control_k03")
    obj = _objective(rec, TABLE, fit_options({}))
    vals = {"tau_s": 1347.29, "ell_um": 38.968, "tau_act_s": 397.028, "tau_rel_s": 274.598}
    theta = np.log10([vals[name] for name in obj.nonlinear])
    ev = obj.evaluate(theta)
    s = dict(zip(obj.linear, 10.0 ** ev.theta[obj.lin_pos], strict=True))
    out = "sigma_out_over_gamma_um2_per_s"
    assert s[out] == obj.lin_lo[obj.linear.index(out)]  # on its bound
    X, p, ti = ev.extra["X_um"], obj.p_idx, obj.t_idx
    fields = obj.unit_fields(theta)
    strain = {k: f.displacement_and_strain(X)[1][ti, p] for k, f in fields.items()}
    dudx = 1.0 + sum(s[k] * strain[k] for k in strain)
    gradient = np.bincount(p, dudx * ev.extra["raw_residuals"])  # d(RSS/2)/dX_p, up to sign
    assert np.abs(gradient).max() < 1e-8


def _gradient_by_differences(obj, theta, fixed, h=1e-5):
    """d(RSS/2)/d theta_nl with X and the free stresses solved again at every point."""
    g = []
    for e in np.eye(theta.size):
        up, down = obj.evaluate(theta + h * e, fixed).rss, obj.evaluate(theta - h * e, fixed).rss
        g.append((up - down) / (4 * h))
    return np.array(g)


@pytest.mark.parametrize("rho", [0.0, 0.6])
@pytest.mark.parametrize("case", ["free", "held", "pinned"])
def test_the_variable_projection_jacobian_gives_the_gradient(case, rho):
    """KymographObjective.jacobian (Kaufman's form, the unit fields differenced at fixed X
    and s): J^T r is the gradient of RSS/2 with X and the free stresses solved inside, also
    with a stress held (its own column too), with one pinned on its bound, and under the
    AR(1) error model's whitening."""
    from rhofit.fit.cell import _objective
    from rhofit.fit.optimize import fit_options

    rec = _shipped_record("kv_control_k03" if case == "pinned" else "3T3_k01")
    obj = _objective(rec, TABLE, fit_options({}))
    obj.noise.rho = rho
    if case == "pinned":
        vals = {"tau_s": 1347.29, "ell_um": 38.968, "tau_act_s": 397.028, "tau_rel_s": 274.598}
        theta = np.log10([vals[name] for name in obj.nonlinear])
    else:
        theta = np.array([c.nominal for c in obj.coords.coords])[obj.nl_pos] + 0.05
    out = "sigma_out_over_gamma_um2_per_s"
    fixed = None
    if case == "held":
        obj.evaluate(theta)
        fixed = {out: 1.3 * obj._warm["s"][out]}
    ev = obj.evaluate(theta, fixed)
    J, J_held = obj.jacobian(theta, fixed)
    g = _gradient_by_differences(obj, theta, fixed)
    np.testing.assert_allclose(J.T @ ev.residuals, g, rtol=2e-3, atol=1e-3 * np.abs(g).max())
    if case == "held":
        level = np.log10(fixed[out])
        h = 1e-5
        d = [obj.evaluate(theta, {out: 10.0 ** (level + s * h)}).rss for s in (1, -1)]
        obj.evaluate(theta, fixed)
        assert J_held[out] @ ev.residuals == pytest.approx((d[0] - d[1]) / (4 * h), rel=1e-4)


def test_profiles_with_the_jacobian_are_those_by_differences(monkeypatch):
    """The kymograph profiles take the objective's Jacobian; their intervals are those of
    profiles that difference the whole residual, to well under 1 % of their widths."""
    from rhofit.fit.kymograph import KymographObjective

    rec = _kymograph_cell(np.random.default_rng(7), noise=0.05, n_paths=5, n_points=9)
    opts = FitOptions(n_starts=1)
    with_jac = fit_cell(rec, TABLE, opts).parameters.set_index("parameter")
    monkeypatch.setattr(KymographObjective, "has_jacobian", False)  # the declared capability
    by_diff = fit_cell(rec, TABLE, opts).parameters.set_index("parameter")
    closed = (
        (by_diff.ci_low > 0) & np.isfinite(by_diff.ci_high) & (by_diff.ci_high > by_diff.ci_low)
    )
    rows = by_diff.index[closed]
    assert len(rows) >= 5  # enough closed intervals to compare
    width = np.log10(by_diff.loc[rows, "ci_high"]) - np.log10(by_diff.loc[rows, "ci_low"])
    for end in ("ci_low", "ci_high"):
        a, b = np.log10(with_jac.loc[rows, end]), np.log10(by_diff.loc[rows, end])
        assert np.all(np.abs(a - b) <= 0.01 * width), end
    assert (with_jac.identifiability == by_diff.identifiability).all()
