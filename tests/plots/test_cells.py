"""Per-cell figures: the identification panel says what the cell's marking measures."""

import numpy as np
import pandas as pd

from rhofit.plots.cells import identification_text, kymograph_figure


def _fit():
    rows = [
        ("E_Pa", "parameter", 2300.0, 2000.0, 2600.0, "structurally_non_identifiable"),
        ("tau_act_s", "parameter", 60.0, 0.0, 200.0, "practically_non_identifiable"),
        ("ell_um", "combination", 36.6, 30.4, 57.7, "identifiable"),
        ("tau_s", "combination", 3466.0, 2269.0, np.inf, "practically_non_identifiable"),
    ]
    cols = ["parameter", "kind", "value", "ci_low", "ci_high", "identifiability"]
    return pd.DataFrame(rows, columns=cols)


def test_identification_text_lists_measured_and_bounded():
    text = identification_text(_fit())
    measured, bounded = text.split("bounded:")
    assert "ell_um" in measured and "[30.4, 57.7]" in measured
    assert "tau_s" in bounded and "[2.27e+03, inf]" in bounded
    assert "tau_act_s" in bounded and "[0, 200]" in bounded
    assert "E_Pa" not in text  # physical parameters are not what the marking measures


def test_kymograph_figure_with_the_panel():
    t = np.linspace(0, 2700, 5)
    marks = pd.DataFrame({"path_id": "a", "t_s": t, "x_um": 5.0 + 0.001 * t})
    curves = marks.assign(X_um=5.0)
    fig = kymograph_figure(None, None, None, None, marks, curves, 2.5, [(600, 1500)], "k", _fit())
    assert len(fig.axes) == 2
    texts = [t.get_text() for t in fig.axes[1].texts]
    assert any("ell_um" in t for t in texts)


def test_a_kymograph_with_time_along_x_is_shown_with_time_down(tmp_path):
    import tifffile

    img = np.zeros((40, 270), np.uint16)  # 40 pixels of position (rows), 270 frames (columns)
    tifffile.imwrite(tmp_path / "k.tif", img)
    t = np.linspace(0, 2700, 5)
    marks = pd.DataFrame({"path_id": "a", "t_s": t, "x_um": 1.0 + 0.0001 * t})
    fig = kymograph_figure(
        tmp_path / "k.tif",
        0.1,
        10.0,
        20.0,
        marks,
        marks,
        2.5,
        [(600, 1500)],
        "k",
        time_axis="x",
    )
    (shown,) = fig.axes[0].images
    assert shown.get_array().shape == (270, 40)
    left, right, bottom, top = shown.get_extent()
    assert (left, right, bottom, top) == (-2.0, 2.0, 2700.0, 0.0)


def test_residual_panels_show_the_adequacy_of_the_fit():
    from rhofit.plots.cells import strain_energy_figure

    t = np.linspace(0, 2700, 5)
    marks = pd.DataFrame({"path_id": "a", "t_s": t, "x_um": 5.0 + 0.001 * t})
    res = marks.assign(residual_um=0.01 * np.sin(t))
    meta = {"status": "misfit", "rho": 0.42, "misfit_p": 0.003, "error_model": "ar1"}
    fig = kymograph_figure(
        None, None, None, None, marks, marks.assign(X_um=5.0), 2.5, [(600, 1500)], "k",
        _fit(), residuals=res, meta=meta,
    )  # fmt: skip
    assert len(fig.axes) == 3
    title = fig.axes[2].get_title(loc="left")
    assert "misfit" in title and "rho = 0.42" in title and "p = 0.003" in title
    trace = pd.DataFrame({"t_s": t, "strain_energy_pJ": 0.1 + 0 * t})
    fig = strain_energy_figure(
        trace, trace, [(300, 600)], "s", residuals=trace.assign(residual_pJ=0.0), meta=meta
    )
    assert len(fig.axes) == 2 and "misfit" in fig.axes[1].get_title(loc="left")
