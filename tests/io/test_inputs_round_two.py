"""Inputs, round two: special files, multi-point exports, reused path ids, empty sheets,
missing images, colliding cell ids and big tables.

Each family is generated here, not only the case that was reported: every kind of special
file, counters with and without blank-line blocks and in every separator, ids that collide
by case or by a suffix of any result, and big tables read by both of the delimited reader's
paths (the vectorised one for plain files, the line-by-line one for everything else).
"""

from __future__ import annotations

import os
import socket
import string
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rhofit.io import delimited
from rhofit.io.cells import read_cell_data
from rhofit.io.energy import read_strain_energy
from rhofit.io.errors import InputError
from rhofit.io.paths import read_paths
from rhofit.io.sheet import read_cell_sheet
from rhofit.io.tables import read_text_checked

TIMES = (0, 900, 1800, 2700)  # s: the record covers the sheet's pulse 600:1500
HEADER = "cell_id\tcondition\tscene\tdata\tL_um\tl0_um\tpulses\timage"


def _paths_text(n_paths: int = 2, rng=None, sep: str = ",") -> str:
    rng = rng or np.random.default_rng(0)
    rows = [sep.join(["path_id", "t_s", "x_um"])]
    for p in range(n_paths):
        x = rng.uniform(-20.0, 20.0)
        rows += [sep.join([f"p{p}", f"{t:g}", f"{x + 1e-4 * t:.4f}"]) for t in TIMES]
    return "\n".join(rows) + "\n"


# --- special files ----------------------------------------------------------------------


def _special(tmp_path: Path, kind: str) -> Path:
    if kind == "fifo":
        path = tmp_path / "data.csv"
        os.mkfifo(path)
        return path
    if kind == "socket":
        path = tmp_path / "data.csv"
        sock = socket.socket(socket.AF_UNIX)
        sock.bind(str(path))
        return path
    if kind == "char-device":
        return Path("/dev/zero")
    if kind == "directory":
        path = tmp_path / "data.csv"
        path.mkdir()
        return path
    raise AssertionError(kind)


WHAT = {
    "fifo": "named pipe",
    "socket": "socket",
    "char-device": "character device",
    "directory": "directory",
}


@pytest.mark.parametrize("kind", list(WHAT))
@pytest.mark.parametrize(
    "reader",
    [
        lambda p: read_paths(p),
        lambda p: read_strain_energy(p),
        lambda p: read_text_checked(p),
        lambda p: read_cell_sheet(p),
    ],
    ids=["paths", "energy", "text", "sheet"],
)
def test_a_special_file_is_refused_before_it_is_read(tmp_path, kind, reader):
    """A named pipe would block for ever, a device never ends: each is refused at once,
    with the file and what it is named."""
    path = _special(tmp_path, kind)
    with pytest.raises(InputError) as err:
        reader(path)
    assert str(path) in str(err.value) and WHAT[kind] in str(err.value)


@pytest.mark.parametrize("kind", ["fifo", "char-device", "directory"])
def test_a_special_file_as_the_image_names_the_sheet_row(tmp_path, kind):
    image = _special(tmp_path, kind)
    (tmp_path / "p.csv").write_text(_paths_text())
    sheet = tmp_path / "cells.tsv"
    row = f"k1\t3T3\tkymograph\tp.csv\t25\t2.5\t600:1500\t{image}"
    sheet.write_text(f"{HEADER}\n{row}\n")
    (cell,) = read_cell_sheet(sheet, root=tmp_path)
    with pytest.raises(InputError) as err:
        read_cell_data(cell)
    msg = str(err.value)
    assert msg.startswith(f"{sheet}:2: column image:") and WHAT[kind] in msg


@pytest.mark.parametrize("suffix", [".png", ".tif", ".jpg"])
def test_an_image_that_does_not_exist_is_an_error_whatever_its_format(tmp_path, suffix):
    (tmp_path / "p.csv").write_text(_paths_text())
    sheet = tmp_path / "cells.tsv"
    sheet.write_text(f"{HEADER}\nk1\t3T3\tkymograph\tp.csv\t25\t2.5\t600:1500\tkymo{suffix}\n")
    (cell,) = read_cell_sheet(sheet, root=tmp_path)
    with pytest.raises(InputError, match=rf"cells.tsv:2: column image: .*kymo\{suffix} not found"):
        read_cell_data(cell)


