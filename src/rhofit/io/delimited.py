"""Delimited text as labs save it: the separator and the decimal mark are detected, not assumed.

Rules (documented in ``docs/inputs.md``):

* separators: comma, semicolon, tab or blanks (a run of spaces); a file is read with the one
  separator that its header (or, without a header, its lines) shows; otherwise it is refused,
  naming what was seen;
* decimal mark: a point, or a comma in a file that is not comma-separated (a European-locale
  save: ``27,05;0,5``); a file that mixes both, or a value with both (``1.234,5``), is
  refused; in a comma-separated file a decimal comma cannot be told from a separator, and the
  field count says so;
* comments: lines starting with ``#`` are comments only above the header (or, without a
  header, above the first data line); below it a line starting with ``#`` is refused, never
  dropped: it is a comment out of place or a value that looks like one (quote it, ``"#3"``,
  to mean a value);
* blank lines are skipped (in XY text they separate paths: see ``rhofit.io.paths``);
* every column name is non-empty and appears once (trailing empty names, left by a trailing
  separator, are dropped).
"""

from __future__ import annotations

import csv
import difflib
import io
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from rhofit.io.errors import InputError
from rhofit.io.tables import read_text_checked

__all__ = [
    "SEPARATOR_NAMES",
    "Dialect",
    "split_fields",
    "header_separator",
    "data_separator",
    "detect_decimal",
    "parse_number",
    "numbered_lines",
    "check_header",
    "read_table",
    "MISSING",
]

SEPARATOR_NAMES = {",": "comma", ";": "semicolon", "\t": "tab", " ": "blank"}
MISSING = ("", "nan", "na", "n/a", "null", "none")
_DOT = re.compile(r"^[+-]?(\d+\.\d*|\.\d+)([eE][+-]?\d+)?$")
_COMMA = re.compile(r"^[+-]?(\d+,\d*|,\d+)([eE][+-]?\d+)?$")
# blanks between two values (not blanks after a comma or semicolon separator: "27.05, 0")
_BLANK_BETWEEN = re.compile(r"[^\s,;][ ]+[^\s,;]")


@dataclass(frozen=True)
class Dialect:
    """How a delimited file is written: its separator and decimal mark."""

    sep: str
    decimal: str = "."

    def describe(self) -> str:
        """E.g. ``"semicolon-separated, decimal comma"``."""
        mark = "decimal comma" if self.decimal == "," else "decimal point"
        return f"{SEPARATOR_NAMES[self.sep]}-separated, {mark}"


# a cell may be as long as an input may be (a note pasted into the sheet): csv's default
# limit of 128 kB would refuse a valid file
csv.field_size_limit(64 * 2**20)


def split_fields(path: Path, line: str, sep: str, n: int) -> list[str]:
    """The fields of one line (quotes as a spreadsheet writes them; blanks: runs of spaces)."""
    if sep == " ":
        return line.split()
    try:
        return next(csv.reader([line], delimiter=sep, strict=True))
    except csv.Error as exc:
        raise InputError(path, f"malformed quoting: {exc}", n) from None
    except StopIteration:  # pragma: no cover - csv returns [] for an empty line
        return []


def numbered_lines(text: str) -> list[tuple[int, str]]:
    """Non-blank lines with their 1-based numbers."""
    return [(n, ln) for n, ln in enumerate(text.splitlines(), start=1) if ln.strip()]


def logical_lines(text: str) -> list[tuple[int, str]]:
    """Non-blank records with the number of their first line: a line whose quotes are
    open (an odd number of ``\"``, a spreadsheet's quoted cell with a line break in it)
    goes on with the next lines until they close."""
    out: list[tuple[int, str]] = []
    start, parts, quotes = 0, [], 0
    for n, ln in enumerate(text.splitlines(), start=1):
        if not parts:
            start = n
        parts.append(ln)
        quotes += ln.count('"')
        if quotes % 2 == 0:
            record = "\n".join(parts)
            if record.strip():
                out.append((start, record))
            parts, quotes = [], 0
    if parts:  # a quote never closed: the lines as they are (split_fields names it)
        out.extend((start + i, ln) for i, ln in enumerate(parts) if ln.strip())
    return out


