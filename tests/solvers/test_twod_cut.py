"""The open cut x = 0 of the 2D half cell (issue 14, section 2): zero *passive* traction, the
seed's natural condition (eq. 1.38 with the active stress a body force), against zero *total*
traction (rhofit's earlier condition, ``cut="total"``)."""

import numpy as np
import pytest

from rhofit import MaxwellBar, Pulse, StressProtocol
from rhofit.models.halfcell import HalfCell2D
from rhofit.solvers import Request, SolverOptions, simulate
from rhofit.solvers.twod import Options2D, simulate_2d

E, ETA, GAMMA = 2300.0, 6.8e6, 3e4
#: the seed's network protocol (config twod): one activation, 5 kPa, ramps of 70 s
SEED = StressProtocol(0.0, (Pulse(300.0, 1200.0, 5000.0, 70.0, 70.0),))


def _seed_cell(**over):
    """The seed's half cell of config twod: 30 x 30 um, l0 = 5 um, Newtonian region."""
    return HalfCell2D(E, ETA, GAMMA, **{**dict(Lx_um=30.0, Ly_um=15.0, l0_um=5.0), **over})


def _at_1200(cell):
    """u_x at the cut's middle (0, 0) and the box flow (nm/s) at 1200 s: P1, h = 1.5 um,
    dt = 10 s, the resolution of issue 14's numbers."""
    res = simulate_2d(cell, SEED, 1200.0, Options2D(h_um=1.5, dt_s=10.0, order=1), [[0.0, 0.0]])
    return res.probe_u_um[-1, 0, 0], 1e3 * res.box_flow_um_per_s[-1]


def test_the_seeds_cut_lets_material_leave_the_old_one_pulled_it_in():
    """Issue 14: u_x at the cut +0.52 um (total) against -7.1 um (passive); flow next to the
    region -0.067 nm/s against -4.6 nm/s."""
    ux_p, flow_p = _at_1200(_seed_cell())
    ux_t, flow_t = _at_1200(_seed_cell(cut="total"))
    assert ux_p == pytest.approx(-7.1, rel=0.03)  # out through the cut (the seed's "vanish")
    assert ux_t == pytest.approx(0.52, rel=0.05)  # pulled into the cell by the line force
    assert flow_p == pytest.approx(-4.6, rel=0.03)
    assert flow_t == pytest.approx(-0.067, rel=0.05)
    assert flow_p / flow_t > 50  # the old condition all but stopped the flow


def test_the_sides_are_not_what_holds_the_material():
    """Slip instead of fixed sides: about 30 % less flow with the old cut, a few % with the
    seed's; so the fixed sides cannot explain a flow 60x weaker than the bar's."""
    _, fixed_p = _at_1200(_seed_cell())
    _, slip_p = _at_1200(_seed_cell(sides="slip"))
    _, fixed_t = _at_1200(_seed_cell(cut="total"))
    _, slip_t = _at_1200(_seed_cell(cut="total", sides="slip"))
    assert abs(slip_p / fixed_p - 1) < 0.06
    assert 0.2 < 1 - slip_t / fixed_t < 0.4


def _sxx_at_cut(cell: HalfCell2D, res, k: int = 0) -> np.ndarray:
    """Passive sigma_xx (Pa) on the cut, |y| <= Ly/2, from the vertex velocities of snapshot
    k: Newtonian region, sigma = eta D(eps(v)); one-sided second-order difference in x,
    central in y."""
    X, Y = res.vertices_um
    v = res.snapshot_v_um_per_s[k]
    col = np.flatnonzero(np.isclose(X, 0.0))
    col = col[np.argsort(Y[col])]
    out = []
    for j in range(1, col.size - 1):
        y = Y[col[j]]
        if abs(y) > cell.Ly_um / 2 + 1e-9:
            continue
        row = np.flatnonzero(np.isclose(Y, y))
        row = row[np.argsort(X[row])]
        hx = X[row[1]] - X[row[0]]
        dvx = (-3 * v[0, row[0]] + 4 * v[0, row[1]] - v[0, row[2]]) / (2 * hx)
        dvy = (v[1, col[j + 1]] - v[1, col[j - 1]]) / (Y[col[j + 1]] - Y[col[j - 1]])
        out.append(cell.eta_Pa_s * (cell.c * dvx + cell.lam * dvy))
    return np.array(out)


