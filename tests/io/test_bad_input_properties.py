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

from rhofit.fit.parameters import read_parameter_table
from rhofit.io.energy import read_strain_energy
from rhofit.io.errors import InputError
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
