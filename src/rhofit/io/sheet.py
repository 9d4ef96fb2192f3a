"""The cell sheet (``config/cells.tsv``): one row per cell, validated with file and line.

Columns (documented in ``config/README.md``): ``cell_id, condition, scene, data, L_um, l0_um,
pulses`` always; ``width_um`` for strain energy; ``pixel_size_um, frame_interval_s,
coord_units, center_x`` for ImageJ inputs (``.roi``, ``.zip``, ``.txt``); ``history_s``
(optional: how long the background stress has acted before the record, s or ``inf``; empty:
the config's default); ``notes`` free text.
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from rhofit.io.errors import InputError
from rhofit.io.tables import csv_rows, read_text_checked

__all__ = [
    "Cell",
    "read_cell_sheet",
    "parse_pulses",
    "DEFAULT_CONDITIONS",
    "SCENES",
    "COLUMNS",
    "REQUIRED",
    "IMAGEJ_SUFFIXES",
]

DEFAULT_CONDITIONS = ("3T3", "zyxin_null", "rescue")
SCENES = ("kymograph", "strain_energy")
REQUIRED = ("cell_id", "condition", "scene", "data", "L_um", "l0_um", "pulses")
OPTIONAL = (
    "width_um",
    "pixel_size_um",
    "frame_interval_s",
    "coord_units",
    "center_x",
    "image",
    "history_s",
    "notes",
)
COLUMNS = REQUIRED + OPTIONAL
COORD_UNITS = ("pixel", "calibrated")
IMAGEJ_SUFFIXES = (".roi", ".zip", ".txt")
_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class Cell:
    """One row of the cell sheet, parsed; ``line`` is its line in ``sheet``."""

    cell_id: str
    condition: str
    scene: str
    data: Path
    L_um: float
    l0_um: float
    pulses: tuple[tuple[float, float], ...]
    sheet: Path
    line: int
    width_um: float | None = None
    pixel_size_um: float | None = None
    frame_interval_s: float | None = None
    coord_units: str | None = None
    center_x: float | None = None
    image: Path | None = None
    history_s: float | None = None
    notes: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def model_scene(self) -> str:
        """The scene of :class:`rhofit.model.MaxwellBar`: glass or substrate."""
        return "glass" if self.scene == "kymograph" else "substrate"

    @property
    def is_imagej(self) -> bool:
        return self.data.suffix.lower() in IMAGEJ_SUFFIXES

    def as_row(self, root: Path | None = None) -> dict:
        """The sheet columns of this cell (numbers as numbers, empty cells as None)."""
        data = self.data
        if root is not None:
            try:
                data = data.resolve().relative_to(Path(root).resolve())
            except ValueError:
                pass
        return {
            "cell_id": self.cell_id,
            "condition": self.condition,
            "scene": self.scene,
            "data": str(data),
            "L_um": self.L_um,
            "l0_um": self.l0_um,
            "pulses": ";".join(f"{a:g}:{b:g}" for a, b in self.pulses),
            "width_um": self.width_um,
            "pixel_size_um": self.pixel_size_um,
            "frame_interval_s": self.frame_interval_s,
            "coord_units": self.coord_units,
            "center_x": self.center_x,
            "history_s": self.history_s,
            "notes": self.notes or None,
        }

    def where(self, column: str | None = None) -> str:
        col = f", column {column}" if column else ""
        return f"cell {self.cell_id} (line {self.line}{col})"


def _relative(path: Path, root: Path | None) -> Path:
    if root is None:
        return path
    try:
        return path.resolve().relative_to(Path(root).resolve())
    except ValueError:
        return path


def parse_pulses(text: str) -> tuple[tuple[float, float], ...]:
    """``"300:1200"`` or ``"300:600;1200:1500"`` to ((t_on, t_off), ...); ValueError if bad."""
    pulses = []
    for part in text.split(";"):
        part = part.strip()
        if not part:
            continue
        pieces = part.split(":")
        if len(pieces) != 2:
            msg = f"pulse {part!r} is not t_on_s:t_off_s"
            raise ValueError(msg)
        try:
            t_on, t_off = float(pieces[0]), float(pieces[1])
        except ValueError:
            msg = f"pulse {part!r} has a value that is not a number"
            raise ValueError(msg) from None
        if not (math.isfinite(t_on) and math.isfinite(t_off)):
            msg = f"pulse {part!r} is not finite"
            raise ValueError(msg)
        if t_on < 0:
            msg = f"pulse {part!r} starts before t = 0 (the start of the record)"
            raise ValueError(msg)
        if not t_off > t_on:
            msg = f"pulse {part!r} ends before it starts"
            raise ValueError(msg)
        pulses.append((t_on, t_off))
    if not pulses:
        msg = "no pulse given (expected t_on_s:t_off_s, pairs separated by ';')"
        raise ValueError(msg)
    pulses.sort()
    for (a_on, a_off), (b_on, b_off) in zip(pulses, pulses[1:], strict=False):
        if b_on < a_off:
            msg = f"pulses {a_on:g}:{a_off:g} and {b_on:g}:{b_off:g} overlap"
            raise ValueError(msg)
    return tuple(pulses)


def _suggest(name: str, options: tuple[str, ...]) -> str:
    close = difflib.get_close_matches(name, options, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _number(path: Path, line: int, column: str, text: str, positive: bool = True) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(path, f"column {column}: {text!r} is not a number", line) from None
    if not math.isfinite(value) or (positive and value <= 0):
        raise InputError(path, f"column {column}: must be a finite number > 0, got {text}", line)
    return value


def read_cell_sheet(
    path: str | Path,
    conditions: tuple[str, ...] = DEFAULT_CONDITIONS,
    root: str | Path | None = None,
    errors: list[InputError] | None = None,
) -> list[Cell]:
    """Parse and validate the cell sheet.

    ``data`` paths are relative to ``root`` (default: the sheet's parent's parent, i.e. the
    repository root for ``config/cells.tsv``). With ``errors`` given, bad rows are reported
    there and skipped; otherwise the first error raises :class:`InputError`.
    """
    path = Path(path)
    root = Path(root) if root is not None else path.resolve().parent.parent

    def fail(what: str, line: int | None = None) -> None:
        err = InputError(path, what, line)
        if errors is None:
            raise err
        errors.append(err)

    # comment lines and blank lines skipped, line numbers kept
    numbered = csv_rows(path, read_text_checked(path), delimiter="\t")
    if not numbered:
        raise InputError(path, "empty cell sheet: expected a header line and one row per cell")
    header_line, header = numbered[0]
    header = [h.strip() for h in header]
    for col in REQUIRED:
        if col not in header:
            unknown = [h for h in header if h not in COLUMNS]
            hint = _suggest(col, tuple(unknown))
            raise InputError(path, f"missing column {col!r}{hint}", header_line)
    for h in header:
        if h not in COLUMNS:
            raise InputError(path, f"unknown column {h!r}{_suggest(h, COLUMNS)}", header_line)
    cells: list[Cell] = []
    seen: dict[str, int] = {}
    for line, row in numbered[1:]:
        if len(row) != len(header):
            fail(f"expected {len(header)} tab-separated fields, found {len(row)}", line)
            continue
        rec = {h: v.strip() for h, v in zip(header, row, strict=True)}
        try:
            cells.append(_parse_row(path, line, rec, conditions, root, seen))
        except InputError as exc:
            if errors is None:
                raise
            errors.append(exc)
    return cells


def _history(path: Path, line: int, text: str) -> float:
    """Column history_s: seconds >= 0, or inf (the steady state of the background stress)."""
    if text.strip().lower() in ("inf", "infinity"):
        return math.inf
    value = _number(path, line, "history_s", text, positive=False)
    if value < 0:
        msg = f"column history_s: must be >= 0 s or inf, got {text}"
        raise InputError(path, msg, line)
    return value


def _parse_row(
    path: Path, line: int, rec: dict, conditions: tuple[str, ...], root: Path, seen: dict
) -> Cell:
    cid = rec["cell_id"]
    if not _ID.match(cid):
        raise InputError(
            path,
            f"column cell_id: {cid!r} is not a valid id (letters, digits, '_', '-', '.')",
            line,
        )
    if cid in seen:
        raise InputError(path, f"duplicate cell_id {cid!r} (first on line {seen[cid]})", line)
    seen[cid] = line
    cond = rec["condition"]
    if cond not in conditions:
        hint = _suggest(cond, conditions)
        raise InputError(
            path,
            f"column condition: unknown condition {cond!r}{hint}; known: {', '.join(conditions)}",
            line,
        )
    scene = rec["scene"]
    if scene not in SCENES:
        raise InputError(
            path,
            f"column scene: unknown scene {scene!r}{_suggest(scene, SCENES)}; "
            f"known: {', '.join(SCENES)}",
            line,
        )
    if not rec["data"]:
        raise InputError(path, "column data: empty (path of the input file)", line)
    data = Path(rec["data"])
    data = data if data.is_absolute() else root / data
    L = _number(path, line, "L_um", rec["L_um"])
    l0 = _number(path, line, "l0_um", rec["l0_um"])
    if not l0 < L:
        raise InputError(path, f"column l0_um: must be < L_um = {L:g}, got {l0:g}", line)
    try:
        pulses = parse_pulses(rec["pulses"])
    except ValueError as exc:
        raise InputError(path, f"column pulses: {exc}", line) from None
    opt: dict = {}
    if rec.get("history_s"):
        opt["history_s"] = _history(path, line, rec["history_s"])
    if rec.get("image"):
        image = Path(rec["image"])
        opt["image"] = image if image.is_absolute() else root / image
    if scene == "strain_energy":
        if not rec.get("width_um"):
            raise InputError(path, "column width_um: required for strain_energy cells", line)
        opt["width_um"] = _number(path, line, "width_um", rec["width_um"])
    if data.suffix.lower() in IMAGEJ_SUFFIXES:
        if scene != "kymograph":
            raise InputError(
                path,
                f"column data: ImageJ files ({data.suffix}) hold kymograph "
                "paths, but the scene is strain_energy",
                line,
            )
        units = rec.get("coord_units", "")
        if units not in COORD_UNITS:
            raise InputError(
                path,
                f"column coord_units: must be one of {', '.join(COORD_UNITS)}"
                f" for ImageJ input {data.name}, got {units!r}",
                line,
            )
        opt["coord_units"] = units
        if not rec.get("center_x"):
            raise InputError(
                path,
                "column center_x: required for ImageJ input (x of the "
                "centre of the activation region, in coord_units)",
                line,
            )
        opt["center_x"] = _number(path, line, "center_x", rec["center_x"], positive=False)
        if units == "pixel":
            for col in ("pixel_size_um", "frame_interval_s"):
                if not rec.get(col):
                    raise InputError(
                        path, f"column {col}: required for ImageJ input in pixel units", line
                    )
                opt[col] = _number(path, line, col, rec[col])
    return Cell(
        cid, cond, scene, data, L, l0, pulses, path, line, notes=rec.get("notes", ""), **opt
    )