def test_an_image_that_is_no_tiff_is_read_with_a_note(tmp_path):
    """A PNG beside the marks: its calibration cannot be read, and the notes say so."""
    (tmp_path / "p.csv").write_text(_paths_text())
    (tmp_path / "kymo.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 32)
    sheet = tmp_path / "cells.tsv"
    sheet.write_text(f"{HEADER}\nk1\t3T3\tkymograph\tp.csv\t25\t2.5\t600:1500\tkymo.png\n")
    (cell,) = read_cell_sheet(sheet, root=tmp_path)
    data = read_cell_data(cell)
    assert any("kymo.png" in n and "not a TIFF" in n for n in data.notes)


# --- the multi-point tool's counters -----------------------------------------------------


def _multipoint(counters: int, per: int, sep: str, blank_between: bool = False, extra="") -> str:
    head = sep.join([" ", "X", "Y", "Counter", "Count"] + ([extra] if extra else []))
    rows, k = [head], 1
    for c in range(counters):
        for i in range(per):
            fields = [str(k), f"{100 + 20 * c + 0.5 * i:.1f}", str(3 * i), str(c), str(i + 1)]
            rows.append(sep.join(fields + (["1"] if extra else [])))
            k += 1
        if blank_between and c < counters - 1:
            rows.append("")
    return "\n".join(rows) + "\n"


@pytest.mark.parametrize("sep", ["\t", ",", ";"])
@pytest.mark.parametrize("counters", [1, 2, 5])
def test_each_counter_of_a_multipoint_table_is_a_path(tmp_path, sep, counters):
    """Fiji's multi-point tool numbers its point types (Counter 0, 1, ...) and counts the
    points of each (Count): one path per counter, in the table's order, never one path of
    all points."""
    path = tmp_path / "marks.txt"
    path.write_text(_multipoint(counters, 4, sep))
    df = read_paths(path, 100.0, "pixel", 100.0, 0.1, 10.0, "y")
    sizes = df.groupby("path_id", sort=False).size()
    assert len(sizes) == counters and (sizes == 4).all()
    if counters > 1:
        assert list(sizes.index) == [f"marks_counter{c}" for c in range(counters)]
    for c, (_, grp) in enumerate(df.groupby("path_id", sort=False)):
        np.testing.assert_allclose(grp.x_um.to_numpy()[0], 0.1 * (100 + 20 * c - 100))


def test_counters_in_blank_line_blocks_and_points_of_a_counter_apart(tmp_path):
    """Blocks and counters together: a path per (block, counter); a counter's points may
    be interleaved with another's (placed alternately) and still form one path."""
    path = tmp_path / "m.txt"
    rows = ["\tX\tY\tCounter\tCount"]
    for i in range(4):  # counters 0 and 1 placed alternately
        rows += [
            f"{2 * i + 1}\t{100 + i}\t{3 * i}\t0\t{i + 1}",
            f"{2 * i + 2}\t{150 + i}\t{3 * i}\t1\t{i + 1}",
        ]
    path.write_text("\n".join(rows) + "\n")
    df = read_paths(path, 100.0, "pixel", 100.0, 0.1, 10.0, "y")
    assert df.groupby("path_id").size().to_dict() == {"m_counter0": 4, "m_counter1": 4}
    path.write_text(_multipoint(2, 3, "\t", blank_between=True))
    df = read_paths(path, 100.0, "pixel", 100.0, 0.1, 10.0, "y")
    assert df.path_id.nunique() == 2


@pytest.mark.parametrize("column", ["Slice", "Frame", "Ch"])
def test_points_on_several_images_of_a_stack_are_refused(tmp_path, column):
    path = tmp_path / "m.txt"
    text = _multipoint(1, 4, "\t", extra=column).splitlines()
    text[-1] = text[-1][: text[-1].rstrip("1").__len__()] + "2"  # the last point on image 2
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(InputError, match=rf"m.txt:5: the points lie on 2 {column.lower()}s"):
        read_paths(path, 100.0, "pixel", 100.0, 0.1, 10.0, "y")


# --- a path id used again -----------------------------------------------------------------


def test_a_path_id_used_again_in_a_later_block_is_refused(tmp_path):
    path = tmp_path / "p.csv"
    rows = ["path_id,t_s,x_um"] + [f"a,{t},1.{t}" for t in (0, 1, 2)]
    rows += [f"b,{t},5.{t}" for t in (0, 1, 2)] + [f"a,{t},9.{t}" for t in (5, 6, 7)]
    path.write_text("\n".join(rows) + "\n")
    with pytest.raises(
        InputError, match=r"p.csv:8: path 'a' has points on lines 2\.\.\. and again"
    ):
        read_paths(path)


def test_paths_interleaved_row_by_row_are_read(tmp_path):
    """A table sorted by time (every path's point at each time) is one valid layout."""
    path = tmp_path / "p.csv"
    rows = ["path_id,t_s,x_um"] + [
        f"{p},{t},{x}.{t}" for t in (0, 1, 2, 3) for p, x in (("a", 1), ("b", 5))
    ]
    path.write_text("\n".join(rows) + "\n")
    df = read_paths(path)
    assert df.groupby("path_id").size().to_dict() == {"a": 4, "b": 4}


# --- the sheet: empty, colliding ids -----------------------------------------------------


def test_a_sheet_with_a_header_and_no_rows_is_an_error(tmp_path):
    sheet = tmp_path / "cells.tsv"
    sheet.write_text(f"{HEADER}\n# no cells yet\n\n")
    with pytest.raises(InputError, match="header and no rows"):
        read_cell_sheet(sheet, root=tmp_path)


def _sheet(tmp_path: Path, ids: list[str]) -> Path:
    (tmp_path / "p.csv").write_text(_paths_text())
    rows = [f"{cid}\t3T3\tkymograph\tp.csv\t25\t2.5\t600:1500\t" for cid in ids]
    sheet = tmp_path / "cells.tsv"
    sheet.write_text("\n".join([HEADER, *rows]) + "\n")
    return sheet


@pytest.mark.parametrize(
    ("ids", "line", "what"),
    [
        (["c1", "C1"], 3, "only by case"),
        (["cell_A", "x", "CELL_a"], 4, "only by case"),
        (["c1", "c1.curves"], 3, "plus '.curves'"),
        (["c1.LR", "c1"], 2, "plus '.LR'"),
        (["a", "b", "a.parameters.x"], 4, "plus '.parameters.x'"),
        (["a.b", "a.b.residuals"], 3, "plus '.residuals'"),
    ],
)
def test_cell_ids_whose_results_would_collide_are_refused_naming_both_rows(
    tmp_path, ids, line, what
):
    sheet = _sheet(tmp_path, ids)
    with pytest.raises(InputError) as err:
        read_cell_sheet(sheet, root=tmp_path)
    msg = str(err.value)
    assert msg.startswith(f"{sheet}:{line}:") and what in msg and "line " in msg


def test_ids_that_only_look_alike_are_fine(tmp_path):
    ids = ["c1", "c10", "c1_a", "c1-b", "c.1", "c2", "c1.2", "c1.curve", "c1.x.lr"]
    sheet = _sheet(tmp_path, ids)
    assert [c.cell_id for c in read_cell_sheet(sheet, root=tmp_path)] == ids


def test_the_result_tags_are_those_of_the_workflow():
    """Every word the rules put between {cell} (or {kcell}, {ecell}) and a result's suffix
    is in RESULT_TAGS, so that the collision rule sees every file name a cell can take."""
    import re

    from rhofit.io.sheet import RESULT_TAGS

    rules = Path(__file__).resolve().parents[2] / "workflow" / "rules"
    text = "".join(p.read_text() for p in rules.glob("*.smk"))
    tags = set(re.findall(r"\{(?:cell|kcell|ecell)\}\.([a-z_]+)\.[a-z]+", text))
    assert tags and tags <= set(RESULT_TAGS), tags - set(RESULT_TAGS)


_ID = st.one_of(
    st.text(string.ascii_letters[:4] + string.digits[:3] + "._", min_size=1, max_size=6),
    st.sampled_from(["a.lr", "A.curves", "a.starts.x", "ab.residuals", "b.LR"]),
).filter(lambda s: s[0].isalnum())


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(ids=st.lists(_ID, min_size=1, max_size=6, unique=True))
def test_any_set_of_ids_is_refused_exactly_when_two_results_share_a_name(tmp_path_factory, ids):
    """The rule as a property: refused if and only if two ids are equal case-folded, or one
    case-folded is another's plus a dot and more; else every row is read."""
    from rhofit.io.sheet import RESULT_TAGS

    keys = [i.casefold() for i in ids]
    clash = len(set(keys)) < len(keys) or any(
        a != b and a.startswith(b + ".") and a[len(b) + 1 :].split(".")[0] in RESULT_TAGS
        for a in keys
        for b in keys
    )
    sheet = _sheet(tmp_path_factory.mktemp("ids"), ids)
    if clash:
        with pytest.raises(InputError):
            read_cell_sheet(sheet, root=sheet.parent)
    else:
        assert [c.cell_id for c in read_cell_sheet(sheet, root=sheet.parent)] == ids


# --- big tables: the vectorised reader and the line-by-line one agree --------------------


def _both(path: Path, columns: dict, monkeypatch) -> tuple:
    def outcome():
        try:
            return delimited.read_table(path, columns), None
        except InputError as exc:
            return None, str(exc)

    fast = outcome()
    with monkeypatch.context() as m:
        m.setattr(delimited, "_read_plain", lambda path, text, columns: None)
        slow = outcome()
    return fast, slow


VARIANTS = {
    "plain": lambda t: t,
    "tabs": lambda t: t.replace(",", "\t"),
    "semicolons": lambda t: t.replace(",", ";"),
    "crlf": lambda t: t.replace("\n", "\r\n"),
    "comments on top": lambda t: "# exported by hand\n#\n" + t,
    "blank lines on top and at the end": lambda t: "\n\n" + t + "\n\n  \n",
    "blank line between rows": lambda t: t.replace("\np1,", "\n\np1,", 1),
    "comment below the header": lambda t: t.replace("\np1,", "\n# p1 was bad\np1,", 1),
    "trailing separators": lambda t: t.replace("\n", ",\n"),
    "quoted ids": lambda t: t.replace("p1,", '"p1",'),
    "spaces around cells": lambda t: t.replace(",", " , "),
    "a missing value": lambda t: t.replace("p2,900,", "p2,900,NA\nx,", 1),
    "a decimal comma": lambda t: t.replace(",", ";").replace(".", ","),
    "a word for a number": lambda t: t.replace("p3,900,", "p3,nine hundred,", 1),
    "inf": lambda t: t.replace("p3,900,", "p3,inf,", 1),
    "an extra field": lambda t: t.replace("p4,0,", "p4,0,1,", 1),
    "a field short": lambda t: t.replace("p4,0,", "p4,", 1),
    "other columns": lambda t: (
        t.replace("x_um\n", "x_um,note\n").replace("\np", ",\np")[:-1] + ",z\n"
    ),
    "ids of a comment sign": lambda t: t.replace("\np5,", "\n#p5,"),
    # a first data row with one field more: the parser alone would take it for an index
    "an extra field on every row": lambda t: t.replace("\np", "\n0,p"),
    "an unnamed index without its header": lambda t: (
        "\n".join([ln if i == 0 else f"{i},{ln}" for i, ln in enumerate(t.splitlines())]) + "\n"
    ),
    "a row short of an unread column": lambda t: (
        t.replace("x_um\n", "x_um,note\n")
        .replace("\np", ",a\np")
        .replace(",a\np0,0,", "\np0,0,", 1)
    ),
    "a commented row behind a label column": lambda t: (
        t.replace("path_id", "label,path_id")
        .replace("\np", "\nA,p")
        .replace("\nA,p3,", "\n#B,p3,", 1)
    ),
}


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_the_vectorised_reader_is_the_line_by_line_one(tmp_path, monkeypatch, variant):
    """On the same file both paths give the same table (values, lines, dialect) or the same
    error: the vectorised one only takes what it is sure of."""
    path = tmp_path / "p.csv"
    # 300 paths: more lines than the vectorised reader leaves to the line-by-line one
    base = _paths_text(300, np.random.default_rng(3))
    text = VARIANTS[variant](base)
    assert text != base or variant == "plain"  # the quirk is in the file
    path.write_text(text)
    columns = {"path_id": str, "t_s": float, "x_um": float}
    (df_a, err_a), (df_b, err_b) = _both(path, columns, monkeypatch)
    assert err_a == err_b
    if df_a is not None:
        pd.testing.assert_frame_equal(df_a, df_b)
        assert df_a.attrs["dialect"] == df_b.attrs["dialect"]


def test_a_big_table_is_read_by_the_vectorised_path(tmp_path, monkeypatch):
    """20,000 paths: the plain file goes through the vectorised reader, and its errors (a
    short path, time going back) are the line-by-line reader's, on the same lines."""
    rng = np.random.default_rng(5)
    text = _paths_text(20000, rng)
    path = tmp_path / "big.csv"
    path.write_text(text)
    calls = []
    plain = delimited._read_plain
    monkeypatch.setattr(delimited, "_read_plain", lambda p, t, c: calls.append(1) or plain(p, t, c))
    df = read_paths(path, 25.0)
    assert calls and len(df) == 80000 and df.line.iloc[-1] == 80001
    lines = text.splitlines()  # path p's rows are lines[1 + 4p : 5 + 4p], file lines + 1
    lines[1 + 4 * 10000 + 1] = lines[40002].replace(",900,", ",-5,")  # p10000 goes back
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"big.csv:40003: path 'p10000': time does not increase"):
        read_paths(path, 25.0)
    del lines[1 + 4 * 13333 : 3 + 4 * 13333]  # p13333, later in the file, left with two points
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"big.csv:40003: path 'p10000'"):
        read_paths(path, 25.0)  # the first problem in the file's order
    del lines[1 + 4 * 5000 : 3 + 4 * 5000]  # p5000, earlier, left with two points (line 20002)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"big.csv:20002: path 'p5000' has 2 point\(s\)"):
        read_paths(path, 25.0)


