"""The cell sheet (``cells`` of config.yaml): one row per cell, validated with file and line.

Columns (documented in ``config/README.md`` and ``docs/inputs.md``): ``cell_id, condition,
scene, data, L_um, l0_um, pulses`` always; ``width_um`` for strain energy; ``pixel_size_um,
frame_interval_s, coord_units, center_x, time_axis`` for ImageJ inputs (``.roi``, ``.zip``,
``.txt``); ``image``, ``history_s`` (how long the background stress has acted before the
record, s or ``inf``; empty: the config's default) and ``notes`` optional.

The sheet is tab-separated; lines starting with ``#`` are comments anywhere (a cell id cannot
start with ``#``, so commenting a row out is how a cell is left out). Optional cells at the
end of a row may be omitted (as spreadsheets save them); a column appears once; a new optional
column is one entry of :data:`OPTIONAL` and one field of :class:`Cell`.
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass, fields
from pathlib import Path

from rhofit.io.delimited import SEPARATOR_NAMES, check_header, logical_lines, split_fields
from rhofit.io.errors import InputError
from rhofit.io.tables import read_text_checked
from rhofit.models.protocol import parse_history

__all__ = [
    "Cell",
    "read_cell_sheet",
    "parse_pulses",
    "DEFAULT_CONDITIONS",
    "DEFAULT_CONTROLS",
    "sheet_conditions",
    "SCENES",
    "COLUMNS",
    "REQUIRED",
    "IMAGEJ_SUFFIXES",
]

DEFAULT_CONDITIONS = ("3T3", "zyxin_null", "rescue")
#: synthetic positive controls a sheet may also hold (the shipped cohort's Kelvin-Voigt cells):
#: fitted and compared like any cell, left out of the conditions' figures and tests
DEFAULT_CONTROLS = ("kv_control",)


def sheet_conditions(config: dict) -> tuple[str, ...]:
    """The conditions a sheet may use under ``config``: its ``conditions`` (default
    :data:`DEFAULT_CONDITIONS`), then its ``controls`` (default none, as the config schema)."""
    conditions = tuple(config.get("conditions", DEFAULT_CONDITIONS))
    controls = tuple(c for c in config.get("controls", ()) if c not in conditions)
    return conditions + controls


SCENES = ("kymograph", "strain_energy")
REQUIRED = ("cell_id", "condition", "scene", "data", "L_um", "l0_um", "pulses")
OPTIONAL = (
    "width_um",
    "pixel_size_um",
    "frame_interval_s",
    "coord_units",
    "center_x",
    "time_axis",
    "image",
    "history_s",
    "notes",
)
COLUMNS = REQUIRED + OPTIONAL
COORD_UNITS = ("pixel", "calibrated")
TIME_AXES = ("x", "y")
IMAGEJ_SUFFIXES = (".roi", ".zip", ".txt")
ROI_SUFFIXES = (".roi", ".zip")
_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class Cell:
    """One row of the cell sheet, parsed; ``line`` is its line in ``sheet`` (0: not known).

    :meth:`to_params` and :meth:`from_params` carry a cell into a Snakemake job as plain
    values (what the job depends on: editing one row reruns that cell only; where the row
    sits in the sheet does not matter).
    """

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
    time_axis: str | None = None
    image: Path | None = None
    history_s: float | None = None
    notes: str = ""

    _PATHS = ("data", "image")

    def to_params(self, root: Path | None = None, drop: tuple[str, ...] = ("notes",)) -> dict:
        """Every field but the sheet, the line and ``drop`` (by default the free-text notes,
        which change no number), as builtins: paths as strings, relative to ``root`` where
        they lie under it, so a moved checkout reruns nothing."""
        out = {}
        for f in fields(self):
            if f.name in ("sheet", "line", *drop):
                continue
            v = getattr(self, f.name)
            out[f.name] = str(_relative(v, root)) if isinstance(v, Path) else v
        return out

    @classmethod
    def from_params(cls, params: dict, sheet: str | Path = "") -> Cell:
        """The cell of :meth:`to_params` (``sheet`` for messages; line unknown)."""
        kw = dict(params)
        for name in cls._PATHS:
            if kw.get(name) is not None:
                kw[name] = Path(kw[name])
        kw["pulses"] = tuple(tuple(float(x) for x in p) for p in kw["pulses"])
        return cls(sheet=Path(sheet), line=0, **kw)

    @property
    def model_scene(self) -> str:
        """The scene of :class:`rhofit.models.bar.MaxwellBar`: glass or substrate."""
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
            "time_axis": self.time_axis,
            "image": None if self.image is None else str(_relative(self.image, root)),
            "history_s": self.history_s,
            "notes": self.notes or None,
        }

    def where(self, column: str | None = None) -> str:
        col = f", column {column}" if column else ""
        line = f"line {self.line}" if self.line > 0 else str(self.sheet or "sheet")
        return f"cell {self.cell_id} ({line}{col})"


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
        hint = ""
        if re.fullmatch(r"[+-]?\d*,\d+", text):
            hint = " (a decimal comma? the sheet takes decimal points)"
        raise InputError(path, f"column {column}: {text!r} is not a number{hint}", line) from None
    if not math.isfinite(value) or (positive and value <= 0):
        raise InputError(path, f"column {column}: must be a finite number > 0, got {text}", line)
    return value


def read_cell_sheet(
    path: str | Path,
    conditions: tuple[str, ...] = DEFAULT_CONDITIONS + DEFAULT_CONTROLS,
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

    text = read_text_checked(path)
    lines = [(n, ln) for n, ln in logical_lines(text) if not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError(path, "empty cell sheet: expected a header line and one row per cell")
    header_line, header = _sheet_header(path, *lines[0])
    cells: list[Cell] = []
    seen: dict[str, int] = {}
    for line, text in lines[1:]:
        try:
            rec = _record(path, line, text, header)
            cells.append(_parse_row(path, line, rec, conditions, root, seen))
        except InputError as exc:
            if errors is None:
                raise
            errors.append(exc)
    if not lines[1:]:
        fail("the cell sheet has a header and no rows: no cell to fit (one row per cell)")
    for err in _collisions(path, cells):
        fail(err.what, err.line)
    return cells


#: the words the pipeline puts between a cell's id and a result's suffix
#: (``results/fits/{cell}.curves.parquet``; tests/io/test_inputs_round_two.py keeps this
#: list true to workflow/rules)
RESULT_TAGS = ("curves", "diagnostics", "lr", "parameters", "profiles", "residuals", "starts")


def _collisions(path: Path, cells: list[Cell]) -> list[InputError]:
    """Cell ids whose results would share a file: ids equal but for case (one file on a
    case-insensitive disk, macOS and Windows by default), or one id another's plus a dot,
    a word of RESULT_TAGS and maybe more (cell ``c1.curves`` writes
    ``results/fits/c1.curves.parquet``, which is cell ``c1``'s curves). The normal form is
    the case-folded id; each error names both rows."""
    first: dict[str, Cell] = {}
    out = []
    for c in cells:
        key = c.cell_id.casefold()
        if key in first:
            other = first[key]
            out.append(InputError(path, f"cell_id {c.cell_id!r} differs from {other.cell_id!r} "
                                  f"(line {other.line}) only by case: their results would be "
                                  "one file on a case-insensitive disk", c.line))  # fmt: skip
            continue
        first[key] = c
    for key, c in first.items():
        stem = key
        while "." in stem:
            stem = stem.rsplit(".", 1)[0]
            other = first.get(stem)
            tag = key[len(stem) + 1 :].split(".", 1)[0]
            if other is not None and tag in RESULT_TAGS:
                out.append(InputError(
                    path,
                    f"cell_id {c.cell_id!r} is {other.cell_id!r} (line {other.line}) plus "
                    f"{c.cell_id[len(stem):]!r}: its results (results/fits/{c.cell_id}.parquet) "
                    f"would be named as those of {other.cell_id!r} (e.g. "
                    f"results/fits/{other.cell_id}{c.cell_id[len(stem):]}.parquet); rename one",
                    c.line,
                ))  # fmt: skip
                break
    return out


def _history(path: Path, line: int, text: str) -> float:
    """Column history_s: seconds >= 0, or inf (the steady state of the background stress)."""
    try:
        return parse_history(text)
    except ValueError as exc:
        raise InputError(path, f"column history_s: {exc}", line) from None


def _sheet_header(path: Path, n: int, line: str) -> tuple[int, list[str]]:
    """The column names of the header line: tab-separated, known, each once."""
    if "\t" not in line:
        for sep in (",", ";", " "):
            names = {f.strip() for f in split_fields(path, line, sep, n)}
            if all(col in names for col in REQUIRED):
                raise InputError(
                    path,
                    f"the header is {SEPARATOR_NAMES[sep]}-separated: the cell sheet is "
                    "tab-separated (save it as tab-delimited text)",
                    n,
                )
    header = check_header(path, n, split_fields(path, line, "\t", n), "\t")
    for col in REQUIRED:
        if col not in header:
            unknown = [h for h in header if h not in COLUMNS]
            hint = _suggest(col, tuple(unknown))
            raise InputError(path, f"missing column {col!r}{hint}", n)
    for h in header:
        if h not in COLUMNS:
            raise InputError(path, f"unknown column {h!r}{_suggest(h, COLUMNS)}", n)
    return n, header


def _record(path: Path, n: int, text: str, header: list[str]) -> dict[str, str]:
    """One row as {column: stripped text}; omitted trailing optional cells are empty."""
    row = split_fields(path, text, "\t", n)
    width = len(header)
    if len(row) == 1 < width:
        seen = [SEPARATOR_NAMES[s] for s in (",", ";") if s in text]
        if re.search(r"\S {2,}\S|\S \S", text.strip()) and not seen:
            seen.append("blank")
        how = f" ({' or '.join(seen)}-separated? the sheet is tab-separated)" if seen else ""
        raise InputError(path, f"expected {width} tab-separated fields, found 1{how}", n)
    extra = [(i, v) for i, v in enumerate(row[width:], start=width + 1) if v.strip()]
    if extra:
        i, v = extra[0]
        raise InputError(
            path, f"field {i} holds {v.strip()!r}, but the header names only {width} columns", n
        )
    missing = header[len(row) :]
    required = [c for c in missing if c in REQUIRED]
    if required:
        raise InputError(
            path,
            f"expected {width} tab-separated fields, found {len(row)}: the required "
            f"column{'s' if len(required) > 1 else ''} {', '.join(required)} "
            f"{'are' if len(required) > 1 else 'is'} missing (only optional cells at the end "
            "of a row may be left out)",
            n,
        )
    row = row[:width] + [""] * len(missing)
    return {h: v.strip() for h, v in zip(header, row, strict=True)}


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
        if math.isinf(opt["history_s"]) and scene == "strain_energy":
            msg = (
                "column history_s: inf (the steady state of the background stress) does not "
                "exist on a substrate, where a Maxwell fluid on springs creeps for ever; give "
                "the seconds the cell has been adhered before the record"
            )
            raise InputError(path, msg, line)
    if rec.get("image"):
        image = Path(rec["image"])
        opt["image"] = image if image.is_absolute() else root / image
    if scene == "strain_energy":
        if not rec.get("width_um"):
            raise InputError(path, "column width_um: required for strain_energy cells", line)
        opt["width_um"] = _number(path, line, "width_um", rec["width_um"])
    axis = rec.get("time_axis", "")
    if axis and axis not in TIME_AXES:
        raise InputError(
            path,
            f"column time_axis: must be x or y (the image axis along which time runs), "
            f"got {axis!r}",
            line,
        )
    opt["time_axis"] = axis or None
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
        if units == "calibrated" and data.suffix.lower() in ROI_SUFFIXES:
            raise InputError(
                path,
                f"column coord_units: ImageJ ROI files ({data.name}) store pixel coordinates "
                "whatever the image's calibration: set coord_units to pixel (with "
                "pixel_size_um and frame_interval_s, and center_x in pixels)",
                line,
            )
        opt["coord_units"] = units
        if not axis:
            absent = "" if "time_axis" in rec else " (the sheet has no time_axis column)"
            raise InputError(
                path,
                f"column time_axis: required for ImageJ input {data.name}{absent}: x or y, "
                "the image axis along which time runs (y in a KymographBuilder kymograph, "
                "one row per frame; x if time runs horizontally); it is never guessed",
                line,
            )
        if not rec.get("center_x"):
            raise InputError(
                path,
                "column center_x: required for ImageJ input (the coordinate of the centre of "
                "the activation region along the position axis, in coord_units)",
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