def _candidates(line: str) -> list[str]:
    out = [s for s in ("\t", ";", ",") if s in line]
    if _BLANK_BETWEEN.search(line.strip()):
        out.append(" ")
    return out


def header_separator(path: Path, n: int, line: str, wanted: tuple[str, ...]) -> str:
    """The separator that splits the header ``line`` into the ``wanted`` column names.

    When none does, the separator giving the most fields (for the message of the missing
    column); a single field stays comma (the default) so the message lists it whole.
    """
    found = []
    for sep in _candidates(line):
        names = {f.strip() for f in split_fields(path, line, sep, n)}
        if all(w in names for w in wanted):
            found.append(sep)
    if len(found) == 1:
        return found[0]
    if len(found) > 1:
        seen = " and ".join(SEPARATOR_NAMES[s] for s in found)
        raise InputError(
            path,
            f"the header can be split by {seen} into the columns {', '.join(wanted)}: "
            "use one separator",
            n,
        )
    best = ","
    count = 1
    for sep in _candidates(line):
        k = len(split_fields(path, line, sep, n))
        if k > count:
            best, count = sep, k
    return best


def data_separator(lines: list[str]) -> str:
    """The separator of header-less numeric lines (ImageJ XY coordinates).

    A tab or a semicolon anywhere wins; a comma is a separator unless the lines also have
    blanks between values (then the comma is a decimal comma: ``27,05 0,00``).
    """
    joined = "\n".join(lines)
    if "\t" in joined:
        return "\t"
    if ";" in joined:
        return ";"
    if "," in joined:
        if any(_BLANK_BETWEEN.search(ln.strip()) for ln in lines):
            return " "
        return ","
    return " "


def detect_decimal(path: Path, sep: str, cells: list[tuple[int, str]]) -> str:
    """The decimal mark of the numbers ``cells`` ((line, text) pairs) of a file.

    A comma only where it cannot be the separator; a file that mixes both is refused.
    """
    first_dot = next(((n, c) for n, c in cells if _DOT.match(c.strip())), None)
    first_comma = next(((n, c) for n, c in cells if _COMMA.match(c.strip())), None)
    both = next(((n, c) for n, c in cells if "," in c and "." in c), None)
    if both is not None:
        n, c = both
        raise InputError(
            path,
            f"{c.strip()!r} has both a decimal point and a comma (a thousands separator?): "
            "save numbers without thousands separators",
            n,
        )
    if first_comma is None:
        return "."
    if sep == ",":  # pragma: no cover - a comma-separated field holds no comma unless quoted
        n, c = first_comma
        raise InputError(
            path, f"{c.strip()!r}: a decimal comma in a comma-separated file is ambiguous", n
        )
    if first_dot is not None:
        (nd, d), (nc, c) = first_dot, first_comma
        raise InputError(
            path,
            f"the numbers mix decimal points (line {nd}: {d.strip()!r}) and decimal commas "
            f"(line {nc}: {c.strip()!r}) in a {SEPARATOR_NAMES[sep]}-separated file: "
            "save it with one decimal mark",
            max(nd, nc),
        )
    return ","


def parse_number(text: str, decimal: str) -> float:
    """``float`` of a cell with the file's decimal mark; ValueError if not a number."""
    text = text.strip()
    if decimal == ",":
        if "." in text:
            raise ValueError(text)
        text = text.replace(",", ".")
    return float(text)


def check_header(
    path: Path, n: int, names: list[str], sep: str, unnamed_first: bool = False
) -> list[str]:
    """Stripped column names; trailing empty ones dropped; empty or repeated ones refused.

    ``unnamed_first``: the first column may have no name (the row index that pandas and
    Fiji's Results tables write); it is never one of the columns read.
    """
    names = [h.strip() for h in names]
    while names and names[-1] == "":
        names.pop()
    sep_name = SEPARATOR_NAMES[sep]
    for i, h in enumerate(names, start=1):
        if h == "" and not (unnamed_first and i == 1):
            raise InputError(
                path,
                f"header field {i} (of the {sep_name}-separated header) has no name: "
                "every column needs one",
                n,
            )
    seen: dict[str, int] = {}
    for i, h in enumerate(names, start=1):
        if h in seen:
            raise InputError(
                path,
                f"column {h!r} appears twice in the header (fields {seen[h]} and {i}): "
                "which one is meant cannot be told",
                n,
            )
        seen[h] = i
    return names


