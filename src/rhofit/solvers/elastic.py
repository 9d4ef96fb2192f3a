r"""Closed forms of the elastic response :math:`w = (1 - l^2\partial_{xx})^{-1} c` of the bar.

For the two shapes of the motor stress, :math:`c = 1` (``all``) and
:math:`c = H(l_0 - x)` (``in``), with :math:`w'(0) = 0` and :math:`w(L) = 0` (free end) or
:math:`w'(L) = 0` (fixed end):

.. math::

    w = c_{in} + A\,(e^{(x - l_0)/l} + e^{-(x + l_0)/l}) \quad (x < l_0), \qquad
    w = c_{out} + P\,e^{-(x - l_0)/l} + Q\,e^{-(L - x)/l} \quad (x > l_0),

with :math:`w` and :math:`w'` continuous at :math:`l_0`. Every exponential is at most 1 on
its interval, so the 3 x 3 system for (A, P, Q) is well conditioned for any :math:`L/l`.
With :math:`l = l_p` and :math:`c = \sigma_{out}` this is the Edwards–Schwarz profile
:math:`\sigma_{out}(1 - \cosh(x/l_p)/\cosh(L/l_p))`. :mod:`rhofit.solvers.exact` uses it to
sum the slowly converging elastic part of the modal series in closed form.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from rhofit.models._checks import read_only

__all__ = ["ElasticShapes"]


class ElasticShapes:
    """Values, integrals and gradient Gram matrix of ``w_all`` and ``w_in``."""

    def __init__(self, L: float, l0: float, length: float, end: str) -> None:
        self.L, self.l0, self.l = L, l0, length
        e2 = math.exp(-2.0 * l0 / length)
        E = math.exp(-(L - l0) / length)
        last = [0.0, E, 1.0] if end == "free" else [0.0, -E, 1.0]
        mat = np.array([[1.0 + e2, -1.0, -E], [1.0 - e2, 1.0, -E], last])
        self.c = np.array([[1.0, 1.0], [1.0, 0.0]])  # (c_in, c_out) of all, in
        c_in, c_out = self.c[:, 0], self.c[:, 1]
        rhs = np.stack([c_out - c_in, 0.0 * c_in, -c_out if end == "free" else 0.0 * c_in])
        self.coef = np.linalg.solve(mat, rhs).T  # rows: all, in; columns: A, P, Q

    @staticmethod
    @functools.lru_cache(maxsize=64)
    def of(L: float, l0: float, length: float, end: str) -> ElasticShapes:
        """The shapes of (L, l0, length, end), built once and shared, read-only: a fit with
        a fixed l_p asks for the same ones at every evaluation."""
        shapes = ElasticShapes(L, l0, length, end)
        read_only(shapes.gradient_gram, shapes.c, shapes.coef)  # the Gram formed now, shared
        return shapes

    def value(self, x: np.ndarray) -> np.ndarray:
        """(2, n_x): w_all(x), w_in(x) for 0 <= x <= L."""
        x = np.asarray(x, dtype=float)[None, :]
        L, l0, lw = self.L, self.l0, self.l
        A, P, Q = (self.coef[:, i : i + 1] for i in range(3))
        c_in, c_out = self.c[:, 0:1], self.c[:, 1:2]
        xi, xo = np.minimum(x, l0), np.maximum(x, l0)
        inner = c_in + A * (np.exp((xi - l0) / lw) + np.exp(-(xi + l0) / lw))
        outer = c_out + P * np.exp(-(xo - l0) / lw) + Q * np.exp(-(L - xo) / lw)
        return np.where(x <= l0, inner, outer)

    def integral(self, x: np.ndarray) -> np.ndarray:
        """(2, n_x): :math:`\\int_0^x w` for 0 <= x <= L."""
        x = np.asarray(x, dtype=float)[None, :]
        L, l0, lw = self.L, self.l0, self.l
        A, P, Q = (self.coef[:, i : i + 1] for i in range(3))
        c_in, c_out = self.c[:, 0:1], self.c[:, 1:2]
        xi, xo = np.minimum(x, l0), np.maximum(x, l0)
        inner = c_in * xi + A * lw * (np.exp((xi - l0) / lw) - np.exp(-(xi + l0) / lw))
        at_l0 = c_in * l0 + A * lw * (1.0 - math.exp(-2.0 * l0 / lw))
        outer = (
            at_l0
            + c_out * (xo - l0)
            - P * lw * np.expm1(-(xo - l0) / lw)
            + Q * lw * (np.exp(-(L - xo) / lw) - math.exp(-(L - l0) / lw))
        )
        return np.where(x <= l0, inner, outer)

    @functools.cached_property
    def gradient_gram(self) -> np.ndarray:
        """2 x 2 matrix :math:`\\int_0^L w_i' w_j'\\,dx` (i, j in all, in)."""
        L, l0, lw = self.L, self.l0, self.l
        A, P, Q = self.coef.T
        # on [x0, x1] write w' = alpha e^{(x - x1)/l} + beta e^{-(x - x0)/l}
        pieces = [
            (l0, A / lw, -(A / lw) * math.exp(-l0 / lw)),
            (L - l0, Q / lw, -P / lw),
        ]
        gram = np.zeros((2, 2))
        for D, alpha, beta in pieces:
            same = -0.5 * lw * math.expm1(-2.0 * D / lw)
            cross = D * math.exp(-D / lw)
            gram += (np.outer(alpha, alpha) + np.outer(beta, beta)) * same
            gram += (np.outer(alpha, beta) + np.outer(beta, alpha)) * cross
        return gram
