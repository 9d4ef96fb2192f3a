"""Property-based bad-input suite: every reader, fed truncated, shuffled, wrongly typed,
wrongly encoded, binary, empty or huge files, either returns a valid table or raises an
InputError that names the file (and the line, where there is one). Never a traceback from
deep inside pandas, csv, yaml or roifile.

The number of cases tried per reader is set by hypothesis' ``max_examples`` below; the
README quotes the total.
"""

from __future__ import annotations

import io
import math
import os
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
import roifile
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rhofit.io.energy import read_strain_energy
from rhofit.io.errors import InputError
from rhofit.io.parameter_table import read_parameter_table
from rhofit.io.params import read_parameters
from rhofit.io.paths import read_paths
from rhofit.io.sheet import read_cell_sheet

ROOT = Path(__file__).resolve().parents[2]
# cases per reader; RHOFIT_EXAMPLES=5000 for a deeper run by hand
EXAMPLES = int(os.environ.get("RHOFIT_EXAMPLES", "150"))
SETTINGS = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

# --- valid files to start from ------------------------------------------------------------


def _paths_csv() -> bytes:
    rows = ["path_id,t_s,x_um"]
    for p in ("a", "b"):
        rows += [f"{p},{t:g},{3.0 + 0.001 * t:.4f}" for t in range(0, 2700, 300)]
    return ("\n".join(rows) + "\n").encode()


def _energy_csv() -> bytes:
    rows = ["t_s,strain_energy_pJ"] + [f"{t},{0.1 + 1e-5 * t:.5f}" for t in range(10, 400, 10)]
    return ("\n".join(rows) + "\n").encode()


def _xy_text() -> bytes:
    return b"".join(f"{100 + 0.01 * t:.2f}\t{t}\n".encode() for t in range(0, 270, 20))


def _roi_zip() -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for i in range(2):
            pts = np.column_stack([np.linspace(100, 110, 8) + i, np.linspace(0, 260, 8)])
            roi = roifile.ImagejRoi.frompoints(pts, name=f"p{i}")
            roi.roitype = roifile.ROI_TYPE.POLYLINE
            zf.writestr(f"p{i}.roi", roi.tobytes())
    return buf.getvalue()


def _roi_single() -> bytes:
    pts = np.column_stack([np.linspace(100, 110, 8), np.linspace(0, 260, 8)])
    roi = roifile.ImagejRoi.frompoints(pts, name="p")
    roi.roitype = roifile.ROI_TYPE.POLYLINE
    return roi.tobytes()


def _sheet() -> bytes:
    head = "cell_id\tcondition\tscene\tdata\tL_um\tl0_um\tpulses\twidth_um\n"
    rows = [
        "k1\t3T3\tkymograph\tpaths.csv\t25\t2.5\t600:1500\t\n",
        "s1\t3T3\tstrain_energy\tw.csv\t25\t8\t300:600;1500:1800\t30\n",
    ]
    return (head + "".join(rows)).encode()


def _params_yaml() -> bytes:
    return (
        b"E_Pa: 2300\neta_Pa_s: 6.8e6\ngamma_Pa_s_per_um2: 3.0e4\nL_um: 30\nl0_um: 2.5\n"
        b"sigma_out_Pa: 500\npulses:\n  - {t_on_s: 600, t_off_s: 1500, sigma_act_Pa: 5000,"
        b" tau_act_s: 60, tau_rel_s: 120, sigma_rel_Pa: 500}\n"
    )


def _parameter_table() -> bytes:
    return (ROOT / "config" / "parameters.tsv").read_bytes()


# --- mutations --------------------------------------------------------------------------------


def _mutations(data: bytes):
    lines = data.split(b"\n")
    return st.one_of(
        st.integers(0, len(data)).map(lambda k: data[:k]),  # truncated
        st.permutations(lines).map(lambda ls: b"\n".join(ls)),  # shuffled lines
        st.tuples(st.integers(0, max(len(data) - 1, 0)), st.binary(min_size=1, max_size=8)).map(
            lambda kb: data[: kb[0]] + kb[1] + data[kb[0] + len(kb[1]) :]
        ),  # overwritten bytes (binary junk)
        st.tuples(
            st.integers(0, max(len(lines) - 1, 0)),
            st.text(alphabet=st.characters(codec="utf-8"), max_size=12),
        ).map(
            lambda it: b"\n".join(
                (
                    re.sub(rb"[^,\t\s]+", lambda m, t=it[1]: t.encode(), ln, count=1)
                    if j == it[0]
                    else ln
                )
                for j, ln in enumerate(lines)
            )
        ),  # a field replaced by text (wrongly typed)
        st.sampled_from(["utf-16", "utf-32", "cp1252"]).map(
            lambda enc: data.decode("utf-8", "replace").replace("a", "ä").encode(enc, "replace")
        ),  # wrongly encoded
        st.binary(max_size=200),  # not the format at all
        st.just(b""),  # empty
        st.integers(1, 4).map(lambda k: b"\n".join(lines[:1] + lines[1:] * k)),  # duplicated
    )


