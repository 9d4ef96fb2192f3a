r"""An independent closed-form solution of the stress PDE, for the tests.

In the Laplace domain (zero state before t = 0) the PDE of :mod:`rhofit.models.bar` becomes an
ODE in x,

.. math::

    (\tau s\, l_p^2 + \ell^2)\,\hat\Sigma'' - (1 + \tau s)\,\hat\Sigma
        = -(1 + \tau s)\,\hat\sigma_m,

and for any rheology of :mod:`rhofit.models.rheology`, with its complex modulus
:math:`E^*(s) = 1/J(s)` written here from the constitutive laws (not from the solver's
series form), :math:`\hat\Sigma - \hat\sigma_m = c E^*(s)\,\hat\varepsilon` and
:math:`\hat\varepsilon = (1/kN + 1/(\gamma s))\,\hat\Sigma''` give

.. math::

    \frac{c}{J(s)}\Big(\frac{1}{kN} + \frac{1}{\gamma s}\Big)\hat\Sigma'' - \hat\Sigma
        = -\hat\sigma_m ,

solved exactly with cosh/sinh on [0, l0] and [l0, L] (continuity of the stress and its
gradient at l0, symmetry at 0, the end condition at L). The displacement is
:math:`\hat u = (J(s)/c)(\hat S - \hat M)`. The time functions of the protocol are sums
of switched exponentials :math:`H(t - t_j) e^{-\mu_j (t - t_j)}`; each is inverted
numerically with the fixed Talbot contour (Abate and Valkó 2004) at :math:`t - t_j > 0`.
Nothing here shares code with the modal ``exact`` solver or the finite elements.
"""

from __future__ import annotations

import numpy as np

from rhofit.models.bar import MaxwellBar
from rhofit.models.protocol import StressProtocol


def switched_terms(protocol: StressProtocol) -> list[tuple[float, float, float, str]]:
    """(t_j, mu_j, c_j, shape) with shape 'all' (whole bar) or 'in' (activation region)."""
    terms = [(0.0, 0.0, protocol.sigma_out_Pa, "all")]
    for p in protocol.pulses:
        ra, rr = 1.0 / p.tau_act_s, 1.0 / p.tau_rel_s
        d = p.t_off_s - p.t_on_s
        f_off = p.sigma_act_Pa * (1 - np.exp(-d * ra))
        terms += [
            (p.t_on_s, 0.0, p.sigma_act_Pa, "in"),
            (p.t_on_s, ra, -p.sigma_act_Pa, "in"),
            (p.t_off_s, 0.0, -p.sigma_act_Pa, "in"),
            (p.t_off_s, ra, p.sigma_act_Pa * np.exp(-d * ra), "in"),
            (p.t_off_s, 0.0, p.sigma_rel_Pa, "in"),
            (p.t_off_s, rr, f_off - p.sigma_rel_Pa, "in"),
        ]
    return terms


def modulus(bar, s: np.ndarray) -> np.ndarray:
    """Complex modulus E*(s) (seed units, without c) from each rheology's law."""
    rheology = getattr(bar, "rheology", "maxwell")
    E = bar.E_Pa
    if rheology == "elastic":
        return E + 0.0 * s
    if rheology == "kelvin_voigt":
        return E + bar.eta_Pa_s * s
    if rheology == "maxwell":
        return bar.eta_Pa_s * s / (1.0 + bar.tau_s * s)
    if rheology == "sls":  # spring E_inf beside the Maxwell element (E, eta)
        return bar.E_inf_Pa + bar.eta_Pa_s * s / (1.0 + bar.eta_Pa_s / E * s)
    if rheology == "burgers":  # Maxwell (E, eta) in series with Kelvin-Voigt (E2, eta2)
        return 1.0 / (1.0 / E + 1.0 / (bar.eta_Pa_s * s) + 1.0 / (bar.E2_Pa + bar.eta2_Pa_s * s))
    raise ValueError(rheology)


def _wavenumber(bar, s: np.ndarray) -> np.ndarray:
    """k(s) of the cosh/sinh solutions: the Maxwell formula, or the general one."""
    if getattr(bar, "rheology", "maxwell") == "maxwell":
        tau, lp, ell = bar.tau_s, bar.penetration_length_um, bar.ell_um
        return np.sqrt((1 + tau * s) / (tau * s * lp**2 + ell**2))
    inv_kn = 1.0 / bar.kN if bar.has_springs else 0.0
    inv_gamma = 1.0 / bar.gamma_Pa_s_per_um2 if bar.has_friction else 0.0
    return np.sqrt(modulus(bar, s) ** -1 / (bar.c * (inv_kn + inv_gamma / s)))


