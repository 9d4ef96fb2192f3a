"""Hand-marked kymograph paths: tidy CSV, ImageJ ROIs and ImageJ "XY Coordinates" text.

Every reader returns one tidy table ``path_id, t_s, x_um`` (x signed, from the centre of the
activation region along the fibre), with one ``line`` column naming where each point came
from (CSV and text: the line; ROIs: the entry). Units are converted here, once:

* pixel coordinates: ``x_um = (x - center_x) * pixel_size_um``, ``t_s = y * frame_interval_s``
  (a kymograph from KymographBuilder has position along x and one frame per row along y;
  ImageJ's integer coordinate of row r is y = r);
* calibrated coordinates: ``x_um = x - center_x`` (µm), ``t_s = y`` (s).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from rhofit.io.errors import InputError
from rhofit.io.tables import check_size, read_csv_checked, read_text_checked

__all__ = ["read_paths", "read_roi_paths", "read_xy_text", "check_paths", "PATH_COLUMNS"]

PATH_COLUMNS = ("path_id", "t_s", "x_um")
MIN_POINTS = 3
_LINE_TYPES = ("POLYLINE", "FREELINE", "LINE", "POINT", "ANGLE")


def check_paths(df: pd.DataFrame, source: Path, L_um: float | None = None) -> pd.DataFrame:
    """Validate a tidy path table: >= 3 points, increasing time, |x| <= L."""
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
                f"(t_s = {grp['t_s'].iloc[i]:g} after {grp['t_s'].iloc[i - 1]:g})",
                grp["line"].iloc[i],
            )
    if (df["t_s"] < 0).any():
        row = df[df["t_s"] < 0].iloc[0]
        raise InputError(
            source, f"t_s = {row.t_s:g} is before the start of the record (t = 0)", row.line
        )
    if L_um is not None:
        bad = df[df["x_um"].abs() > L_um]
        if len(bad):
            row = bad.iloc[0]
            raise InputError(
                source,
                f"path {row.path_id!r}: x_um = {row.x_um:g} lies outside +-L_um = +-{L_um:g}",
                row.line,
            )
    return df


def _convert(x, y, units, center_x, pixel_size_um, frame_interval_s):
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if units == "pixel":
        return (x - center_x) * pixel_size_um, y * frame_interval_s
    return x - center_x, y


def read_roi_paths(
    path: Path,
    units: str,
    center_x: float,
    pixel_size_um: float | None = None,
    frame_interval_s: float | None = None,
) -> pd.DataFrame:
    """Segmented-line ROIs from an ImageJ ``.roi`` or ``RoiSet.zip``."""
    import roifile

    check_size(path)
    try:
        rois = roifile.roiread(path)
    except Exception as exc:  # an undocumented binary format: any parser failure is bad input
        raise InputError(path, f"not an ImageJ ROI file ({type(exc).__name__}: {exc})") from None
    if not isinstance(rois, list):
        rois = [rois]
    if not rois:
        raise InputError(path, "no ROI in the file")
    frames = []
    for i, roi in enumerate(rois, start=1):
        name = roi.name or f"{path.stem}_{i}"
        kind = roi.roitype.name
        if kind not in _LINE_TYPES:
            raise InputError(
                path, f"ROI {name!r} (entry {i}) is a {kind}; mark each path as a segmented line"
            )
        try:
            xy = np.asarray(roi.coordinates(), dtype=float).reshape(-1, 2)
        except Exception as exc:  # noqa: BLE001 - as above: a damaged entry
            raise InputError(
                path, f"ROI {name!r} (entry {i}): unreadable coordinates ({exc})"
            ) from None
        if not np.all(np.isfinite(xy)):
            raise InputError(path, f"ROI {name!r} (entry {i}): coordinates are not finite")
        xu, ts = _convert(xy[:, 0], xy[:, 1], units, center_x, pixel_size_um, frame_interval_s)
        if len(ts) >= 2 and np.all(np.diff(ts) < 0):
            xu, ts = xu[::-1], ts[::-1]  # drawn bottom to top: the drawing direction is free
        frames.append(
            pd.DataFrame(
                {"path_id": str(name), "t_s": ts, "x_um": xu, "line": f"ROI {name} (entry {i})"}
            )
        )
    return pd.concat(frames, ignore_index=True)


def read_xy_text(
    path: Path,
    units: str,
    center_x: float,
    pixel_size_um: float | None = None,
    frame_interval_s: float | None = None,
) -> pd.DataFrame:
    """ImageJ "XY Coordinates" text: two numeric columns; blank lines separate paths."""
    lines = read_text_checked(path).splitlines()
    blocks: list[list[tuple[int, float, float]]] = [[]]
    for n, raw in enumerate(lines, start=1):
        text = raw.strip()
        if not text:
            if blocks[-1]:
                blocks.append([])
            continue
        parts = text.replace(",", " ").split()
        if n == 1 and [p.upper() for p in parts[:2]] == ["X", "Y"]:
            continue  # column headers
        if len(parts) < 2:
            raise InputError(path, f"expected two numbers X Y, got {text!r}", n)
        try:
            x, y = float(parts[0]), float(parts[1])
        except ValueError:
            raise InputError(path, f"expected two numbers X Y, got {text!r}", n) from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise InputError(path, f"not a finite number: {text!r}", n)
        blocks[-1].append((n, x, y))
    blocks = [b for b in blocks if b]
    if not blocks:
        raise InputError(path, "no coordinates in the file")
    frames = []
    for i, block in enumerate(blocks, start=1):
        ln, x, y = (np.array(v) for v in zip(*block, strict=True))
        xu, ts = _convert(x, y, units, center_x, pixel_size_um, frame_interval_s)
        pid = path.stem if len(blocks) == 1 else f"{path.stem}_{i}"
        frames.append(pd.DataFrame({"path_id": pid, "t_s": ts, "x_um": xu, "line": ln}))
    return pd.concat(frames, ignore_index=True)


def read_paths(
    path: str | Path,
    L_um: float | None = None,
    units: str | None = None,
    center_x: float | None = None,
    pixel_size_um: float | None = None,
    frame_interval_s: float | None = None,
) -> pd.DataFrame:
    """Read and validate marked paths from a CSV, ``.roi``, ``.zip`` or ``.txt`` file."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (".roi", ".zip", ".txt"):
        if units is None or center_x is None:
            raise InputError(path, "ImageJ input needs coord_units and center_x")
        reader = read_roi_paths if suffix in (".roi", ".zip") else read_xy_text
        df = reader(path, units, center_x, pixel_size_um, frame_interval_s)
    else:
        df = read_csv_checked(path, {"path_id": str, "t_s": float, "x_um": float})
    df = check_paths(df, path, L_um)
    return df[["path_id", "t_s", "x_um", "line"]].reset_index(drop=True)