# --- quirks of valid exports ---------------------------------------------------------------


def test_excels_sep_line_names_the_separator(tmp_path):
    path = tmp_path / "p.csv"
    body = _paths_text(3, sep=";").replace(".", ",")  # the European save: decimal commas
    path.write_text("sep=;\n" + body)
    df = read_paths(path)
    assert df.path_id.nunique() == 3 and df.line.iloc[0] == 3
    path.write_text("sep=,\n" + body)
    with pytest.raises(InputError, match=r"p.csv:2: the first line says the separator is ','"):
        read_paths(path)


def test_xy_text_with_trailing_tabs_is_read(tmp_path):
    path = tmp_path / "m.txt"
    path.write_text("".join(f"{100 + t}\t{t * 3}\t\n" for t in range(5)))
    df = read_paths(path, 100.0, "pixel", 100.0, 0.1, 10.0, "y")
    assert len(df) == 5 and df.t_s.iloc[-1] == 120.0


def test_an_empty_roi_in_a_set_is_refused_not_dropped(tmp_path):
    import zipfile

    import roifile

    path = tmp_path / "RoiSet.zip"
    good = roifile.ImagejRoi.frompoints(np.array([[100.0, 0], [101, 10], [102, 20]]), name="a")
    empty = roifile.ImagejRoi.frompoints(np.array([[100.0, 0], [101, 10], [102, 20]]), name="b")
    good.roitype = empty.roitype = roifile.ROI_TYPE.POLYLINE
    empty.n_coordinates = 0
    empty.integer_coordinates = np.zeros((0, 2), np.int32)
    empty.subpixel_coordinates = np.zeros((0, 2), np.float32)
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("a.roi", good.tobytes())
        zf.writestr("b.roi", empty.tobytes())
    with pytest.raises(InputError, match=r"ROI b \(entry 2\): has no points"):
        read_paths(path, 100.0, "pixel", 100.0, 0.1, 10.0, "y")


