"""Marked paths: tidy CSV, ImageJ ROIs built with roifile, XY text; units and bad input."""

import numpy as np
import pandas as pd
import pytest
import roifile
from hypothesis import given, settings
from hypothesis import strategies as st

from rhofit.io.errors import InputError
from rhofit.io.paths import read_paths


def _csv(tmp_path, text, name="p.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


GOOD = "path_id,t_s,x_um\na,0,5.0\na,100,4.8\na,200,4.6\nb,0,-7\nb,50,-6.9\nb,300,-6.5\n"


def test_csv(tmp_path):
    df = read_paths(_csv(tmp_path, GOOD), L_um=25)
    assert list(df.columns) == ["path_id", "t_s", "x_um", "line"]
    assert df.path_id.tolist() == ["a"] * 3 + ["b"] * 3
    assert df.line.tolist() == [2, 3, 4, 5, 6, 7]
    np.testing.assert_allclose(df.x_um, [5, 4.8, 4.6, -7, -6.9, -6.5])


def test_csv_columns_in_any_order_and_comments(tmp_path):
    text = "# marked by hand\nx_um,path_id,t_s,comment\n1,a,0,x\n2,a,1,y\n3,a,2,z\n"
    df = read_paths(_csv(tmp_path, text))
    assert df.x_um.tolist() == [1, 2, 3] and df.line.tolist() == [3, 4, 5]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (GOOD.replace("x_um", "x_mu"), "p.csv:1: missing column 'x_um' (found 'x_mu': misspelt?)"),
        (GOOD.replace("4.8", "nan"), "p.csv:3: column x_um: missing value (nan)"),
        (GOOD.replace("4.8", ""), "p.csv:3: column x_um: missing value (empty)"),
        (
            GOOD.replace("4.8", "4,8"),
            "p.csv:3: expected 3 comma-separated fields as in the "
            "header, found 4 (a decimal comma in a comma-separated file?",
        ),
        (GOOD.replace("4.8", "four"), "p.csv:3: column x_um: 'four' is not a number"),
        (GOOD.replace("a,200", "a,100"), "p.csv:4: path 'a': time does not increase"),
        (GOOD.replace("b,300,-6.5\n", ""), "p.csv:5: path 'b' has 2 point(s); at least 3"),
        (GOOD.replace("-6.5", "-26.5"), "p.csv:7: path 'b': x_um = -26.5 lies outside +-L_um"),
        (GOOD.replace("b,0,", "b,-10,"), "p.csv:5: t_s = -10 is before the start of the record"),
        ("path_id,t_s,x_um\n", "p.csv:1: no data rows below the header"),
        ("", "p.csv: empty file"),
        (GOOD.replace("a,0,5.0", "a,inf,5.0"), "p.csv:2: column t_s: 'inf' is not finite"),
    ],
)
def test_bad_csv(tmp_path, text, message):
    with pytest.raises(InputError) as err:
        read_paths(_csv(tmp_path, text), L_um=25)
    assert message in str(err.value)


def test_missing_file_and_bad_encoding(tmp_path):
    with pytest.raises(InputError, match="nope.csv: file not found"):
        read_paths(tmp_path / "nope.csv")
    p = tmp_path / "latin.csv"
    p.write_bytes("path_id,t_s,x_um\n\xe9,0,1\n".encode("latin-1"))
    with pytest.raises(InputError, match=r"latin.csv:2: not UTF-8 text"):
        read_paths(p)


def _roi(points, name, kind=roifile.ROI_TYPE.POLYLINE):
    roi = roifile.ImagejRoi.frompoints(np.asarray(points, dtype=float), name=name)
    roi.roitype = kind
    return roi


def test_roi_zip_in_pixels(tmp_path):
    p = tmp_path / "RoiSet.zip"
    # x in pixels around the centre 100, y = frame rows
    roifile.roiwrite(
        p,
        [
            _roi([[110, 0], [109.5, 10], [108.25, 20]], "right"),
            _roi([[80, 30], [81, 20], [82, 5]], "left"),
        ],
    )  # drawn upwards
    df = read_paths(
        p,
        L_um=25,
        units="pixel",
        center_x=100,
        pixel_size_um=0.2,
        frame_interval_s=10,
        time_axis="y",
    )
    right = df[df.path_id == "right"]
    np.testing.assert_allclose(right.x_um, [2.0, 1.9, 1.65], atol=1e-5)
    np.testing.assert_allclose(right.t_s, [0, 100, 200])
    left = df[df.path_id == "left"]
    np.testing.assert_allclose(left.t_s, [50, 200, 300])  # reversed into time order
    np.testing.assert_allclose(left.x_um, [-3.6, -3.8, -4.0], atol=1e-5)


def test_a_roi_is_pixels_whatever_the_declared_units(tmp_path):
    """ImageJ ROI files store pixels always: a calibrated declaration is refused (it was
    read, multiplying positions by the wrong factor)."""
    p = tmp_path / "one.roi"
    _roi([[12.5, 0], [12.0, 60], [11.0, 120]], "f1").tofile(p)
    with pytest.raises(
        InputError,
        match=r"one.roi: coord_units = calibrated: ImageJ ROI files "
        r"store pixel coordinates",
    ):
        read_paths(p, units="calibrated", center_x=10.0, time_axis="y")
    df = read_paths(
        p, units="pixel", center_x=10.0, pixel_size_um=0.5, frame_interval_s=2, time_axis="y"
    )
    np.testing.assert_allclose(df.x_um, [1.25, 1.0, 0.5], atol=1e-6)
    np.testing.assert_allclose(df.t_s, [0, 120, 240])


