"""ImageJ coordinates to µm and s: the sheet's units, centre, calibration and orientation.

With the image's time axis ``time_axis`` (``y``: one row per frame, as KymographBuilder draws
it; ``x``: time runs horizontally) the position coordinate ``p`` is the other one, and

* pixel coordinates: ``x_um = (p - center_x) * pixel_size_um``,
  ``t_s = (time coordinate) * frame_interval_s`` (ImageJ's integer coordinate of row r is r);
* calibrated coordinates (XY text only): ``x_um = p - center_x`` (µm), ``t_s`` = the time
  coordinate (s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rhofit.io.errors import InputError

__all__ = ["Conversion", "conversion"]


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


def conversion(path: Path, units, center_x, pixel_size_um, frame_interval_s, time_axis):
    if time_axis not in ("x", "y"):
        raise InputError(
            path,
            f"time_axis must be x or y (the image axis along which time runs), got {time_axis!r}",
        )
    """The :class:`Conversion` of a file; InputError if ``time_axis`` is not x or y."""
    return Conversion(units, center_x, pixel_size_um, frame_interval_s, time_axis)
