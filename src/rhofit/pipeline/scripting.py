"""Helpers for the pipeline's thin scripts (``workflow/scripts``)."""

from __future__ import annotations

import contextlib
import sys
import traceback
from collections.abc import Iterator
from pathlib import Path

__all__ = ["logged"]


@contextlib.contextmanager
def logged(log_path: str | Path) -> Iterator[None]:
    """Send stdout and stderr to ``log_path``; an exception is logged, then re-raised.

    The last line of the log (and Snakemake's error message) is the exception's own
    message, which names the cell and the file.
    """
    log_path = Path(log_path)
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with (
        open(log_path, "w", encoding="utf-8") as log,
        contextlib.redirect_stdout(log),
        contextlib.redirect_stderr(log),
    ):
        try:
            yield
        except Exception as exc:
            traceback.print_exc(file=log)
            print(f"ERROR: {exc}", file=log, flush=True)
            print(f"ERROR: {exc}", file=sys.__stderr__, flush=True)
            raise
