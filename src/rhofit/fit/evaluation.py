"""What an objective evaluation returns, and the error for a non-finite objective."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Evaluation", "NonFiniteObjectiveError", "check_finite"]


class NonFiniteObjectiveError(FloatingPointError):
    """The objective is not finite; the message names the cell and the parameters."""


@dataclass(frozen=True, eq=False)
class Evaluation:
    f: float  # n log(RSS / n)
    rss: float
    theta: np.ndarray  # every coordinate, log10, in the order of coords.names
    residuals: np.ndarray
    extra: dict


def check_finite(value: float, cell_id: str, params: dict[str, float]) -> None:
    if not math.isfinite(value):
        text = ", ".join(f"{k} = {v:.6g}" for k, v in params.items())
        msg = f"cell {cell_id}: the objective is not finite at {text}"
        raise NonFiniteObjectiveError(msg)