def test_time_along_x(tmp_path):
    """A kymograph with time in the horizontal: X is the frame, Y the position."""
    p = tmp_path / "one.roi"
    _roi([[0, 112.5], [60, 112.0], [120, 111.0]], "f1").tofile(p)
    df = read_paths(
        p, units="pixel", center_x=100.0, pixel_size_um=0.2, frame_interval_s=5, time_axis="x"
    )
    np.testing.assert_allclose(df.x_um, [2.5, 2.4, 2.2], atol=1e-6)
    np.testing.assert_allclose(df.t_s, [0, 300, 600])
    with pytest.raises(InputError, match="ImageJ input needs coord_units, center_x and time_axis"):
        read_paths(p, units="pixel", center_x=100.0, pixel_size_um=0.2, frame_interval_s=5)


PX = {"units": "pixel", "center_x": 0, "pixel_size_um": 1, "frame_interval_s": 1, "time_axis": "y"}


def test_bad_rois(tmp_path):
    p = tmp_path / "RoiSet.zip"
    rect = roifile.ImagejRoi.frompoints(np.array([[1.0, 1.0], [5.0, 5.0]]), name="box")
    rect.roitype = roifile.ROI_TYPE.RECT
    roifile.roiwrite(p, [_roi([[1, 0], [2, 1], [3, 2]], "ok"), rect])
    with pytest.raises(InputError, match=r"ROI box \(entry 2\): is a rectangle ROI, not a line"):
        read_paths(p, **PX)
    roifile.roiwrite(p, [_roi([[1, 0], [2, 5], [3, 2]], "zigzag")], mode="w")
    with pytest.raises(InputError, match=r"ROI zigzag \(entry 1\): path 'zigzag': time does"):
        read_paths(p, **PX)
    junk = tmp_path / "junk.zip"
    junk.write_bytes(b"not a zip")
    with pytest.raises(InputError, match="junk.zip: not an ImageJ ROI zip"):
        read_paths(junk, **PX)
    with pytest.raises(InputError, match="ImageJ input needs coord_units, center_x and time"):
        read_paths(junk)


def test_xy_text(tmp_path):
    text = "X\tY\n110\t0\n109\t10\n108\t20\n\n90\t0\n91\t10\n92\t20\n"
    p = _csv(tmp_path, text, "paths.txt")
    df = read_paths(
        p, units="pixel", center_x=100, pixel_size_um=0.5, frame_interval_s=2, time_axis="y"
    )
    assert df.path_id.unique().tolist() == ["paths_1", "paths_2"]
    np.testing.assert_allclose(df.x_um, [5, 4.5, 4, -5, -4.5, -4])
    np.testing.assert_allclose(df.t_s, [0, 20, 40, 0, 20, 40])
    bad = _csv(tmp_path, "1 2\n3 x\n", "bad.txt")
    with pytest.raises(InputError, match=r"bad.txt:2: 'x' is not a number \(expected X Y\)"):
        read_paths(bad, **PX)


@settings(max_examples=40, deadline=None)
@given(
    x=st.lists(st.floats(-20, 20), min_size=3, max_size=15),
    px=st.floats(0.05, 1.0),
    dt=st.floats(0.5, 30.0),
    center=st.floats(0, 400),
)
def test_roi_round_trip(tmp_path_factory, x, px, dt, center):
    """µm -> pixels -> ROI -> rhofit gives back the µm and seconds (float32 storage)."""
    tmp = tmp_path_factory.mktemp("rt")
    t = dt * np.arange(len(x))
    pts = np.column_stack([np.array(x) / px + center, t / dt])
    p = tmp / "r.roi"
    _roi(pts, "p").tofile(p)
    df = read_paths(
        p, units="pixel", center_x=center, pixel_size_um=px, frame_interval_s=dt, time_axis="y"
    )
    np.testing.assert_allclose(df.t_s, t, rtol=1e-6, atol=1e-4 * dt)
    np.testing.assert_allclose(df.x_um, x, atol=1e-4 * max(1.0, center * px))


def test_shipped_roi_zip_matches_its_csv():
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    sheet = pd.read_csv(repo / "data" / "synthetic" / "cells.tsv", sep="\t", comment="#")
    row = sheet.set_index("cell_id").loc["3T3_k01"]  # the calibration the sheet states
    roi = read_paths(
        repo / row.data,
        units=row.coord_units,
        center_x=float(row.center_x),
        pixel_size_um=float(row.pixel_size_um),
        frame_interval_s=float(row.frame_interval_s),
        time_axis=row.time_axis,
    )
    csv = pd.read_csv(repo / "data" / "synthetic" / "3T3_k01" / "paths.csv")
    np.testing.assert_allclose(roi.t_s, csv.t_s)
    np.testing.assert_allclose(roi.x_um, csv.x_um, atol=1e-4)
