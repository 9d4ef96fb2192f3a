"""Inputs as labs make them: a realistic-input suite of well over 100 cases, all generated here.

Each case writes a cell sheet and a data file (and sometimes a kymograph TIFF) the way a lab
produces them: Fiji ROI Manager sets (zipped on macOS too), "Save XY Coordinates" from
calibrated and uncalibrated kymographs, Fiji Results tables, spreadsheets saved in other
locales, strain energies in the wrong unit, kymographs with time along x. Then it reads the
cell as the pipeline does (:func:`read_cell_sheet`, :func:`read_cell_data`) and checks:

* a valid case reads back to the values written (0 silent misreads);
* an invalid case raises :class:`InputError` (never another exception: 0 tracebacks) whose
  message names the file, the line or ROI entry, and the real problem; ``rhofit fit`` on it
  exits 1 and writes nothing (0 partial outputs).
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import roifile
import tifffile

from rhofit.cli import main
from rhofit.io.cells import describe, read_cell_data
from rhofit.io.errors import InputError
from rhofit.io.sheet import read_cell_sheet

ROOT = Path(__file__).resolve().parents[2]
PX, DT, CENTER = 0.1, 10.0, 250.0  # um per pixel, s per frame, centre (pixels)
CENTER_UM = 25.0  # the centre in calibrated coordinates
COLUMNS = (
    "cell_id condition scene data L_um l0_um pulses width_um pixel_size_um frame_interval_s "
    "coord_units center_x time_axis image notes"
).split()

# --- the truth: three hand-marked paths, at frame times, away from the centre -----------------

FRAMES = np.array([0, 20, 45, 60, 75, 100, 150, 200, 270])


def _truth() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    t = FRAMES * DT
    return {
        "p1": (t, np.round(8.0 - 0.0005 * t, 1)),
        "p2": (t, np.round(-6.5 + 0.0004 * t, 1)),
        "p3": (t[1:], np.round(12.3 - 0.0003 * t[1:], 1)),
    }


TRUTH = _truth()
ENERGY_T = np.arange(10.0, 2710.0, 10.0)
ENERGY_W = np.round(0.05 + 0.3 * np.exp(-(((ENERGY_T - 900.0) / 400.0) ** 2)), 6)


@dataclass
class Case:
    """Files to write, the sheet row, and what reading them must give."""

    id: str
    files: dict[str, bytes | str]
    row: dict[str, str]
    expect: dict | None = None  # valid: {path_id: (t, x)} or {"energy": (t, w)}
    error: tuple[str, ...] = ()  # invalid: substrings of the message, in this order
    summary: tuple[str, ...] = ()  # valid: substrings of the check-inputs summary
    header: list[str] = field(default_factory=lambda: list(COLUMNS))
    sheet_text: Callable[[list[str], dict], str] | None = None


def _num(v: float, decimal: str = ".", fmt: str = "{:g}") -> str:
    return fmt.format(v).replace(".", decimal)


# --- writers ----------------------------------------------------------------------------------


def tidy_csv(
    paths=None,
    sep=",",
    decimal=".",
    eol="\n",
    index=False,
    order=("path_id", "t_s", "x_um"),
    comments=(),
    trailing="",
    quote=False,
    blank_every=0,
    bom=False,
):
    paths = TRUTH if paths is None else paths
    head = ([""] if index else []) + list(order)
    lines = [*comments, sep.join(head) + trailing]
    k = 0
    for pid, (t, x) in paths.items():
        for ti, xi in zip(t, x, strict=True):
            vals = {"path_id": f'"{pid}"' if quote else pid, "t_s": _num(ti, decimal)}
            vals["x_um"] = _num(xi, decimal)
            vals["comment"] = "ok"
            row = ([str(k)] if index else []) + [vals[c] for c in order]
            lines.append(sep.join(row) + trailing)
            k += 1
            if blank_every and k % blank_every == 0:
                lines.append("")
    text = eol.join(lines) + eol
    return ("\ufeff" if bom else "") + text


def _image_coords(t, x, time_axis="y", units="pixel"):
    if units == "pixel":
        pos, tim = x / PX + CENTER, t / DT
    else:
        pos, tim = x + CENTER_UM, t
    return (pos, tim) if time_axis == "y" else (tim, pos)


def _roi(pid, a, b, kind=roifile.ROI_TYPE.POLYLINE, subtype=None, name=True):
    roi = roifile.ImagejRoi.frompoints(np.column_stack([a, b]), name=pid)
    if not name:
        roi.name = ""
    roi.roitype = kind
    if subtype is not None:
        roi.subtype = subtype
    return roi


def roi_zip(paths=None, time_axis="y", macos=False, folder="", rois=None, extra=()):
    paths = TRUTH if paths is None else paths
    if rois is None:
        rois = [_roi(pid, *_image_coords(t, x, time_axis)) for pid, (t, x) in paths.items()]
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        used = set()
        for i, roi in enumerate(rois):
            stem = roi.name or f"{i:04d}-0001"
            stem = stem if stem not in used else f"{stem}-{i}"  # a zip's entries are unique
            used.add(stem)
            zf.writestr(f"{folder}{stem}.roi", roi.tobytes())
            if macos:
                zf.writestr(f"__MACOSX/{folder}._{roi.name}.roi", b"\x00\x05\x16\x07junk")
        if macos:
            zf.writestr(".DS_Store", b"\x00\x00\x00\x01Bud1")
        for name, blob in extra:
            zf.writestr(name, blob)
    return buf.getvalue()


def xy_text(
    paths=None,
    units="pixel",
    sep="\t",
    decimal=".",
    fmt="{:.4f}",
    header=None,
    results=False,
    time_axis="y",
    eol="\n",
    blanks=1,
    extra_cols=False,
):
    paths = TRUTH if paths is None else paths
    lines = []
    if results:
        lines.append(sep.join([" ", "Area", "X", "Y", "Slice"] if extra_cols else [" ", "X", "Y"]))
    elif header:
        lines.append(header)
    k = 1
    blocks = []
    for t, x in paths.values():
        a, b = _image_coords(t, x, time_axis, units)
        block = []
        for ai, bi in zip(a, b, strict=True):
            xs, ys = _num(ai, decimal, fmt), _num(bi, decimal, fmt)
            if results:
                fields = [str(k), "0", xs, ys, "1"] if extra_cols else [str(k), xs, ys]
            else:
                fields = [xs, ys]
            block.append(sep.join(fields))
            k += 1
        blocks.append(block)
    body = (eol * (blanks + 1)).join(eol.join(b) for b in blocks)
    return eol.join(lines + [body]) + eol


def energy_csv(t=ENERGY_T, w=ENERGY_W, sep=",", decimal=".", eol="\n", head=None, fmt="{:g}"):
    head = head or sep.join(["t_s", "strain_energy_pJ"])
    rows = [sep.join([_num(a, decimal), _num(b, decimal, fmt)]) for a, b in zip(t, w, strict=True)]
    return eol.join([head, *rows]) + eol


def tiff(time_axis="y", px=PX, dt=DT, shape=(300, 500), calibrated=True, unit="um"):
    """A small ImageJ TIFF (zeros), calibrated as KymographBuilder writes it."""
    rows, cols = shape if time_axis == "y" else shape[::-1]
    buf = io.BytesIO()
    kw = {}
    if calibrated:
        res = (1.0 / px, 1.0 / dt) if time_axis == "y" else (1.0 / dt, 1.0 / px)
        meta = {"unit": unit, "yunit": "s"} if time_axis == "y" else {"unit": "s", "yunit": unit}
        kw = {"resolution": res, "metadata": {**meta, "axes": "YX"}}
    else:
        kw = {"metadata": {"axes": "YX"}}
    tifffile.imwrite(buf, np.zeros((rows, cols), np.uint8), imagej=True, compression="zlib", **kw)
    return buf.getvalue()


# --- sheet rows ---------------------------------------------------------------------------


def kymo_row(data, **kw) -> dict[str, str]:
    row = {
        "cell_id": "k1",
        "condition": "3T3",
        "scene": "kymograph",
        "data": data,
        "L_um": "25",
        "l0_um": "2.5",
        "pulses": "600:1500",
    }
    if data.endswith((".roi", ".zip", ".txt")):
        row.update(
            pixel_size_um=f"{PX:g}",
            frame_interval_s=f"{DT:g}",
            coord_units="pixel",
            center_x=f"{CENTER:g}",
            time_axis="y",
        )
    row.update({k: str(v) for k, v in kw.items()})
    return row


def energy_row(data="w.csv", **kw) -> dict[str, str]:
    row = {
        "cell_id": "s1",
        "condition": "3T3",
        "scene": "strain_energy",
        "data": data,
        "L_um": "25",
        "l0_um": "8",
        "pulses": "300:600;1500:1800",
        "width_um": "30",
    }
    row.update({k: str(v) for k, v in kw.items()})
    return row


def _sheet(header: list[str], row: dict, omit_trailing=False, eol="\n") -> str:
    cells = [row.get(h, "") for h in header]
    if omit_trailing:
        while cells and cells[-1] == "":
            cells.pop()
    return eol.join(["# lab sheet", "\t".join(header), "\t".join(cells)]) + eol


def _ids(paths, stem):
    if len(paths) == 1:
        return {stem: next(iter(paths.values()))}
    return {f"{stem}_{i}": v for i, v in enumerate(paths.values(), start=1)}


# --- the cases ----------------------------------------------------------------------------

CASES: list[Case] = []


def valid(id, files, row, expect=None, summary=(), **kw):
    CASES.append(Case(id, files, row, TRUTH if expect is None else expect, (), summary, **kw))


def invalid(id, files, row, *error, **kw):
    CASES.append(Case(id, files, row, None, error, **kw))


def _tidy_cases():
    base = kymo_row("marks.csv")
    for sep, dec in ((",", "."), (";", ","), (";", "."), ("\t", "."), ("\t", ","), (" ", ".")):
        valid(f"csv-sep{ord(sep)}-dec{dec}", {"marks.csv": tidy_csv(sep=sep, decimal=dec)}, base)
    valid("csv-comma-blank", {"marks.csv": tidy_csv(sep=", ")}, base)
    valid("csv-semicolon-blank-comma", {"marks.csv": tidy_csv(sep="; ", decimal=",")}, base)
    valid("csv-crlf", {"marks.csv": tidy_csv(eol="\r\n")}, base)
    valid("csv-bom-excel", {"marks.csv": tidy_csv(bom=True, sep=";", decimal=",")}, base)
    valid("csv-pandas-index", {"marks.csv": tidy_csv(index=True)}, base)
    valid("csv-comments-on-top", {"marks.csv": tidy_csv(comments=("# marked by A.", "#"))}, base)
    valid(
        "csv-other-order-extra-column",
        {"marks.csv": tidy_csv(order=("x_um", "comment", "path_id", "t_s"))},
        base,
    )
    valid("csv-trailing-separator", {"marks.csv": tidy_csv(trailing=",")}, base)
    valid("csv-trailing-tab", {"marks.csv": tidy_csv(sep="\t", trailing="\t")}, base)
    valid("csv-quoted-ids", {"marks.csv": tidy_csv(quote=True)}, base)
    hashed = {"#3": TRUTH["p1"], "p2": TRUTH["p2"]}
    valid("csv-quoted-hash-id", {"marks.csv": tidy_csv(hashed, quote=True)}, base, hashed)
    valid("csv-blank-lines", {"marks.csv": tidy_csv(blank_every=4)}, base)
    one = {"a": TRUTH["p1"]}
    valid("csv-one-path", {"marks.csv": tidy_csv(one)}, base, one)

    def bad(id, text, *error, row=base):
        invalid(id, {"marks.csv": text}, row, *error)

    good = tidy_csv()
    bad(
        "csv-hash-id-unquoted",
        tidy_csv({"#3": TRUTH["p1"]}),
        "marks.csv:2:",
        "starts with '#' below the header",
    )
    lines = good.splitlines()
    commented = "\n".join(lines[:4] + ["# " + lines[4]] + lines[5:]) + "\n"
    bad("csv-commented-row", commented, "marks.csv:5:", "comments are allowed only above")
    bad(
        "csv-decimal-comma-comma-separated",
        tidy_csv(decimal=","),
        "marks.csv:3:",
        "found 4 (a decimal comma in a comma-separated file?",
    )
    mixed = tidy_csv(sep=";", decimal=",").replace("7,9", "7.9", 1)
    bad("csv-mixed-decimals", mixed, "marks.csv:", "mix decimal points (line")
    bad(
        "csv-thousands",
        tidy_csv(sep=";", decimal=",").replace(";2000;", ";2.000,0;", 1),
        "marks.csv:",
        "'2.000,0' has both a decimal point and a comma",
    )
    bad(
        "csv-duplicate-column",
        good.replace("path_id,t_s,x_um", "path_id,t_s,x_um,x_um").replace("\n", ",1\n")[:],
        "marks.csv:1:",
        "column 'x_um' appears twice in the header (fields 3 and 4)",
    )
    bad(
        "csv-misspelt-semicolon",
        tidy_csv(sep=";").replace("x_um", "x_mu"),
        "marks.csv:1:",
        "missing column 'x_um' (found 'x_mu': misspelt?)",
        "(semicolon-separated)",
    )
    bad(
        "csv-header-semicolon-rows-comma",
        good.replace("path_id,t_s,x_um", "path_id;t_s;x_um"),
        "marks.csv:2:",
        "expected 3 semicolon-separated fields as in the header, found 1",
    )
    bad(
        "csv-pipe-separated",
        good.replace(",", "|"),
        "marks.csv:1:",
        "missing column 'path_id': the header is one field, 'path_id|t_s|x_um' (no comma",
    )
    bad(
        "csv-results-table",
        xy_text(results=True, sep=","),
        "marks.csv:1:",
        "columns X, Y are image coordinates",
    )
    bad("csv-nan", good.replace("7.9", "NaN", 1), "marks.csv:3:", "missing value (NaN)")
    bad("csv-text", good.replace("7.9", "7.9um", 1), "marks.csv:3:", "'7.9um' is not a number")
    bad("csv-time-back", good.replace(",450,", ",100,", 1), "marks.csv:4:", "time does not")
    bad(
        "csv-outside-L",
        good.replace(",12.2\n", ",27.2\n", 1),
        "marks.csv:",
        "x_um = 27.2 lies outside +-L_um",
    )
    bad("csv-empty", "", "marks.csv:", "empty file")
    bad("csv-header-only", "path_id,t_s,x_um\n", "marks.csv:1:", "no data rows")
    bad(
        "csv-empty-name-mid",
        good.replace("path_id,t_s,x_um", "path_id,,t_s,x_um").replace(",0,", ",,0,"),
        "marks.csv:1:",
        "header field 2 (of the comma-separated header) has no name",
    )
    bad(
        "csv-two-points",
        tidy_csv({"a": (TRUTH["p1"][0][:2], TRUTH["p1"][1][:2])}),
        "marks.csv:2:",
        "path 'a' has 2 point(s)",
    )
    bad(
        "csv-latin1",
        tidy_csv().encode("utf-8").replace(b"p1", b"\xe9p1", 1),
        "marks.csv:2:",
        "not UTF-8",
    )


def _roi_cases():
    base = kymo_row("RoiSet.zip")
    valid("roi-zip", {"RoiSet.zip": roi_zip()}, base, summary=("paths     3",))
    valid(
        "roi-zip-macos",
        {"RoiSet.zip": roi_zip(macos=True)},
        base,
        summary=("skipped 4 macOS metadata entries", "as Fiji does"),
    )
    valid("roi-zip-folder", {"RoiSet.zip": roi_zip(folder="RoiSet/")}, base)
    valid("roi-zip-macos-folder", {"RoiSet.zip": roi_zip(folder="RoiSet/", macos=True)}, base)
    valid(
        "roi-zip-with-readme",
        {"RoiSet.zip": roi_zip(extra=[("notes.txt", b"marked by A.")])},
        base,
        summary=("skipped entries that are not .roi files: notes.txt",),
    )
    valid(
        "roi-time-along-x",
        {"RoiSet.zip": roi_zip(time_axis="x")},
        kymo_row("RoiSet.zip", time_axis="x"),
    )
    t, x = TRUTH["p1"]
    valid(
        "roi-single",
        {"p1.roi": _roi("p1", *_image_coords(t, x)).tobytes()},
        kymo_row("p1.roi"),
        {"p1": TRUTH["p1"]},
    )
    up = [_roi(pid, *(c[::-1] for c in _image_coords(t, x))) for pid, (t, x) in TRUTH.items()]
    valid("roi-drawn-upwards", {"RoiSet.zip": roi_zip(rois=up)}, base)
    for kind in (roifile.ROI_TYPE.FREELINE, roifile.ROI_TYPE.POINT):
        rois = [_roi(pid, *_image_coords(t, x), kind=kind) for pid, (t, x) in TRUTH.items()]
        valid(f"roi-{kind.name.lower()}", {"RoiSet.zip": roi_zip(rois=rois)}, base)
    unnamed = [_roi(pid, *_image_coords(t, x), name=False) for pid, (t, x) in TRUTH.items()]
    expect = {f"{i:04d}-0001": v for i, v in enumerate(TRUTH.values())}
    valid("roi-unnamed", {"RoiSet.zip": roi_zip(rois=unnamed)}, base, expect)
    sub = {"p1": (TRUTH["p1"][0], TRUTH["p1"][1] + 0.025)}  # quarter-pixel positions
    valid("roi-subpixel", {"RoiSet.zip": roi_zip(sub)}, base, sub)
    shifted = kymo_row("RoiSet.zip", center_x=300, pixel_size_um=0.2, frame_interval_s=5)
    pts = {pid: (x / 0.2 + 300, t / 5) for pid, (t, x) in TRUTH.items()}  # another calibration
    rois = [_roi(pid, *pts[pid]) for pid in TRUTH]
    valid("roi-other-calibration", {"RoiSet.zip": roi_zip(rois=rois)}, shifted)

    def bad(id, rois, *error, row=base):
        invalid(id, {"RoiSet.zip": roi_zip(rois=rois)}, row, *error)

    good = [_roi(pid, *_image_coords(t, x)) for pid, (t, x) in TRUTH.items()]
    shapes = {
        "angle": (roifile.ROI_TYPE.ANGLE, None, "is a angle ROI, not a line"),
        "rect": (roifile.ROI_TYPE.RECT, None, "is a rectangle ROI, not a line"),
        "oval": (roifile.ROI_TYPE.OVAL, None, "is a oval ROI, not a line"),
        "polygon": (roifile.ROI_TYPE.POLYGON, None, "is a polygon (an area) ROI"),
        "freehand": (roifile.ROI_TYPE.FREEHAND, None, "is a freehand area ROI"),
        "traced": (roifile.ROI_TYPE.TRACED, None, "is a traced (wand) area ROI"),
        "arrow": (roifile.ROI_TYPE.LINE, roifile.ROI_SUBTYPE.ARROW, "is an arrow ROI"),
        "ellipse": (roifile.ROI_TYPE.FREELINE, roifile.ROI_SUBTYPE.ELLIPSE, "is an ellipse"),
    }
    for label, (kind, subtype, msg) in shapes.items():
        odd = _roi("odd", *_image_coords(*TRUTH["p1"]), kind=kind, subtype=subtype)
        bad(f"roi-{label}", [good[0], odd], "RoiSet.zip:ROI odd (entry 2):", msg)
    twin = _roi("p1", *_image_coords(*TRUTH["p2"]))
    bad(
        "roi-duplicate-names",
        [good[0], good[1], twin],
        "RoiSet.zip:ROI p1 (entry 3):",
        "two ROIs are named 'p1' (entries 1 and 3)",
    )
    zig = _roi("zig", [2300, 2310, 2305], [0, 50, 20])
    bad("roi-back-in-time", [zig], "RoiSet.zip:ROI zig (entry 1):", "time does not increase")
    short = _roi("s", [2300, 2310], [0, 50], kind=roifile.ROI_TYPE.LINE)
    bad("roi-straight-line", [short], "RoiSet.zip:ROI s (entry 1):", "has 2 point(s)")
    invalid(
        "roi-calibrated-declared",
        {"RoiSet.zip": roi_zip()},
        kymo_row("RoiSet.zip", coord_units="calibrated"),
        "cells.tsv:3:",
        "column coord_units: ImageJ ROI files (RoiSet.zip) store pixel coordinates",
    )
    invalid(
        "roi-no-time-axis",
        {"RoiSet.zip": roi_zip()},
        kymo_row("RoiSet.zip", time_axis=""),
        "cells.tsv:3:",
        "column time_axis: required for ImageJ input RoiSet.zip: x or y",
    )
    invalid(
        "roi-sheet-without-time-axis-column",
        {"RoiSet.zip": roi_zip()},
        base,
        "cells.tsv:3:",
        "(the sheet has no time_axis column)",
        header=[c for c in COLUMNS if c != "time_axis"],
    )
    invalid(
        "roi-bad-time-axis",
        {"RoiSet.zip": roi_zip()},
        kymo_row("RoiSet.zip", time_axis="t"),
        "cells.tsv:3:",
        "column time_axis: must be x or y",
    )
    invalid(
        "roi-wrong-time-axis",
        {"RoiSet.zip": roi_zip(time_axis="x")},
        base,
        "RoiSet.zip:ROI p2 (entry 2):",
        "time does not increase",
        "time along y",
    )
    invalid(
        "roi-pixel-size-in-nm",
        {"RoiSet.zip": roi_zip()},
        kymo_row("RoiSet.zip", pixel_size_um=100),
        "RoiSet.zip:ROI p1 (entry 1):",
        "lies outside +-L_um",
        "pixel_size_um 100",
    )
    invalid(
        "roi-frame-interval-in-min",
        {"RoiSet.zip": roi_zip()},
        kymo_row("RoiSet.zip", frame_interval_s=f"{1 / 6:.4f}"),
        "cells.tsv:3:",
        "ends after the record of RoiSet.zip",
        "frame_interval_s 0.1667",
    )
    invalid(
        "roi-macos-only",
        {"RoiSet.zip": roi_zip(rois=[], macos=False, extra=[("__MACOSX/._p1.roi", b"x")])},
        base,
        "RoiSet.zip:",
        "no ROI (.roi entry) in the zip (skipped: __MACOSX/._p1.roi)",
    )
    invalid(
        "roi-damaged-entry",
        {"RoiSet.zip": roi_zip(extra=[("p9.roi", b"Iout\x00\x01junk")])},
        base,
        "RoiSet.zip:entry 4 (p9.roi):",
        "not an ImageJ ROI",
    )
    invalid("roi-not-a-zip", {"RoiSet.zip": b"PK\x03\x04 nope"}, base, "RoiSet.zip:", "not a zip")
    invalid(
        "roi-missing-center",
        {"RoiSet.zip": roi_zip()},
        kymo_row("RoiSet.zip", center_x=""),
        "cells.tsv:3:",
        "column center_x: required for ImageJ input",
    )


def _xy_cases():
    base = kymo_row("marks.txt")
    cal = kymo_row("marks.txt", coord_units="calibrated", center_x=25, pixel_size_um="")
    cal["frame_interval_s"] = ""
    ids = _ids(TRUTH, "marks")
    valid("xy-pixel-tab", {"marks.txt": xy_text(fmt="{:g}")}, base, ids)
    valid("xy-pixel-4dp", {"marks.txt": xy_text()}, base, ids)
    valid("xy-calibrated", {"marks.txt": xy_text(units="calibrated")}, cal, ids)
    valid(
        "xy-calibrated-decimal-comma",
        {"marks.txt": xy_text(units="calibrated", decimal=",")},
        cal,
        ids,
        summary=("read as tab-separated, decimal comma",),
    )
    valid("xy-decimal-comma-pixel", {"marks.txt": xy_text(decimal=",")}, base, ids)
    valid("xy-header", {"marks.txt": xy_text(header="X\tY")}, base, ids)
    valid("xy-results-table", {"marks.txt": xy_text(results=True)}, base, ids)
    valid(
        "xy-results-extra-columns", {"marks.txt": xy_text(results=True, extra_cols=True)}, base, ids
    )
    valid(
        "xy-results-decimal-comma",
        {"marks.txt": xy_text(results=True, decimal=",")},
        base,
        ids,
    )
    valid("xy-blank-separated", {"marks.txt": xy_text(sep=" ")}, base, ids)
    valid("xy-comma-separated", {"marks.txt": xy_text(sep=",")}, base, ids)
    valid("xy-comma-blank-separated", {"marks.txt": xy_text(sep=", ")}, base, ids)
    valid("xy-semicolon-decimal-comma", {"marks.txt": xy_text(sep=";", decimal=",")}, base, ids)
    valid("xy-blank-decimal-comma", {"marks.txt": xy_text(sep=" ", decimal=",")}, base, ids)
    valid("xy-crlf", {"marks.txt": xy_text(eol="\r\n")}, base, ids)
    valid("xy-two-blank-lines", {"marks.txt": xy_text(blanks=2)}, base, ids)
    valid(
        "xy-time-along-x",
        {"marks.txt": xy_text(time_axis="x")},
        kymo_row("marks.txt", time_axis="x"),
        ids,
    )
    one = {"p1": TRUTH["p1"]}
    valid("xy-one-path", {"marks.txt": xy_text(one)}, base, {"marks": TRUTH["p1"]})
    t, x = TRUTH["p1"]
    split = {"a": (t[:5], x[:5]), "b": (t[5:], x[5:])}
    valid(
        "xy-stray-blank-line",
        {"marks.txt": xy_text(split)},
        base,
        _ids(split, "marks"),
        summary=("WARNING", "follow each other in time: one path split by the blank line"),
    )

    def bad(id, text, *error, row=base):
        invalid(id, {"marks.txt": text}, row, *error)

    bad(
        "xy-decimal-comma-comma-separated",
        xy_text(units="calibrated", sep=",", decimal=","),
        "marks.txt:1:",
        "4 comma-separated fields: decimal commas in a comma-separated file",
        row=cal,
    )
    bad(
        "xy-results-without-header",
        xy_text(results=True).split("\n", 1)[1],
        "marks.txt:1:",
        "3 tab-separated fields: which are X and Y cannot be told",
    )
    bad(
        "xy-mixed-decimals",
        xy_text(decimal=",").replace("0,0000", "0.0000", 1),
        "marks.txt:",
        "mix decimal points",
    )
    good = xy_text()
    lines = good.split("\n")
    bad(
        "xy-hash-below",
        "\n".join(lines[:3] + ["# frame 45 skipped"] + lines[3:]),
        "marks.txt:4:",
        "comments are allowed only at the top",
    )
    bad("xy-text", good.replace("\n329.0000", "\n329.0000px", 1), "marks.txt:2:", "not a number")
    bad(
        "xy-ragged",
        "\n".join(lines[:2] + [lines[2] + "\t7"] + lines[3:]),
        "marks.txt:3:",
        "3 tab-separated fields, expected 2",
    )
    bad(
        "xy-x-and-lowercase-x",
        xy_text(header="X\tx\tY").replace("\n", "\t1\n").replace("Y\t1\n", "Y\n", 1),
        "marks.txt:1:",
        "the header has X and x: which is X cannot be told",
    )
    bad("xy-no-x-y-header", xy_text(header="a\tb"), "marks.txt:1:", "names no X and Y columns")
    bad(
        "xy-duplicate-x",
        xy_text(results=True).replace(" \tX\tY", "X\tX\tY", 1),
        "marks.txt:1:",
        "column 'X' appears twice",
    )
    bad(
        "xy-pixels-declared-calibrated",
        xy_text(),
        "marks.txt:1:",
        "x_um = 80 lies outside +-L_um = +-25",
        "calibrated: x_um = x - center_x 250",
        row=kymo_row("marks.txt", coord_units="calibrated", center_x=250),
    )
    bad("xy-empty", "", "marks.txt:", "no coordinates")
    bad("xy-one-column", "2330\n2329\n2330\n", "marks.txt:1:", "expected two numbers X Y")


def _image_cases():
    row = kymo_row("RoiSet.zip", image="kymo.tif")
    files = {"RoiSet.zip": roi_zip()}
    valid("tif-consistent", {**files, "kymo.tif": tiff()}, row)
    valid(
        "tif-consistent-time-along-x",
        {"RoiSet.zip": roi_zip(time_axis="x"), "kymo.tif": tiff(time_axis="x")},
        kymo_row("RoiSet.zip", image="kymo.tif", time_axis="x"),
    )
    valid(
        "tif-uncalibrated",
        {**files, "kymo.tif": tiff(calibrated=False)},
        row,
        summary=("the image has no calibration, nothing to cross-check",),
    )
    valid("tif-micron-unit", {**files, "kymo.tif": tiff(unit="micron")}, row)
    valid("tif-nm-unit", {**files, "kymo.tif": tiff(px=100.0, unit="nm")}, row)
    cal_row = kymo_row(
        "marks.txt", image="kymo.tif", coord_units="calibrated", center_x=25, pixel_size_um=""
    )
    valid(
        "tif-calibrated-xy",
        {"marks.txt": xy_text(units="calibrated"), "kymo.tif": tiff()},
        cal_row,
        _ids(TRUTH, "marks"),
    )
    invalid(
        "tif-pixel-size-mismatch",
        {**files, "kymo.tif": tiff(px=0.2)},
        row,
        "cells.tsv:3:",
        "column pixel_size_um: 0.1 um, but the image kymo.tif is calibrated at 0.2 um per "
        "pixel along x",
    )
    invalid(
        "tif-frame-interval-mismatch",
        {**files, "kymo.tif": tiff(dt=5.0)},
        row,
        "cells.tsv:3:",
        "column frame_interval_s: 10 s, but the image kymo.tif has 5 s per pixel along y",
    )
    invalid(
        "tif-orientation-contradiction",
        {**files, "kymo.tif": tiff(time_axis="x")},
        row,
        "cells.tsv:3:",
        "column time_axis: time_axis = y, but the image kymo.tif is calibrated with x in s, "
        "y in um: time runs along x",
    )
    invalid(
        "tif-missing",
        files,
        row,
        "cells.tsv:3:",
        "column image:",
        "kymo.tif not found",
    )
    invalid("tif-not-a-tiff", {**files, "kymo.tif": b"II*\x00junk"}, row, "kymo.tif:", "not a TIFF")
    invalid(
        "tif-calibrated-declared-as-pixels",
        {"marks.txt": xy_text(units="calibrated", fmt="{:g}"), "kymo.tif": tiff()},
        kymo_row("marks.txt", image="kymo.tif", center_x=25, pulses="60:150"),
        "marks.txt:",
        "lies outside the image kymo.tif",
        "calibrated coordinates declared as coord_units = pixel",
    )
    small = {**files, "kymo.tif": tiff(shape=(100, 500))}
    invalid(
        "tif-wrong-image",
        small,
        row,
        "RoiSet.zip:ROI p1 (entry 1):",
        "y = 150 lies outside the image kymo.tif (100 pixels along y",
    )


def _energy_cases():
    base = energy_row()
    expect = {"energy": (ENERGY_T, ENERGY_W)}
    for sep, dec in ((",", "."), (";", ","), ("\t", "."), ("\t", ","), (" ", "."), (";", ".")):
        valid(
            f"energy-sep{ord(sep)}-dec{dec}",
            {"w.csv": energy_csv(sep=sep, decimal=dec)},
            base,
            expect,
        )
    valid("energy-crlf", {"w.csv": energy_csv(eol="\r\n")}, base, expect)
    valid("energy-scientific", {"w.csv": energy_csv(fmt="{:.6e}")}, base, expect)
    valid(
        "energy-comments",
        {"w.csv": "# TFM, substrate 16 kPa\n" + energy_csv()},
        base,
        expect,
    )
    indexed = "\n".join(
        [",t_s,strain_energy_pJ"]
        + [f"{i},{a:g},{b:g}" for i, (a, b) in enumerate(zip(ENERGY_T, ENERGY_W, strict=True))]
    )
    valid("energy-index-column", {"w.csv": indexed + "\n"}, base, expect)

    def bad(id, text, *error, row=base):
        invalid(id, {"w.csv": text}, row, *error)

    bad(
        "energy-in-J",
        energy_csv(w=ENERGY_W * 1e-12, fmt="{:.6e}"),
        "w.csv:2:",
        "every strain_energy_pJ is below 1e-06",
        "in which unit was the trace saved",
    )
    bad(
        "energy-in-fJ",
        energy_csv(w=ENERGY_W * 1e5),
        "w.csv:",
        "implausible for pJ",
        "fJ = 1e-3 pJ",
    )
    bad("energy-all-zero", energy_csv(w=ENERGY_W * 0), "w.csv:2:", "every strain_energy_pJ")
    bad("energy-negative", energy_csv(w=ENERGY_W - 0.1), "w.csv:2:", "is negative")
    bad(
        "energy-wrong-unit-header",
        energy_csv(head="t_s,strain_energy_fJ"),
        "w.csv:1:",
        "missing column 'strain_energy_pJ' (found 'strain_energy_fJ': misspelt?)",
    )
    bad(
        "energy-tab-misspelt",
        energy_csv(sep="\t", head="t_s\tenergy_pJ"),
        "w.csv:1:",
        "(tab-separated)",
    )
    bad(
        "energy-duplicate-column",
        energy_csv(head="t_s,strain_energy_pJ,t_s").replace("\n1", "\n1").replace("\n", ",0\n"),
        "w.csv:1:",
        "column 't_s' appears twice",
    )
    bad("energy-hash-row", energy_csv() + "#2710,0.1\n", "w.csv:", "starts with '#'")
    invalid(
        "energy-pulse-before-record",
        {"w.csv": energy_csv(t=ENERGY_T + 1000)},
        energy_row(pulses="300:600;1500:1800"),
        "cells.tsv:3:",
        "pulse 300:600 of cell s1 ends before the first sample of w.csv (t = 1010 s)",
    )
    invalid(
        "energy-pulse-after-record",
        {"w.csv": energy_csv()},
        energy_row(pulses="300:600;2600:2800"),
        "cells.tsv:3:",
        "pulse 2600:2800 of cell s1 ends after the record of w.csv",
    )


def _sheet_cases():
    files = {"marks.csv": tidy_csv()}
    row = kymo_row("marks.csv")

    def sheet(fn):
        return lambda header, r: fn(header, r)

    valid(
        "sheet-trailing-cells-omitted",
        files,
        row,
        sheet_text=sheet(lambda h, r: _sheet(h, r, omit_trailing=True)),
    )
    valid(
        "sheet-header-trailing-tab",
        files,
        row,
        sheet_text=sheet(lambda h, r: _sheet(h, r).replace("notes\n", "notes\t\n")),
    )
    valid("sheet-crlf", files, row, sheet_text=sheet(lambda h, r: _sheet(h, r, eol="\r\n")))
    valid(
        "sheet-bom-and-comments",
        files,
        row,
        sheet_text=sheet(lambda h, r: "\ufeff# exported\n" + _sheet(h, r) + "# k2 left out\n"),
    )
    valid(
        "sheet-commented-out-row",
        files,
        row,
        sheet_text=sheet(lambda h, r: _sheet(h, r) + "#" + _sheet(h, r).splitlines()[-1] + "\n"),
    )
    valid(
        "sheet-columns-reordered",
        files,
        row,
        header=["data", *[c for c in COLUMNS if c != "data"]],
    )
    roi_row = kymo_row("RoiSet.zip")
    valid(
        "sheet-roi-trailing-omitted",
        {"RoiSet.zip": roi_zip()},
        roi_row,
        sheet_text=sheet(lambda h, r: _sheet(h, r, omit_trailing=True)),
    )

    def bad(id, text_fn, *error, r=row, f=files):
        invalid(id, f, r, *error, sheet_text=sheet(text_fn))

    bad(
        "sheet-duplicate-column",
        lambda h, r: _sheet(h, r).replace("\tnotes", "\tL_um"),
        "cells.tsv:2:",
        "column 'L_um' appears twice in the header (fields 5 and 15)",
    )
    bad(
        "sheet-comma-separated",
        lambda h, r: _sheet(h, r).replace("\t", ","),
        "cells.tsv:2:",
        "the header is comma-separated: the cell sheet is tab-separated",
    )
    bad(
        "sheet-semicolon-separated",
        lambda h, r: _sheet(h, r).replace("\t", ";").replace("600:1500", "600:1500"),
        "cells.tsv:2:",
        "the header is semicolon-separated",
    )
    bad(
        "sheet-spaces-row",
        lambda h, r: (
            _sheet(h, r).rsplit("\n", 2)[0]
            + "\n"
            + "    ".join(_sheet(h, r).splitlines()[-1].split("\t"))
            + "\n"
        ),
        "cells.tsv:3:",
        "found 1 (blank-separated? the sheet is tab-separated)",
    )
    bad(
        "sheet-required-omitted",
        lambda h, r: _sheet(h, {k: v for k, v in r.items() if k != "pulses"}, omit_trailing=True),
        "cells.tsv:3:",
        "expected 15 tab-separated fields, found 6: the required column pulses is missing",
    )
    bad(
        "sheet-row-too-short",
        lambda h, r: _sheet(h, r).rstrip("\n").rsplit("\t", 10)[0] + "\n",
        "cells.tsv:3:",
        "the required columns l0_um, pulses are missing",
    )
    bad(
        "sheet-extra-field",
        lambda h, r: _sheet(h, r).rstrip("\n") + "\t\tstray\n",
        "cells.tsv:3:",
        "field 17 holds 'stray', but the header names only 15 columns",
    )
    bad(
        "sheet-decimal-comma",
        lambda h, r: _sheet(h, {**r, "L_um": "25,5"}),
        "cells.tsv:3:",
        "'25,5' is not a number (a decimal comma?",
    )
    bad(
        "sheet-empty-header-name",
        lambda h, r: _sheet(h, r).replace("\tpulses\t", "\tpulses\t\t", 1),
        "cells.tsv:2:",
        "header field 8 (of the tab-separated header) has no name",
    )
    bad(
        "sheet-unknown-column",
        lambda h, r: _sheet(h, r).replace("\tnotes", "\tnote"),
        "cells.tsv:2:",
        "unknown column 'note' (did you mean 'notes'?)",
    )
    bad(
        "sheet-quoted-hash-id",
        lambda h, r: _sheet(h, {**r, "cell_id": '"#k1"'}),
        "cells.tsv:3:",
        "column cell_id: '#k1' is not a valid id",
    )
    bad(
        "sheet-data-missing",
        lambda h, r: _sheet(h, {**r, "data": "nope.csv"}),
        "nope.csv:",
        "file not found",
    )


_tidy_cases()
_roi_cases()
_xy_cases()
_image_cases()
_energy_cases()
_sheet_cases()


def _write(case: Case, tmp: Path) -> Path:
    for name, blob in case.files.items():
        target = tmp / name
        if isinstance(blob, str):
            target.write_bytes(blob.encode("utf-8"))
        else:
            target.write_bytes(blob)
    sheet = tmp / "cells.tsv"
    text = (case.sheet_text or _sheet)(case.header, case.row)
    sheet.write_bytes(text.encode("utf-8"))
    return sheet


def _read(sheet: Path, root: Path):
    cells = read_cell_sheet(sheet, root=root)
    assert len(cells) == 1
    return read_cell_data(cells[0])


def _assert_read_back(data, expect: dict) -> None:
    df = data.table
    if "energy" in expect:
        t, w = expect["energy"]
        np.testing.assert_allclose(df.t_s, t, rtol=1e-12)
        np.testing.assert_allclose(df.strain_energy_pJ, w, rtol=1e-6)
        return
    got = {pid: g for pid, g in df.groupby("path_id", sort=False)}
    assert list(got) == list(expect), (list(got), list(expect))
    for pid, (t, x) in expect.items():
        np.testing.assert_allclose(got[pid].t_s, t, atol=1e-3)
        np.testing.assert_allclose(got[pid].x_um, x, atol=1e-4)


def test_the_suite_is_large_and_mixed():
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids))
    n_valid = sum(c.expect is not None for c in CASES)
    assert len(CASES) >= 100 and n_valid >= 40 and len(CASES) - n_valid >= 60


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_realistic_input(tmp_path, case, capsys):
    sheet = _write(case, tmp_path)
    if case.expect is not None:
        data = _read(sheet, tmp_path)  # any exception fails the case: no tracebacks
        _assert_read_back(data, case.expect)
        summary = describe(data)
        for part in case.summary:
            assert part in summary, summary
        return
    with pytest.raises(InputError) as err:
        _read(sheet, tmp_path)
    msg = str(err.value)
    pos = 0
    for part in case.error:
        i = msg.find(part, pos)
        assert i >= 0, f"{part!r} not in {msg!r}"
        pos = i + len(part)
    where = msg.split(": ", 1)[0]
    assert Path(err.value.path).name in where and Path(err.value.path).name in case.error[0]
    # the pipeline's entry point writes nothing and exits 1 with the same message
    out = tmp_path / "results" / "k1.parquet"
    params = str(ROOT / "config" / "parameters.tsv")
    cell = case.row["cell_id"]
    argv = ["fit", "--sheet", str(sheet), "--cell", cell, "--out", str(out), "--root"]
    rc = main([*argv, str(tmp_path), "--params", params, "--config", "none.yaml", "--quiet"])
    assert rc == 1
    assert msg in capsys.readouterr().err
    assert not out.parent.exists()
