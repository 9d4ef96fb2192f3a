"""A cell's data, read according to its sheet row, with the checks that need both.

Errors (:class:`InputError`): a pulse that ends after the record or before its first sample,
an image whose own calibration or orientation contradicts the sheet, image coordinates that
lie outside the image. Warnings (printed by ``rhofit check-inputs``, nothing refused): no
mark before the light goes on, the light off within the first tenth of the record, a path
shorter than a third of the record, XY paths that follow each other in time; notes: what a
reader skipped or how it read a file.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from rhofit.fit.record import CellRecord
from rhofit.io.energy import read_strain_energy
from rhofit.io.errors import InputError
from rhofit.io.image import TIFF_SUFFIXES, ImageCalibration, read_calibration
from rhofit.io.imagej import Conversion
from rhofit.io.paths import read_paths
from rhofit.io.sheet import Cell
from rhofit.io.tables import check_size

__all__ = ["CellData", "read_cell_data", "describe", "cell_warnings"]

#: relative tolerance of a calibration cross-check (ImageJ stores 1/step as a rational)
CALIBRATION_RTOL = 1e-3
#: the sheet's pixel size or frame interval within this of the image's: rounded by hand
#: (noted, the sheet's used); farther, one of the two is wrong (an error)
ROUNDING_RTOL = 0.01


@dataclass(frozen=True, eq=False)
class CellData:
    """The sheet row and its table: paths (``path_id, t_s, x_um``) or a strain-energy trace.

    ``notes``: what the readers skipped or detected (nothing wrong); ``warnings``: what looks
    wrong but may be meant (see :func:`cell_warnings`).
    """

    cell: Cell
    table: pd.DataFrame
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()

    @property
    def record(self) -> CellRecord:
        """The record the fit consumes: the row's values and the table, no files."""
        return CellRecord.of(self.cell, self.table)

    @property
    def t_range(self) -> tuple[float, float]:
        t = self.table["t_s"]
        return float(t.min()), float(t.max())


def _conversion(cell: Cell) -> Conversion | None:
    if not cell.is_imagej or cell.time_axis is None:
        return None
    return Conversion(
        cell.coord_units or "pixel",
        cell.center_x or 0.0,
        cell.pixel_size_um,
        cell.frame_interval_s,
        cell.time_axis,
    )


def read_cell_data(cell: Cell) -> CellData:
    """Read the cell's file and check it against its row (pulses, image calibration)."""
    notes: list[str] = []
    if cell.scene == "kymograph":
        table = read_paths(
            cell.data,
            cell.L_um,
            cell.coord_units,
            cell.center_x,
            cell.pixel_size_um,
            cell.frame_interval_s,
            cell.time_axis,
            notes,
        )
    else:
        table = read_strain_energy(cell.data)
    dialect = table.attrs.get("dialect")
    if dialect is not None and (dialect.sep != "," or dialect.decimal != "."):
        notes.append(f"{cell.data.name}: read as {dialect.describe()}")
    conv = _conversion(cell)
    _check_spread(cell, table, conv)
    _check_pulses(cell, table, conv)
    if cell.image is not None:
        _image_file(cell)
        if cell.image.suffix.lower() in TIFF_SUFFIXES:
            _check_image(cell, table, conv, notes)
        else:
            notes.append(f"{cell.image.name}: not a TIFF, its calibration is not cross-checked")
    data = CellData(cell, table, tuple(notes))
    return CellData(cell, table, tuple(notes), tuple(cell_warnings(data)))


def _unit_hint(conv: Conversion | None) -> str:
    return conv.hint() if conv is not None else ""


def _check_pulses(cell: Cell, table: pd.DataFrame, conv: Conversion | None) -> None:
    t_first, t_end = float(table["t_s"].min()), float(table["t_s"].max())
    for t_on, t_off in cell.pulses:
        if t_off > t_end:
            raise InputError(
                cell.sheet,
                f"column pulses: pulse {t_on:g}:{t_off:g} of cell "
                f"{cell.cell_id} ends after the record of {cell.data.name}, which "
                f"ends at t = {t_end:g} s{_unit_hint(conv)}",
                cell.line,
            )
        if t_off <= t_first:
            raise InputError(
                cell.sheet,
                f"column pulses: pulse {t_on:g}:{t_off:g} of cell {cell.cell_id} ends before "
                f"the first sample of {cell.data.name} (t = {t_first:g} s): the record says "
                f"nothing of it{_unit_hint(conv)}",
                cell.line,
            )