def _tiff(path: Path, px_x: float, px_y: float, unit_y: str, finterval=None) -> None:
    import tifffile

    meta = {"unit": "um", "yunit": unit_y, "axes": "YX"}
    if finterval is not None:
        meta["finterval"] = finterval
    tifffile.imwrite(path, np.zeros((300, 400), np.uint8), imagej=True,
                     resolution=(1.0 / px_x, 1.0 / px_y), metadata=meta)  # fmt: skip


def _marks_cell(tmp_path: Path, px_sheet: float, image: str) -> Path:
    (tmp_path / "m.txt").write_text(
        "\n\n".join(
            "\n".join(f"{200 + 5 * p + 0.2 * i}\t{30 * i}" for i in range(9)) for p in range(2)
        )
        + "\n"  # fmt: skip
    )
    head = HEADER + "\tpixel_size_um\tframe_interval_s\tcoord_units\tcenter_x\ttime_axis"
    row = f"k1\t3T3\tkymograph\tm.txt\t25\t2.5\t600:1500\t{image}\t{px_sheet}\t10\tpixel\t200\ty"
    sheet = tmp_path / "cells.tsv"
    sheet.write_text(f"{head}\n{row}\n")
    return sheet


@pytest.mark.parametrize(("px_sheet", "noted"), [(0.1, False), (0.1003, True), (0.1009, True)])
def test_a_pixel_size_rounded_by_hand_is_noted_and_the_sheets_used(tmp_path, px_sheet, noted):
    _tiff(tmp_path / "k.tif", 0.1, 10.0, "s")
    sheet = _marks_cell(tmp_path, px_sheet, "k.tif")
    (cell,) = read_cell_sheet(sheet, root=tmp_path)
    data = read_cell_data(cell)
    note = [n for n in data.notes if n.startswith("pixel_size_um:")]
    assert bool(note) == noted
    if noted:
        assert "rounded?" in note[0] and "sheet's is used" in note[0]
    np.testing.assert_allclose(data.table.x_um.iloc[1], 0.2 * px_sheet)


