"""ImageJ ROIs (``.roi``, ``RoiSet.zip`` from the ROI Manager) as marked paths, in pixels.

ImageJ ROI files store pixel coordinates whatever the image's calibration, so ROIs are read
with ``coord_units = pixel`` only. Accepted: segmented, freehand and straight lines and
multi-points; every other type is refused, naming the entry. Names are unique (each is a
path id). In a zip, entries that are not ``.roi`` files and macOS metadata are skipped, as
Fiji does, and said in ``notes``.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pandas as pd

from rhofit.io.errors import InputError
from rhofit.io.imagej import conversion
from rhofit.io.tables import MAX_INPUT_BYTES, check_size, read_bytes_checked

__all__ = ["read_roi_paths", "roi_entries"]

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


def _is_macos_metadata(name: str) -> bool:
    base = name.rsplit("/", 1)[-1]
    return name.startswith("__MACOSX/") or base.startswith("._") or base == ".DS_Store"


def roi_entries(path: Path, notes: list[str] | None = None) -> list[tuple[str, bytes]]:
    """(entry name, bytes) of every ROI of a ``.roi`` file or an ROI Manager zip.

    As Fiji does, a zip's entries that are not ``*.roi`` files are skipped, and so is the
    metadata macOS adds when it zips (``__MACOSX/``, ``._*``, ``.DS_Store``); what was
    skipped is said in ``notes`` (``rhofit check-inputs`` prints it).
    """
    if path.suffix.lower() == ".roi":
        return [(path.name, read_bytes_checked(path))]
    check_size(path)
    try:
        zf = zipfile.ZipFile(path)
    except Exception as exc:  # noqa: BLE001 - BadZipFile, NotImplementedError, ...: bad input
        raise InputError(path, f"not an ImageJ ROI zip (not a zip file: {exc})") from None
    entries, macos, other = [], [], []
    with zf:
        for k, info in enumerate(zf.infolist(), start=1):
            name = info.filename
            if not name:  # a damaged central directory (ZipInfo.is_dir would fail on it)
                raise InputError(path, f"entry {k} of the zip has no name: a damaged zip")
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
    conv = conversion(path, units, center_x, pixel_size_um, frame_interval_s, time_axis)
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
        if not len(xy):  # it would vanish from the table without a word
            raise InputError(
                path,
                "has no points (an empty ROI): delete it in the ROI Manager or mark its path",
                f"ROI {name} (entry {i})",
            )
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
