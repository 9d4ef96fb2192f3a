"""What the pipeline draws (rhofit.studies.twod_flow.flow_comparison): the seed's half cell,
the same with sliding sides, the mirrored strip and the 1D bar."""

import numpy as np

from rhofit import Pulse, StressProtocol
from rhofit.models.halfcell import HalfCell2D
from rhofit.solvers.twod import Options2D
from rhofit.studies.twod_flow import flow_comparison


def test_the_seeds_half_cell_flows_more_than_the_bar_and_the_sides_hardly_matter():
    cell = HalfCell2D(2300.0, 6.8e6, 3e4, Lx_um=30.0, Ly_um=15.0, l0_um=5.0)
    prot = StressProtocol(0.0, (Pulse(300.0, 1200.0, 5000.0, 70.0, 70.0),))
    df = flow_comparison(cell, prot, 2400.0, Options2D(h_um=1.5, dt_s=10.0, order=1))
    piv = df.pivot(index="t_s", columns="source", values="flow_nm_per_s")
    assert set(piv.columns) == {"2d", "2d slip sides", "2d strip", "1d"}
    peak = piv.min()  # inflow is negative
    assert abs(piv["2d strip"] - piv["1d"]).max() < 0.05 * abs(peak["1d"])  # one problem
    # the open cut lets the activated material leave: more inflow than the bar, and it lasts
    assert peak["2d"] < 1.2 * peak["1d"] < 0
    assert piv.loc[1200.0, "2d"] < 5 * piv.loc[1200.0, "1d"] < 0
    # holding the sides changes the flow by at most some 10 % of its peak (14 % here, in the
    # rise; 9 % at P2, h = 1 um) and by 3 % late in the light, not by a factor
    assert np.abs(piv["2d slip sides"] - piv["2d"]).max() < 0.2 * abs(peak["2d"])
    assert abs(piv.loc[1200.0, "2d slip sides"] / piv.loc[1200.0, "2d"] - 1) < 0.05
