"""Parquet output: atomic writes with provenance in the file's metadata."""

from __future__ import annotations

import contextlib
import csv
import json
import os
import stat
import tempfile
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from rhofit.io.errors import InputError

__all__ = [
    "MAX_INPUT_BYTES",
    "check_size",
    "read_bytes_checked",
    "read_text_checked",
    "csv_rows",
    "OutputError",
    "write_atomic",
    "write_parquet",
    "write_text",
    "read_metadata",
    "read_csv_checked",
]

_KEY = b"rhofit"

#: inputs larger than this are refused before they are read: no hand-marked path, trace,
#: sheet or parameter file comes near it, and reading a wrong 10 GB file would only hang
MAX_INPUT_BYTES = 64 * 2**20


_SPECIAL = (
    (stat.S_ISFIFO, "a named pipe (FIFO)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def check_size(path: Path, max_bytes: int | None = MAX_INPUT_BYTES) -> None:
    """InputError unless ``path`` is a regular file of at most ``max_bytes`` (None: any size).

    Special files are refused before they are opened: a named pipe would block the reader
    for ever and a device such as /dev/zero never ends."""
    try:
        st = path.stat()
    except FileNotFoundError:
        raise InputError(path, "file not found") from None
    except OSError as exc:
        raise InputError(path, f"cannot be read: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(path, "is a directory, not a file")
    for test, kind in _SPECIAL:
        if test(st.st_mode):
            raise InputError(path, f"is {kind}, not a regular file: rhofit reads files only")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(path, "is not a regular file: rhofit reads files only")
    if max_bytes is not None and st.st_size > max_bytes:
        raise InputError(path, _too_big(st.st_size, max_bytes))


def _too_big(size: int, max_bytes: int) -> str:
    return (
        f"the file is {size / 2**20:.0f} MB, larger than the {max_bytes // 2**20} MB "
        "an input of rhofit can be (the wrong file?)"
    )


def read_bytes_checked(path: str | Path, max_bytes: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``, read in one bounded read (a
    file that says it is small and is not, as under /proc, is refused once it passes the
    bound); every failure an InputError."""
    path = Path(path)
    check_size(path, max_bytes)
    try:
        with path.open("rb") as fh:
            raw = fh.read(max_bytes + 1)
    except OSError as exc:
        raise InputError(path, f"cannot be read: {exc.strerror}") from None
    if len(raw) > max_bytes:
        raise InputError(path, _too_big(len(raw), max_bytes))
    return raw


def read_text_checked(path: str | Path) -> str:
    """The text of a UTF-8 input file (a BOM is dropped); every failure an InputError."""
    path = Path(path)
    raw = read_bytes_checked(path)
    if b"\x00" in raw:
        line = raw[: raw.index(b"\x00")].count(b"\n") + 1
        raise InputError(path, "contains NUL bytes: a binary file, or text not in UTF-8", line)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise InputError(path, f"not UTF-8 text ({exc.reason} at byte {exc.start})", line) from None
    return text


def csv_rows(path: Path, text: str, delimiter: str = ",") -> list[tuple[int, list[str]]]:
    """Numbered rows of a CSV/TSV text; blank lines and lines starting with # skipped."""
    rows = []
    kind = "TSV" if delimiter == "\t" else "CSV"
    reader = csv.reader(text.splitlines(), delimiter=delimiter)
    while True:
        try:
            r = next(reader)
        except StopIteration:
            break
        except csv.Error as exc:
            raise InputError(path, f"malformed {kind}: {exc}", reader.line_num) from None
        n = reader.line_num
        if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#"):
            rows.append((n, r))
    return rows


class OutputError(OSError):
    """An output could not be written (unwritable directory, full disk, ...); names the file."""


def write_atomic(path: str | Path, write) -> Path:
    """Call ``write(tmp)`` on a temporary file next to ``path``, then rename it into place.

    The file gets the permissions a plain ``open()`` would give it (0666 less the umask;
    ``mkstemp`` alone would leave 0600), and nothing is left behind on failure; temporary
    files of an earlier, killed write of the same file are removed first. A failure
    of the file system (permission denied, no space left, ...) raises :class:`OutputError`
    naming the file and the reason.
    """
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        for stale in path.parent.glob(f".{path.name}.*.tmp"):  # left by a killed run
            _remove(str(stale))
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except OSError as exc:
        _remove(tmp)
        if isinstance(exc, OutputError):
            raise
        reason = exc.strerror or str(exc)
        raise OutputError(exc.errno, f"cannot write {path}: {reason}") from None
    except BaseException:
        _remove(tmp)
        raise
    return path


def _remove(tmp: str | None) -> None:
    if tmp is not None:
        with contextlib.suppress(OSError):
            Path(tmp).unlink(missing_ok=True)


def write_parquet(df: pd.DataFrame, path: str | Path, metadata: dict | None = None) -> Path:
    """Write ``df`` to ``path`` atomically (temporary file, then rename).

    ``metadata`` (JSON-serialisable) is stored under the key ``rhofit`` of the schema, next
    to pandas' own; read it back with :func:`read_metadata`.
    """
    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[_KEY] = json.dumps(metadata or {}, sort_keys=True, default=str).encode()
    table = table.replace_schema_metadata(meta)
    return write_atomic(path, lambda tmp: pq.write_table(table, tmp))


def write_text(path: str | Path, text: str) -> Path:
    """Write text atomically (temporary file, then rename)."""
    return write_atomic(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def read_metadata(path: str | Path) -> dict:
    """The ``rhofit`` metadata of a parquet file written by :func:`write_parquet`."""
    meta = pq.read_schema(path).metadata or {}
    return json.loads(meta.get(_KEY, b"{}"))


def read_csv_checked(path: str | Path, columns: dict[str, type]) -> pd.DataFrame:
    """Read a delimited table with the given columns: :func:`rhofit.io.delimited.read_table`.

    The separator (comma, semicolon, tab, blanks) and the decimal mark are detected; every
    bad cell is an error naming its line.
    """
    from rhofit.io.delimited import read_table

    return read_table(path, columns)
