"""The 2D half cell: reduction to the 1D glass bar, observed convergence orders in h and dt,
stability in stiff and extreme cases, and the seed's flow pattern."""

import numpy as np
import pytest

from rhofit import MaxwellBar, Pulse, StressProtocol
from rhofit.models.halfcell import HalfCell2D
from rhofit.solvers import Request, SolverOptions, simulate
from rhofit.solvers.twod import Options2D, simulate_2d

E, ETA, GAMMA = 2300.0, 6.8e6, 3e4
PROT = StressProtocol(0.0, (Pulse(100.0, 400.0, 5000.0, 60.0, 60.0),))
PTS = np.array([[3.0, 0.0], [6.0, 0.0], [12.0, 0.0]])


def _strip(**over):
    """A y-independent strip: Maxwell everywhere, mirrored at x = 0, sliding sides."""
    kw = dict(Lx_um=24.0, Ly_um=1.0, l0_um=2.0, activation="maxwell", left="symmetric")
    return HalfCell2D(E, ETA, GAMMA, **{**kw, "sides": "slip", **over})


def _ux(h, dt, order=2, scheme="bdf2", t_end=600.0):
    res = simulate_2d(
        _strip(), PROT, t_end, Options2D(h_um=h, dt_s=dt, order=order, scheme=scheme), PTS
    )
    return res


def test_a_y_independent_strip_is_the_1d_glass_bar():
    prot = StressProtocol(0.0, (Pulse(300.0, 900.0, 5000.0, 60.0, 120.0, 500.0),))
    cell = _strip(Lx_um=30.0, Ly_um=2.0, l0_um=2.5)
    pts = np.array([[5.0, 0.0], [10.0, 1.0], [20.0, -1.5]])
    res = simulate_2d(cell, prot, 1800.0, Options2D(h_um=0.5, dt_s=2.0), pts)
    bar = MaxwellBar(
        "glass", E_Pa=E, eta_Pa_s=ETA, gamma_Pa_s_per_um2=GAMMA, L_um=30.0, l0_um=2.5, end="fixed"
    )
    exact = simulate(
        bar, prot, Request(t_s=res.t_s[1:], x_um=pts[:, 0]), "exact", SolverOptions(tol=1e-9)
    ).displacement_um
    scale = np.abs(exact).max()
    assert scale > 0.5  # a real signal: fibres move by most of a micrometre
    assert np.abs(res.probe_u_um[1:, :, 0] - exact).max() < 1e-3 * scale
    assert np.abs(res.probe_u_um[:, :, 1]).max() < 1e-5 * scale  # no transverse motion


@pytest.mark.parametrize(("order", "expected"), [(1, 2.0), (2, 3.0)])
def test_observed_order_in_h(order, expected):
    ref = _ux(0.125 if order == 1 else 0.25, 4.0, order).probe_u_um[:, :, 0]
    hs = np.array([2.0, 1.0, 0.5])
    errs = [np.abs(_ux(h, 4.0, order).probe_u_um[:, :, 0] - ref).max() for h in hs]
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert expected - 0.3 < slope < expected + 0.5, (errs, slope)


@pytest.mark.parametrize(("scheme", "expected"), [("bdf1", 1.0), ("bdf2", 2.0)])
def test_observed_order_in_dt(scheme, expected):
    ref = _ux(1.0, 0.25, scheme=scheme).probe_u_um[:, :, 0]
    dts = np.array([8.0, 4.0, 2.0])
    errs = []
    for dt in dts:
        u = _ux(1.0, dt, scheme=scheme).probe_u_um[:, :, 0]
        errs.append(np.abs(u - ref[:: int(dt / 0.25)]).max())
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert expected - 0.3 < slope < expected + 0.4, (errs, slope)


