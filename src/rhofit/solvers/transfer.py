r"""Per-mode transfer functions of the bar for any rheology (used by :mod:`.rheology`).

With :math:`\Sigma = \sum a_n \cos k_n x`, the strain coefficients
:math:`\varepsilon_n = -k_n^2 (1/kN + 1/(\gamma s))\, a_n` (force balance, seed eq. 1.3–1.4)
and the law :math:`\hat a_n - \hat s_n = c E^*(s)\,\hat\varepsilon_n` give, per mode,

.. math::

    \hat a_n = H_n(s)\,\hat s_n, \qquad H_n = \frac{J}{J + \varphi_n}, \qquad
    \hat\varepsilon_n = G_n(s)\,\hat s_n, \qquad G_n = -\frac{\varphi_n}{c}\,H_n,

with :math:`\varphi_n = \alpha_n + \beta_n/s`, :math:`\alpha_n = c k_n^2/kN` (0 on glass),
:math:`\beta_n = c k_n^2/\gamma` (0 on a substrate), and the series compliance
:math:`J = j_1 + f_1/s + 1/(E_2 + \eta_2 s)` (:class:`~rhofit.models.rheology.Compliance`).
With :math:`A = \alpha + j_1`, :math:`B = \beta + f_1`:

* no Kelvin–Voigt element (elastic, Maxwell): :math:`H = (j_1 s + f_1)/(A s + B)`, one pole
  :math:`\lambda = B/A` (none if B = 0), residue :math:`(f_1\alpha - j_1\beta)/A^2`,
  feed-through :math:`j_1/A`;
* with one (Kelvin–Voigt, SLS, Burgers): :math:`H = N/R`,
  :math:`R = \eta_2 A s^2 + (E_2 A + \eta_2 B + 1) s + E_2 B`,
  :math:`N = \eta_2 j_1 s^2 + (E_2 j_1 + \eta_2 f_1 + 1) s + E_2 f_1`; two real poles (one
  on glass without a series spring, or when :math:`E_2 B = 0`, where the root s = 0 of R
  cancels that of N). The discriminant is written as
  :math:`D = 1 + 2(E_2A + \eta_2B) + (E_2A - \eta_2B)^2 \ge 1`, free of cancellation, so the
  poles are distinct and the residues :math:`N(-\lambda)/R'(-\lambda)`,
  :math:`R'(-\lambda) = \mp\sqrt D`, bounded.

:math:`G_n` follows from :math:`H_n`: feed-through :math:`-\alpha h_\infty/c`, an integrator
:math:`-\beta H_n(0)/c` (the steady flow of a fluid on glass) and residues
:math:`-(\alpha - \beta/\lambda_j) h_j/c`. Every pole is real and positive (the mode is a
network of springs and dashpots).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from rhofit.models._checks import read_only
from rhofit.models.rheology import Compliance

__all__ = ["ModeTransfer", "mode_transfer", "wavenumbers"]


@functools.lru_cache(maxsize=256)
def wavenumbers(L: float, l0: float, end: str, n0: int, n1: int):
    r"""k_n, and the projections :math:`p_n, q_n` of 1 and :math:`H(l_0 - x)` on cos(k_n x).

    They depend on the geometry alone, not on the parameters of a fit: built once and
    shared, as read-only arrays.
    """
    idx = np.arange(n0, n1, dtype=float)
    if end == "free":
        k = (idx + 0.5) * math.pi / L
        norm = np.full(idx.size, L / 2)
    else:
        k = idx * math.pi / L
        norm = np.where(idx == 0, L, L / 2)
    kk = np.where(k > 0, k, 1.0)
    p = np.where(k > 0, np.sin(k * L) / kk, L) / norm
    q = np.where(k > 0, np.sin(k * l0) / kk, l0) / norm
    return read_only(k, p, q)


@dataclass(frozen=True, eq=False)
class ModeTransfer:
    """Poles and residues of :math:`H_n` and :math:`G_n` for a block of modes (module doc).

    ``lam``, ``h``, ``g``: (n, 2), columns unused where ``pole`` is False; ``h_inf``,
    ``g_inf``, ``g_int``: (n,).
    """

    lam: np.ndarray
    pole: np.ndarray
    h: np.ndarray
    g: np.ndarray
    h_inf: np.ndarray
    g_inf: np.ndarray
    g_int: np.ndarray


def mode_transfer(comp: Compliance, alpha: np.ndarray, beta: np.ndarray, c: float) -> ModeTransfer:
    """Partial fractions of the mode transfers for ``alpha``, ``beta`` (1/Pa, 1/(Pa s))."""
    alpha, beta = np.broadcast_arrays(np.asarray(alpha, float), np.asarray(beta, float))
    n = alpha.size
    j1, f1 = comp.j1, comp.f1
    A, B = alpha + j1, beta + f1
    lam = np.zeros((n, 2))
    h = np.zeros((n, 2))
    if comp.eta2 is None:
        if not j1 > 0.0:
            msg = "a rheology without a Kelvin-Voigt element needs a series spring (j1 > 0)"
            raise ValueError(msg)
        h_inf = j1 / A
        pos = B > 0.0
        lam[:, 0] = np.where(pos, B / A, 0.0)
        h[:, 0] = np.where(pos, (f1 * alpha - j1 * beta) / A**2, 0.0)
        H0 = np.where(pos, f1 / np.where(pos, B, 1.0), h_inf)
    else:
        E2, eta2 = comp.E2, comp.eta2
        d2, d1, d0 = eta2 * A, E2 * A + eta2 * B + 1.0, E2 * B
        n2, n1, n0 = eta2 * j1, E2 * j1 + eta2 * f1 + 1.0, E2 * f1
        x, y = E2 * A, eta2 * B
        sq = np.sqrt(1.0 + 2.0 * (x + y) + (x - y) ** 2)
        quad = d2 > 0.0
        d2s = np.where(quad, d2, 1.0)
        big = np.where(quad, (d1 + sq) / (2.0 * d2s), 0.0)
        small = np.where(quad, 2.0 * d0 / (d1 + sq), d0 / d1)

        def num(s):
            return (n2 * s - n1) * s + n0  # N(-s)

        lam[:, 0], lam[:, 1] = small, big
        # residues N(-lam)/R'(-lam): R'(-small) = sqrt D, R'(-big) = -sqrt D (quadratic);
        # R' = d1 (linear, d2 = 0)
        h[:, 0] = num(small) / np.where(quad, sq, d1)
        h[:, 1] = np.where(quad, -num(big) / sq, 0.0)
        h_inf = np.where(quad, n2 / d2s, n1 / d1)
        H0 = np.where(d0 > 0.0, n0 / np.where(d0 > 0.0, d0, 1.0), n1 / d1)
    pole = lam > 0.0
    h = np.where(pole, h, 0.0)
    safe = np.where(pole, lam, 1.0)
    g = np.where(pole, -(alpha[:, None] - beta[:, None] / safe) * h / c, 0.0)
    return ModeTransfer(
        lam=lam,
        pole=pole,
        h=h,
        g=g,
        h_inf=h_inf,
        g_inf=-alpha * h_inf / c,
        g_int=-beta * H0 / c,
    )
