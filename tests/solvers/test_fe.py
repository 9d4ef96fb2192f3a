"""Finite elements against the exact solution: accuracy, convergence orders, stiff cases."""

import numpy as np
import pytest

from params import bar, protocol
from rhofit.solvers import Request, SolverOptions, simulate
from rhofit.verification.bar import relative_error, stiff_cases

T = np.linspace(0.0, 2400.0, 13)
X = np.array([-20.0, -10.0, -4.0, 3.0, 6.0, 10.0, 15.0, 24.0])


def _err(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("scene", ["glass", "substrate", "full"])
@pytest.mark.parametrize("end", ["free", "fixed"])
def test_fe_bdf2_default_resolution_matches_exact(scene, end):
    b = bar(scene, end)
    req = Request(
        t_s=T,
        x_um=X,
        profile_x_um=np.linspace(0, b.L_um, 11),
        velocity=True,
        strain_energy=b.has_springs,
    )
    ex = simulate(b, protocol(), req, "exact", SolverOptions(tol=1e-9))
    fe = simulate(b, protocol(), req, "fe-bdf2")
    assert _err(fe.displacement_um, ex.displacement_um) < 1e-3
    assert _err(fe.stress_Pa[1:], ex.stress_Pa[1:]) < 1e-3
    assert _err(fe.velocity_um_per_s[1:], ex.velocity_um_per_s[1:]) < 1e-2
    if b.has_springs:
        assert _err(fe.strain_energy_pJ, ex.strain_energy_pJ) < 1e-3


@pytest.mark.parametrize("case", stiff_cases(), ids=lambda c: c.name)
def test_fe_bdf2_default_resolution_on_stiff_cases(case):
    ref = simulate(case.bar, case.protocol, case.request, "exact", SolverOptions(tol=1e-8))
    sol = simulate(case.bar, case.protocol, case.request, "fe-bdf2")
    assert relative_error(case, sol, ref) < 1e-3


def _order(hs, errs):
    return np.polyfit(np.log(hs), np.log(errs), 1)[0]


@pytest.mark.parametrize(("solver", "expected"), [("fe-bdf1", 1.0), ("fe-bdf2", 2.0)])
@pytest.mark.parametrize("scene", ["glass", "substrate"])
def test_time_convergence_order(solver, expected, scene):
    """Error against the same mesh with a tiny step, so only the time error is measured."""
    b = bar(scene)
    req = Request(t_s=T[1:], x_um=X, strain_energy=b.has_springs)
    opts = dict(n_elements=60, grade=False)
    ref = simulate(b, protocol(), req, "fe-bdf2", SolverOptions(dt_s=0.05, **opts))
    dts = np.array([40.0, 20.0, 10.0, 5.0])
    key = "strain_energy_pJ" if b.has_springs else "displacement_um"
    errs = [
        _err(
            getattr(simulate(b, protocol(), req, solver, SolverOptions(dt_s=d, **opts)), key),
            getattr(ref, key),
        )
        for d in dts
    ]
    assert _order(dts, errs) == pytest.approx(expected, abs=0.25)


@pytest.mark.parametrize("scene", ["glass", "substrate"])
def test_space_convergence_order_of_the_stress(scene):
    """P1: the stress converges like h^2 (time error made negligible)."""
    b = bar(scene)
    xp = np.linspace(0.0, b.L_um, 7)[1:-1]
    req = Request(t_s=[700.0, 1500.0], profile_x_um=xp)
    ex = simulate(b, protocol(), req, "exact", SolverOptions(tol=1e-10))
    ns = np.array([12, 24, 48, 96])
    errs = [
        _err(
            simulate(
                b, protocol(), req, "fe-bdf2", SolverOptions(n_elements=int(n), dt_s=0.5)
            ).stress_Pa,
            ex.stress_Pa,
        )
        for n in ns
    ]
    assert 1.7 < _order(1.0 / ns, errs) < 2.6  # P1: second order (superconvergent here)


def test_superposition_of_pulses():
    """The model is linear: background alone + each pulse alone = everything at once."""
    from rhofit import StressProtocol

    b = bar("full")
    both = protocol()
    req = Request(t_s=T, x_um=X, profile_x_um=[1.0, 7.0])
    parts = [StressProtocol(both.sigma_out_Pa)] + [StressProtocol(0.0, (p,)) for p in both.pulses]
    # one resolution for all runs (the default one depends on the protocol's time scales)
    for solver, opts in (
        ("fe-bdf2", SolverOptions(n_elements=80, dt_s=5.0)),
        ("exact", SolverOptions(tol=1e-12)),
    ):
        whole = simulate(b, both, req, solver, opts)
        summed = [simulate(b, p, req, solver, opts) for p in parts]
        np.testing.assert_allclose(
            whole.displacement_um, sum(s.displacement_um for s in summed), rtol=1e-9, atol=1e-12
        )
        np.testing.assert_allclose(
            whole.stress_Pa, sum(s.stress_Pa for s in summed), rtol=1e-9, atol=1e-9
        )


def test_grid_passes_through_break_points_and_outputs():
    from rhofit.solvers.grid import make_time_grid

    prot = protocol()
    grid, idx = make_time_grid(
        prot, np.array([17.0, 1000.0, 2222.2]), dt=7.0, grade=True, fastest=30.0
    )
    for b in prot.breakpoints:
        assert np.min(np.abs(grid - b)) < 1e-9
    np.testing.assert_allclose(grid[idx], [17.0, 1000.0, 2222.2])
    steps = np.diff(grid)
    assert steps.max() <= 7.0 + 1e-9 and np.all(steps > 0)