def _creep(bar, s: np.ndarray) -> np.ndarray:
    """J(s)/c, the transfer from S - M to u."""
    if getattr(bar, "rheology", "maxwell") == "maxwell":
        return (bar.tau_s + 1.0 / s) / (bar.c * bar.eta_Pa_s)
    return 1.0 / (bar.c * modulus(bar, s))


def _laplace_fields(bar: MaxwellBar, s: np.ndarray, shape: str, x: np.ndarray):
    """Transforms of S - M and of the stress gradient for a unit step of the given shape.

    Inner region: Sigma = c_in + A (e^{k(x - l0)} + e^{-k(x + l0)}); outer region:
    Sigma = c_out + P e^{-k(x - l0)} + Q e^{-k(L - x)}; with Re k >= 0 every exponential is
    bounded, so the 3 x 3 system for (A, P, Q) is well conditioned for any k L.
    """
    L, l0 = bar.L_um, bar.l0_um
    c_in, c_out = (1.0, 1.0) if shape == "all" else (1.0, 0.0)
    k = _wavenumber(bar, s)
    k = np.where(k.real < 0, -k, k)
    e2 = np.exp(-2 * k * l0)
    E = np.exp(-k * (L - l0))
    one, zero = np.ones_like(s), np.zeros_like(s)
    rows = [
        [1 + e2, -one, -E],
        [1 - e2, one, -E],
        [zero, E, one] if bar.end == "free" else [zero, -E, one],
    ]
    mat = np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)
    rhs = np.stack([(c_out - c_in) * one, zero, (-c_out if bar.end == "free" else 0.0) * one], -1)
    A, P, Q = np.moveaxis(np.linalg.solve(mat, rhs[..., None])[..., 0], -1, 0)
    kk, A, P, Q = k[:, None], A[:, None], P[:, None], Q[:, None]
    X = x[None, :]
    inner = X <= l0
    ein, ein2 = np.exp(kk * (np.minimum(X, l0) - l0)), np.exp(-kk * (np.minimum(X, l0) + l0))
    eo1 = np.exp(-kk * (np.maximum(X, l0) - l0))
    eo2 = np.exp(-kk * (L - np.maximum(X, l0)))
    i0 = A * (1 - e2[:, None]) / kk
    smm = np.where(
        inner,
        A * (ein - ein2) / kk,
        i0 + P * (1 - eo1) / kk + Q * (eo2 - E[:, None]) / kk,
    )
    gx = np.where(inner, A * kk * (ein - ein2), -kk * P * eo1 + kk * Q * eo2)
    return smm, gx


def _talbot(fhat, T: float, m: int = 32) -> np.ndarray:
    """Fixed Talbot inversion of ``fhat(s) -> (n_s, ...)`` at T > 0."""
    r = 2.0 * m / (5.0 * T)
    theta = np.arange(1, m) * np.pi / m
    cot = 1.0 / np.tan(theta)
    s = np.concatenate([[r + 0j], r * theta * (cot + 1j)])
    sig = np.concatenate([[1.0 + 0j], 1.0 + 1j * (theta + (theta * cot - 1.0) * cot)])
    w = np.exp(s * T) * sig
    w[0] *= 0.5
    vals = fhat(s)
    return (r / m) * np.real(np.tensordot(w, vals, axes=(0, 0)))


def reference(bar: MaxwellBar, protocol: StressProtocol, t: np.ndarray, x: np.ndarray):
    """Displacement u (n_t, n_x) at x >= 0 and strain energy W(t) in pJ (None on glass)."""
    xq, wq = np.polynomial.legendre.leggauss(64)
    # Gauss points on [0, l0] and [l0, L] for the energy integral
    L, l0 = bar.L_um, bar.l0_um
    xe = np.concatenate([0.5 * l0 * (xq + 1), l0 + 0.5 * (L - l0) * (xq + 1)])
    we = np.concatenate([0.5 * l0 * wq, 0.5 * (L - l0) * wq])
    u = np.zeros((t.size, x.size))
    gx = np.zeros((t.size, xe.size))
    for tj, mu, c, shape in switched_terms(protocol):
        if c == 0.0:
            continue
        for i, ti in enumerate(t):
            T = ti - tj
            if T <= 0:
                continue

            def fu(s, shape=shape, mu=mu):
                smm, _ = _laplace_fields(bar, s, shape, x)
                return (_creep(bar, s) / (s + mu))[:, None] * smm

            u[i] += c * _talbot(fu, T)
            if bar.has_springs:

                def fg(s, shape=shape, mu=mu):
                    _, g = _laplace_fields(bar, s, shape, xe)
                    return g / (s + mu)[:, None]

                gx[i] += c * _talbot(fg, T)
    W = None
    if bar.has_springs:
        W = bar.energy_factor() * 1e-6 * (gx**2 @ we)
    return u, W
