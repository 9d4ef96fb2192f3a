"""The network's scenarios on small cells: the fibre kymograph against the 1D bar (Fig. 4h),
fibres in a passive versus a contractile background (Fig. 3e,f), and the flow box."""

import numpy as np
import pandas as pd
import pytest

from rhofit.models.bar import MaxwellBar
from rhofit.models.network import Activation, NetworkParameters
from rhofit.models.protocol import Pulse, StressProtocol
from rhofit.solvers.network import build_cell, run_network
from rhofit.studies.network import (
    background_contraction,
    bar_from_fit,
    box_flow,
    fibre_flow,
    fibre_kymograph,
    fit_dipole,
    kymograph_summary,
    scaled,
)


@pytest.fixture(scope="module")
def kymograph():
    bar = MaxwellBar("glass", E_Pa=2300.0, eta_Pa_s=1e7, gamma_Pa_s_per_um2=3e4, L_um=12.0,
                     l0_um=2.0)  # fmt: skip
    prot = StressProtocol(300.0, (Pulse(100.0, 400.0, 5000.0, 60.0, 60.0, 500.0),))
    X = np.array([-8.0, -4.0, 4.0, 8.0])
    return fibre_kymograph(bar, prot, X, 700.0, width_um=6.0, spacing_um=1.0)


def test_the_networks_follow_the_continuum_paths_and_remeshing_does_not_move_them(kymograph):
    """The spring twin follows the bar with the mapping's dipole; the cable network with its
    dipole fitted to the bar's paths (its activated stretch bears no compression, so the
    fit asks for less than the mapping's sigma_act A_f); and the cables' paths are the same
    with remeshing off (each fibre's rest length is conserved through the remeshing)."""
    paths, vertices, runs = kymograph
    summary = kymograph_summary(paths, 2.0, 400.0).set_index("source")
    runs = runs.set_index("source")
    assert summary.loc["network (spring)", "rms_relative"] < 0.25
    assert runs.loc["network (spring)", "dipole_scale"] == 1.0
    cable = runs.loc["network (cable)"]
    assert cable.F0_fitted and 0.05 < cable.dipole_scale < 0.5 and cable.collapse > 0
    assert cable.F0_pN == pytest.approx(cable.dipole_scale * cable.F0_mapping_pN)
    assert summary.loc["network (cable)", "rms_relative"] < 0.3
    on, off = (paths[paths.source == s].set_index(["path", "t_s"]).x_um
               for s in ("network (cable)", "network (cable, remeshing off)"))  # fmt: skip
    assert runs.loc["network (cable, remeshing off)", "collapse"] == 0
    assert (on - off).abs().max() < 0.1
    cont = paths[paths.source == "continuum"].pivot(index="t_s", columns="X_um", values="x_um")
    moved = cont.loc[400.0] - cont.loc[0.0]
    assert (moved[[-8.0, -4.0]] > 0).all() and (moved[[4.0, 8.0]] < 0).all()  # inwards
    assert set(runs.links) == {"cable", "spring"} and (runs.n_steps > 0).all()
    assert {"t_s", "vertex", "x_um", "y_um", "fibre", "links"} <= set(vertices.columns)


def test_the_fitted_dipole_recovers_a_known_one():
    """Paths of a cable network at 0.4 of the mapping's dipole as the target: the fit finds
    0.4 (the objective is a smooth function of the dipole through the remeshing)."""
    bar = MaxwellBar("glass", E_Pa=2300.0, eta_Pa_s=1e7, gamma_Pa_s_per_um2=3e4, L_um=8.0,
                     l0_um=2.0)  # fmt: skip
    prot = StressProtocol(0.0, (Pulse(50.0, 250.0, 5000.0, 30.0, 30.0),))
    X = np.array([-6.0, -3.0, 3.0, 6.0])
    params = NetworkParameters.from_bar(bar, background_E=0.01, background_eta=0.001)
    net = build_cell(params, 8.0, 2.0, 1.0, (0.0,), scaled(prot, 0.4), Activation(2.0))
    run = run_network(net, 400.0, 10.0, tracers_X_um=X, record_vertices=False)
    target = run.tracers.pivot(index="t_s", columns="tracer", values="x_um").to_numpy()
    fit = fit_dipole(bar, prot, X, target, 400.0, 4.0, 1.0, 0.01, 0.001, 10.0, "cable")
    assert fit.scale == pytest.approx(0.4, abs=0.02) and fit.rms_um < 0.01
    assert fit.converged and fit.F0_pN == pytest.approx(0.4 * fit.F0_mapping_pN, rel=0.06)


