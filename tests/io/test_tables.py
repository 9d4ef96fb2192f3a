"""Outputs: written atomically, with the permissions of a plain open(), nothing left on failure."""

import os

import pandas as pd
import pytest

from rhofit.io.tables import read_metadata, write_atomic, write_parquet, write_text


def test_outputs_are_written_atomically_with_normal_permissions(tmp_path):
    out = write_parquet(pd.DataFrame({"a": [1.0]}), tmp_path / "sub" / "t.parquet", {"k": 1})
    assert read_metadata(out) == {"k": 1}
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600
    write_text(tmp_path / "t.md", "x\n")
    assert (tmp_path / "t.md").read_text() == "x\n"


def test_a_failed_write_leaves_nothing_behind(tmp_path):
    (tmp_path / "kept.txt").write_text("old")

    def broken(tmp):
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        write_atomic(tmp_path / "kept.txt", broken)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept.txt"]
    assert (tmp_path / "kept.txt").read_text() == "old"  # the previous version is intact
