"""The 2D box-flow and the network kymograph figures draw what their names say."""

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from rhofit.plots.network import network_kymograph_figure
from rhofit.plots.twod import box_flow_figure


def test_box_flow_figure_draws_one_line_per_source():
    t = np.linspace(0.0, 600.0, 7)
    flow = -np.sin(t / 200.0)
    df = pd.concat(
        [pd.DataFrame({"source": s, "t_s": t, "flow_nm_per_s": flow}) for s in ("2d", "1d")]
    )
    fig = box_flow_figure(df, (100.0, 400.0), "flow")
    ax = fig.axes[0]
    assert len(ax.get_lines()) == 3  # two sources and the zero line
    assert ax.get_ylabel() == "mean x velocity in the box (nm/s)"
    plt.close(fig)


def test_network_kymograph_figure_labels_each_network_with_its_rms():
    t = np.linspace(0.0, 300.0, 4)
    paths = pd.concat(
        [
            pd.DataFrame({"source": s, "path": j, "t_s": t, "x_um": x0 + 0.1 * t / 300})
            for s in ("continuum", "network (cable)")
            for j, x0 in enumerate((2.0, 5.0))
        ]
    )
    summary = pd.DataFrame({"source": ["network (cable)"], "rms_um": [0.05]})
    fig = network_kymograph_figure(paths, summary, [(50.0, 200.0)], "fibre")
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    assert "continuum" in labels and "network (cable): RMS 0.05 um" in labels
    assert fig.axes[0].yaxis_inverted()  # time runs down, as in a kymograph
    plt.close(fig)
