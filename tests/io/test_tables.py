"""Outputs: written atomically, with the permissions of a plain open(), nothing left on failure."""

import os

import pandas as pd
import pytest

from rhofit.io.tables import OutputError, read_metadata, write_atomic, write_parquet, write_text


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

    with pytest.raises(OutputError, match=r"cannot write .*kept.txt: disk full"):
        write_atomic(tmp_path / "kept.txt", broken)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept.txt"]
    assert (tmp_path / "kept.txt").read_text() == "old"  # the previous version is intact


def test_an_unwritable_results_directory_is_a_clear_error(tmp_path):
    results = tmp_path / "results"
    results.mkdir()
    results.chmod(0o500)
    try:
        if os.access(results, os.W_OK):  # root ignores permissions: take a file as parent
            results = tmp_path / "a_file"
            results.write_text("")
            reason = "Not a directory"
        else:
            reason = "Permission denied"
        with pytest.raises(OutputError, match=f"cannot write {results}/x/t.parquet: {reason}"):
            write_parquet(pd.DataFrame({"a": [1.0]}), results / "x" / "t.parquet")
    finally:
        (tmp_path / "results").chmod(0o700)


def test_a_full_disk_is_a_clear_error(tmp_path):
    def to_full_disk(tmp):
        with open("/dev/full", "wb") as fh:  # every write fails with ENOSPC
            fh.write(b"x" * 2**16)
            fh.flush()

    with pytest.raises(OutputError, match=r"t.md: No space left on device"):
        write_atomic(tmp_path / "t.md", to_full_disk)
    assert list(tmp_path.iterdir()) == []
