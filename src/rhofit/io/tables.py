"""Parquet output: atomic writes with provenance in the file's metadata."""

from __future__ import annotations

import csv
import difflib
import json
import math
import os
import tempfile
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from rhofit.io.errors import InputError

__all__ = ["write_atomic", "write_parquet", "write_text", "read_metadata", "read_csv_checked"]

_KEY = b"rhofit"


def write_atomic(path: str | Path, write) -> Path:
    """Call ``write(tmp)`` on a temporary file next to ``path``, then rename it into place.

    The file gets the permissions a plain ``open()`` would give it (0666 less the umask;
    ``mkstemp`` alone would leave 0600), and nothing is left behind on failure.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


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
    """Read a CSV with the given columns; every bad cell is an error naming its line.

    Columns may come in any order; other columns are ignored. Lines starting with ``#`` and
    blank lines are skipped. The result has the requested columns (converted) and ``line``,
    the line of each row in the file.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError(path, "file not found") from None
    except IsADirectoryError:
        raise InputError(path, "is a directory, not a file") from None
    except UnicodeDecodeError as exc:
        raise InputError(path, f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    rows = [
        (n, r)
        for n, r in enumerate(csv.reader(text.splitlines()), start=1)
        if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")
    ]
    if not rows:
        raise InputError(path, f"empty file: expected a header with {', '.join(columns)}")
    header_line, header = rows[0]
    header = [h.strip() for h in header]
    index = {}
    for col in columns:
        if col not in header:
            close = difflib.get_close_matches(col, [h for h in header if h not in columns], 1, 0.6)
            hint = f" (found {close[0]!r}: misspelt?)" if close else ""
            raise InputError(
                path,
                f"missing column {col!r}{hint}; the header is {', '.join(header)}",
                header_line,
            )
        index[col] = header.index(col)
    if len(rows) == 1:
        raise InputError(path, "no data rows below the header", header_line)
    data: dict[str, list] = {col: [] for col in columns}
    lines = []
    for n, r in rows[1:]:
        if len(r) != len(header):
            raise InputError(
                path,
                f"expected {len(header)} comma-separated fields as in the header, found {len(r)}",
                n,
            )
        for col, kind in columns.items():
            cell = r[index[col]].strip()
            if cell == "" or cell.lower() in ("nan", "na", "n/a", "null", "none"):
                raise InputError(path, f"column {col}: missing value ({cell or 'empty'})", n)
            if kind is float:
                try:
                    value = float(cell)
                except ValueError:
                    raise InputError(path, f"column {col}: {cell!r} is not a number", n) from None
                if not math.isfinite(value):
                    raise InputError(path, f"column {col}: {cell!r} is not finite", n)
                data[col].append(value)
            else:
                data[col].append(cell)
        lines.append(n)
    df = pd.DataFrame(data)
    df["line"] = lines
    return df