def _comment_below(path: Path, n: int, what: str) -> InputError:
    return InputError(
        path,
        f"line starts with '#' below the {what}: comments are allowed only above it, and a "
        "value starting with '#' must be quoted (\"#3\"); delete the line to leave it out",
        n,
    )


def _fit_fields(path: Path, n: int, row: list[str], width: int, sep: str, line: str) -> list[str]:
    """A data row with exactly ``width`` fields (trailing empty fields dropped)."""
    while len(row) > width and row[-1].strip() == "":
        row = row[:-1]
    if len(row) == width:
        return row
    sep_name = SEPARATOR_NAMES[sep]
    hint = ""
    if sep == "," and len(row) > width and re.search(r"\d,\d", line):
        hint = (
            " (a decimal comma in a comma-separated file? save with ';' as separator or "
            "with decimal points)"
        )
    raise InputError(
        path,
        f"expected {width} {sep_name}-separated fields as in the header, found {len(row)}{hint}",
        n,
    )


#: units a comment may name, by the unit suffix of a column: its own names, and the other
#: units of the same kind
_UNIT_WORDS = {
    "_pJ": (("pJ", "picojoule", "picojoules"),
            ("aJ", "fJ", "nJ", "uJ", "µJ", "μJ", "mJ", "J", "joule", "joules")),
    "_um": (("um", "µm", "μm", "micron", "microns", "micrometre", "micrometres",
             "micrometer", "micrometers"),
            ("nm", "mm", "cm", "m", "px", "pixel", "pixels", "metre", "metres", "meter",
             "meters")),
}  # fmt: skip
#: where a comment says what unit the numbers are in: "in fJ", "(nJ)", "[mm]", "unit: px"
_UNIT_SAID = re.compile(r"(?:\bin|\bunits?\s*[:=]?|[(\[])\s*([A-Za-zµμ]+)\b")


def _check_comment_units(path: Path, comments, columns: tuple[str, ...]) -> None:
    """InputError if a comment above the header says the numbers are in a unit that a
    column's name contradicts (``# energy in fJ`` above ``strain_energy_pJ``): one of the
    two is wrong, and reading the numbers as the column says would be off by a factor of
    1000 or so. Only a unit the comment gives for the numbers counts ("in ...", "(...)",
    "[...]", "unit: ..."), not every word (``# 488 nm laser``, ``# 35 mm dish``), and not
    where the comment names the column's own unit too."""
    for n, text in comments:
        said = _UNIT_SAID.findall(text)
        words = set(re.findall(r"[A-Za-zµμ]+", text))
        for col in columns:
            for suffix, (own, others) in _UNIT_WORDS.items():
                if not col.endswith(suffix) or words & set(own):
                    continue
                wrong = [w for w in said if w in others]
                if wrong:
                    raise InputError(
                        path,
                        f"a comment says {wrong[0]!r} ({text.strip()!r}), but the column "
                        f"{col} is in {own[0]}: convert the numbers to {own[0]}, or "
                        "correct the comment",
                        n,
                    )


def _header_of(path: Path, lines: list[tuple[int, str]], columns: tuple[str, ...]):
    """(line number, separator, column names, data lines) of a CSV with a header."""
    body = list(lines)
    comments = []
    while body and body[0][1].lstrip().startswith("#"):
        comments.append(body.pop(0))
    _check_comment_units(path, comments, columns)
    if not body:
        raise InputError(path, f"empty file: expected a header with {', '.join(columns)}")
    n, line = body[0]
    said = _EXCEL_SEP.fullmatch(line.strip())
    if said is not None:  # Excel's first line naming the separator ("sep=;")
        body.pop(0)
        if not body:
            raise InputError(path, f"empty file: expected a header with {', '.join(columns)}")
        n, line = body[0]
    sep = header_separator(path, n, line, columns)
    if said is not None and sep != said.group(1) and all(c in line for c in columns):
        raise InputError(
            path,
            f"the first line says the separator is {said.group(1)!r}, but the header is "
            f"{SEPARATOR_NAMES.get(sep, sep)}-separated",
            n,
        )
    names = check_header(path, n, split_fields(path, line, sep, n), sep, unnamed_first=True)
    return n, sep, names, body[1:]


