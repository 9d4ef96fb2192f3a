"""Validation helpers shared by the model layer (and the solvers).

Every message is built first, then raised, and names the parameter and its valid range.
:func:`read_only` guards arrays that are built once and shared.
"""

from __future__ import annotations

import math

__all__ = [
    "require_finite",
    "require_positive",
    "require_nonnegative",
    "require_choice",
    "read_only",
]


def read_only(*arrays):
    """The arrays, made read-only (built once and shared, e.g. cached: an in-place change
    would corrupt every later user's); the array itself if only one is given."""
    for a in arrays:
        a.flags.writeable = False
    return arrays[0] if len(arrays) == 1 else arrays


def _as_float(name: str, value: object) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        msg = f"{name} must be a number, got {value!r}"
        raise ValueError(msg) from None
    return x


def require_finite(name: str, value: object) -> float:
    """Return ``value`` as a float; raise ``ValueError`` naming ``name`` if not finite."""
    x = _as_float(name, value)
    if not math.isfinite(x):
        msg = f"{name} must be a finite number, got {value!r}"
        raise ValueError(msg)
    return x


def require_positive(name: str, value: object, unit: str = "") -> float:
    """Return ``value`` as a float in (0, inf); raise ``ValueError`` otherwise."""
    x = _as_float(name, value)
    if not (math.isfinite(x) and x > 0.0):
        msg = f"{name} must be finite and > 0{(' ' + unit) if unit else ''}, got {value!r}"
        raise ValueError(msg)
    return x


def require_nonnegative(name: str, value: object, unit: str = "") -> float:
    """Return ``value`` as a float in [0, inf); raise ``ValueError`` otherwise."""
    x = _as_float(name, value)
    if not (math.isfinite(x) and x >= 0.0):
        msg = f"{name} must be finite and >= 0{(' ' + unit) if unit else ''}, got {value!r}"
        raise ValueError(msg)
    return x


def require_choice(name: str, value: object, choices: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``choices``; raise ``ValueError`` otherwise."""
    if value not in choices:
        msg = f"{name} must be one of {', '.join(choices)}; got {value!r}"
        raise ValueError(msg)
    return str(value)