def _check(exc: InputError, path: Path) -> None:
    msg = str(exc)
    assert msg.startswith(str(path)), msg
    assert exc.what and "Traceback" not in msg
    if exc.line is not None:
        assert msg.startswith(f"{path}:{exc.line}: ")


def _run(read, path: Path, blob: bytes, valid):
    path.write_bytes(blob)
    try:
        out = read(path)
    except InputError as exc:
        _check(exc, path)
        return
    valid(out)


def _valid_paths(df):
    assert list(df.columns) == ["path_id", "t_s", "x_um", "line"]
    assert df.t_s.map(math.isfinite).all() and df.x_um.map(math.isfinite).all()
    for _, g in df.groupby("path_id"):
        assert len(g) >= 3 and (np.diff(g.t_s.to_numpy()) > 0).all()
    assert (df.x_um.abs() <= 25).all() and (df.t_s >= 0).all()


def _valid_energy(df):
    assert len(df) >= 3 and (np.diff(df.t_s.to_numpy()) > 0).all()
    assert (df.strain_energy_pJ >= 0).all() and (df.t_s >= 0).all()


def _reader(kind):
    if kind == "csv":
        return lambda p: read_paths(p, L_um=25.0)
    if kind in ("roi", "zip", "txt"):
        return lambda p: read_paths(
            p,
            L_um=25.0,
            units="pixel",
            center_x=100.0,
            pixel_size_um=0.1,
            frame_interval_s=10,
            time_axis="y",
        )
    raise AssertionError(kind)


CASES = {
    "csv": _paths_csv(),
    "txt": _xy_text(),
    "zip": _roi_zip(),
    "roi": _roi_single(),
}


@pytest.mark.parametrize("suffix", sorted(CASES))
def test_path_readers_on_mutated_files(tmp_path, suffix):
    @SETTINGS
    @given(blob=_mutations(CASES[suffix]))
    def run(blob):
        _run(_reader(suffix), tmp_path / f"marks.{suffix}", blob, _valid_paths)

    run()


def test_strain_energy_reader_on_mutated_files(tmp_path):
    @SETTINGS
    @given(blob=_mutations(_energy_csv()))
    def run(blob):
        _run(read_strain_energy, tmp_path / "w.csv", blob, _valid_energy)

    run()


def test_cell_sheet_on_mutated_files(tmp_path):
    (tmp_path / "paths.csv").write_bytes(_paths_csv())
    (tmp_path / "w.csv").write_bytes(_energy_csv())

    def valid(cells):
        assert len({c.cell_id for c in cells}) == len(cells)
        for c in cells:
            assert c.L_um > c.l0_um > 0 and all(a < b for a, b in c.pulses)

    @SETTINGS
    @given(blob=_mutations(_sheet()))
    def run(blob):
        _run(lambda p: read_cell_sheet(p, root=tmp_path), tmp_path / "cells.tsv", blob, valid)

    run()


def test_parameter_files_on_mutated_files(tmp_path):
    @SETTINGS
    @given(blob=_mutations(_params_yaml()))
    def run(blob):
        _run(lambda p: read_parameters(p, "glass"), tmp_path / "P.yaml", blob, lambda r: None)

    run()


def test_parameter_table_on_mutated_files(tmp_path):
    @SETTINGS
    @given(blob=_mutations(_parameter_table()))
    def run(blob):
        _run(read_parameter_table, tmp_path / "parameters.tsv", blob, lambda t: None)

    run()


@pytest.mark.parametrize("suffix", ["csv", "txt", "zip", "roi"])
def test_a_huge_file_is_refused_before_it_is_read(tmp_path, suffix):
    path = tmp_path / f"marks.{suffix}"
    with open(path, "wb") as fh:  # sparse: 200 MB on disk in no time
        fh.truncate(200 * 2**20)
    with pytest.raises(InputError, match=r"200 MB.*larger than"):
        _reader(suffix)(path)


# --- habits of labs: locales, Results tables, duplicates, orientation, macOS zips, units ------
# Each generator writes a valid file the way some lab would, from random values; the reader
# must give back those values (or refuse with an InputError when the habit makes the file
# ambiguous). Nothing is ever read silently as something else.