#: the tables rhofit reads, by the columns that make each: a file asked for as one kind and
#: holding another's columns is named as what it is
_KINDS = (
    (("path_id", "t_s", "x_um"), "a table of marked paths"),
    (("t_s", "strain_energy_pJ"), "a strain-energy trace"),
    (("cell_id", "condition", "scene", "data"), "a cell sheet"),
    (("parameter_id", "scene", "scale", "lower", "upper"), "a parameter table"),
)


def _other_kind(names: list[str], columns) -> str | None:
    """What the header ``names`` make, if it is another kind of rhofit table."""
    have = set(names)
    for cols, kind in _KINDS:
        if set(cols) <= have and set(cols) != set(columns):
            return kind
    return None


def _missing_column(path: Path, n: int, col: str, names: list[str], sep: str, columns) -> None:
    other = _other_kind(names, columns)
    if other is not None:
        wanted = next((kind for cols, kind in _KINDS if set(cols) == set(columns)), None)
        raise InputError(
            path,
            f"this is {other} (columns {', '.join(names)}), not "
            f"{wanted or 'a table with ' + ', '.join(columns)}: the wrong file for this cell, "
            "or the wrong scene in the sheet?",
            n,
        )
    if len(names) == 1:
        raise InputError(
            path,
            f"missing column {col!r}: the header is one field, {names[0]!r} (no comma, "
            "semicolon or tab between the names)",
            n,
        )
    close = difflib.get_close_matches(col, [h for h in names if h not in columns], 1, 0.6)
    hint = f" (found {close[0]!r}: misspelt?)" if close else ""
    how = "" if sep == "," else f" ({SEPARATOR_NAMES[sep]}-separated)"
    if {"X", "Y"} <= set(names):
        hint += (
            "; columns X, Y are image coordinates (a Fiji Results table?): give the file a "
            ".txt name to read it as ImageJ XY coordinates, with the cell's coord_units"
        )
    raise InputError(
        path, f"missing column {col!r}{hint}; the header is {', '.join(names)}{how}", n
    )


def read_table(path: str | Path, columns: dict[str, type]) -> pd.DataFrame:
    """Read a delimited table with the given columns; every bad cell names its line.

    Columns may come in any order; other columns are ignored. The result has the requested
    columns (converted) and ``line``, the line of each row in the file; ``df.attrs["dialect"]``
    is the :class:`Dialect` read.
    """
    path = Path(path)
    text = read_text_checked(path)
    fast = _read_plain(path, text, columns)
    if fast is not None:
        return fast
    lines = numbered_lines(text)
    wanted = tuple(columns)
    n_head, sep, names, body = _header_of(path, lines, wanted)
    for col in wanted:
        if col not in names:
            _missing_column(path, n_head, col, names, sep, wanted)
    index = {col: names.index(col) for col in wanted}
    if not body:
        raise InputError(path, "no data rows below the header", n_head)
    rows = []
    for n, line in body:
        if line.lstrip().startswith("#"):
            raise _comment_below(path, n, "header")
        row = _fit_fields(path, n, split_fields(path, line, sep, n), len(names), sep, line)
        rows.append((n, row))
    numeric = [(n, r[index[c]]) for n, r in rows for c, k in columns.items() if k is float]
    decimal = detect_decimal(path, sep, numeric)
    data: dict[str, list] = {col: [] for col in wanted}
    for n, r in rows:
        for col, kind in columns.items():
            data[col].append(_cell(path, n, col, r[index[col]], kind, decimal))
    df = pd.DataFrame(data)
    df["line"] = [n for n, _ in rows]
    df.attrs["dialect"] = Dialect(sep, decimal)
    return df


#: a file of fewer lines is read line by line only; the header of a longer one is looked
#: for among its first lines
_HEAD_LINES = 1000

#: Excel's first line of a CSV that names its separator
_EXCEL_SEP = re.compile(r"sep=([,;\t|])")

#: line breaks that str.splitlines takes and a CSV parser does not: a text with any of them
#: is read line by line
_ODD_BREAKS = re.compile("[\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029]")


