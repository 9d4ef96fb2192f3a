"""What the model must show: flow reversal, its absence for E -> inf, non-negative energy."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from params import bar
from rhofit import MaxwellBar, Pulse, StressProtocol
from rhofit.solvers import Request, simulate


def _flow(b, solver="exact"):
    prot = StressProtocol(300.0, (Pulse(300.0, 1200.0, 3000.0, 60.0, 120.0, 150.0),))
    t = np.linspace(1250.0, 2400.0, 24)
    req = Request(t_s=t, x_um=[4.0, 6.0, 9.0], velocity=True)
    return simulate(b, prot, req, solver).velocity_um_per_s


def test_3t3_flow_reverses_after_activation():
    v = _flow(bar("glass"))
    # x > 0: outward (positive) flow after the light goes off, at every marked point
    assert np.all(v.max(axis=0) > 0)


def test_stiff_limit_shows_no_reversal():
    """E -> inf (tau -> 0): a purely viscous bar keeps flowing inwards (Suppl. Note Fig. 4)."""
    v = _flow(bar("glass", E_Pa=2300.0 * 1e6))
    assert np.all(v < 0)
    v_fe = _flow(bar("glass", E_Pa=2300.0 * 1e6), solver="fe-bdf2")
    assert np.all(v_fe < 0)


positive = st.floats(min_value=0.05, max_value=20.0)


@settings(max_examples=25, deadline=None)
@given(
    E=st.floats(100.0, 1e6),
    tau=st.floats(1.0, 1e6),
    lp=positive,
    l0=st.floats(0.5, 10.0),
    s_out=st.floats(0.0, 1e4),
    s_act=st.floats(0.0, 1e4),
    tau_a=st.floats(0.1, 500.0),
)
def test_strain_energy_is_never_negative(E, tau, lp, l0, s_out, s_act, tau_a):
    b = MaxwellBar(
        "substrate", E_Pa=E, eta_Pa_s=E * tau, lp_um=lp, width_um=10.0, L_um=25.0, l0_um=l0
    )
    prot = StressProtocol(s_out, (Pulse(100.0, 400.0, s_act, tau_a, tau_a),))
    req = Request(t_s=np.linspace(0.0, 800.0, 9), strain_energy=True)
    for solver in ("exact", "fe-bdf2"):
        w = simulate(b, prot, req, solver).strain_energy_pJ
        assert np.all(w >= 0.0)