@pytest.mark.parametrize("sides", ["slip", "fixed"])
def test_the_passive_traction_vanishes_at_the_cut(sides):
    """sigma_xx(0, y) = 0 with the seed's cut, = -sigma_a with the old one (total traction
    zero). Fixed sides: the field is 2D and nearly incompressible (lambda = 4.5), so the
    difference estimate converges (about h^2) instead of being exact."""
    prot = StressProtocol(0.0, (Pulse(100.0, 800.0, 5000.0, 60.0, 60.0),))
    sa = prot.sigma_0(600.0)
    worst = {}
    for cut in ("passive", "total"):
        for h in (0.5, 0.25) if sides == "fixed" else (0.5,):
            cell = HalfCell2D(E, ETA, GAMMA, 15.0, 5.0, 3.0, sides=sides, cut=cut)
            res = simulate_2d(cell, prot, 600.0, Options2D(h_um=h, dt_s=10.0), snapshots_s=(600,))
            s = _sxx_at_cut(cell, res) / sa
            assert s.size >= 5
            worst[cut, h] = np.abs(s - (0.0 if cut == "passive" else -1.0)).max()
    if sides == "slip":  # y-independent: the estimate is exact to the step error
        assert worst["passive", 0.5] < 1e-3 and worst["total", 0.5] < 1e-3
    else:
        assert worst["passive", 0.25] < 0.05
        assert worst["passive", 0.5] / worst["passive", 0.25] > 3  # converging to zero
        assert worst["total", 0.25] < 0.01


def test_an_open_strip_is_the_1d_bar_with_a_free_end_turned_round():
    """Maxwell activation region, open cut, sliding sides: y-independent, and with the seed's
    cut only the gradient of the active stress acts, so sigma0 on [0, l0] is -sigma0 on
    [l0, Lx]: the bar of length Lx with a free end at x' = Lx - x = Lx and the activation
    region |x'| < Lx - l0, u_x(x) = u_bar(Lx - x) (exact solver). The old cut is not."""
    prot = StressProtocol(0.0, (Pulse(300.0, 900.0, 5000.0, 60.0, 120.0, 500.0),))
    pts = np.array([[1.0, 0.0], [5.0, 0.0], [10.0, 1.0], [20.0, -1.5]])
    bar = MaxwellBar(
        "glass", E_Pa=E, eta_Pa_s=ETA, gamma_Pa_s_per_um2=GAMMA, L_um=30.0, l0_um=27.5, end="free"
    )
    opts = Options2D(h_um=0.5, dt_s=2.0)
    errs = {}
    for cut in ("passive", "total"):
        cell = HalfCell2D(
            E, ETA, GAMMA, 30.0, 2.0, 2.5, activation="maxwell", sides="slip", cut=cut
        )
        res = simulate_2d(cell, prot, 1800.0, opts, pts)
        if cut == "passive":
            exact = simulate(
                bar, prot, Request(t_s=res.t_s[1:], x_um=30.0 - pts[:, 0]), "exact",
                SolverOptions(tol=1e-9),
            ).displacement_um  # fmt: skip
            scale = np.abs(exact).max()
            assert scale > 3.0  # the cut moves out by micrometres
            assert np.abs(res.probe_u_um[:, :, 1]).max() < 1e-5 * scale  # y-independent
        errs[cut] = np.abs(res.probe_u_um[1:, :, 0] - exact).max() / scale
    assert errs["passive"] < 1e-3
    assert errs["total"] > 0.5


def test_the_cut_condition_does_not_matter_at_a_mirrored_left_side():
    """left="symmetric" holds u_x at x = 0, so the boundary term acts on held unknowns only."""
    cells = [
        HalfCell2D(E, ETA, GAMMA, 24.0, 8.0, 2.0, activation="maxwell", left="symmetric", cut=c)
        for c in ("passive", "total")
    ]
    flows = [
        simulate_2d(c, SEED, 1500.0, Options2D(h_um=1.0, dt_s=10.0)).box_flow_um_per_s
        for c in cells
    ]
    assert np.abs(flows[0]).max() > 1e-4  # a real flow (> 0.1 nm/s)
    np.testing.assert_array_equal(flows[0], flows[1])


def test_a_bad_cut_names_itself():
    with pytest.raises(ValueError, match="cut"):
        _seed_cell(cut="free")