def _close(a: float, b: float, rtol: float = CALIBRATION_RTOL) -> bool:
    return abs(a - b) <= rtol * max(abs(a), abs(b))


def _agree(cell: Cell, column: str, sheet: float, image: float, what: str, notes: list) -> None:
    """The sheet's value against the image's: the same (to CALIBRATION_RTOL) is fine, within
    ROUNDING_RTOL a value rounded by hand (said in the notes; the sheet's is used), farther
    an error naming the sheet's row."""
    if _close(sheet, image):
        return
    if _close(sheet, image, ROUNDING_RTOL):
        off = abs(sheet - image) / max(abs(sheet), abs(image))
        notes.append(f"{column}: {what}, {off:.1%} apart (rounded?): the sheet's is used")
        return
    raise InputError(cell.sheet, f"column {column}: {what}", cell.line)


def _image_file(cell: Cell) -> None:
    """The sheet's image exists and is a regular file (whatever its format)."""
    if not cell.image.exists():
        raise InputError(cell.sheet, f"column image: {cell.image} not found", cell.line)
    try:
        check_size(cell.image, max_bytes=None)
    except InputError as exc:
        raise InputError(cell.sheet, f"column image: {cell.image} {exc.what}", cell.line) from None


def _check_image(
    cell: Cell, table: pd.DataFrame, conv: Conversion | None, notes: list[str]
) -> None:
    """The sheet's calibration and orientation against the TIFF's own; coordinates inside."""
    cal = read_calibration(cell.image)
    name = cell.image.name
    t_axis = cell.time_axis
    if t_axis is None:
        notes.append(f"{name}: no time_axis in the sheet, calibration not cross-checked")
        return
    p_axis = "x" if t_axis == "y" else "y"
    pos, tim = cal.axis(p_axis), cal.axis(t_axis)
    if (
        tim is not None
        and tim.kind == "length"
        and cell.frame_interval_s is not None
        and pos is not None
        and pos.kind == "length"
    ):
        # a reslice keeps the stack's spatial calibration on both axes: the sheet, which
        # gives the frame interval, says which axis is time
        notes.append(
            f"{name}: its {t_axis} axis is calibrated in {tim.unit} (a reslice keeps the "
            f"spatial calibration), taken as time with the sheet's frame_interval_s "
            f"{cell.frame_interval_s:g} s"
        )
        tim = None
    if (pos is not None and pos.kind == "time") or (tim is not None and tim.kind == "length"):
        shown = ", ".join(
            f"{a} in {c.unit}" for a, c in (("x", cal.x), ("y", cal.y)) if c is not None
        )
        raise InputError(
            cell.sheet,
            f"column time_axis: time_axis = {t_axis}, but the image {name} is calibrated "
            f"with {shown}: time runs along {p_axis}",
            cell.line,
        )
    if pos is None and tim is None and cal.frame_interval_s is None:
        notes.append(f"{name}: the image has no calibration, nothing to cross-check")
    if pos is not None and cell.pixel_size_um is not None:
        what = (
            f"{cell.pixel_size_um:g} um, but the image {name} is calibrated at "
            f"{pos.step:.6g} um per pixel along {p_axis} (unit {pos.unit!r})"
        )
        _agree(cell, "pixel_size_um", cell.pixel_size_um, pos.step, what, notes)
    step, how = (tim.step, f"{tim.step:.6g} s per pixel along {t_axis}") if tim else (None, "")
    if step is None and cal.frame_interval_s is not None:
        step, how = cal.frame_interval_s, f"a frame interval of {cal.frame_interval_s:.6g} s"
    if step is not None and cell.frame_interval_s is not None:
        what = f"{cell.frame_interval_s:g} s, but the image {name} has {how}"
        _agree(cell, "frame_interval_s", cell.frame_interval_s, step, what, notes)
    if conv is not None:
        _check_inside(cell, table, conv, cal)


