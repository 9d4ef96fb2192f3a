r"""The strain energy as a quadratic form in the protocol's stresses (:class:`EnergyGram`).

The stress of the 1D bar is linear in the motor stress (seed Suppl. Note eq. 1.3–1.7), so
with the sources :math:`\sigma_{out}` and each pulse's :math:`\sigma_{act}` the strain
energy at any amplitudes is :math:`W = c\cdot G(t)\,c`; the modal solution of
:mod:`rhofit.solvers.exact` gives G, by the compiled kernel
(:mod:`rhofit.solvers.kernel_gram`) or by the NumPy path (its oracle).
"""

from __future__ import annotations

import dataclasses
import types

import numpy as np

from rhofit.models.bar import PJ_PER_PA_UM3, MaxwellBar
from rhofit.models.protocol import StressProtocol, pulse_curves
from rhofit.solvers.base import check_history
from rhofit.solvers.elastic import ElasticShapes
from rhofit.solvers.exact import _CHUNK, _N0, _ElasticPart
from rhofit.solvers.kernel import parameters as kernel_parameters
from rhofit.solvers.kernel_gram import gram_add, gram_sources
from rhofit.solvers.modal import Modes, Timeline, apart, coefficients, initial_state

__all__ = ["EnergyGram"]


class EnergyGram:
    r"""The strain energy as a quadratic form in the protocol's stresses.

    The sources are :math:`\sigma_{out}` and each pulse's :math:`\sigma_{act}`, in this order
    (the pulses in the protocol's order); each pulse's ``sigma_rel_Pa`` must be 0, so that
    the motor stress is linear in them. The stress is linear in the motor stress, so for
    amplitudes c (the protocol's own stresses, or any others) the energy is

    .. math::

        W(t) = \sum_{ij} c_i c_j\, G_{ij}(t), \qquad
        G_{ij} = \frac{w h}{kN}\Big[\sum_n \frac{L k_n^2}{2}
        (r^i_n r^j_n + r^i_n e^j_n + e^i_n r^j_n) + g^i\cdot\Gamma g^j\Big],

    with :math:`a^i_n = r^i_n + e^i_n` the coefficients of the unit source i and its
    closed-form part (:class:`_ElasticPart`, :math:`\Gamma` its gradient Gram matrix): the
    terms of :func:`_series` and :func:`_observables` for one source, so that W at the
    protocol's stresses is that of :func:`solve_exact` with the same modes (to rounding).
    All sources are solved in one pass (:func:`_source_coefficients`).

    ``G`` (S, S, n_t) holds the first :attr:`n` modes, ``half`` the first n/2: the
    truncation rule of this module applies to W at the amplitudes a caller chooses
    (:meth:`converged`), and :meth:`refine` doubles n, adding only the new modes. The first
    pass is that of :func:`solve_exact` (16 modes with springs). Used by the strain-energy
    fit, which solves the amplitudes inside each evaluation.
    """

    def __init__(
        self, bar: MaxwellBar, protocol: StressProtocol, t: np.ndarray, kernel: bool = True
    ) -> None:
        if any(p.sigma_rel_Pa != 0.0 for p in protocol.pulses):
            msg = "EnergyGram: every pulse must relax to sigma_rel_Pa = 0"
            raise ValueError(msg)
        check_history(bar, protocol)
        self.bar = bar
        self.t = np.asarray(t, dtype=float)
        t = self.t
        if not t.size or (t[1:] <= t[:-1]).any() or t[0] < 0:
            msg = "EnergyGram needs strictly increasing times >= 0"
            raise ValueError(msg)
        self.factor = bar.energy_factor() * PJ_PER_PA_UM3
        #: the compiled kernel's parameters and the unit pulses (None: the NumPy path)
        self._kernel = None
        if kernel:
            units = [dataclasses.replace(p, sigma_act_Pa=1.0) for p in protocol.pulses]
            self._kernel = kernel_parameters(
                bar, StressProtocol(1.0, tuple(units), protocol.history_s)
            )
            self._compiled_first_pass()
            return
        self.sources = _UnitSources(protocol, self.t)  # the NumPy path's segments
        springs = bar.has_springs
        n = _N0 // 4 if springs else _N0
        modes = Modes(bar, 0, n, extra=_ElasticPart.rate(bar) if springs else None)
        a = _source_coefficients(modes, self.sources)  # (S, n (+2), n_t)
        self.g = None
        closed = 0.0
        if springs:
            # _ElasticPart of each source: g = (sigma_out, sigma_0) + (beta_inf/tau) Phi_inf[.]
            tau, lp, ell = bar.tau_s, bar.penetration_length_um, bar.ell_um
            g = ((1.0 - ell**2 / lp**2) / tau) * a[:, n:]  # (S, 2, n_t)
            g[0, 0] += 1.0
            g[1:, 1] += self.sources.sig0[1:]
            self.g = g
            gram = ElasticShapes.of(bar.L_um, bar.l0_um, lp, bar.end).gradient_gram
            closed = np.einsum("iat,ab,jbt->ijt", g, gram, g)
        h = n // 2
        self.half = self.factor * (self._modal(modes, a, slice(0, h)) + closed)
        self.G = self.half + self.factor * self._modal(modes, a, slice(h, n))
        self.n = n

    def _modal(self, modes: Modes, a: np.ndarray, cols: slice) -> np.ndarray:
        """The modes ``cols``' part of G: w_n (r^i r^j + r^i e^j + e^i r^j) summed."""
        R = a[:, cols]
        w = (modes.k[cols] ** 2 * (self.bar.L_um / 2))[:, None]  # int_0^L sin^2(k x) = L/2
        if self.g is None:
            return np.einsum("int,jnt->ijt", R * w, R)
        g = self.g
        wB = (self.bar.tau_s / modes.B[cols])[:, None]
        E = wB * (g[:, 0:1] * modes.p[cols, None] + g[:, 1:2] * modes.q[cols, None])
        R = R - E
        Rw = R * w
        cross = np.einsum("int,jnt->ijt", Rw, E)
        return np.einsum("int,jnt->ijt", Rw, R) + cross + cross.transpose(1, 0, 2)

    def _compiled_first_pass(self) -> None:
        """G and half of the first 16 modes, and g, from the compiled kernel
        (:func:`rhofit.solvers.kernel_gram.gram_add`: the same terms, every mode's coefficients
        by the stable forms)."""
        g, pulses = self._kernel
        self.g = gram_sources(g, pulses, self.t)
        lp = self.bar.penetration_length_um
        gram = ElasticShapes.of(self.bar.L_um, self.bar.l0_um, lp, self.bar.end).gradient_gram
        closed = np.einsum("iat,ab,jbt->ijt", self.g, gram, self.g)
        n = _N0 // 4
        self.half = self.factor * closed
        gram_add(g, pulses, self.t, self.g, 0, n // 2, self.half)
        self.G = self.half.copy()
        gram_add(g, pulses, self.t, self.g, n // 2, n, self.G)
        self.n = n

    def refine(self) -> None:
        """Double the modes (the new ones only, in chunks of bounded memory): ``half``
        becomes the present G."""
        if self._kernel is not None:
            G = self.G.copy()
            gram_add(*self._kernel, self.t, self.g, self.n, 2 * self.n, G)
            self.half, self.G = self.G, G
            self.n *= 2
            return
        S, m = self.G.shape[0], self.t.size
        step = max(8, _CHUNK // max(S * m, 1))
        G = self.G
        for c0 in range(self.n, 2 * self.n, step):
            modes = Modes(self.bar, c0, min(2 * self.n, c0 + step))
            a = _source_coefficients(modes, self.sources)
            G = G + self.factor * self._modal(modes, a, slice(0, modes.n))
        self.half, self.G = self.G, G
        self.n *= 2

    def converged(self, c: np.ndarray, tol: float) -> bool:
        """The truncation rule of this module for W = c.G.c: n and n/2 modes agree to
        ``tol`` of the largest magnitude of W."""
        W = np.einsum("ijt,i,j->t", self.G, c, c)
        Wh = np.einsum("ijt,i,j->t", self.half, c, c)
        scale = float(np.max(np.abs(W))) if W.size else 0.0
        return scale == 0.0 or float(np.max(np.abs(W - Wh))) <= tol * scale


class _UnitSources:
    """The unit sources of :class:`EnergyGram` at the times t: sigma_out = 1 alone, then each
    pulse with sigma_act = 1 alone, their segments between every break point (one constant
    and one exponential per pulse and segment, as :class:`~rhofit.models.protocol.Segment`)
    and each source's sigma_0(t) (S, n_t), by :func:`~rhofit.models.protocol.pulse_curves`
    with sigma_act = 1 and sigma_rel = 0."""

    def __init__(self, protocol: StressProtocol, t: np.ndarray) -> None:
        self.protocol, self.t = protocol, t
        pulses = protocol.pulses
        on, off = (np.array([getattr(p, k) for p in pulses]) for k in ("t_on_s", "t_off_s"))
        ta, tr = (np.array([getattr(p, k) for p in pulses]) for k in ("tau_act_s", "tau_rel_s"))
        s_off = -np.expm1(-(off - on) / ta)  # Pulse.sigma_off_Pa of a unit pulse
        self.rates = np.concatenate([1.0 / ta, 1.0 / tr])
        t_end = float(t.max()) if t.size else 1.0
        knots = [b for b in protocol.breakpoints if b < t_end] + [t_end]
        starts = np.array(knots[:-1])
        nseg, P = starts.size, len(pulses)
        st = starts[None, :]
        rising = (st >= on[:, None]) & (st < off[:, None])
        falling = st >= off[:, None]
        self.C0 = np.where(rising, 1.0, 0.0)
        self.MU = np.where(rising, 1.0 / ta[:, None], np.where(falling, 1.0 / tr[:, None], 1.0))
        self.AM = np.where(
            rising,
            -np.exp(-np.maximum(st - on[:, None], 0.0) * self.MU),
            np.where(
                falling, s_off[:, None] * np.exp(-np.maximum(st - off[:, None], 0.0) * self.MU), 0.0
            ),
        )
        if not t.size or (np.diff(t) <= 0).any() or t[0] < 0:
            msg = "EnergyGram needs strictly increasing times >= 0"
            raise ValueError(msg)
        # a time on a break point (t > 0) belongs to the segment before it (modal.py)
        seg_of = np.minimum(np.maximum(np.searchsorted(starts, t, side="left") - 1, 0), nseg - 1)
        self.bounds = np.searchsorted(seg_of, np.arange(nseg + 1), side="left")
        self.since = t - starts[seg_of]
        self.lengths = np.diff(starts)
        self.em_mu = np.expm1(-self.MU[:, seg_of] * self.since[None, :])  # (P, n_t)
        self.emu_end = np.expm1(-self.MU[:, :-1] * self.lengths[None, :])  # (P, nseg - 1)
        self.sig0 = np.zeros((P + 1, t.size))
        if P:
            col = (on[:, None], off[:, None], 1.0, ta[:, None], tr[:, None], 0.0, s_off[:, None])
            self.sig0[1:] = pulse_curves(t, *col, left=True)[0]
        # what initial_state reads of a Timeline: the background's history
        self.background = types.SimpleNamespace(history=protocol.history_s, sigma_out=1.0)

    def protocols(self) -> list[StressProtocol]:
        """The unit sources as protocols (for the general path)."""
        h = self.protocol.history_s
        units = [dataclasses.replace(p, sigma_act_Pa=1.0) for p in self.protocol.pulses]
        return [StressProtocol(1.0, (), h)] + [StressProtocol(0.0, (p,)) for p in units]


def _source_coefficients(modes: Modes, src: _UnitSources) -> np.ndarray:
    r"""Coefficients a_n(t) of each unit source, (S, n, n_t).

    :func:`~rhofit.solvers.modal.coefficients_fast` for the S protocols at once: they share
    the modes, the segments and the exponentials of the modes' rates, and differ in their
    constants and exponentials per segment. Time runs along the last axis. Within a
    segment, with :math:`\epsilon = \mathrm{expm1}(-\lambda T)`, :math:`\Phi_0 =
    -\epsilon/\lambda` (T for λ = 0), :math:`\epsilon_\mu = \mathrm{expm1}(-\mu T)`,
    :math:`\sigma_0 = c_0 + c_1(1 + \epsilon_\mu)`, :math:`b = \beta(p\sigma_{out} + q c_0)`
    and :math:`d = \beta q c_1/(\lambda - \mu)`, coefficients_fast's state
    :math:`z = (1 + \epsilon) Z + b\Phi_0 + (\epsilon_\mu - \epsilon) d` is
    :math:`Z + \epsilon (Z - d) + \Phi_0 b + \epsilon_\mu d`, so a = (τ s + z)/B is four
    terms of per-segment vectors, one product each with the exponentials. Near a resonance
    (a rate within 1e-4 of a pulse's) the general path, source by source.
    """
    lam = modes.lam
    if not apart(lam, src.rates).all():
        tls = [Timeline(p, src.t) for p in src.protocols()]
        return np.stack([coefficients(modes, tl, False, False)["a"].T for tl in tls])
    beta, B, taus, p, q = modes.beta, modes.B, modes.taus, modes.p, modes.q
    (P, nseg), n = src.C0.shape, lam.size
    D = np.divide(
        (beta * q)[None, None, :] * src.AM[:, :, None],
        lam[None, None, :] - src.MU[:, :, None],
        out=np.zeros((P, nseg, n)),
        where=src.AM[:, :, None] != 0.0,
    )  # (P, nseg, n)
    pos = lam > 0
    inv_lam = np.where(pos, 1.0 / np.where(pos, lam, 1.0), 0.0)[:, None]

    def exps(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        em = np.expm1(-lam[:, None] * T[None, :])
        phi0 = em * -inv_lam
        if not pos.all():
            phi0[~pos] = T  # lam = 0: int_0^T dr
        return em, phi0

    em, phi0 = exps(src.since)  # (n, n_t), every source's
    em_end, phi0_end = exps(src.lengths)  # (n, nseg - 1)
    bp, bq, tq = beta * p, beta * q, taus * q
    Z = np.zeros((P + 1, n))
    Z[0] = initial_state(modes, src.background)
    out = np.empty((P + 1, n, src.t.size))
    for s in range(nseg):
        ZD = Z.copy()
        ZD[1:] -= D[:, s]
        b = np.empty((P + 1, n))
        b[0] = bp
        b[1:] = src.C0[:, s, None] * bq
        lo, hi = src.bounds[s], src.bounds[s + 1]
        if hi > lo:
            base = Z.copy()
            base[0] += taus * p
            base[1:] += (src.C0[:, s] + src.AM[:, s])[:, None] * tq
            Dp = (D[:, s] + src.AM[:, s, None] * tq) / B
            out[:, :, lo:hi] = (
                (base / B)[:, :, None]
                + em[None, :, lo:hi] * (ZD / B)[:, :, None]
                + phi0[None, :, lo:hi] * (b / B)[:, :, None]
            )
            out[1:, :, lo:hi] += src.em_mu[:, None, lo:hi] * Dp[:, :, None]
        if s < nseg - 1:
            Z = Z + em_end[:, s] * ZD + phi0_end[:, s] * b
            Z[1:] += src.emu_end[:, s, None] * D[:, s]
    return out
