"""Issue 15, case by case: each silent misread or misleading message it lists, as it was found.

The realistic-input suite (``test_realistic_inputs.py``) covers these habits more broadly;
here is the exact example of each, so a regression shows under the issue's own words.
"""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest
import roifile

from rhofit.io.cells import read_cell_data
from rhofit.io.energy import read_strain_energy
from rhofit.io.errors import InputError
from rhofit.io.paths import read_paths
from rhofit.io.sheet import read_cell_sheet

PX = {"units": "pixel", "center_x": 0.0, "pixel_size_um": 1.0, "frame_interval_s": 1.0}
CAL = {"units": "calibrated", "center_x": 0.0}


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_bytes(text.encode() if isinstance(text, str) else text)
    return p


def test_xy_text_with_decimal_commas_is_read_right(tmp_path):
    # was: X = 27, Y = 500 (every comma a separator, the first two tokens kept)
    p = _write(tmp_path, "m.txt", "27,0500\t0,0000\n26,5000\t10,0000\n26,0000\t20,0000\n")
    df = read_paths(p, time_axis="y", **CAL)
    np.testing.assert_allclose(df.x_um, [27.05, 26.5, 26.0])
    np.testing.assert_allclose(df.t_s, [0, 10, 20])


def test_a_results_table_index_is_not_read_as_x(tmp_path):
    # was: the index column read as X, the Y column dropped without notice
    text = " \tX\tY\n1\t27.05\t0\n2\t26.5\t10\n3\t26\t20\n"
    df = read_paths(_write(tmp_path, "m.txt", text), time_axis="y", **CAL)
    np.testing.assert_allclose(df.x_um, [27.05, 26.5, 26.0])
    without_header = text.split("\n", 1)[1]
    with pytest.raises(InputError, match=r"m.txt:1: 3 tab-separated fields: which are X and Y"):
        read_paths(_write(tmp_path, "m.txt", without_header), time_axis="y", **CAL)


def test_calibrated_rois_are_refused(tmp_path):
    # was: accepted, positions multiplied by the wrong factor (10x)
    roi = roifile.ImagejRoi.frompoints(np.array([[12.5, 0], [12.0, 6], [11.0, 12]]), name="f")
    roi.roitype = roifile.ROI_TYPE.POLYLINE
    p = tmp_path / "one.roi"
    roi.tofile(p)
    with pytest.raises(InputError, match="ImageJ ROI files store pixel coordinates"):
        read_paths(p, time_axis="y", **CAL)


@pytest.mark.parametrize("line", ["#3,0,5.0", "#3 ,0,5.0", "  #3,0,5.0"])
def test_a_data_line_starting_with_hash_is_never_dropped(tmp_path, line):
    # was: dropped as a comment, quoted or not
    text = f"path_id,t_s,x_um\n{line}\n#3,10,5.1\n#3,20,5.2\n"
    with pytest.raises(InputError, match=r"m.csv:2: line starts with '#' below the header"):
        read_paths(_write(tmp_path, "m.csv", text))
    quoted = text.replace("#3", '"#3"').replace('"#3" ', '"#3"').replace('  "', '"')
    df = read_paths(_write(tmp_path, "m.csv", quoted))
    assert df.path_id.unique().tolist() == ["#3"] and len(df) == 3


def test_two_rois_with_one_name_are_not_merged(tmp_path):
    # was: merged into one path (8 points from two 4-point marks)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for k, entry in enumerate(["p1.roi", "p1-1.roi"]):
            pts = np.column_stack([np.full(4, 10.0 + k), np.arange(4.0)])
            roi = roifile.ImagejRoi.frompoints(pts, name="p1")
            roi.roitype = roifile.ROI_TYPE.POLYLINE
            zf.writestr(entry, roi.tobytes())
    p = _write(tmp_path, "RoiSet.zip", buf.getvalue())
    with pytest.raises(InputError, match=r"ROI p1 \(entry 2\): two ROIs are named 'p1'"):
        read_paths(p, time_axis="y", **PX)


def test_duplicate_column_names_are_refused(tmp_path):
    # was: last wins in the sheet, first wins in CSVs
    csv = "path_id,t_s,x_um,x_um\na,0,1,9\na,1,1,9\na,2,1,9\n"
    with pytest.raises(InputError, match=r"m.csv:1: column 'x_um' appears twice"):
        read_paths(_write(tmp_path, "m.csv", csv))
    sheet = (
        "cell_id\tcondition\tscene\tdata\tL_um\tl0_um\tpulses\tL_um\n"
        "k1\t3T3\tkymograph\tm.csv\t25\t2.5\t1:2\t30\n"
    )
    with pytest.raises(InputError, match=r"cells.tsv:1: column 'L_um' appears twice"):
        read_cell_sheet(_write(tmp_path, "cells.tsv", sheet), root=tmp_path)


def test_time_along_x_is_read_as_declared(tmp_path):
    # was: assumed position along x (plausible nonsense for a kymograph with time along x)
    text = "0\t30.5\n10\t30.0\n20\t29.0\n"  # X = time (s), Y = position (um)
    df = read_paths(_write(tmp_path, "m.txt", text), time_axis="x", **CAL)
    np.testing.assert_allclose(df.t_s, [0, 10, 20])
    np.testing.assert_allclose(df.x_um, [30.5, 30.0, 29.0])