def test_a_pixel_size_far_from_the_images_is_an_error(tmp_path):
    _tiff(tmp_path / "k.tif", 0.1, 10.0, "s")
    sheet = _marks_cell(tmp_path, 0.105, "k.tif")
    (cell,) = read_cell_sheet(sheet, root=tmp_path)
    with pytest.raises(InputError, match=r"cells.tsv:2: column pixel_size_um: 0.105 um"):
        read_cell_data(cell)


def test_a_resliced_tiff_with_both_axes_in_um_takes_time_from_the_sheet(tmp_path):
    """A reslice of a stack keeps the spatial calibration on both axes; the sheet's
    frame_interval_s and time_axis say the rows are frames: read, with a note."""
    _tiff(tmp_path / "k.tif", 0.1, 0.1, "um")
    sheet = _marks_cell(tmp_path, 0.1, "k.tif")
    (cell,) = read_cell_sheet(sheet, root=tmp_path)
    data = read_cell_data(cell)
    assert any("reslice" in n and "frame_interval_s 10 s" in n for n in data.notes)
    assert data.table.t_s.max() == pytest.approx(240.0 * 10.0)


# --- units that a comment or a magnitude contradicts ---------------------------------------


@pytest.mark.parametrize(
    ("comment", "column", "bad"),
    [
        ("# strain energy in fJ", "strain_energy_pJ", "fJ"),
        ("# W (nJ), exported from the TFM script", "strain_energy_pJ", "nJ"),
        ("# energies in joules", "strain_energy_pJ", "joules"),
        ("# energy in pJ; the old file was in fJ", "strain_energy_pJ", None),
        ("# recorded 2026-12-01, cell 3", "strain_energy_pJ", None),
    ],
)
def test_a_comment_naming_another_energy_unit_is_refused(tmp_path, comment, column, bad):
    path = tmp_path / "w.csv"
    rows = [comment, f"t_s,{column}"] + [f"{t},{0.5 + 1e-4 * t:.5f}" for t in range(10, 400, 10)]
    path.write_text("\n".join(rows) + "\n")
    if bad is None:
        assert len(read_strain_energy(path)) == 39
        return
    with pytest.raises(InputError, match=rf"w.csv:1: a comment says '{bad}'"):
        read_strain_energy(path)