_POSITIONS = st.lists(
    st.floats(-20, 20, allow_nan=False).map(lambda v: round(v, 3)), min_size=3, max_size=9
)
_LOCALES = st.sampled_from(
    [(",", "."), (";", ","), (";", "."), ("\t", "."), ("\t", ","), (" ", ".")]
)


def _fmt(v: float, decimal: str) -> str:
    return f"{v:.4f}".replace(".", decimal)


@SETTINGS
@given(xs=st.lists(_POSITIONS, min_size=1, max_size=4), locale=_LOCALES, crlf=st.booleans())
def test_tidy_csv_in_any_locale_reads_back(tmp_path, xs, locale, crlf):
    sep, dec = locale
    eol = "\r\n" if crlf else "\n"
    lines = [sep.join(["path_id", "t_s", "x_um"])]
    for j, x in enumerate(xs):
        lines += [sep.join([f"p{j}", _fmt(10.0 * k, dec), _fmt(v, dec)]) for k, v in enumerate(x)]
    path = tmp_path / "m.csv"
    path.write_text(eol.join(lines) + eol)
    df = read_paths(path, L_um=25.0)
    np.testing.assert_allclose(df.x_um, np.concatenate(xs), atol=1e-9)
    assert df.path_id.nunique() == len(xs)


@SETTINGS
@given(
    xs=st.lists(_POSITIONS, min_size=1, max_size=3),
    locale=_LOCALES,
    layout=st.sampled_from(["plain", "header", "results", "results+columns"]),
    time_axis=st.sampled_from(["x", "y"]),
)
def test_xy_text_and_results_tables_read_back(tmp_path, xs, locale, layout, time_axis):
    """XY coordinates (calibrated) in any locale, as plain text or a Fiji Results table."""
    sep, dec = locale
    if sep == "," or (sep == " " and layout.startswith("results")):
        sep = "\t"  # a comma-separated decimal comma is refused (tested below)
    lines = {"plain": [], "header": [sep.join(["X", "Y"])]}.get(layout, [])
    if layout == "results":
        lines = [sep.join([" ", "X", "Y"])]
    elif layout == "results+columns":
        lines = [sep.join([" ", "Label", "X", "Y", "Length"])]
    blocks, k = [], 1
    for x in xs:
        block = []
        for i, v in enumerate(x):
            pos, tim = _fmt(v + 30.0, dec), _fmt(10.0 * i, dec)
            a, b = (pos, tim) if time_axis == "y" else (tim, pos)
            row = [a, b]
            if layout == "results":
                row = [str(k), a, b]
            elif layout == "results+columns":
                row = [str(k), "kymo.tif", a, b, _fmt(1.5, dec)]
            block.append(sep.join(row))
            k += 1
        blocks.append("\n".join(block))
    path = tmp_path / "m.txt"
    path.write_text("\n".join([*lines, "\n\n".join(blocks)]) + "\n")
    df = read_paths(path, L_um=25.0, units="calibrated", center_x=30.0, time_axis=time_axis)
    np.testing.assert_allclose(df.x_um, np.concatenate(xs), atol=1e-9)
    assert df.path_id.nunique() == len(xs)


@SETTINGS
@given(xs=_POSITIONS, ys=_POSITIONS)
def test_decimal_commas_in_comma_separated_xy_are_refused(tmp_path, xs, ys):
    path = tmp_path / "m.txt"
    path.write_text(
        "".join(f"{_fmt(a, ',')},{_fmt(b, ',')}\n" for a, b in zip(xs, ys, strict=False))
    )
    with pytest.raises(InputError, match=r"m.txt:1: 4 comma-separated fields: decimal commas"):
        read_paths(path, units="calibrated", center_x=0.0, time_axis="y")


@SETTINGS
@given(
    header=st.permutations(["path_id", "t_s", "x_um", "comment", "frame"]),
    twice=st.sampled_from(["path_id", "t_s", "x_um", "comment"]),
    sep=st.sampled_from([",", ";", "\t"]),
)
def test_duplicate_column_names_are_refused(tmp_path, header, twice, sep):
    names = [*header, twice]
    rows = [sep.join(names)] + [sep.join(["a", str(k), "1.5", "x", "0", "a"]) for k in range(3)]
    path = tmp_path / "m.csv"
    path.write_text("\n".join(rows) + "\n")
    with pytest.raises(InputError, match=f"m.csv:1: column '{twice}' appears twice"):
        read_paths(path)