def test_the_box_flow_points_inwards_during_the_activation(kymograph):
    _, vertices, _ = kymograph
    flow = box_flow(vertices[vertices.links == "spring"], 2.0).set_index("t_s").flow_nm_per_s
    assert flow.loc[150.0:400.0].min() > 0
    assert flow.loc[150.0:400.0].max() > 5 * abs(flow.loc[0.0:90.0]).max()
    bar = MaxwellBar("glass", E_Pa=2300.0, eta_Pa_s=1e7, gamma_Pa_s_per_um2=3e4, L_um=12.0,
                     l0_um=2.0)  # fmt: skip
    prot = StressProtocol(300.0, (Pulse(100.0, 400.0, 5000.0, 60.0, 60.0, 500.0),))
    both = fibre_flow(bar, prot, vertices, 2.0).pivot(index="t_s", columns="source",
                                                      values="flow_nm_per_s")  # fmt: skip
    during = both.loc[150.0:400.0]
    assert (during["continuum"] > 0).all() and (during["network (cable)"] > 0).all()
    spring, cont = during["network (spring)"], during["continuum"]
    assert 0.5 < spring.mean() / cont.mean() < 2.0  # same flow, up to the lattice


def test_only_a_contracting_background_pinches_the_fibres():
    params = NetworkParameters()
    _, s = background_contraction(
        params, Pulse(30.0, 330.0, 1000.0, 70.0, 70.0), 360.0, spacing_um=1.5
    )  # 50 x 20 um, three fibres, activated 10 x 15 um
    s = s.set_index("case")
    only, both = s.loc["fibres only"], s.loc["fibres and background"]
    assert both.pinch_um > 3 * only.pinch_um and both.pinch_um > 0.02
    assert only.background_over_fibre_speed < 0.5 < both.background_over_fibre_speed


def test_a_fit_table_gives_the_bar_and_protocol_or_names_what_is_missing():
    class Cell:
        cell_id, L_um, l0_um, pulses = "c1", 20.0, 2.5, ((600.0, 1500.0),)

    fit = pd.DataFrame({
        "parameter": ["E_Pa", "eta_Pa_s", "gamma_Pa_s_per_um2", "sigma_act_Pa", "tau_act_s",
                      "tau_rel_s", "sigma_out_Pa"],
        "value": [2300.0, 1e7, 3e4, 5000.0, 70.0, 100.0, 600.0],
    })  # fmt: skip
    bar, prot = bar_from_fit(fit, Cell)
    assert bar.L_um == 20.0 and prot.sigma_out_Pa == 600.0 and prot.pulses[0].t_on_s == 600.0
    with pytest.raises(ValueError, match="c1.*tau_rel_s"):
        bar_from_fit(fit[fit.parameter != "tau_rel_s"], Cell)


def test_the_seed_sized_cell_runs_with_its_step_bound():
    """50 x 20 um at 1 um spacing (the size of the issue's speed target, a short run)."""
    prot = StressProtocol(0.0, (Pulse(10.0, 40.0, 5000.0, 10.0, 10.0),))
    net = build_cell(NetworkParameters(c=5.5), 25.0, 10.0, 1.0, (0.0,), prot)
    run = run_network(net, 60.0, 10.0, record_vertices=False)
    assert net.mesh.alive.sum() > 1000 and run.n_steps >= 60.0 / net.stable_dt(0.0) * 0.5
    net.mesh.check()


def test_the_docs_example_runs():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "network.md").read_text()
    block = text.split("```python\n", 1)[1].split("```", 1)[0]
    scope: dict = {}
    exec(compile(block, "docs/network.md", "exec"), scope)  # noqa: S102 - our own docs
    run = scope["run"]
    moved = run.tracers.groupby("X_um").x_um.agg(lambda x: x.iloc[-1] - x.iloc[0])
    assert moved[-10.0] > 0 > moved[10.0]  # net towards the region: cables do not push back
    assert run.vertices.t_s.max() == 1800.0
