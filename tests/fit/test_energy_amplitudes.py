"""The strain energy as a quadratic form in the stresses (EnergyGram), and the strain-energy
objective with its stresses solved inside (EnergyObjective.profiled, the multistart's)."""

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rhofit import MaxwellBar, Pulse, StressProtocol
from rhofit.fit.cell import _objective, fit_cell
from rhofit.fit.coords import EnergyCoords
from rhofit.fit.energy import EnergyObjective
from rhofit.fit.optimize import FitOptions, nelder_mead
from rhofit.fit.record import CellRecord
from rhofit.io.parameter_table import ParameterSpec, read_parameter_table
from rhofit.solvers import Request, SolverOptions, simulate
from rhofit.solvers.gram import EnergyGram
from rhofit.solvers.modal import Modes
from rhofit.studies.synth import ar1_errors

ROOT = Path(__file__).resolve().parents[2]
TABLE = read_parameter_table(ROOT / "config" / "parameters.tsv")


def _bar(tau_s=5454.0, lp=13.6) -> MaxwellBar:
    return MaxwellBar(
        "substrate", E_Pa=2300.0, eta_Pa_s=2300.0 * tau_s, lp_um=lp, width_um=30.0,
        L_um=25.0, l0_um=8.0,
    )  # fmt: skip


def _energy(bar, prot, t):
    """W of solve_exact, and the number of modes it took."""
    sol = simulate(bar, prot, Request(t_s=t, strain_energy=True), "exact")
    return sol.strain_energy_pJ, sol.info["modes"]


