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
in pixels only. Formats and conventions: ``docs/inputs.md``.
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd

from rhofit.io.delimited import (
    SEPARATOR_NAMES,
    check_header,
    data_separator,
    detect_decimal,
    numbered_lines,
    parse_number,
    split_fields,
)
from rhofit.io.errors import InputError
from rhofit.io.tables import MAX_INPUT_BYTES, check_size, read_csv_checked, read_text_checked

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
# segmented, freehand and straight lines, and multi-points (clicked along a feature)
_LINE_TYPES = ("POLYLINE", "FREELINE", "LINE", "POINT")
_TYPE_NAMES = {
    "POLYGON": "polygon (an area)",
    "RECT": "rectangle",
    "OVAL": "oval",
    "FREEHAND": "freehand area",
    "TRACED": "traced (wand) area",
    "ANGLE": "angle",
    "NOROI": "placeholder (no ROI)",
    "UNKNOWN": "ROI of unknown type",
}
_SUBTYPE_NAMES = {"ARROW": "arrow", "ELLIPSE": "ellipse", "ROTATED_RECT": "rotated rectangle"}


class Conversion:
    """Image coordinates to µm and s: the sheet's units, centre, calibration and orientation."""

    def __init__(
        self,
        units: str,
        center_x: float,
        pixel_size_um: float | None,
        frame_interval_s: float | None,
        time_axis: str | None,
    ) -> None:
        if time_axis not in ("x", "y"):
            msg = f"time_axis must be x or y, got {time_axis!r}"
            raise ValueError(msg)
        self.units = units
        self.center = center_x
        self.px = pixel_size_um
        self.dt = frame_interval_s
        self.time_axis = time_axis

    @property
    def position_axis(self) -> str:
        return "x" if self.time_axis == "y" else "y"

    def __call__(self, first, second) -> tuple[np.ndarray, np.ndarray]:
        """(x_um, t_s) of the image coordinates (first = X, second = Y)."""
        a = np.asarray(first, dtype=float)
        b = np.asarray(second, dtype=float)
        pos, tim = (a, b) if self.time_axis == "y" else (b, a)
        if self.units == "pixel":
            return (pos - self.center) * self.px, tim * self.dt
        return pos - self.center, tim

    def hint(self) -> str:
        """How positions and times came about, for messages about their range."""
        p, t = self.position_axis, self.time_axis
        if self.units == "pixel":
            how = (
                f"x_um = ({p} - center_x {self.center:g}) * pixel_size_um {self.px:g}, "
                f"t_s = {t} * frame_interval_s {self.dt:g}"
            )
        else:
            how = f"calibrated: x_um = {p} - center_x {self.center:g}, t_s = {t}"
        return (
            f" [from ImageJ coordinates, time along {t}: {how}; are coord_units, center_x, "
            "pixel_size_um, frame_interval_s and time_axis right?]"
        )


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


def _conversion(path: Path, units, center_x, pixel_size_um, frame_interval_s, time_axis):
    if time_axis not in ("x", "y"):
        raise InputError(
            path,
            f"time_axis must be x or y (the image axis along which time runs), got {time_axis!r}",
        )
    return Conversion(units, center_x, pixel_size_um, frame_interval_s, time_axis)


# --- ImageJ ROIs ------------------------------------------------------------------------------


def _is_macos_metadata(name: str) -> bool:
    base = name.rsplit("/", 1)[-1]
    return name.startswith("__MACOSX/") or base.startswith("._") or base == ".DS_Store"


def roi_entries(path: Path, notes: list[str] | None = None) -> list[tuple[str, bytes]]:
    """(entry name, bytes) of every ROI of a ``.roi`` file or an ROI Manager zip.

    As Fiji does, a zip's entries that are not ``*.roi`` files are skipped, and so is the
    metadata macOS adds when it zips (``__MACOSX/``, ``._*``, ``.DS_Store``); what was
    skipped is said in ``notes`` (``rhofit check-inputs`` prints it).
    """
    check_size(path)
    if path.suffix.lower() == ".roi":
        return [(path.name, path.read_bytes())]
    try:
        zf = zipfile.ZipFile(path)
    except Exception as exc:  # noqa: BLE001 - BadZipFile, NotImplementedError, ...: bad input
        raise InputError(path, f"not an ImageJ ROI zip (not a zip file: {exc})") from None
    entries, macos, other = [], [], []
    with zf:
        for info in zf.infolist():
            name = info.filename
            if info.is_dir():
                continue
            if _is_macos_metadata(name):
                macos.append(name)
                continue
            if not name.lower().endswith(".roi"):
                other.append(name)
                continue
            if info.file_size > MAX_INPUT_BYTES:
                raise InputError(path, f"entry {name} is {info.file_size} bytes: not an ROI")
            try:
                entries.append((name, zf.read(info)))
            except Exception as exc:  # noqa: BLE001 - a damaged zip: any failure is bad input
                raise InputError(path, f"entry {name}: cannot be read ({exc})") from None
    if notes is not None and macos:
        notes.append(
            f"{path.name}: skipped {len(macos)} macOS metadata entr"
            f"{'y' if len(macos) == 1 else 'ies'} ({', '.join(macos[:3])}"
            f"{', ...' if len(macos) > 3 else ''}), as Fiji does"
        )
    if notes is not None and other:
        notes.append(f"{path.name}: skipped entries that are not .roi files: {', '.join(other)}")
    if not entries:
        skipped = f" (skipped: {', '.join((macos + other)[:5])})" if macos or other else ""
        raise InputError(path, f"no ROI (.roi entry) in the zip{skipped}")
    return entries


