r"""Compiled quadratic form of the strain energy in the protocol's stresses (numba).

:class:`rhofit.solvers.gram.EnergyGram` from the kernel of :mod:`rhofit.solvers.kernel`:
with :math:`a^i_n = r^i_n + e^i_n` the coefficients of unit source i (:math:`\sigma_{out}
= 1` after the history, then each pulse with :math:`\sigma_{act} = 1` alone) and their
closed-form part,

.. math::

    G_{ij}(t) = \frac{w h}{kN}\Big[\sum_n \frac{L k_n^2}{2}
        (r^i_n r^j_n + r^i_n e^j_n + e^i_n r^j_n) + g^i\cdot\Gamma g^j\Big],

every mode's exponentials and convolutions formed once for all the sources
(:func:`rhofit.solvers.kernel._coef`). The closed-form term :math:`g\cdot\Gamma g` is
formed by the caller.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from rhofit.solvers import kernel as _k
from rhofit.solvers.compile import jit, plain

__all__ = ["gram_sources", "gram_add"]


def _sources(P):
    """The unit sources of EnergyGram: sigma_out = 1 (with the history), then each pulse
    alone; (s_out, weight of each pulse) per source."""
    S = P + 1
    s_out = np.zeros(S)
    s_out[0] = 1.0
    wgt = np.zeros((S, max(P, 1)))
    for i in range(P):
        wgt[i + 1, i] = 1.0
    return s_out, wgt


def _gram_sources(g, pulses, t):
    """The closed-form part g (S, 2, n_t) of each unit source (EnergyGram.g)."""
    P, nt = pulses.shape[0], t.size
    lay = _k._layout(t, pulses)
    s_out, wgt = _sources(P)
    gs = np.zeros((P + 1, 2, nt))
    for i in range(P + 1):
        sig0, isig0, dsig0 = _k._pulse_samples(t, pulses[i - 1 : i] if i else pulses[:0])
        G = _k._closed(g, lay, t, pulses, s_out[i], wgt[i, :P], sig0, isig0, dsig0, False)[0]
        for r in range(nt):
            gs[i, 0, r] = G[r, 0]
            gs[i, 1, r] = G[r, 1]
    return gs


def _gram_add(g, pulses, t, gs, n0, n1, out):
    r"""Add the modes n0 <= n < n1 to the quadratic form ``out`` (S, S, n_t) of the unit
    sources: :math:`\frac{wh}{kN}\sum_n \frac{L k_n^2}{2}(r^i r^j + r^i e^j + e^i r^j)`
    (EnergyGram._modal), with the closed-form parts ``gs`` of :func:`_gram_sources`."""
    L, l0, free_end, tau, ell, lp, history = g[0], g[1], g[2] > 0, g[3], g[4], g[5], g[7]
    wfac = g[10]
    lay = _k._layout(t, pulses)  # formed here: a layout handed back to Python and in again
    # would cross numba's boxing, which its disk cache does not restore for a callee
    P, nt = lay[3].shape[1], t.size
    S = gs.shape[0]
    s_out, wgt = _sources(S - 1)
    R, E = np.empty((S, nt)), np.empty((S, nt))
    a, ia, da = np.empty((S, nt)), np.empty((S, nt)), np.empty((S, nt))
    z0 = np.empty(S)
    work, pw = _k._workspace(S, P)
    for n in range(n0, n1):
        k, p, q, A, B, lam, beta = _k._mode(n, L, l0, free_end, tau, ell, lp)
        w = wfac * k * k * (L / 2)
        for i in range(S):
            z0[i] = _k._initial(lam, beta, p, s_out[i], history)
        _k._coef_into(lam, beta, B, tau, A, p, q, s_out, z0, wgt[:, :P], lay, False, a, ia, da,
                      work, pw)  # fmt: skip
        for i in range(S):
            for r in range(nt):
                E[i, r] = (tau / B) * (gs[i, 0, r] * p + gs[i, 1, r] * q)
                R[i, r] = a[i, r] - E[i, r]
        for i in range(S):  # the terms are symmetric in i and j: formed once per pair
            for j in range(i, S):
                for r in range(nt):
                    v = w * (R[i, r] * (R[j, r] + E[j, r]) + E[i, r] * R[j, r])
                    out[i, j, r] += v
                    if j != i:
                        out[j, i, r] += v


_PY = {"_sources": _sources, "_gram_sources": _gram_sources, "_gram_add": _gram_add}


@cache
def _compiled():
    _k.compiled()  # the helpers first: these functions call them as _k attributes
    jit(globals(), _PY, depends=(_k.__file__,))
    return globals()["_gram_sources"], globals()["_gram_add"]


def gram_sources(g: np.ndarray, pulses: np.ndarray, t: np.ndarray) -> np.ndarray:
    """:func:`_gram_sources`, compiled."""
    return _compiled()[0](plain(g), plain(pulses), plain(t))


def gram_add(g, pulses, t, gs, n0: int, n1: int, out: np.ndarray) -> None:
    """:func:`_gram_add`, compiled."""
    if not (out.flags.c_contiguous and out.flags.writeable and out.dtype == np.float64):
        raise ValueError("gram_add adds into a writable C-contiguous float64 array")
    _compiled()[1](plain(g), plain(pulses), plain(t), plain(gs), n0, n1, out)