@pytest.mark.parametrize(
    ("comment", "refused"),
    [("# positions in mm", True), ("# x in pixels", True), ("# x in um, every 3 px", False),
     ("# x in µm", False), ("# marked by hand", False)],
)  # fmt: skip
def test_a_comment_naming_another_length_unit_is_refused(tmp_path, comment, refused):
    path = tmp_path / "p.csv"
    path.write_text(comment + "\n" + _paths_text(2))
    if refused:
        with pytest.raises(InputError, match=r"p.csv:1: a comment says"):
            read_paths(path)
    else:
        assert read_paths(path).path_id.nunique() == 2


def test_positions_in_millimetres_in_an_um_column_are_refused(tmp_path):
    """Paths of a 25 um bar whose marks all lie within 0.03 of the centre: mm, not um."""
    text = _paths_text(3)
    lines = [text.splitlines()[0]]
    for ln in text.splitlines()[1:]:
        pid, t, x = ln.split(",")
        lines.append(f"{pid},{t},{float(x) / 1000:.6f}")
    (tmp_path / "p.csv").write_text("\n".join(lines) + "\n")
    sheet = tmp_path / "cells.tsv"
    sheet.write_text(f"{HEADER}\nk1\t3T3\tkymograph\tp.csv\t25\t2.5\t600:1500\t\n")
    (cell,) = read_cell_sheet(sheet, root=tmp_path)
    with pytest.raises(InputError, match=r"p.csv:\d+: every position lies within .* \(millimetres"):
        read_cell_data(cell)


