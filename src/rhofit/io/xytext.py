"""ImageJ "XY Coordinates" text and Fiji Results tables (X, Y columns) as marked paths.

Two numbers per line, X and Y, or a header naming X and Y (a Results table's first column,
the row number, has no name); blank lines separate paths, and so does the multi-point
tool's ``Counter`` column (its point types: one path per counter, named
``<file>_counter<k>``); points on several slices, frames or channels of a stack are
refused; separator (tab, comma, semicolon, blanks) and decimal mark (point, or comma where
the separator is not a comma) detected; comments only at the top.
"""

from __future__ import annotations

import math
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
from rhofit.io.imagej import conversion
from rhofit.io.tables import read_text_checked

__all__ = ["read_xy_text"]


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


#: a multi-point Results table's columns that say which points belong together: the
#: counter (Fiji's multi-point tool numbers its point types 0, 1, ...: one path each) and
#: the image of a stack a point was placed on (one kymograph is one image)
_COUNTER = "COUNTER"
_PLANES = ("SLICE", "FRAME", "CH")


def _group_columns(path: Path, n: int, fields: list[str], sep: str) -> dict[str, int]:
    """Where the header has the multi-point tool's Counter, Slice, Frame or Ch columns."""
    names = [h.strip().upper() for h in check_header(path, n, fields, sep, unnamed_first=True)]
    return {h: i for i, h in enumerate(names) if h == _COUNTER or h in _PLANES}


def _xy_layout(path: Path, lines: list[tuple[int, str]]):
    """Separator, (X, Y, width) and the data lines of an XY file."""
    first_n, first = lines[0]
    sep = data_separator([ln for _, ln in lines])
    fields = split_fields(path, first, sep, first_n)
    while len(fields) > 1 and not fields[-1].strip():  # trailing separators (tabs)
        fields.pop()
    if not all(_is_number(f) for f in fields if f.strip()) or not fields[0].strip():
        groups = _group_columns(path, first_n, fields, sep)
        return sep, (*_xy_columns(path, first_n, fields, sep), groups), lines[1:]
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
    return sep, (0, 1, 2, {}), lines


def _xy_blocks(path: Path, text: str) -> tuple[list[tuple[str, list]], str, str]:
    """The paths as (counter label, [(line, X text, Y text, grouping columns)]): blocks
    separated by blank lines, each split by its counter; the separator and decimal mark."""
    raw = text.splitlines()
    numbered = numbered_lines(text)
    while numbered and numbered[0][1].lstrip().startswith("#"):  # comments at the top
        numbered.pop(0)
    if not numbered:
        raise InputError(path, "no coordinates in the file")
    sep, (ix, iy, width, groups), data = _xy_layout(path, numbered)
    start = data[0][0] if data else len(raw) + 1
    blocks: list[list] = [[]]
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
        blocks[-1].append((n, fields[ix], fields[iy], {k: fields[i] for k, i in groups.items()}))
    blocks = [b for b in blocks if b]
    if not blocks:
        raise InputError(path, "no coordinates in the file")
    _one_image(path, blocks)
    blocks = _by_counter(blocks)
    cells = [(n, c) for _, b in blocks for n, x, y, _ in b for c in (x, y)]
    decimal = detect_decimal(path, sep, cells)
    return blocks, sep, decimal


def _one_image(path: Path, blocks: list) -> None:
    """InputError if the points lie on more than one slice, frame or channel of a stack."""
    for col in _PLANES:
        first: dict[str, int] = {}
        for b in blocks:
            for n, _, _, g in b:
                if col in g:
                    first.setdefault(g[col].strip(), n)
        if len(first) > 1:
            (v1, n1), (v2, n2) = list(first.items())[:2]
            raise InputError(
                path,
                f"the points lie on {len(first)} {col.lower()}s of a stack ({col.title()} "
                f"{v1} on line {n1}, {v2} on line {n2}): a kymograph is one image; mark "
                "it on one, or export each path on its own",
                n2,
            )


def _by_counter(blocks: list) -> list[tuple[str, list]]:
    """(label, points) per path: each blank-line block split by the multi-point tool's
    counter (its point types: one path each), in the order the paths first appear; the
    label says which counter ('' without one)."""
    out = []
    for b in blocks:
        parts: dict[str, list] = {}
        for point in b:
            parts.setdefault(point[3].get(_COUNTER, "").strip(), []).append(point)
        out.extend(parts.items())
    return out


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
    conv = conversion(path, units, center_x, pixel_size_um, frame_interval_s, time_axis)
    blocks, sep, decimal = _xy_blocks(path, read_text_checked(path))
    frames = []
    counters = {label for label, _ in blocks}
    for i, (label, block) in enumerate(blocks, start=1):
        ln = np.array([n for n, _, _, _ in block])
        x = np.array([_xy_number(path, n, v, decimal) for n, v, _, _ in block])
        y = np.array([_xy_number(path, n, v, decimal) for n, _, v, _ in block])
        xu, ts = conv(x, y)
        if len(blocks) == 1:
            pid = path.stem
        elif len(counters) == len(blocks):  # one path per counter
            pid = f"{path.stem}_counter{label}"
        else:
            pid = f"{path.stem}_{i}"
        frames.append(pd.DataFrame({"path_id": pid, "t_s": ts, "x_um": xu, "line": ln}))
    if notes is not None:
        if decimal == "," or sep != "\t":
            notes.append(
                f"{path.name}: read as {SEPARATOR_NAMES[sep]}-separated, decimal "
                f"{'comma' if decimal == ',' else 'point'}"
            )
    return pd.concat(frames, ignore_index=True)
