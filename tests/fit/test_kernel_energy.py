"""The strain-energy objective's compiled amplitude solve against its NumPy oracle.

fit.kernel_energy solves the stresses of the quadratic form W = c.G.c inside every
evaluation of the multistart (EnergyObjective.profiled); with ``kernel = False`` the
objective takes the NumPy loop. Both must take the same steps: the same f and the same
coordinates, with and without the drift, under AR(1) whitening, with amplitudes at their
bounds, and over a whole fit.
"""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rhofit import MaxwellBar, Pulse, StressProtocol
from rhofit.fit.cell import _objective
from rhofit.fit.energy import EnergyObjective
from rhofit.fit.optimize import FitOptions
from rhofit.fit.record import CellRecord
from rhofit.io.parameter_table import read_parameter_table
from rhofit.models.parameters import ParameterSpec
from rhofit.solvers import Request, simulate

ROOT = Path(__file__).resolve().parents[2]
TABLE = read_parameter_table(ROOT / "config" / "parameters.tsv")


def _table(drift: bool) -> dict:
    out = {k: dict(v) for k, v in TABLE.items()}
    if drift:
        out["strain_energy"]["drift_pJ_per_h"] = ParameterSpec(
            "drift_pJ_per_h", "strain_energy", "lin", -1e3, 1e3, 0.0, True, "pJ/h"
        )
    return out


def _cell(rng, noise=0.005) -> CellRecord:
    """Two pulses on the springs, a drift the data have (-0.1 of the mean an hour)."""
    bar = MaxwellBar("substrate", E_Pa=2300.0, eta_Pa_s=2300.0 * 5454.0, lp_um=13.6,
                     width_um=30.0, L_um=25.0, l0_um=8.0)  # fmt: skip
    pulses = (Pulse(300.0, 600.0, 6000.0, 60.0, 150.0), Pulse(1500.0, 1800.0, 5000.0, 80.0, 200.0))
    t = np.arange(10.0, 2700.0, 10.0)
    w = simulate(bar, StressProtocol(3000.0, pulses), Request(t_s=t, strain_energy=True), "exact")
    w = w.strain_energy_pJ
    w = w - 0.1 * w.mean() * t / 3600.0 + rng.normal(0.0, noise, t.size)
    table = pd.DataFrame({"t_s": t, "strain_energy_pJ": w})
    light = ((300.0, 600.0), (1500.0, 1800.0))
    return CellRecord("s1", "3T3", "strain_energy", 25.0, 8.0, light, table, width_um=30.0)


@pytest.mark.parametrize("drift", [False, True], ids=["no-drift", "drift"])
@pytest.mark.parametrize("rho", [0.0, 0.6])
def test_the_compiled_amplitudes_are_the_numpy_ones(drift, rho, rng):
    """profiled() at points around the nominal one: the same f (1e-9 relative) and the
    same solved coordinates (1e-7 decades; the loops stop on the same tests, rounding
    apart), from the same warm starts."""
    record = _cell(rng)
    opts = FitOptions()
    fast = _objective(record, _table(drift), opts)
    slow = _objective(record, _table(drift), opts)
    slow.kernel = False
    assert isinstance(fast, EnergyObjective) and fast.kernel and fast.solves_inside
    fast.noise.rho = slow.noise.rho = rho
    nominal = fast.bounds()[2][fast.outer_pos]
    for _ in range(10):
        x = nominal + rng.normal(0.0, 0.3, nominal.size)
        fa, ta = fast.profiled(x)
        fb, tb = slow.profiled(x)
        assert fa == pytest.approx(fb, rel=1e-9)
        np.testing.assert_allclose(ta, tb, rtol=0, atol=1e-7)


def test_amplitudes_held_at_their_bounds_are_the_same(rng):
    """Bounds of the stresses' coordinates so tight that the solve ends on them (the active
    set of both loops): the same coordinates, on the bounds."""
    record = _cell(rng)
    fast = _objective(record, TABLE, FitOptions())
    slow = _objective(record, TABLE, FitOptions())
    slow.kernel = False
    for obj in (fast, slow):
        obj._amp_lo = obj._amp_warm - 0.5
        obj._amp_hi = obj._amp_warm - 0.4  # below the nominal stresses: the fit pushes up
    x = fast.bounds()[2][fast.outer_pos]
    fa, ta = fast.profiled(x)
    fb, tb = slow.profiled(x)
    assert fa == pytest.approx(fb, rel=1e-9)
    np.testing.assert_allclose(ta, tb, rtol=0, atol=1e-9)
    amp = ta[fast.amp_pos]
    assert np.isclose(amp, fast._amp_hi).any()


def test_a_whole_energy_fit_is_the_same_with_the_compiled_amplitudes(same_fit_both_ways, rng):
    """fit_cell with the compiled and the NumPy amplitude solve: the same estimates,
    intervals, classes and status."""
    record = _cell(rng)
    opts = FitOptions(n_starts=1, maxfev_per_dim=60, profile_max_steps=4)
    same_fit_both_ways(record, TABLE, opts, EnergyObjective, rtol=1e-5)


def test_a_stress_the_energy_cannot_see_takes_the_least_squares_step(rng):
    """A source whose Gram rows are 0 (a pulse the trace cannot see) makes the normal
    equations singular: both loops take the least-squares step of least norm instead, and
    end at the same amplitudes."""
    from rhofit.solvers.gram import EnergyGram

    record = _cell(rng)
    fast = _objective(record, TABLE, FitOptions())
    slow = _objective(record, TABLE, FitOptions())
    slow.kernel = False
    theta = fast.bounds()[2]
    phys = fast.coords.to_physical(theta)
    bar, prot = fast.model(phys)
    G = EnergyGram(bar, prot, fast._times).G.copy()
    G[2, :, :] = 0.0
    G[:, 2, :] = 0.0
    c = np.array([phys[s] for s in fast._source_ids])
    E = phys["E_Pa"]
    lo, hi = np.sqrt(E * 10.0**fast._amp_lo), np.sqrt(E * 10.0**fast._amp_hi)
    with pytest.raises(np.linalg.LinAlgError):
        J = 2.0 * np.einsum("ijt,i->jt", G, c)[fast._free].T
        np.linalg.solve(J.T @ J, J.T @ fast.w)
    ca, ra = fast._solve_amplitudes(G, c, fast._free, lo, hi)
    cb, rb = slow._solve_amplitudes(G, c, fast._free, lo, hi)
    assert ra == pytest.approx(rb, rel=1e-9)
    np.testing.assert_allclose(ca, cb, rtol=1e-7)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_gram_matrix_that_is_not_finite_ends_the_solve_as_the_numpy_loop_does(rng, bad):
    """A non-finite G: both loops return an RSS that is not finite (profiled then names the
    cell and its parameters), none raises from inside."""
    record = _cell(rng)
    fast = _objective(record, TABLE, FitOptions())
    slow = _objective(record, TABLE, FitOptions())
    slow.kernel = False
    S, n = len(fast._source_ids), fast.n
    G = np.ones((S, S, n))
    G[0, 0, 1] = bad
    c = np.ones(S)
    lo, hi = np.full(fast._free.size, 0.1), np.full(fast._free.size, 10.0)
    _, ra = fast._solve_amplitudes(G, c, fast._free, lo, hi)
    _, rb = slow._solve_amplitudes(G, c, fast._free, lo, hi)
    assert not np.isfinite(ra) and not np.isfinite(rb)
