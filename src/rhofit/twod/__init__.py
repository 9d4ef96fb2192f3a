"""The seed's two-dimensional active Maxwell half cell: model and finite-element solver."""

from rhofit.twod.model import HalfCell2D
from rhofit.twod.solver import Options2D, Result2D, default_box, simulate_2d

__all__ = ["HalfCell2D", "Options2D", "Result2D", "default_box", "simulate_2d"]