@pytest.mark.parametrize(("scale", "warned"), [(1.0, None), (1e-3, "nJ"), (1e3, "fJ")])
def test_a_trace_of_unusual_size_for_pj_is_warned_of(tmp_path, scale, warned):
    w = tmp_path / "w.csv"
    rows = ["t_s,strain_energy_pJ"] + [
        f"{t},{scale * (0.5 + 1e-4 * t):.6g}" for t in range(10, 2700, 10)
    ]
    w.write_text("\n".join(rows) + "\n")
    sheet = tmp_path / "cells.tsv"
    sheet.write_text(
        "cell_id\tcondition\tscene\tdata\tL_um\tl0_um\tpulses\twidth_um\n"
        "s1\t3T3\tstrain_energy\tw.csv\t25\t6\t300:600\t30\n"
    )
    (cell,) = read_cell_sheet(sheet, root=tmp_path)
    warnings = read_cell_data(cell).warnings
    found = [m for m in warnings if "strain energy is" in m]
    if warned is None:
        assert not found
    else:
        assert len(found) == 1 and f"saved in {warned}" in found[0]


def test_a_comment_that_only_mentions_a_unit_is_read(tmp_path):
    """Comments labs write that name units without saying the numbers are in them."""
    path = tmp_path / "p.csv"
    for comment in ("# m = 3", "# 488 nm laser, 60x oil", "# 35 mm glass-bottom dish",
                    "# x in μm", "# positions converted from pixels to microns",
                    "# Acquired with 60x objective, 0.1 um/px"):  # fmt: skip
        path.write_text(comment + "\n" + _paths_text(2))
        assert read_paths(path).path_id.nunique() == 2, comment
    w = tmp_path / "w.csv"
    rows = ["# analysed by J. Smith", "t_s,strain_energy_pJ"]
    w.write_text("\n".join(rows + [f"{t},{0.5 + 1e-4 * t:.5f}" for t in range(10, 400, 10)]))
    assert len(read_strain_energy(w)) == 39