def _sheet(tmp_path, data, pulses="600:1500", extra=""):
    head = "cell_id\tcondition\tscene\tdata\tL_um\tl0_um\tpulses\twidth_um\n"
    return _write(
        tmp_path, "cells.tsv", head + f"s1\t3T3\tstrain_energy\t{data}\t25\t8\t{pulses}\t30\n"
    )


def test_a_pulse_before_the_first_sample_is_refused(tmp_path):
    _write(tmp_path, "w.csv", "t_s,strain_energy_pJ\n1000,0.1\n1010,0.2\n1020,0.3\n")
    (cell,) = read_cell_sheet(_sheet(tmp_path, "w.csv", "300:600"), root=tmp_path)
    with pytest.raises(
        InputError,
        match=r"cells.tsv:2: column pulses: pulse 300:600 .* ends "
        r"before the first sample of w.csv \(t = 1000 s\)",
    ):
        read_cell_data(cell)


@pytest.mark.parametrize(
    ("scale", "message"),
    [(1e-12, "every strain_energy_pJ is below"), (1e3 * 1e2, "implausible for pJ")],
)
def test_strain_energies_in_j_or_fj_are_refused(tmp_path, scale, message):
    rows = "".join(f"{t},{0.2 * scale:.6e}\n" for t in (10, 20, 30))
    with pytest.raises(InputError, match=message):
        read_strain_energy(_write(tmp_path, "w.csv", "t_s,strain_energy_pJ\n" + rows))


def test_a_stray_blank_line_is_said_at_check_time(tmp_path):
    _write(tmp_path, "m.txt", "10\t0\n10\t1\n10\t2\n\n10\t3\n10\t4\n10\t5\n")
    head = "cell_id\tcondition\tscene\tdata\tL_um\tl0_um\tpulses\tpixel_size_um\t"
    head += "frame_interval_s\tcoord_units\tcenter_x\ttime_axis\n"
    row = "k1\t3T3\tkymograph\tm.txt\t25\t2.5\t1:2\t1\t1\tpixel\t0\ty\n"
    (cell,) = read_cell_sheet(_write(tmp_path, "cells.tsv", head + row), root=tmp_path)
    data = read_cell_data(cell)
    assert "one path split by the blank line above line 5?" in " ".join(data.warnings)


def test_calibrated_xy_declared_as_pixels_shows_at_check_time(tmp_path):
    # was: accepted silently with times x10; without an image to check against, a warning
    text = "".join(f"{27.0 - 0.0001 * t:.4f}\t{t:.4f}\n" for t in range(0, 2701, 300))
    _write(tmp_path, "m.txt", text)
    head = "cell_id\tcondition\tscene\tdata\tL_um\tl0_um\tpulses\tpixel_size_um\t"
    head += "frame_interval_s\tcoord_units\tcenter_x\ttime_axis\n"
    row = "k1\t3T3\tkymograph\tm.txt\t25\t2.5\t600:1500\t0.1\t10\tpixel\t250\ty\n"
    (cell,) = read_cell_sheet(_write(tmp_path, "cells.tsv", head + row), root=tmp_path)
    data = read_cell_data(cell)
    assert data.t_range == (0.0, 27000.0)
    assert "within the first 10 % of the record (0-27000 s): is the time unit" in " ".join(
        data.warnings
    )


@pytest.mark.parametrize("sep", [";", "\t"])
def test_semicolon_and_tab_csvs_are_read_not_called_misspelt(tmp_path, sep):
    text = sep.join(["path_id", "t_s", "x_um"]) + "\n"
    text += "".join(
        sep.join(["a", str(t), "1,5" if sep == ";" else "1.5"]) + "\n" for t in (0, 1, 2)
    )
    df = read_paths(_write(tmp_path, "m.csv", text))
    assert df.x_um.tolist() == [1.5, 1.5, 1.5]


def test_a_header_ending_in_a_tab_is_fine(tmp_path):
    # was: unknown column ''
    head = "cell_id\tcondition\tscene\tdata\tL_um\tl0_um\tpulses\twidth_um\t\n"
    p = _write(tmp_path, "cells.tsv", head + "s1\t3T3\tstrain_energy\tw.csv\t25\t8\t1:2\t30\t\n")
    assert read_cell_sheet(p, root=tmp_path)[0].width_um == 30


def test_a_macos_zip_is_read_and_the_skipped_entries_named(tmp_path):
    # was: refused whole without naming the entry
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        pts = np.column_stack([np.full(3, 10.0), np.arange(3.0)])
        roi = roifile.ImagejRoi.frompoints(pts, name="p1")
        roi.roitype = roifile.ROI_TYPE.POLYLINE
        zf.writestr("p1.roi", roi.tobytes())
        zf.writestr("__MACOSX/._p1.roi", b"\x00\x05\x16\x07\x00\x02\x00\x00Mac OS X")
    notes: list[str] = []
    df = read_paths(
        _write(tmp_path, "RoiSet.zip", buf.getvalue()), time_axis="y", notes=notes, **PX
    )
    assert len(df) == 3 and "skipped 1 macOS metadata entry (__MACOSX/._p1.roi)" in notes[0]


def test_trailing_optional_cells_may_be_omitted(tmp_path):
    # was: refused by field count
    head = "cell_id\tcondition\tscene\tdata\tL_um\tl0_um\tpulses\twidth_um\tnotes\timage\n"
    p = _write(tmp_path, "cells.tsv", head + "s1\t3T3\tstrain_energy\tw.csv\t25\t8\t1:2\t30\n")
    (cell,) = read_cell_sheet(p, root=tmp_path)
    assert cell.notes == "" and cell.image is None