def _read_plain(path: Path, text: str, columns: dict[str, type]) -> pd.DataFrame | None:
    """The table of :func:`read_table` by pandas' C parser, for a plain file of more than
    _HEAD_LINES lines: a header among them, then one row per line with no blank or comment lines, no
    quotes, exactly the header's fields, no missing values, numbers that ``float`` reads
    (decimal points) and that are finite (pandas' own parser of numbers: on 2.7 million
    numbers of every magnitude and length the same doubles as ``float``'s; it is not
    promised correctly rounded, so a value may at most be one unit in its last place off,
    far below any measurement's error). None for anything else: the line-by-line reader
    then reads the file (or names the line that is wrong), so both accept and refuse the
    same files; this one makes a large valid table cost seconds and a few times its size
    in memory (bench/bench_inputs.py)."""
    if "\r" in text:
        text = text.replace("\r\n", "\n")
    if '"' in text or _ODD_BREAKS.search(text):
        return None
    head_end = -1  # the end of the first _HEAD_LINES lines
    for _ in range(_HEAD_LINES):
        head_end = text.find("\n", head_end + 1)
        if head_end < 0:
            return None  # a small file: read line by line, at no cost worth saving
    head = numbered_lines(text[:head_end])
    if all(ln.lstrip().startswith("#") for _, ln in head):
        return None  # no header among the first lines
    wanted = tuple(columns)
    # the header as the line-by-line reader finds it (comments, Excel's sep= line, the
    # units the comments name): the same errors, raised here
    n_head, sep, names, _ = _header_of(path, head, wanted)
    if sep == " " or any(c not in names for c in wanted):
        return None
    offset = sum(len(ln) + 1 for ln in text[:head_end].split("\n")[:n_head])
    data = text[offset:].encode("utf-8").rstrip()  # bytes: no wider copy in the parser
    if not data or re.search(rb"(^|\n)[ \t]*(\n|#)", data):
        return None  # a blank line between rows, or a comment: read line by line
    if not _fields_everywhere(data, sep, len(names)):
        return None
    index = {col: names.index(col) for col in wanted}
    dtype = {i: "string[pyarrow]" for i in range(len(names))}
    dtype |= {index[c]: float for c, k in columns.items() if k is float}
    try:
        raw = pd.read_csv(
            io.BytesIO(data), sep=sep, header=None, names=list(range(len(names))), dtype=dtype,
            quoting=csv.QUOTE_NONE, na_filter=False, skip_blank_lines=True, engine="c",
        )  # fmt: skip
    except (ValueError, pd.errors.ParserError):
        return None
    del data
    out = {}
    for col, kind in columns.items():
        cells = raw[index[col]]
        if kind is float:
            values = cells.to_numpy(dtype=float)
            if not np.isfinite(values).all():
                return None
            out[col] = values
            continue
        codes, uniques = pd.factorize(cells)
        stripped = pd.Index(np.asarray(uniques, dtype=object)).str.strip()
        if stripped.str.lower().isin(MISSING).any() or stripped.str.startswith("#").any():
            return None  # a missing value, or a comment line below the header
        out[col] = np.asarray(stripped, dtype=object)[codes]
    df = pd.DataFrame(out)
    df["line"] = np.arange(n_head + 1, n_head + 1 + len(df))
    df.attrs["dialect"] = Dialect(sep, ".")
    return df


def _fields_everywhere(data: bytes, sep: str, width: int) -> bool:
    """Does every line of ``data`` (no quotes) hold exactly ``width`` fields? Counted in
    vectorised steps: the parser alone would take a row with one field more for an index
    and fill a short one, where the line-by-line reader refuses both."""
    buf = np.frombuffer(data, dtype=np.uint8)
    breaks = np.flatnonzero(buf == ord("\n"))
    seps = np.flatnonzero(buf == ord(sep))
    per_line = np.bincount(np.searchsorted(breaks, seps), minlength=breaks.size + 1)
    return bool((per_line == width - 1).all())


def _cell(path: Path, n: int, col: str, text: str, kind: type, decimal: str):
    cell = text.strip()
    if cell.lower() in MISSING:
        raise InputError(path, f"column {col}: missing value ({cell or 'empty'})", n)
    if kind is not float:
        return cell
    try:
        value = parse_number(cell, decimal)
    except ValueError:
        raise InputError(path, f"column {col}: {cell!r} is not a number", n) from None
    if not math.isfinite(value):
        raise InputError(path, f"column {col}: {cell!r} is not finite", n)
    return value
