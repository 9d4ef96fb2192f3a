"""Per-cell figures: a kymograph with the marked and fitted paths (seed Suppl. Note Fig. 3),
a strain-energy trace with its fit (seed Fig. 2f), and the zyxin-null comparison of the
seed's Suppl. Note Fig. 4."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

__all__ = ["kymograph_figure", "identification_text", "strain_energy_figure", "stiffening_figure"]


def _activation(ax, l0: float, pulses) -> None:
    from matplotlib.patches import Rectangle

    for t_on, t_off in pulses:
        ax.add_patch(
            Rectangle(
                (-l0, t_on),
                2 * l0,
                t_off - t_on,
                fill=False,
                ec="tab:blue",
                lw=1.2,
                ls="--",
                zorder=5,
            )
        )


def kymograph_figure(
    image: Path | None,
    pixel_size_um: float | None,
    frame_interval_s: float | None,
    center_x: float | None,
    marks: pd.DataFrame,
    curves: pd.DataFrame,
    l0: float,
    pulses,
    title: str,
    fit: pd.DataFrame | None = None,
    time_axis: str | None = None,
    residuals: pd.DataFrame | None = None,
    meta: dict | None = None,
):
    """Kymograph (x: position along the fibre, y: time downwards) with paths overlaid.

    ``residuals`` (the fit's residual table) and ``meta`` (its metadata): a panel below shows
    the residuals of every path against time, with the error model's rho and the misfit
    test, so that structure the model does not describe is seen.

    ``fit``: the cell's parameter table; a panel on the right then lists what this cell's
    marking identifies (value and 95 % interval) and what it only bounds. ``time_axis``: the
    image axis along which time runs (the sheet's column); an image with time along x is
    shown transposed, so that time runs down as in every other kymograph figure.
    """
    import matplotlib.pyplot as plt

    rows = 2 if residuals is not None else 1
    heights = [4.2, 1.5][:rows]
    cols, widths = (2, [5.5, 4.0]) if fit is not None else (1, [5.5])
    fig = plt.figure(figsize=(sum(widths), 5.5 + 1.6 * (rows - 1)))
    grid = fig.add_gridspec(rows, cols, height_ratios=heights, width_ratios=widths)
    ax = fig.add_subplot(grid[0, 0])
    if fit is not None:
        side = fig.add_subplot(grid[:, 1])
        side.axis("off")
        side.text(
            0.0,
            1.0,
            identification_text(fit),
            va="top",
            ha="left",
            family="monospace",
            fontsize=6.5,
            transform=side.transAxes,
        )
    if residuals is not None:
        res_ax = fig.add_subplot(grid[1, 0])
        for _, g in residuals.groupby("path_id", sort=False):
            res_ax.plot(g.t_s, g.residual_um, "-o", ms=2, lw=0.6, alpha=0.7)
        residual_panel(res_ax, pulses, "residual (um)", meta)
        gone = _excluded(residuals)
        if len(gone):  # an excluded mark: drawn where it was marked, crossed
            ax.plot(gone.x_um, gone.t_s, "x", color="tab:orange", ms=7, mew=1.5, zorder=5,
                    label="excluded (outlier)")  # fmt: skip
    if image is not None and Path(image).is_file() and pixel_size_um and frame_interval_s:
        import tifffile

        img = tifffile.imread(image)
        if time_axis == "x":
            img = img.T
        w = img.shape[1]
        x0 = -(center_x or w / 2) * pixel_size_um
        extent = (x0, x0 + w * pixel_size_um, img.shape[0] * frame_interval_s, 0)
        ax.imshow(img, cmap="gray", extent=extent, aspect="auto", interpolation="nearest")
    else:
        ax.invert_yaxis()
    for _, g in curves.groupby("path_id"):
        ax.plot(g.x_um, g.t_s, color="gold", lw=1.0)
    ax.plot(marks.x_um, marks.t_s, "o", ms=2.5, mfc="none", mec="tab:red", mew=0.8)
    _activation(ax, l0, pulses)
    ax.set(xlabel="position along the fibre (um)", ylabel="time (s)", title=title)
    ax.plot([], [], color="gold", label="fitted paths")
    ax.plot([], [], "o", mfc="none", mec="tab:red", label="marked points")
    ax.plot([], [], ls="--", color="tab:blue", label="activation region and window")
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig


_SHORT = {"identifiable": "measured", "practically_non_identifiable": "bounded"}


def identification_text(fit: pd.DataFrame) -> str:
    """What a cell's data identify: the profiled quantities, value, 95 % interval, class."""
    rows = fit[(fit.kind == "combination") | fit.parameter.isin(["tau_act_s", "tau_rel_s"])]
    rows = rows[rows.identifiability != "fixed"]
    lines = ["what this marking identifies (95 %)", ""]
    for ident in ("identifiable", "practically_non_identifiable"):
        sel = rows[rows.identifiability == ident]
        if sel.empty:
            continue
        lines.append(f"{_SHORT[ident]}:")
        for r in sel.itertuples():
            lo = "0" if r.ci_low <= 0 else f"{r.ci_low:.3g}"
            hi = (
                "inf"
                if not pd.notna(r.ci_high) or r.ci_high == float("inf")
                else f"{r.ci_high:.3g}"
            )
            lines.append(f" {r.parameter[:30]:<30} {r.value:9.3g} [{lo}, {hi}]")
        lines.append("")
    return "\n".join(lines)


def residual_panel(ax, pulses, ylabel: str, meta: dict | None) -> None:
    """Zero line, light windows, and the fit's adequacy in the title of a residual panel."""
    ax.axhline(0.0, color="0.4", lw=0.8)
    for t_on, t_off in pulses:
        ax.axvspan(t_on, t_off, color="tab:blue", alpha=0.12, lw=0)
    ax.set(xlabel="time (s)", ylabel=ylabel)
    if meta:
        ax.set_title(adequacy_text(meta), fontsize=7, loc="left")


def adequacy_text(meta: dict) -> str:
    """The fit's status, error model and misfit test in one line."""
    rho = meta.get("rho", 0.0)
    p = meta.get("misfit_p", float("nan"))
    status = str(meta.get("status", "")).split(" (")[0]
    model = meta.get("error_model", "iid")
    return f"{status}; errors {model}, rho = {rho:.2f}; misfit test p = {p:.2g}"


def _excluded(residuals: pd.DataFrame | None) -> pd.DataFrame:
    """The rows of the points a fit left out as outliers (``excluded``; none in older
    residual tables)."""
    if residuals is None or "excluded" not in residuals:
        return pd.DataFrame()
    return residuals[residuals.excluded.astype(bool)]


def strain_energy_figure(
    trace: pd.DataFrame,
    curve: pd.DataFrame,
    pulses,
    title: str,
    residuals: pd.DataFrame | None = None,
    meta: dict | None = None,
):
    """The trace with its fit and, with ``residuals``, a residual panel below."""
    import matplotlib.pyplot as plt

    if residuals is None:
        fig, ax = plt.subplots(figsize=(6.5, 3.5))
    else:
        fig, (ax, res_ax) = plt.subplots(
            2, 1, figsize=(6.5, 5.0), sharex=True, gridspec_kw={"height_ratios": [3, 1.3]}
        )
        res_ax.plot(residuals.t_s, residuals.residual_pJ, ".", ms=2.5, color="0.3")
        residual_panel(res_ax, pulses, "residual (pJ)", meta)
    for t_on, t_off in pulses:
        ax.axvspan(t_on, t_off, color="tab:blue", alpha=0.15, lw=0)
    ax.plot(trace.t_s, trace.strain_energy_pJ, ".", ms=2.5, color="0.3", label="measured")
    ax.plot(curve.t_s, curve.strain_energy_pJ, color="tab:red", lw=1.3, label="fit")
    gone = _excluded(residuals)
    if len(gone):  # named in the status: drawn, marked, not fitted
        ax.plot(gone.t_s, gone.strain_energy_pJ, "x", color="tab:orange", ms=6, mew=1.5,
                label="excluded (outlier)")  # fmt: skip
    ax.set(xlabel="" if residuals is not None else "time (s)", ylabel="strain energy (pJ)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def stiffening_figure(
    marks: pd.DataFrame,
    own: pd.DataFrame,
    stiff: pd.DataFrame,
    wild: pd.DataFrame,
    rms: dict[str, float],
    l0: float,
    pulses,
    title: str,
):
    """Marked paths of a zyxin-null cell with its own fit and with wild-type parameters,
    E -> infinity (seed Suppl. Note Fig. 4)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 5.5))
    styles = [
        ("own fit", own, "gold", "-"),
        ("wild type", wild, "tab:green", ":"),
        ("wild type, E -> inf", stiff, "tab:purple", "--"),
    ]
    for label, cur, color, ls in styles:
        for i, (_, g) in enumerate(cur.groupby("path_id")):
            ax.plot(
                g.x_um,
                g.t_s,
                color=color,
                ls=ls,
                lw=1.1,
                label=f"{label} (rms {rms[label]:.2f} um)" if i == 0 else None,
            )
    ax.plot(
        marks.x_um,
        marks.t_s,
        "o",
        ms=2.5,
        mfc="none",
        mec="tab:red",
        mew=0.8,
        label="marked points",
    )
    _activation(ax, l0, pulses)
    ax.invert_yaxis()
    ax.set(xlabel="position along the fibre (um)", ylabel="time (s)", title=title)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig
