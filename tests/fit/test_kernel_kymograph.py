"""The kymograph objective's compiled inner problem against its NumPy oracle.

The unit fields formed without objects (fit.unit_fields.UnitFieldPlan) against
ModalField/SteadyFlowField, the compiled Gauss–Newton (fit.kernel_kymograph) against
KymographObjective's NumPy path, evaluation by evaluation (the same iterations, f, X,
stresses and Jacobian) and for a whole fit.
"""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rhofit import MaxwellBar, Pulse, StressProtocol
from rhofit.fit import kernel_kymograph, unit_fields
from rhofit.fit.coords import KymographCoords
from rhofit.fit.kymograph import KymographObjective
from rhofit.fit.optimize import FitOptions
from rhofit.fit.record import CellRecord
from rhofit.io.parameter_table import read_parameter_table
from rhofit.models.parameters import ParameterSpec
from rhofit.solvers import Request, SolverOptions, simulate

ROOT = Path(__file__).resolve().parents[2]
TABLE = read_parameter_table(ROOT / "config" / "parameters.tsv")
SCALE = FitOptions().scale["kymograph"]


def _table(rel: bool = False, lag: bool = False) -> dict:
    """The kymograph parameters, with sigma_rel and the lag fitted on request."""
    out = dict(TABLE["kymograph"])
    if rel:
        out["sigma_rel_Pa"] = ParameterSpec(
            "sigma_rel_Pa", "kymograph", "log10", 1.0, 1e7, 500.0, True, "Pa"
        )
    if lag:
        out["lag_s"] = ParameterSpec("lag_s", "kymograph", "log10", 1.0, 300.0, 20.0, True, "s")
    return out


def _cell(rng, times=None, noise=0.05) -> CellRecord:
    """Six paths marked at staggered times (some at t = 0), a seed-like glass cell."""
    bar = MaxwellBar("glass", E_Pa=2300.0, eta_Pa_s=6.8e6, gamma_Pa_s_per_um2=3e4, L_um=25.0,
                     l0_um=2.5)  # fmt: skip
    prot = StressProtocol(500.0, (Pulse(600.0, 1500.0, 5000.0, 60.0, 120.0),))
    X = np.array([-18.0, -9.0, -4.0, 4.5, 10.0, 17.0])
    rows = []
    for j, x in enumerate(X):
        t = np.linspace(0.0, 2700.0, 10) + (0.0 if times is None else times[j])
        u = simulate(bar, prot, Request(t_s=t, x_um=[x]), "exact", SolverOptions(tol=1e-9))
        x_obs = x + u.displacement_um[:, 0] + noise * rng.standard_normal(t.size)
        rows.append(pd.DataFrame({"path_id": f"p{j}", "t_s": t, "x_um": x_obs}))
    table = pd.concat(rows, ignore_index=True)
    return CellRecord("k1", "3T3", "kymograph", 25.0, 2.5, ((600.0, 1500.0),), table)


def _pair(record, table, history_s):
    coords = KymographCoords(table, SCALE)
    fast = KymographObjective(record, coords, 1e-5, history_s)
    slow = KymographObjective(record, coords, 1e-5, history_s, kernel=False)
    assert fast.kernel and not slow.kernel
    return fast, slow


@pytest.mark.parametrize("history_s", [0.0, 900.0, math.inf])
@pytest.mark.parametrize("rel", [False, True])
def test_the_plan_forms_the_arrays_of_the_field_objects(history_s, rel, rng):
    """UnitFieldPlan.solve gives what ModalField/SteadyFlowField.kernel_arrays give, for
    every unit stress, from rest, after a finite and after an infinite history, with a lag,
    at times that include t = 0 and at times that do not."""
    for times in (None, np.array([5.0, 0.0, 12.0, 3.0, 0.0, 8.0])):
        record = _cell(rng, times)
        fast, slow = _pair(record, _table(rel=rel, lag=True), history_s)
        names = list(slow.unit_fields(fast.bounds()[2][fast.nl_pos]))
        assert list(fast._plan.kinds) == names
        for _ in range(3):
            theta = fast.bounds()[2][fast.nl_pos] + rng.normal(0.0, 0.4, len(fast.nl_pos))
            got = fast._fields(theta)
            want = unit_fields.pack(slow.unit_fields(theta))
            assert got.names == want.names and got.modes == want.modes
            assert got.estimated_error == pytest.approx(want.estimated_error, rel=1e-9, abs=1e-15)
            for a, b in zip(got.arrays, want.arrays, strict=True):
                a, b = np.asarray(a), np.asarray(b)
                assert a.shape == b.shape and a.dtype == b.dtype
                if a.dtype != float:  # the modes of each, the rows at rest
                    assert (a == b).all()
                    continue
                scale = max(np.abs(b).max(), 1e-300) if b.size else 1.0
                assert np.abs(a - b).max(initial=0.0) <= 1e-12 * scale


@pytest.mark.parametrize("history_s", [0.0, math.inf])
@pytest.mark.parametrize("rho", [0.0, 0.5])
def test_the_compiled_inner_problem_is_the_numpy_one(history_s, rho, rng):
    """Evaluation by evaluation: the same Gauss–Newton iterations, and f, X, the stresses and
    the Jacobian within 1e-9 (relative), with every stress free, one held (inside and
    outside its bounds), sigma_rel free and AR(1) whitening."""
    record = _cell(rng, np.array([5.0, 0.0, 12.0, 3.0, 0.0, 8.0]))
    for rel in (False, True):
        fast, slow = _pair(record, _table(rel=rel), history_s)
        fast.noise.rho = slow.noise.rho = rho
        nominal = fast.bounds()[2][fast.nl_pos]
        for i in range(8):
            theta = nominal + rng.normal(0.0, 0.3, nominal.size)
            held = None if i % 2 else {fast.linear[i % len(fast.linear)]: 10 ** rng.uniform(-3, 3)}
            a, b = fast.evaluate(theta, held), slow.evaluate(theta, held)
            assert a.extra["iterations"] == b.extra["iterations"]
            assert a.f == pytest.approx(b.f, rel=1e-9, abs=1e-9)
            np.testing.assert_allclose(a.extra["X_um"], b.extra["X_um"], rtol=0, atol=1e-9)
            np.testing.assert_allclose(a.theta, b.theta, rtol=0, atol=1e-9)
            np.testing.assert_allclose(a.residuals, b.residuals, rtol=0, atol=1e-9)
            np.testing.assert_allclose(
                a.extra["inner_jacobian"], b.extra["inner_jacobian"], rtol=1e-9, atol=1e-12
            )
            Ja, ha = fast.jacobian(theta, held)
            Jb, hb = slow.jacobian(theta, held)
            np.testing.assert_allclose(Ja, Jb, rtol=0, atol=1e-9 * np.abs(Jb).max())
            assert ha.keys() == hb.keys()
            for name in ha:
                np.testing.assert_allclose(ha[name], hb[name], rtol=0, atol=1e-9)


def test_a_stress_held_at_its_bound_keeps_the_active_set(rng):
    """A Gauss–Newton step that would take a free stress past its bound holds it there in
    both paths (the active set), with the same X."""
    record = _cell(rng)
    fast, slow = _pair(record, _table(), 0.0)
    lo = fast.lin_lo.copy()
    # bounds so tight around a wrong value that the step must hit them
    fast.lin_lo = slow.lin_lo = lo * 0 + 1e-2
    fast.lin_hi = slow.lin_hi = lo * 0 + 2e-2
    theta = fast.bounds()[2][fast.nl_pos]
    a, b = fast.evaluate(theta), slow.evaluate(theta)
    assert a.extra["iterations"] == b.extra["iterations"]
    np.testing.assert_allclose(a.theta, b.theta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.extra["X_um"], b.extra["X_um"], rtol=0, atol=1e-9)
    sol = 10.0 ** a.theta[fast.lin_pos]
    assert ((np.isclose(sol, 1e-2)) | (np.isclose(sol, 2e-2))).any()


def test_the_angle_recurrence_keeps_sin_and_cos_to_rounding():
    """_trig's rotation recurrence (fresh every 32 modes) against sin and cos of each angle,
    over 4096 modes at points across the bar; wave numbers that are not evenly spaced are
    taken one by one."""
    ns = kernel_kymograph.compiled()
    L = 25.0
    n = 4096
    k = (np.arange(n) + 0.5) * np.pi / L
    X = np.array([-25.0, -13.3, -0.7, 0.0, 2.5, 19.9, 25.0])
    ti = np.zeros(X.size, np.int64)
    p = np.arange(X.size, dtype=np.int64)
    for kk in (k, np.sort(k * (1.0 + 0.01 * np.sin(np.arange(n))))):
        P = np.zeros((2, 1, n))
        P[0, 0, :] = 1.0 / n  # u = mean of sin(kx)/k, e = mean of cos(kx)
        rows = np.zeros((2, 1))
        rows_b = np.zeros((2, 1), np.bool_)
        U = ns.fields_at(P, np.array([n, n], np.int64), kk, rows, rows, rows, rows_b,
                         np.ones(2), np.ones(2), L, 2.5, X, ti, p)  # fmt: skip
        want = np.sign(X) * (np.sin(np.outer(kk, np.abs(X))) / kk[:, None]).mean(axis=0)
        np.testing.assert_allclose(U[0], want, rtol=0, atol=1e-14)
        assert (U[1] == 0.0).all()


def test_a_whole_fit_is_the_same_with_the_compiled_inner_problem(same_fit_both_ways, rng):
    """fit_cell with the compiled and the NumPy inner problem: the same estimate, intervals
    and evaluations (the multistart's path is the same to rounding)."""
    record = _cell(rng, noise=0.08)
    opts = FitOptions(n_starts=2, maxfev_per_dim=80, profile_max_steps=6)
    same_fit_both_ways(record, TABLE, opts, KymographObjective, rtol=1e-6)
