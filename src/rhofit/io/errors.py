"""The one error type of bad input: it names the file, the line or row, and what is wrong."""

from __future__ import annotations

from pathlib import Path

__all__ = ["InputError"]


class InputError(ValueError):
    """Bad input. ``str(err)`` reads ``FILE:LINE: what is wrong`` (line omitted if unknown)."""

    def __init__(self, path: str | Path, what: str, line: int | None = None) -> None:
        self.path = str(path)
        self.line = line
        self.what = what
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {what}")
