"""The modal solution against an independent Laplace-domain solution and known limits."""

import numpy as np
import pytest

from laplace_reference import reference
from params import bar, protocol
from rhofit import StressProtocol
from rhofit.solvers import Request, SolverOptions, TruncationError, simulate

T = np.array([50.0, 250.0, 310.0, 700.0, 1250.0, 1600.0, 2000.0, 2400.0])
X = np.array([0.5, 3.0, 4.0, 6.0, 10.0, 15.0, 24.0])


@pytest.mark.parametrize("end", ["free", "fixed"])
@pytest.mark.parametrize("scene", ["glass", "substrate", "full"])
def test_exact_matches_independent_laplace_solution(scene, end):
    b = bar(scene, end)
    prot = protocol()
    u_ref, w_ref = reference(b, prot, T, X)
    req = Request(t_s=T, x_um=X, strain_energy=b.has_springs)
    sol = simulate(b, prot, req, "exact", SolverOptions(tol=1e-9))
    err = np.max(np.abs(sol.displacement_um - u_ref)) / np.max(np.abs(u_ref))
    assert err < 1e-8
    if w_ref is not None:
        errw = np.max(np.abs(sol.strain_energy_pJ - w_ref)) / np.max(w_ref)
        assert errw < 1e-8


def test_default_tolerance_reaches_1e6_on_a_kymograph():
    b = bar("glass")
    prot = protocol()
    u_ref, _ = reference(b, prot, T, X)
    sol = simulate(b, prot, Request(t_s=T, x_um=X), "exact", SolverOptions(tol=1e-6))
    assert np.max(np.abs(sol.displacement_um - u_ref)) / np.max(np.abs(u_ref)) < 1e-6


def test_edwards_schwarz_elastic_profile():
    """tau -> infinity: at t = 0+ the substrate stress is sigma_out (1 - cosh(x/lp)/cosh(L/lp))."""
    b = bar("substrate", eta_Pa_s=2300.0 * 1e9)
    x = np.linspace(0.0, b.L_um, 26)
    sol = simulate(
        b,
        protocol(two=False),
        Request(t_s=[0.0, 1.0], profile_x_um=x),
        "exact",
        SolverOptions(tol=1e-7),
    )
    lp = b.penetration_length_um
    es = 500.0 * (1 - np.cosh(x / lp) / np.cosh(b.L_um / lp))
    np.testing.assert_allclose(sol.stress_Pa[0], es, atol=1e-4 * 500)
    np.testing.assert_allclose(sol.stress_Pa[1], es, atol=1e-4 * 500)


def test_glass_steady_state_and_steady_inflow():
    """A constant background stress on glass: Sigma = sigma_out (1 - cosh(x/l)/cosh(L/l)),
    with a steady inflow v = Sigma_x / gamma towards the centre."""
    b = bar("glass")
    x = np.linspace(0.0, b.L_um, 13)
    req = Request(t_s=[1e7], x_um=x, profile_x_um=x, velocity=True)
    sol = simulate(b, StressProtocol(800.0), req, "exact", SolverOptions(tol=1e-8))
    ell, L = b.ell_um, b.L_um
    steady = 800.0 * (1 - np.cosh(x / ell) / np.cosh(L / ell))
    np.testing.assert_allclose(sol.stress_Pa[0], steady, atol=1e-6 * 800)
    v = -800.0 * np.sinh(x / ell) / (ell * np.cosh(L / ell)) / b.gamma_Pa_s_per_um2
    np.testing.assert_allclose(sol.velocity_um_per_s[0], v, rtol=1e-6, atol=1e-12)
    assert np.all(sol.velocity_um_per_s[0, 1:] < 0)


def test_truncation_rule_fails_loudly():
    b = bar("glass")
    req = Request(t_s=[1e-3], x_um=[29.9])
    with pytest.raises(TruncationError, match="short of tol"):
        simulate(b, protocol(), req, "exact", SolverOptions(tol=1e-10, max_modes=256))


def test_negative_positions_are_mirror_images():
    b = bar("glass")
    req = Request(t_s=T, x_um=np.concatenate([-X, X]), velocity=True, profile_x_um=[-3.0, 3.0])
    sol = simulate(b, protocol(), req, "exact")
    n = X.size
    np.testing.assert_array_equal(sol.displacement_um[:, :n], -sol.displacement_um[:, n:])
    np.testing.assert_array_equal(sol.stress_Pa[:, 0], sol.stress_Pa[:, 1])


def test_shared_geometry_is_read_only_and_built_once():
    """The mode shapes and the closed-form elastic shapes depend on the geometry alone: they
    are built once, shared between solves, and cannot be changed by one of them."""
    from rhofit.solvers.elastic import ElasticShapes
    from rhofit.solvers.modal import Modes

    b = bar("glass")
    m1, m2 = Modes(b, 0, 64), Modes(b, 0, 64)
    assert m1.k is m2.k and m1.p is m2.p and m1.q is m2.q
    with pytest.raises(ValueError, match="read-only"):
        m1.k[0] = 1.0
    assert ElasticShapes.of(30.0, 8.0, 5.0, "free") is ElasticShapes.of(30.0, 8.0, 5.0, "free")
    fresh = ElasticShapes(30.0, 8.0, 5.0, "free")
    np.testing.assert_array_equal(ElasticShapes.of(30.0, 8.0, 5.0, "free").coef, fresh.coef)
    shared = ElasticShapes.of(30.0, 8.0, 5.0, "free")
    for a in (shared.coef, shared.c, shared.gradient_gram):
        with pytest.raises(ValueError, match="read-only"):
            a[0, 0] = 1.0
    np.testing.assert_array_equal(shared.gradient_gram, fresh.gradient_gram)


@pytest.mark.parametrize("scene", ["glass", "substrate"])
def test_times_in_any_order_and_repeated_give_the_rows_of_the_sorted_solve(scene):
    """The solvers take distinct sorted times (sorted_times: np.unique's result, without its
    sort when the times already increase) and hand each requested row back in its place."""
    b = bar(scene)
    shuffled = np.array([700.0, 50.0, 2400.0, 50.0, 1250.0, 700.0])
    sorted_req = Request(t_s=np.sort(np.unique(shuffled)), x_um=X, strain_energy=b.has_springs)
    ref = simulate(b, protocol(), sorted_req, "exact", SolverOptions(tol=1e-9))
    sol = simulate(b, protocol(), Request(t_s=shuffled, x_um=X, strain_energy=b.has_springs),
                   "exact", SolverOptions(tol=1e-9))  # fmt: skip
    rows = np.searchsorted(sorted_req.t_s, shuffled)
    np.testing.assert_array_equal(sol.displacement_um, ref.displacement_um[rows])
