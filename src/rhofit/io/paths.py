"""Hand-marked kymograph paths: tidy CSV, ImageJ ROIs and ImageJ "XY Coordinates" text.

Every reader returns one tidy table ``path_id, t_s, x_um`` (x signed, from the centre of the
activation region along the fibre), with one ``line`` column naming where each point came
from (CSV and text: the line; ROIs: the entry). Units are converted here, once. With the
image's time axis ``time_axis`` (``y``: one row per frame, as KymographBuilder draws it;
``x``: time runs horizontally) the position coordinate ``p`` is the other one, and

* pixel coordinates: ``x_um = (p - center_x) * pixel_size_um``,
  ``t_s = (time coordinate) * frame_interval_s`` (ImageJ's integer coordinate of row r is r);
* calibrated coordinates (XY text only): ``x_um = p - center_x`` (µm), ``t_s`` = the time
  coordinate (s).

ImageJ ROI files store pixel coordinates whatever the image's calibration, so ROIs are read
in pixels only (:mod:`rhofit.io.roi`); XY text in :mod:`rhofit.io.xytext`; the conversion in
:mod:`rhofit.io.imagej`. Formats and conventions: ``docs/inputs.md``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from rhofit.io.errors import InputError
from rhofit.io.imagej import Conversion, conversion
from rhofit.io.roi import read_roi_paths, roi_entries
from rhofit.io.tables import read_csv_checked
from rhofit.io.xytext import read_xy_text

__all__ = [
    "read_paths",
    "read_roi_paths",
    "read_xy_text",
    "check_paths",
    "roi_entries",
    "PATH_COLUMNS",
    "Conversion",
]

PATH_COLUMNS = ("path_id", "t_s", "x_um")
MIN_POINTS = 3


def check_paths(
    df: pd.DataFrame, source: Path, L_um: float | None = None, hint: str = ""
) -> pd.DataFrame:
    """Validate a tidy path table: >= 3 points, increasing time, t >= 0, |x| <= L."""
    for pid, grp in df.groupby("path_id", sort=False):
        if len(grp) < MIN_POINTS:
            raise InputError(
                source,
                f"path {pid!r} has {len(grp)} point(s); at least {MIN_POINTS} are needed",
                grp["line"].iloc[0],
            )
        dt = np.diff(grp["t_s"].to_numpy())
        if np.any(dt <= 0):
            i = int(np.argmax(dt <= 0)) + 1
            raise InputError(
                source,
                f"path {pid!r}: time does not increase "
                f"(t_s = {grp['t_s'].iloc[i]:g} after {grp['t_s'].iloc[i - 1]:g}){hint}",
                grp["line"].iloc[i],
            )
    if (df["t_s"] < 0).any():
        row = df[df["t_s"] < 0].iloc[0]
        raise InputError(
            source,
            f"t_s = {row.t_s:g} is before the start of the record (t = 0){hint}",
            row.line,
        )
    if L_um is not None:
        bad = df[df["x_um"].abs() > L_um]
        if len(bad):
            row = bad.iloc[0]
            raise InputError(
                source,
                f"path {row.path_id!r}: x_um = {row.x_um:g} lies outside +-L_um = +-{L_um:g}{hint}",
                row.line,
            )
    return df


def read_paths(
    path: str | Path,
    L_um: float | None = None,
    units: str | None = None,
    center_x: float | None = None,
    pixel_size_um: float | None = None,
    frame_interval_s: float | None = None,
    time_axis: str | None = None,
    notes: list[str] | None = None,
) -> pd.DataFrame:
    """Read and validate marked paths from a CSV, ``.roi``, ``.zip`` or ``.txt`` file.

    ImageJ inputs need ``units``, ``center_x`` and ``time_axis`` (and, in pixels,
    ``pixel_size_um`` and ``frame_interval_s``). ``notes`` collects what a person should
    know though nothing is wrong (skipped zip entries, the separator and decimal mark read).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    hint = ""
    if suffix in (".roi", ".zip", ".txt"):
        if units is None or center_x is None or time_axis is None:
            raise InputError(path, "ImageJ input needs coord_units, center_x and time_axis")
        if units == "pixel" and not (pixel_size_um and frame_interval_s):
            raise InputError(
                path, "ImageJ input in pixels needs pixel_size_um and frame_interval_s"
            )
        reader = read_roi_paths if suffix in (".roi", ".zip") else read_xy_text
        df = reader(path, units, center_x, pixel_size_um, frame_interval_s, time_axis, notes)
        hint = conversion(path, units, center_x, pixel_size_um, frame_interval_s, time_axis)
        hint = hint.hint()
    else:
        df = read_csv_checked(path, {"path_id": str, "t_s": float, "x_um": float})
    df = check_paths(df, path, L_um, hint)
    return df[["path_id", "t_s", "x_um", "line"]].reset_index(drop=True)