def _roi_bytes(name: str, pts: np.ndarray) -> bytes:
    roi = roifile.ImagejRoi.frompoints(pts, name=name)
    roi.roitype = roifile.ROI_TYPE.POLYLINE
    return roi.tobytes()


@SETTINGS
@given(
    xs=st.lists(_POSITIONS, min_size=1, max_size=4),
    time_axis=st.sampled_from(["x", "y"]),
    macos=st.booleans(),
    folder=st.sampled_from(["", "RoiSet/"]),
    duplicate=st.booleans(),
)
def test_roi_sets_orientation_macos_and_duplicate_names(
    tmp_path, xs, time_axis, macos, folder, duplicate
):
    """Orientation as data; macOS metadata skipped; a repeated ROI name refused."""
    buf = io.BytesIO()
    names = [f"p{j}" for j in range(len(xs))]
    if duplicate and len(xs) > 1:
        names[-1] = names[0]
    with zipfile.ZipFile(buf, "w") as zf:
        for j, x in enumerate(xs):
            pos = np.array(x) / 0.1 + 300.0
            frames = np.arange(len(x), dtype=float)
            pts = np.column_stack([pos, frames] if time_axis == "y" else [frames, pos])
            zf.writestr(f"{folder}{j}-{names[j]}.roi", _roi_bytes(names[j], pts))
            if macos:
                zf.writestr(f"__MACOSX/{folder}._{j}-{names[j]}.roi", b"\x00\x05\x16\x07\x00")
    path = tmp_path / "RoiSet.zip"
    path.write_bytes(buf.getvalue())
    kw = dict(units="pixel", center_x=300.0, pixel_size_um=0.1, frame_interval_s=10.0)
    notes: list[str] = []
    if duplicate and len(xs) > 1:
        with pytest.raises(InputError, match=f"two ROIs are named '{names[0]}'"):
            read_paths(path, L_um=25.0, time_axis=time_axis, **kw)
        return
    df = read_paths(path, L_um=25.0, time_axis=time_axis, notes=notes, **kw)
    np.testing.assert_allclose(df.x_um, np.concatenate(xs), atol=1e-4)
    assert ("macOS metadata" in " ".join(notes)) == macos


@SETTINGS
@given(
    w=st.lists(st.floats(0.02, 5.0), min_size=3, max_size=20),
    unit=st.sampled_from([("J", 1e-12), ("fJ", 1e3), ("aJ", 1e6), ("pJ", 1.0)]),
    locale=_LOCALES,
)
def test_strain_energies_in_another_unit_are_refused(tmp_path, w, unit, locale):
    """J and aJ are always told from pJ; fJ only when a value exceeds 10 pJ (1e4 fJ), as here
    with one large cell's 20 pJ."""
    name, factor = unit
    sep, dec = locale
    w = [*w, 20.0]
    rows = [sep.join(["t_s", "strain_energy_pJ"])]
    rows += [
        sep.join([str(10 * (k + 1)), f"{v * factor:.6e}".replace(".", dec)])
        for k, v in enumerate(w)
    ]
    path = tmp_path / "w.csv"
    path.write_text("\n".join(rows) + "\n")
    if name == "pJ":
        df = read_strain_energy(path)
        np.testing.assert_allclose(df.strain_energy_pJ, w, rtol=1e-6)
    else:
        with pytest.raises(InputError, match="implausible for pJ"):
            read_strain_energy(path)


@SETTINGS
@given(xs=_POSITIONS)
def test_rois_declared_calibrated_are_refused(tmp_path, xs):
    path = tmp_path / "one.roi"
    pts = np.column_stack([np.array(xs) / 0.1 + 300.0, np.arange(len(xs), dtype=float)])
    path.write_bytes(_roi_bytes("p", pts))
    with pytest.raises(InputError, match="ImageJ ROI files store pixel coordinates"):
        read_paths(path, units="calibrated", center_x=30.0, time_axis="y")


def test_a_zip_entry_without_a_name_is_refused_naming_the_file(tmp_path):
    """A damaged central directory can give an entry an empty name (found by the mutation
    test above, a NUL over the name's first byte): refused naming the file and the entry,
    not an IndexError from zipfile."""
    data = bytearray(_roi_zip())
    central = data.rindex(b"PK\x01\x02")  # the last entry's central directory record
    data[central + 46] = 0  # its name starts with NUL: zipfile cuts the name there, to ""
    path = tmp_path / "marks.zip"
    path.write_bytes(bytes(data))
    with pytest.raises(InputError, match="entry 2 of the zip has no name") as exc:
        _reader("zip")(path)
    _check(exc.value, path)
