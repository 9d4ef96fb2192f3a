"""A kymograph TIFF's own calibration, to cross-check the sheet's (and its orientation).

ImageJ stores the calibration of a TIFF in its resolution tags (pixels per unit along x and
y) and in its description (``unit``, ``yunit``, ``finterval``). A kymograph made by
KymographBuilder has position along x (µm per pixel) and one frame per row along y (s per
row); one with time along x has the two swapped. Only the header is read, never the pixels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from rhofit.io.errors import InputError
from rhofit.io.tables import check_size

__all__ = ["ImageCalibration", "read_calibration", "TIFF_SUFFIXES"]

TIFF_SUFFIXES = (".tif", ".tiff")
_LENGTH_UM = {
    "um": 1.0,
    "µm": 1.0,
    "μm": 1.0,
    "\\u00b5m": 1.0,
    "micron": 1.0,
    "microns": 1.0,
    "micrometer": 1.0,
    "nm": 1e-3,
    "mm": 1e3,
}
_TIME_S = {
    "s": 1.0,
    "sec": 1.0,
    "second": 1.0,
    "seconds": 1.0,
    "ms": 1e-3,
    "msec": 1e-3,
    "min": 60.0,
    "minute": 60.0,
    "minutes": 60.0,
    "h": 3600.0,
    "hr": 3600.0,
    "hour": 3600.0,
}


@dataclass(frozen=True)
class AxisCalibration:
    """The size of one pixel along an axis, in µm (``kind = "length"``) or s (``"time"``)."""

    step: float
    kind: str
    unit: str

    def describe(self) -> str:
        what = "um per pixel" if self.kind == "length" else "s per pixel"
        return f"{self.step:.6g} {what} (unit {self.unit!r})"


@dataclass(frozen=True)
class ImageCalibration:
    """Shape ``(rows along y, columns along x)`` and the calibration of each axis, if any."""

    path: Path
    shape: tuple[int, int]
    x: AxisCalibration | None
    y: AxisCalibration | None
    frame_interval_s: float | None

    def axis(self, name: str) -> AxisCalibration | None:
        return self.x if name == "x" else self.y

    def extent(self, name: str) -> int:
        """Pixels along axis ``x`` (columns) or ``y`` (rows)."""
        return self.shape[1] if name == "x" else self.shape[0]


def _axis(resolution, unit: str | None) -> AxisCalibration | None:
    if resolution is None or not unit:
        return None
    try:
        num, den = resolution
        per_unit = float(num) / float(den)
    except (TypeError, ValueError, ZeroDivisionError):
        return None
    if not (math.isfinite(per_unit) and per_unit > 0):
        return None
    key = unit.strip().lower()
    if key in _LENGTH_UM:
        return AxisCalibration(_LENGTH_UM[key] / per_unit, "length", unit)
    if key in _TIME_S:
        return AxisCalibration(_TIME_S[key] / per_unit, "time", unit)
    return None  # "pixel", "inch" (a DPI of an uncalibrated image), ...


def read_calibration(path: str | Path) -> ImageCalibration:
    """The calibration of an (ImageJ) TIFF's first image; InputError if it is no TIFF."""
    import tifffile

    path = Path(path)
    if not path.exists():
        raise InputError(path, "file not found (the sheet's image column)")
    check_size(path, max_bytes=None)  # a regular file (tifffile reads the pages it needs)
    try:
        with tifffile.TiffFile(path) as tif:
            page = tif.pages.first
            shape = tuple(int(v) for v in page.shape[:2])
            tags = page.tags
            xres = tags["XResolution"].value if "XResolution" in tags else None
            yres = tags["YResolution"].value if "YResolution" in tags else None
            meta = tif.imagej_metadata or {}
    except Exception as exc:  # noqa: BLE001 - whatever tifffile raises, it is no TIFF we read
        raise InputError(path, f"not a TIFF image ({type(exc).__name__}: {exc})") from None
    unit = meta.get("unit")
    unit = str(unit) if unit is not None else None
    yunit = str(meta.get("yunit", unit)) if unit is not None or "yunit" in meta else None
    interval = meta.get("finterval")
    tunit = str(meta.get("tunit", "s")).lower()
    frame = None
    if interval is not None and tunit in _TIME_S:
        try:
            frame = float(interval) * _TIME_S[tunit]
        except (TypeError, ValueError):
            frame = None
    return ImageCalibration(path, shape, _axis(xres, unit), _axis(yres, yunit), frame)