def _check_inside(cell: Cell, table: pd.DataFrame, conv: Conversion, cal: ImageCalibration):
    """Image coordinates (pixels, or calibrated units) must lie on the image."""
    px = cell.pixel_size_um
    dt = cell.frame_interval_s
    raw = {
        conv.position_axis: table["x_um"].to_numpy() + conv.center,
        conv.time_axis: table["t_s"].to_numpy(),
    }
    if conv.units == "pixel":
        raw[conv.position_axis] = table["x_um"].to_numpy() / px + conv.center
        raw[conv.time_axis] = table["t_s"].to_numpy() / dt
        scale = {"x": 1.0, "y": 1.0}
        unit = "pixels"
    else:
        steps = {a: cal.axis(a).step if cal.axis(a) is not None else None for a in ("x", "y")}
        if None in steps.values():
            return
        scale = steps
        unit = "calibrated units"
    for axis in ("x", "y"):
        size = cal.extent(axis) * scale[axis]
        values = raw[axis]
        bad = np.flatnonzero((values < -scale[axis]) | (values > size + scale[axis]))
        if bad.size:
            i = int(bad[0])
            other = "pixels" if conv.units == "calibrated" else "calibrated coordinates"
            raise InputError(
                cell.data,
                f"{axis} = {values[i]:g} lies outside the image {cell.image.name} "
                f"({cal.extent(axis)} pixels along {axis}, 0-{size:g} in {unit}): "
                f"{other} declared as coord_units = {conv.units}, a wrong time_axis, or "
                "the wrong image?",
                table["line"].iloc[i],
            )


#: the light off before this fraction of the record looks like a time unit off by x10 or more
EARLY_LIGHT = 0.1


def _split_paths(data: CellData) -> list[str]:
    """XY text: consecutive paths that follow each other in time (a stray blank line?)."""
    if data.cell.data.suffix.lower() != ".txt":
        return []
    out = []
    groups = [g for _, g in data.table.groupby("path_id", sort=False)]
    for a, b in zip(groups, groups[1:], strict=False):
        if b["t_s"].iloc[0] > a["t_s"].iloc[-1]:
            out.append(
                f"paths {a.path_id.iloc[0]} (t {a.t_s.iloc[0]:g}-{a.t_s.iloc[-1]:g} s) and "
                f"{b.path_id.iloc[0]} (t {b.t_s.iloc[0]:g}-{b.t_s.iloc[-1]:g} s) follow each "
                f"other in time: one path split by the blank line above line "
                f"{b.line.iloc[0]}?"
            )
    return out


def cell_warnings(data: CellData) -> list[str]:
    """What looks wrong but may be meant: no sample before the light, the light off early in
    the record, short paths, XY paths that may be one."""
    c, df = data.cell, data.table
    t0, t1 = data.t_range
    out = []
    t_last_off = c.pulses[-1][1]
    if t1 > t0 and (t_last_off - t0) < EARLY_LIGHT * (t1 - t0):
        out.append(
            f"the light is off at {t_last_off:g} s, within the first "
            f"{100 * EARLY_LIGHT:.0f} % of the record ({t0:g}-{t1:g} s): is the time unit "
            "right (frame_interval_s, coord_units)?"
        )
    t_on = c.pulses[0][0]
    if t0 >= t_on:
        what = "mark" if c.scene == "kymograph" else "sample"
        out.append(
            f"no {what} before the light goes on at {t_on:g} s (the first at {t0:g} s): "
            "the state before activation is not seen"
        )
    if c.scene == "kymograph" and t1 > t0:
        span = df.groupby("path_id", sort=False)["t_s"].agg(["min", "max"])
        short = span[(span["max"] - span["min"]) < (t1 - t0) / 3]
        if len(short):
            listed = ", ".join(
                f"{pid} ({r['min']:g}-{r['max']:g} s)" for pid, r in short.head(5).iterrows()
            )
            more = f" and {len(short) - 5} more" if len(short) > 5 else ""
            out.append(
                f"{len(short)} path(s) shorter than a third of the record ({t0:g}-{t1:g} s): "
                f"{listed}{more}"
            )
    return out + _split_paths(data) + _unusual_energy(data)