def _decode(path: Path, i: int, entry: str, blob: bytes):
    import roifile

    try:
        return roifile.ImagejRoi.frombytes(blob)
    except Exception as exc:  # noqa: BLE001 - an undocumented binary format: bad input
        raise InputError(
            path, f"not an ImageJ ROI ({type(exc).__name__}: {exc})", f"entry {i} ({entry})"
        ) from None


def _check_kind(path: Path, name: str, i: int, roi) -> None:
    kind = roi.roitype.name
    sub = getattr(roi.subtype, "name", "UNDEFINED")
    where = f"ROI {name} (entry {i})"
    if kind not in _LINE_TYPES:
        what = _TYPE_NAMES.get(kind, kind.lower())
        composite = " (composite)" if getattr(roi, "shape_roi_size", 0) else ""
        raise InputError(
            path,
            f"is a {what}{composite} ROI, not a line: mark each path as a segmented line "
            "(or a freehand line or multi-point)",
            where,
        )
    if sub in _SUBTYPE_NAMES:
        raise InputError(
            path,
            f"is an {_SUBTYPE_NAMES[sub]} ROI, not a path: mark each path as a segmented line",
            where,
        )


def read_roi_paths(
    path: Path,
    units: str,
    center_x: float,
    pixel_size_um: float | None = None,
    frame_interval_s: float | None = None,
    time_axis: str | None = None,
    notes: list[str] | None = None,
) -> pd.DataFrame:
    """Path ROIs (segmented lines, ...) from an ImageJ ``.roi`` or ``RoiSet.zip``, in pixels."""
    if units != "pixel":
        raise InputError(
            path,
            f"coord_units = {units}: ImageJ ROI files store pixel coordinates whatever the "
            "image's calibration; read them with coord_units = pixel, pixel_size_um and "
            "frame_interval_s",
        )
    conv = _conversion(path, units, center_x, pixel_size_um, frame_interval_s, time_axis)
    frames, seen = [], {}
    for i, (entry, blob) in enumerate(roi_entries(path, notes), start=1):
        roi = _decode(path, i, entry, blob)
        name = roi.name or Path(entry).stem
        _check_kind(path, name, i, roi)
        if name in seen:
            raise InputError(
                path,
                f"two ROIs are named {name!r} (entries {seen[name]} and {i}): each path needs "
                "its own name (rename one in the ROI Manager)",
                f"ROI {name} (entry {i})",
            )
        seen[name] = i
        try:
            xy = np.asarray(roi.coordinates(), dtype=float).reshape(-1, 2)
        except Exception as exc:  # noqa: BLE001 - as above: a damaged entry
            raise InputError(
                path, f"unreadable coordinates ({exc})", f"ROI {name} (entry {i})"
            ) from None
        if not np.all(np.isfinite(xy)):
            raise InputError(path, "coordinates are not finite", f"ROI {name} (entry {i})")
        xu, ts = conv(xy[:, 0], xy[:, 1])
        if len(ts) >= 2 and np.all(np.diff(ts) < 0):
            xu, ts = xu[::-1], ts[::-1]  # drawn against time: the drawing direction is free
        frames.append(
            pd.DataFrame(
                {"path_id": str(name), "t_s": ts, "x_um": xu, "line": f"ROI {name} (entry {i})"}
            )
        )
    return pd.concat(frames, ignore_index=True)


# --- ImageJ XY coordinates ------------------------------------------------------------------


def _is_number(text: str) -> bool:
    try:
        parse_number(text, "," if "," in text else ".")
    except ValueError:
        return False
    return True


def _xy_columns(path: Path, n: int, fields: list[str], sep: str) -> tuple[int, int, int]:
    """(index of X, index of Y, width) from a header line (a Fiji Results table's)."""
    # a Results table's first column (the row number) has no name
    names = check_header(path, n, fields, sep, unnamed_first=True)
    upper = [h.upper() for h in names]
    if "X" not in upper or "Y" not in upper:
        shown = ", ".join(h or "''" for h in names)
        raise InputError(
            path,
            f"the header ({shown}) names no X and Y columns: "
            "expected ImageJ XY coordinates (two numbers per line) or a Results table with "
            "X and Y",
            n,
        )
    for axis in ("X", "Y"):
        if upper.count(axis) > 1:
            both = [h for h in names if h.upper() == axis]
            raise InputError(
                path, f"the header has {' and '.join(both)}: which is {axis} cannot be told", n
            )
    return upper.index("X"), upper.index("Y"), len(names)


