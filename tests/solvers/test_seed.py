"""The seed's semi-explicit scheme: it converges, and it blows up where the theory says."""

import math

import numpy as np
import pytest

from params import bar, protocol
from rhofit import StressProtocol
from rhofit.solvers import NonFiniteSolutionError, Request, SolverOptions, simulate


def _err(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("scene", ["glass", "substrate", "full"])
def test_seed_scheme_converges_to_first_order(scene):
    b = bar(scene)
    req = Request(t_s=np.linspace(100.0, 2400.0, 12), x_um=[3.0, 8.0, 15.0])
    ex = simulate(b, protocol(), req, "exact", SolverOptions(tol=1e-9))
    dts = np.array([2.0, 1.0, 0.5])
    errs = [
        _err(
            simulate(
                b, protocol(), req, "seed", SolverOptions(dt_s=d, n_elements=200)
            ).displacement_um,
            ex.displacement_um,
        )
        for d in dts
    ]
    assert np.polyfit(np.log(dts), np.log(errs), 1)[0] == pytest.approx(1.0, abs=0.3)


def test_seed_blows_up_beyond_its_stability_bound_and_fe_does_not():
    """Substrate: unstable for dt > 2 tau (1 + lp^2 k1^2), k1 = pi / (2 L)."""
    b = bar("substrate", E_Pa=2300.0 * 1e3)  # tau = 5.4 s
    k1 = math.pi / (2 * b.L_um)
    bound = 2 * b.tau_s * (1 + (b.penetration_length_um * k1) ** 2)
    prot = StressProtocol(500.0)  # no break points: every step is exactly dt
    for factor, stable in ((0.9, True), (1.1, False)):
        dt = factor * bound
        req = Request(t_s=[300 * dt], strain_energy=True)
        opts = SolverOptions(dt_s=dt, n_elements=100)
        if stable:
            ok = simulate(b, prot, req, "seed", opts)
            ex = simulate(b, prot, req, "exact")
            assert _err(ok.strain_energy_pJ, ex.strain_energy_pJ) < 0.05
        else:
            with pytest.raises(NonFiniteSolutionError, match="unstable for dt beyond about 2 tau"):
                simulate(b, prot, req, "seed", opts)
    req = Request(t_s=np.linspace(50.0, 2400.0, 48), strain_energy=True)
    ex = simulate(b, protocol(), req, "exact")
    for solver in ("fe-bdf1", "fe-bdf2"):
        fe = simulate(b, protocol(), req, solver, SolverOptions(dt_s=10 * bound, n_elements=100))
        assert _err(fe.strain_energy_pJ, ex.strain_energy_pJ) < 0.05


def test_seed_on_glass_is_stable_when_the_hydrodynamic_length_is_long():
    """Glass: g = (1 - r)/(1 + l^2 k^2 r) stays in (-1, 1) for every r once l k1 > 1."""
    b = bar("glass", E_Pa=2300.0 * 1e3)
    assert b.ell_um * math.pi / (2 * b.L_um) > 1
    req = Request(t_s=np.linspace(50.0, 2400.0, 48), x_um=[3.0, 10.0])
    sol = simulate(b, protocol(), req, "seed", SolverOptions(dt_s=200 * b.tau_s, n_elements=80))
    assert np.all(np.isfinite(sol.displacement_um))