CASES = {
    "two pulses after 6 h": (
        StressProtocol(3000.0, (Pulse(300, 600, 6000, 60, 150), Pulse(1500, 1800, 5000, 80, 200)),
                       21600.0),
        np.arange(10.0, 2700.0, 10.0),
    ),
    "from rest, a time on a break point, a pulse past the record": (
        StressProtocol(800.0, (Pulse(100, 400, 3000, 20, 500), Pulse(2000, 2500, 1, 5, 5))),
        np.array([0.0, 50.0, 100.0, 250.0, 400.0, 401.0, 900.0, 1500.0]),
    ),
    "after an hour, three pulses": (
        StressProtocol(2000.0, tuple(Pulse(600 * k, 600 * k + 200, 4000 * k, 30 * k, 90)
                                     for k in (1, 2, 3)), 3600.0),
        np.linspace(5.0, 2400.0, 97),
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", CASES)
def test_the_quadratic_form_at_the_protocols_stresses_is_the_exact_energy(case):
    prot, t = CASES[case]
    bar = _bar()
    W, n = _energy(bar, prot, t)
    gram = EnergyGram(bar, prot, np.unique(t))
    while gram.n < n:
        gram.refine()
    c = np.array([prot.sigma_out_Pa] + [p.sigma_act_Pa for p in prot.pulses])
    Wg = np.einsum("ijt,i,j->t", gram.G, c, c)[np.unique(t, return_inverse=True)[1]]
    np.testing.assert_allclose(Wg, W, rtol=1e-12, atol=1e-12 * np.abs(W).max())
    assert np.allclose(gram.G, gram.G.transpose(1, 0, 2), rtol=1e-13, atol=0.0)


def test_each_source_is_the_energy_of_its_stress_alone_and_the_cross_terms_add_up():
    prot, t = CASES["two pulses after 6 h"]
    bar = _bar()
    gram = EnergyGram(bar, prot, t)
    one = dataclasses.replace(prot.pulses[1], sigma_act_Pa=1.0)
    alone = StressProtocol(0.0, (one,), prot.history_s)
    W1 = simulate(bar, alone, Request(t_s=t, strain_energy=True), "exact").strain_energy_pJ
    np.testing.assert_allclose(gram.G[2, 2], W1, rtol=1e-6)  # modes of its own truncation
    both = StressProtocol(1.0, (one,), prot.history_s)
    W = simulate(bar, both, Request(t_s=t, strain_energy=True), "exact").strain_energy_pJ
    np.testing.assert_allclose(gram.G[0, 0] + 2 * gram.G[0, 2] + gram.G[2, 2], W, rtol=1e-6)


def test_more_modes_change_the_energy_by_less_than_the_rule_promises():
    prot, t = CASES["from rest, a time on a break point, a pulse past the record"]
    bar = _bar()
    c = np.array([prot.sigma_out_Pa] + [p.sigma_act_Pa for p in prot.pulses])
    gram = EnergyGram(bar, prot, t)
    while not gram.converged(c, 1e-9):
        gram.refine()
    W = np.einsum("ijt,i,j->t", gram.G, c, c)
    ref = simulate(
        bar, prot, Request(t_s=t, strain_energy=True), "exact", SolverOptions(tol=1e-12)
    ).strain_energy_pJ
    assert np.max(np.abs(W - ref)) <= 1e-9 * np.abs(ref).max()


def test_a_rate_of_a_mode_at_a_pulses_rate_takes_the_general_path():
    bar = _bar()
    t = np.arange(10.0, 2000.0, 10.0)
    tau = 1.0 / Modes(bar, 0, 16).lam[3]  # the pulse rises at the rate of the fourth mode
    prot = StressProtocol(1000.0, (Pulse(300, 900, 5000, tau, 150),), 21600.0)
    W, n = _energy(bar, prot, t)
    gram = EnergyGram(bar, prot, t)
    while gram.n < n:
        gram.refine()
    c = np.array([1000.0, 5000.0])
    np.testing.assert_allclose(np.einsum("ijt,i,j->t", gram.G, c, c), W, rtol=1e-10)


def test_the_gram_matrix_refuses_what_it_cannot_write_as_a_quadratic_form():
    bar = _bar()
    relaxing = StressProtocol(1000.0, (Pulse(300, 900, 5000, 60, 150, sigma_rel_Pa=200.0),))
    with pytest.raises(ValueError, match="sigma_rel_Pa = 0"):
        EnergyGram(bar, relaxing, np.arange(1.0, 100.0))
    with pytest.raises(ValueError, match="history_s = inf"):
        EnergyGram(bar, StressProtocol(1000.0, (), np.inf), np.arange(1.0, 100.0))
    with pytest.raises(ValueError, match="strictly increasing"):
        EnergyGram(bar, StressProtocol(1000.0), np.array([5.0, 1.0]))


def _record(noise=0.005, seed=0, drift=0.0, rho=0.0, reverse=False) -> CellRecord:
    prot, t = CASES["two pulses after 6 h"]
    W = simulate(_bar(), prot, Request(t_s=t, strain_energy=True), "exact").strain_energy_pJ
    rng = np.random.default_rng(seed)
    w = W + drift * t / 3600.0 + ar1_errors(rng, t.size, noise * W.std(), rho)
    table = pd.DataFrame({"t_s": t, "strain_energy_pJ": w})
    pulses = tuple((p.t_on_s, p.t_off_s) for p in prot.pulses)
    pulses = pulses[::-1] if reverse else pulses  # the sheet's order, not the light's
    return CellRecord("s1", "3T3", "strain_energy", 25.0, 8.0, pulses, table, width_um=30.0)


def _obj(record, table=TABLE, **kw) -> EnergyObjective:
    return _objective(record, table, FitOptions(history_s={"strain_energy": 21600.0}, **kw))


def _walk(obj, n=12, seed=1):
    nom = np.array([c.nominal for c in obj.coords.coords])[obj.outer_pos]
    rng = np.random.default_rng(seed)
    return [nom + rng.normal(0.0, 0.1, nom.size) for _ in range(n)]


def test_the_profiled_f_is_f_at_the_solved_stresses_and_no_other_stresses_do_better():
    obj = _obj(_record())
    assert obj.solves_inside
    assert [obj.coords.names[i] for i in obj.amp_pos] == [
        "sigma_out_sq_over_E_Pa", "sigma_act_sq_over_E_Pa_1", "sigma_act_sq_over_E_Pa_2"
    ]  # fmt: skip
    rng = np.random.default_rng(2)
    lo = np.array([c.lower for c in obj.coords.coords])
    hi = np.array([c.upper for c in obj.coords.coords])
    for x in _walk(obj):
        f, theta = obj.profiled(x)
        np.testing.assert_array_equal(theta[obj.outer_pos], x)
        assert abs(obj.evaluate(theta).f - f) < 1e-6
        for _ in range(6):
            other = theta.copy()
            other[obj.amp_pos] += rng.normal(0.0, 0.01, len(obj.amp_pos))
            assert obj.evaluate(np.clip(other, lo, hi)).f >= f - 1e-8


def test_the_profiled_f_does_not_depend_on_the_warm_start():
    obj = _obj(_record())
    points = _walk(obj)
    forward = [obj.profiled(x)[0] for x in points]
    backward = [obj.profiled(x)[0] for x in points[::-1]][::-1]
    np.testing.assert_allclose(forward, backward, rtol=0, atol=1e-7)


def test_the_solved_stresses_recover_the_truth_on_clean_data():
    obj = _obj(_record(noise=1e-9))
    theta_true = np.log10([5454.0, 3000.0**2 / 2300, 6000.0**2 / 2300, 5000.0**2 / 2300,
                           60.0, 80.0, 150.0, 200.0])  # fmt: skip
    order = ["tau_s", "sigma_out_sq_over_E_Pa", "sigma_act_sq_over_E_Pa_1",
             "sigma_act_sq_over_E_Pa_2", "tau_act_s_1", "tau_act_s_2", "tau_rel_s_1",
             "tau_rel_s_2"]  # fmt: skip
    truth = np.array([theta_true[order.index(n)] for n in obj.coords.names])
    _, theta = obj.profiled(truth[obj.outer_pos])
    np.testing.assert_allclose(theta, truth, atol=1e-6)


def test_a_stress_whose_best_value_is_past_its_bound_is_held_at_the_bound():
    table = {scene: dict(specs) for scene, specs in TABLE.items()}
    spec = table["strain_energy"]["sigma_act_Pa"]
    table["strain_energy"]["sigma_act_Pa"] = dataclasses.replace(spec, upper=3000.0)
    obj = _obj(_record(), table)
    x = _walk(obj, 1)[0]
    f, theta = obj.profiled(x)
    hi = np.array([c.upper for c in obj.coords.coords])
    k = obj.coords.names.index("sigma_act_sq_over_E_Pa_1")
    assert theta[k] == pytest.approx(hi[k], abs=1e-12)
    assert abs(obj.evaluate(theta).f - f) < 1e-6
    lowered = theta.copy()
    lowered[k] -= 0.01
    assert obj.evaluate(lowered).f > f


def test_a_fitted_drift_and_correlated_errors_are_solved_with_the_stresses():
    table = {scene: dict(specs) for scene, specs in TABLE.items()}
    table["strain_energy"]["drift_pJ_per_h"] = ParameterSpec(
        "drift_pJ_per_h", "strain_energy", "lin", -1e3, 1e3, 0.0, True, "pJ/h"
    )
    obj = _obj(_record(drift=-50.0), table)
    assert obj.drift
    obj.noise.rho = 0.4
    for x in _walk(obj, 6):
        f, theta = obj.profiled(x)
        ev = obj.evaluate(theta)
        assert abs(ev.f - f) < 1e-6
        other = theta.copy()
        other[obj.amp_pos] *= 1.0 + 1e-3
        assert obj.evaluate(other).f >= f - 1e-8


def test_a_held_stress_stays_at_its_table_value():
    table = {scene: dict(specs) for scene, specs in TABLE.items()}
    spec = table["strain_energy"]["sigma_out_Pa"]
    table["strain_energy"]["sigma_out_Pa"] = dataclasses.replace(spec, estimate=False)
    obj = _obj(_record(), table)
    assert "sigma_out_sq_over_E_Pa" not in obj.coords.names
    for x in _walk(obj, 4):
        f, theta = obj.profiled(x)
        assert abs(obj.evaluate(theta).f - f) < 1e-6


def test_without_a_known_modulus_the_stresses_stay_simplex_coordinates():
    coords = EnergyCoords(TABLE["strain_energy"], ("sigma_out_Pa", 3000.0), 2)
    obj = EnergyObjective(_record(), coords, history_s=21600.0)
    assert not obj.solves_inside
    coords = EnergyCoords(TABLE["strain_energy"], ("E_Pa", 2300.0), 2, lp="banerjee_marchetti")
    assert not EnergyObjective(_record(), coords, history_s=21600.0).solves_inside


def _assert_nothing_lower_in_every_coordinate(record, fit, options):
    """Nelder-Mead in all the coordinates, from the fit's optimum and under its error model,
    finds no lower f."""
    obj = _obj(record)
    obj.noise.rho = fit.meta["rho"]
    theta = np.log10([fit.parameters.set_index("parameter").loc[n, "value"]
                      for n in obj.coords.names])  # fmt: skip
    f_fit = obj.evaluate(theta).f
    lo = np.array([c.lower for c in obj.coords.coords])
    hi = np.array([c.upper for c in obj.coords.coords])
    _, f_all, *_ = nelder_mead(lambda x: obj.evaluate(x).f, theta, lo, hi, options, step=0.05)
    assert f_all >= f_fit - 1e-3


def test_the_fit_finds_the_optimum_of_every_coordinate_with_the_stresses_solved_inside():
    record = _record(noise=0.01, seed=3)
    options = FitOptions(
        history_s={"strain_energy": 21600.0}, n_starts=2, profiles=False, error_model="iid"
    )
    fit = fit_cell(record, TABLE, options)
    _assert_nothing_lower_in_every_coordinate(record, fit, options)
    starts = fit.starts
    assert (starts.f - starts.f.min()).max() < 0.05  # both starts reach the one optimum


def _table(**changes) -> dict:
    table = {scene: dict(specs) for scene, specs in TABLE.items()}
    table["strain_energy"].update(changes)
    return table


VARIANTS = {
    "pulses out of order, a fitted lag": (
        dict(reverse=True),
        _table(lag_s=ParameterSpec("lag_s", "strain_energy", "log10", 1.0, 300.0, 20.0, True, "s")),
        {},
    ),
    "the scale on eta": ({}, TABLE, dict(scale={"strain_energy": ("eta_Pa_s", 1.25e7)})),
    "the substrate's share": ({}, TABLE, dict(strain_energy="substrate")),
}


@pytest.mark.parametrize("variant", VARIANTS)
def test_the_profiled_f_is_the_full_f_in_every_variant(variant):
    rec_kw, table, opt_kw = VARIANTS[variant]
    obj = _obj(_record(**rec_kw), table, **opt_kw)
    assert obj.solves_inside
    for x in _walk(obj, 6):
        f, theta = obj.profiled(x)
        assert abs(obj.evaluate(theta).f - f) < 1e-6
        other = theta.copy()
        other[obj.amp_pos] *= 1.0 + 1e-3
        assert obj.evaluate(other).f >= f - 1e-8


def test_any_warm_start_within_the_bounds_gives_the_same_f_and_modes():
    obj = _obj(_record())
    lo = np.array([obj.coords.coords[i].lower for i in obj.amp_pos])
    hi = np.array([obj.coords.coords[i].upper for i in obj.amp_pos])
    rng = np.random.default_rng(5)
    for x in _walk(obj, 4):
        f, theta = obj.profiled(x)
        bar, prot = obj.model(obj.coords.to_physical(theta))
        n = simulate(bar, prot, obj._request, "exact", obj._solver_options).info["modes"]
        for _ in range(4):
            obj._amp_warm = rng.uniform(lo, hi)
            f2, theta2 = obj.profiled(x)
            assert abs(f2 - f) < 1e-7
            np.testing.assert_allclose(theta2, theta, atol=1e-6)
        assert n in (16, 32)  # the exact solver's modes at the solved stresses: few


def test_with_correlated_errors_the_ar1_refinement_also_solves_the_stresses_inside():
    record = _record(noise=0.01, seed=4, rho=0.6)
    options = FitOptions(history_s={"strain_energy": 21600.0}, n_starts=2, profiles=False)
    fit = fit_cell(record, TABLE, options)
    assert fit.meta["rho"] > 0.3
    _assert_nothing_lower_in_every_coordinate(record, fit, options)