def _xy_layout(path: Path, lines: list[tuple[int, str]]):
    """Separator, (X, Y, width) and the data lines of an XY file."""
    first_n, first = lines[0]
    sep = data_separator([ln for _, ln in lines])
    fields = split_fields(path, first, sep, first_n)
    if not all(_is_number(f) for f in fields if f.strip()) or not fields[0].strip():
        return sep, _xy_columns(path, first_n, fields, sep), lines[1:]
    width = len(fields)
    if width != 2:
        where = f"{width} {SEPARATOR_NAMES[sep]}-separated fields"
        if sep == "," and width == 4:
            why = "decimal commas in a comma-separated file cannot be read; save with tabs"
        elif width > 2:
            why = (
                "which are X and Y cannot be told (a Fiji Results table saved without its "
                "header? keep the header line with X and Y)"
            )
        else:
            why = "expected two numbers X Y per line"
        raise InputError(path, f"{where}: {why}", first_n)
    return sep, (0, 1, 2), lines


def _xy_blocks(path: Path, text: str) -> tuple[list[list[tuple[int, str, str]]], str, str]:
    """Blocks of (line, X, Y) text separated by blank lines, the separator and decimal mark."""
    raw = text.splitlines()
    numbered = numbered_lines(text)
    while numbered and numbered[0][1].lstrip().startswith("#"):  # comments at the top
        numbered.pop(0)
    if not numbered:
        raise InputError(path, "no coordinates in the file")
    sep, (ix, iy, width), data = _xy_layout(path, numbered)
    start = data[0][0] if data else len(raw) + 1
    blocks: list[list[tuple[int, str, str]]] = [[]]
    for n in range(start, len(raw) + 1):
        line = raw[n - 1]
        if not line.strip():
            if blocks[-1]:
                blocks.append([])
            continue
        if line.lstrip().startswith("#"):
            raise InputError(
                path,
                "line starts with '#' below the first coordinates: comments are allowed "
                "only at the top of the file; delete the line to leave it out",
                n,
            )
        fields = split_fields(path, line, sep, n)
        while len(fields) > width and not fields[-1].strip():
            fields.pop()
        if len(fields) != width:
            raise InputError(
                path,
                f"{len(fields)} {SEPARATOR_NAMES[sep]}-separated fields, expected {width} "
                f"as on the file's first line: {line.strip()!r}",
                n,
            )
        blocks[-1].append((n, fields[ix], fields[iy]))
    blocks = [b for b in blocks if b]
    if not blocks:
        raise InputError(path, "no coordinates in the file")
    cells = [(n, c) for b in blocks for n, x, y in b for c in (x, y)]
    decimal = detect_decimal(path, sep, cells)
    return blocks, sep, decimal


def _xy_number(path: Path, n: int, text: str, decimal: str) -> float:
    try:
        value = parse_number(text, decimal)
    except ValueError:
        raise InputError(path, f"{text.strip()!r} is not a number (expected X Y)", n) from None
    if not math.isfinite(value):
        raise InputError(path, f"not a finite number: {text.strip()!r}", n)
    return value


def read_xy_text(
    path: Path,
    units: str,
    center_x: float,
    pixel_size_um: float | None = None,
    frame_interval_s: float | None = None,
    time_axis: str | None = None,
    notes: list[str] | None = None,
) -> pd.DataFrame:
    """ImageJ "XY Coordinates" text (or a Results table with X, Y); blank lines separate paths.

    Separator (tab, comma, semicolon, blanks) and decimal mark (point, or comma when the
    separator is not a comma) are detected.
    """
    conv = _conversion(path, units, center_x, pixel_size_um, frame_interval_s, time_axis)
    blocks, sep, decimal = _xy_blocks(path, read_text_checked(path))
    frames = []
    for i, block in enumerate(blocks, start=1):
        ln = np.array([n for n, _, _ in block])
        x = np.array([_xy_number(path, n, v, decimal) for n, v, _ in block])
        y = np.array([_xy_number(path, n, v, decimal) for n, _, v in block])
        xu, ts = conv(x, y)
        pid = path.stem if len(blocks) == 1 else f"{path.stem}_{i}"
        frames.append(pd.DataFrame({"path_id": pid, "t_s": ts, "x_um": xu, "line": ln}))
    if notes is not None:
        if decimal == "," or sep != "\t":
            notes.append(
                f"{path.name}: read as {SEPARATOR_NAMES[sep]}-separated, decimal "
                f"{'comma' if decimal == ',' else 'point'}"
            )
    return pd.concat(frames, ignore_index=True)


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
        hint = _conversion(path, units, center_x, pixel_size_um, frame_interval_s, time_axis)
        hint = hint.hint()
    else:
        df = read_csv_checked(path, {"path_id": str, "t_s": float, "x_um": float})
    df = check_paths(df, path, L_um, hint)
    return df[["path_id", "t_s", "x_um", "line"]].reset_index(drop=True)
