"""The one error type of bad input: it names the file, the line or row, and what is wrong."""

from __future__ import annotations

from pathlib import Path

__all__ = ["InputError"]


class InputError(ValueError):
    """Bad input. ``str(err)`` reads ``FILE:LINE: what is wrong`` (line omitted if unknown).

    ``line`` is a 1-based line number, or a place such as ``"ROI p1 (entry 3)"``.
    """

    def __init__(self, path: str | Path, what: str, line: int | str | None = None) -> None:
        if isinstance(line, float) or hasattr(line, "dtype"):
            line = int(line)
        self.path = str(path)
        self.line = line
        self.what = what
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {what}")