@pytest.mark.parametrize(
    "over",
    [
        dict(E_Pa=2300.0 * 1e5),  # tau = 0.03 s << dt: the viscous limit
        dict(eta_Pa_s=ETA * 1e4),  # tau >> record: elastic
        dict(gamma_Pa_s_per_um2=GAMMA * 1e-4),  # ell = 1500 um >> L: friction-free
        dict(gamma_Pa_s_per_um2=GAMMA * 1e4),  # ell = 0.1 um << h: unresolved boundary layer
    ],
    ids=["tau<<dt", "tau>>T", "ell>>L", "ell<<h"],
)
def test_stiff_and_extreme_cases_stay_bounded_without_oscillation(over):
    """Implicit in time: any step is stable. Checked at a step far above every time scale."""
    cell = HalfCell2D(
        **{**dict(E_Pa=E, eta_Pa_s=ETA, gamma_Pa_s_per_um2=GAMMA), **over},
        Lx_um=24.0,
        Ly_um=8.0,
        l0_um=2.0,
    )
    coarse = simulate_2d(cell, PROT, 800.0, Options2D(h_um=1.0, dt_s=20.0), PTS)
    fine = simulate_2d(cell, PROT, 800.0, Options2D(h_um=1.0, dt_s=1.0), PTS)
    ux_c, ux_f = coarse.probe_u_um[:, :, 0], fine.probe_u_um[:, :, 0][::20]
    assert np.all(np.isfinite(ux_c))
    scale = max(np.abs(ux_f).max(), 1e-12)
    assert np.abs(ux_c).max() <= 1.2 * scale  # bounded by the resolved solution
    # no oscillation: the velocity at a probe changes sign at most once over the last steps
    v = np.diff(ux_c[-20:, 0])
    signs = np.sign(v[np.abs(v) > 1e-9 * scale])
    assert np.count_nonzero(np.diff(signs)) <= 1, v


def test_the_seed_half_cell_flows_in_and_back():
    """Newtonian activation region, open left side, fixed sides (the seed's Suppl. Fig. 5B):
    material flows towards the activation region while it is on and back after."""
    cell = HalfCell2D(E, ETA, GAMMA, Lx_um=30.0, Ly_um=15.0, l0_um=5.0)
    prot = StressProtocol(0.0, (Pulse(300.0, 1200.0, 5000.0, 70.0, 70.0),))
    res = simulate_2d(cell, prot, 2400.0, Options2D(h_um=1.0, dt_s=4.0), snapshots_s=(600,))
    flow = res.box_flow_um_per_s
    during = flow[(res.t_s > 400) & (res.t_s < 1200)]
    after = flow[(res.t_s > 1300) & (res.t_s < 1800)]
    assert np.all(during < 0) and np.all(after > 0)
    assert np.abs(flow[res.t_s < 300]).max() == 0.0  # at rest before the light
    u = res.snapshot_u_um[0]
    on_sides = np.isclose(np.abs(res.vertices_um[1]), 15.0) | np.isclose(res.vertices_um[0], 30)
    assert np.abs(u[:, on_sides]).max() == 0.0  # fixed boundary (seed eq. 1.35-1.36)


def test_bad_parameters_name_themselves():
    with pytest.raises(ValueError, match="l0_um must be < Lx_um"):
        HalfCell2D(E, ETA, GAMMA, Lx_um=3.0, Ly_um=5.0, l0_um=4.0)
    with pytest.raises(ValueError, match="gamma_Pa_s_per_um2 must be finite and > 0"):
        HalfCell2D(E, ETA, -1.0, Lx_um=30.0, Ly_um=5.0, l0_um=4.0)
    with pytest.raises(ValueError, match="activation"):
        HalfCell2D(E, ETA, GAMMA, Lx_um=30.0, Ly_um=5.0, l0_um=4.0, activation="elastic")
    with pytest.raises(ValueError, match="order must be 1 or 2"):
        Options2D(order=3)


def test_the_docs_example_runs():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "twod.md").read_text()
    block = text.split("```python\n", 1)[1].split("```", 1)[0]
    scope: dict = {}
    exec(compile(block, "docs/twod.md", "exec"), scope)  # noqa: S102 - our own docs
    res = scope["res"]
    assert res.box_flow_um_per_s.size == 601 and res.box_flow_um_per_s.min() < 0