def test_the_first_problem_in_the_files_order_is_named_whatever_its_kind(tmp_path):
    """A short path before a reused id: the short one is named (as the per-path loop did);
    a table sorted by time, where a path's rows are apart, is read."""
    path = tmp_path / "p.csv"
    rows = [
        "A,0,1",
        "A,1,1",
        "B,0,2",
        "B,1,2",
        "B,2,2",
        "C,0,3",
        "C,1,3",
        "C,2,3",
        "B,5,2",
        "B,6,2",
    ]
    path.write_text("path_id,t_s,x_um\n" + "\n".join(rows) + "\n")
    with pytest.raises(InputError, match=r"p.csv:2: path 'A' has 2 point"):
        read_paths(path)
    rows = ["p1,0,1", "p1,10,1", "p2,20,2", "p2,30,2", "p1,40,1", "p1,50,1", "p2,60,2"]
    path.write_text("path_id,t_s,x_um\n" + "\n".join(rows) + "\n")
    assert read_paths(path).groupby("path_id").size().to_dict() == {"p1": 4, "p2": 3}


def test_a_sheet_note_with_a_line_break_or_of_200_kb_is_read(tmp_path):
    """A spreadsheet's quoted note over two lines, and a note longer than csv's default
    field limit (128 kB): both rows read, the lines after them numbered as in the file."""
    (tmp_path / "p.csv").write_text(_paths_text())
    head = "cell_id\tcondition\tscene\tdata\tL_um\tl0_um\tpulses\tnotes"
    row = "\t3T3\tkymograph\tp.csv\t25\t2.5\t600:1500\t"
    rows = [f'k1{row}"bleached at the end\nof the record"', f"k2{row}{'x' * 200_000}", f"k3{row}"]
    sheet = tmp_path / "cells.tsv"
    sheet.write_text("\n".join([head, *rows, "k4\t3T3\tkymograph\tp.csv\t25\t2.5\tnope\t"]) + "\n")
    with pytest.raises(InputError, match=r"cells.tsv:6: column pulses"):
        read_cell_sheet(sheet, root=tmp_path)  # the row after them, on its own line
    sheet.write_text("\n".join([head, *rows]) + "\n")
    cells = read_cell_sheet(sheet, root=tmp_path)
    assert [(c.cell_id, c.line) for c in cells] == [("k1", 2), ("k2", 4), ("k3", 5)]
    assert cells[0].notes == "bleached at the end\nof the record" and len(cells[1].notes) == 200_000


@pytest.mark.parametrize("sep", [",", ";", "\t"])
def test_a_table_of_another_kind_is_named_as_what_it_is(tmp_path, sep):
    """A strain-energy trace given as marked paths (or the other way round) is named as
    what it is, not as a missing column; so is the cell sheet given as data."""
    w = tmp_path / "w.csv"
    w.write_text(
        sep.join(["t_s", "strain_energy_pJ"])
        + "\n"
        + "".join(f"{t}{sep}0.5\n" for t in range(10, 60, 10))
    )
    p = tmp_path / "p.csv"
    p.write_text(_paths_text(2, sep=sep))
    with pytest.raises(
        InputError, match=r"w.csv:1: this is a strain-energy trace .* not a table of marked paths"
    ):
        read_paths(w)
    with pytest.raises(
        InputError, match=r"p.csv:1: this is a table of marked paths .* not a strain-energy trace"
    ):
        read_strain_energy(p)
    s = tmp_path / "s.csv"
    s.write_text(
        sep.join(["cell_id", "condition", "scene", "data", "t_s"])
        + "\n"
        + sep.join(["k1", "3T3", "kymograph", "p.csv", "1"])
        + "\n"
    )
    with pytest.raises(InputError, match=r"s.csv:1: this is a cell sheet"):
        read_strain_energy(s)
