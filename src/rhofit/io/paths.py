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
    """Validate a tidy path table: >= 3 points, increasing time, t >= 0, |x| <= L; each
    path's points in one block of rows.

    Vectorised over the paths (a table of 600,000 paths is checked in seconds); the first
    path, in the order of the file, with a problem is the one named.
    """
    if df.empty:
        return df
    codes, uniques = pd.factorize(df["path_id"], sort=False)  # in order of first appearance
    t = df["t_s"].to_numpy(dtype=float)
    lines = df["line"].to_numpy()
    n_paths = uniques.size
    sizes = np.bincount(codes, minlength=n_paths)
    first_row = np.full(n_paths, df.shape[0])
    np.minimum.at(first_row, codes, np.arange(codes.size))
    if (codes < 0).any():  # pragma: no cover - the readers give every row an id
        raise InputError(source, "a point has no path_id", lines[int(np.argmax(codes < 0))])
    order = np.argsort(codes, kind="stable")  # each path's rows, in file order
    same = codes[order][1:] == codes[order][:-1]
    back = np.flatnonzero(same & (np.diff(t[order]) <= 0))
    # the first path, in the file's order, that is too short or goes back in time (a
    # path's own size first, as it is checked first)
    short = np.flatnonzero(sizes < MIN_POINTS)
    k_short = short[0] if short.size else n_paths
    k_back = codes[order][back + 1].min() if back.size else n_paths
    k_again = _used_again(codes, t, n_paths)
    if k_again < min(k_short, k_back):  # a path of two that a reused id merged
        _raise_used_again(source, codes, uniques, lines, k_again)
    if k_short < n_paths and k_short <= k_back:
        raise InputError(
            source,
            f"path {uniques[k_short]!r} has {sizes[k_short]} point(s); at least {MIN_POINTS} "
            "are needed",
            lines[first_row[k_short]],
        )
    if k_back < n_paths:
        i = back[np.argmax(codes[order][back + 1] == k_back)] + 1  # its first such row
        r_now, r_before = order[i], order[i - 1]
        raise InputError(
            source,
            f"path {uniques[k_back]!r}: time does not increase "
            f"(t_s = {t[r_now]:g} after {t[r_before]:g}){hint}",
            lines[r_now],
        )
    if (t < 0).any():
        row = df[df["t_s"] < 0].iloc[0]
        raise InputError(
            source,
            f"t_s = {row.t_s:g} is before the start of the record (t = 0){hint}",
            row.line,
        )
    if L_um is not None:
        bad_x = df[df["x_um"].abs() > L_um]
        if len(bad_x):
            row = bad_x.iloc[0]
            raise InputError(
                source,
                f"path {row.path_id!r}: x_um = {row.x_um:g} lies outside +-L_um = +-{L_um:g}{hint}",
                row.line,
            )
    return df


def _runs(codes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The runs of equal ids: first row, length and id of each."""
    starts = np.flatnonzero(np.r_[True, codes[1:] != codes[:-1]])
    return starts, np.diff(np.r_[starts, codes.size]), codes[starts]


def _used_again(codes: np.ndarray, t: np.ndarray, n_paths: int) -> int:
    """The first path (in file order) whose rows come in two or more blocks of several rows
    each, with other paths between, in a table not sorted by time: an id used again for
    another path, which would merge the two (n_paths if none). A table whose times never
    decrease from row to row is one sorted by time, where a path's rows are apart as its
    marks are; a single row marked again under an old id cannot be told from either."""
    if codes.size < 2 or (np.diff(t) >= 0).all():
        return n_paths
    _, run_len, run_code = _runs(codes)
    runs = np.bincount(run_code, minlength=n_paths)
    long_runs = np.bincount(run_code, weights=run_len > 1, minlength=n_paths)
    again = np.flatnonzero((runs > 1) & (long_runs == runs))
    return int(again[0]) if again.size else n_paths


def _raise_used_again(source: Path, codes, uniques, lines, k: int) -> None:
    starts, _, run_code = _runs(codes)
    first, second = starts[run_code == k][:2]
    raise InputError(
        source,
        f"path {uniques[k]!r} has points on lines {lines[first]}... and again from line "
        f"{lines[second]}, with other paths between: one id for two paths? Give each path "
        "its own path_id (or keep a path's points together)",
        lines[second],
    )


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
