"""Helpers for the pipeline's thin scripts (``workflow/scripts``)."""

from __future__ import annotations

import contextlib
import dataclasses
import sys
import traceback
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, TypeVar

__all__ = ["logged", "from_config"]

T = TypeVar("T")


def from_config(cls: type[T], section: Mapping[str, Any], **values: Any) -> T:
    """The dataclass ``cls`` (a model's parameters, a solver's options) from a config
    section: every key of ``section`` that names a field of ``cls`` sets that field, so a
    config key maps to a field by name; the other keys are left to the caller. ``values``:
    fields whose config key has another name (they win over ``section``).

    >>> from rhofit.solvers.twod import Options2D
    >>> from_config(Options2D, {"h_um": 2.0, "dt_s": 4.0, "record_s": 2400})
    Options2D(h_um=2.0, dt_s=4.0, order=2, scheme='bdf2')
    """
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        msg = f"{cls.__name__} has no field(s) {', '.join(unknown)}"
        raise TypeError(msg)
    return cls(**{**{k: v for k, v in section.items() if k in names}, **values})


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