#: a cell's strain energy is about 0.01-10 pJ: a trace whose largest value lies outside
#: these is unusual for pJ (a warning; far outside, energy.PLAUSIBLE_PJ, an error)
USUAL_PJ = (1e-2, 1e2)


def _unusual_energy(data: CellData) -> list[str]:
    """A strain-energy trace whose size is unusual for pJ: saved in nJ or fJ?"""
    if data.cell.scene != "strain_energy":
        return []
    top = float(data.table["strain_energy_pJ"].abs().max())
    low, high = USUAL_PJ
    if top < low:
        return [
            f"the largest strain energy is {top:.3g} pJ, unusually small for a cell "
            f"({low:g}-{high:g} pJ): saved in nJ (x 1000 to pJ)?"
        ]
    if top > high:
        return [
            f"the largest strain energy is {top:.3g} pJ, unusually large for a cell "
            f"({low:g}-{high:g} pJ): saved in fJ (/ 1000 to pJ)?"
        ]
    return []


#: marks whose positions all lie this close to the centre cannot be µm on a bar of L_um
#: >= 1 (less than a pixel of spread): another unit (mm?)
MIN_SPREAD_UM = 0.1


def _check_spread(cell: Cell, table: pd.DataFrame, conv: Conversion | None) -> None:
    """InputError if every mark lies within MIN_SPREAD_UM of the centre of a long bar."""
    if cell.scene != "kymograph" or cell.L_um < 1.0:
        return
    x = table["x_um"].abs()
    if float(x.max()) < MIN_SPREAD_UM:
        raise InputError(
            cell.data,
            f"every position lies within {float(x.max()):.3g} um of the centre, on a bar of "
            f"L_um = {cell.L_um:g} um: are the positions in another unit (millimetres? "
            f"x 1000 to um){_unit_hint(conv)}",
            table["line"].iloc[int(np.argmax(x.to_numpy()))],
        )


def _pulses_text(c: Cell, t0: float, t1: float) -> str:
    span = t1 - t0

    def pct(t: float) -> str:
        if t < t0:
            return f"{t0 - t:g} s before the first sample"
        return f"{100 * (t - t0) / span:.0f} %" if span > 0 else "?"

    parts = [f"{a:g}-{b:g} s (on at {pct(a)}, off at {pct(b)})" for a, b in c.pulses]
    return "; ".join(parts) + f" of the record {t0:g}-{t1:g} s"


def describe(data: CellData) -> str:
    """The summary of one cell for ``rhofit check-inputs``: a head line, then details.

    Paths: how many, points per path, time and position span; a trace: samples, time and
    energy span; the pulses relative to the record; notes and warnings.
    """
    c, df = data.cell, data.table
    t0, t1 = data.t_range
    head = f"{c.cell_id:<16} {c.condition:<11} {c.scene:<14} {c.data.name}"
    lines = [head]
    if c.scene == "kymograph":
        counts = df.groupby("path_id", sort=False).size()
        per = (
            f"{counts.min()}"
            if counts.min() == counts.max()
            else (f"{counts.min()}-{counts.max()} (median {counts.median():g})")
        )
        lines.append(f"paths     {counts.size}, {per} points per path, {len(df)} points")
        lines.append(f"time      {t0:g} to {t1:g} s")
        lines.append(
            f"position  {df['x_um'].min():.3g} to {df['x_um'].max():.3g} um "
            f"(L = {c.L_um:g} um, activation region +-{c.l0_um:g} um)"
        )
    else:
        w = df["strain_energy_pJ"]
        step = np.median(np.diff(df["t_s"].to_numpy()))
        lines.append(f"samples   {len(df)}, every {step:g} s (median)")
        lines.append(f"time      {t0:g} to {t1:g} s")
        lines.append(f"energy    {w.min():.3g} to {w.max():.3g} pJ")
    lines.append(f"pulses    {_pulses_text(c, t0, t1)}")
    lines += [f"note      {n}" for n in data.notes]
    lines += [f"WARNING   {w}" for w in data.warnings]
    return "\n       ".join(lines)
