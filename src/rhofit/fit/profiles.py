r"""Profile likelihoods, confidence intervals and the classification of identifiability.

With :math:`f = n\log(\mathrm{RSS}/n)` (:math:`-2\log L` up to a constant), the profile of a
coordinate :math:`\theta_i` is :math:`\Delta f(v) = \min_{\theta_{-i}} f(v, \theta_{-i}) - \hat
f`, the other coordinates re-optimised by a bounded trust-region least-squares solver on the
residuals (``scipy.optimize.least_squares``, far fewer evaluations than Nelder–Mead near an
optimum; with the objective's Jacobian where it gives one, else forward differences),
warm-started from the previous point of the walk moved along the Hessian's prediction;
linear coordinates and nuisances are solved inside the objective. The 95 %
interval is where :math:`\Delta f` stays below the threshold of :func:`interval_threshold`
(3.84, the asymptotic :math:`\chi^2_1(0.95)`, made exact for linear least squares with the
noise estimated from the residuals: 4.44 for 130 marks and 17 fitted values). The walk starts
with steps of
half the Wald standard error (from a finite-difference Hessian), lengthens them where the
profile is flat, and stops at the first point past the threshold (points beyond it do not
move the interval, up to the objective's warm start of its inner solve) or at the parameter's
bound.

Classification (see :func:`classify`): ``identifiable`` (the profile crosses the threshold
on both sides and the interval spans at most a factor ``identifiable_max_ratio``, default
2), ``practically_non_identifiable`` (it does not, on at least one side, within the bounds:
the interval is one-sided or open; or it is so wide that the data bound the quantity rather
than measure it, which is also how an interval closed only far out, where other
coordinates run into their bounds, is caught), ``structurally_non_identifiable`` (a
direction of the physical parameters along which the data do not change f at all, found
numerically from the Hessian of f in the physical parameters and confirmed by a profile
that stays flat over decades).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from scipy.special import fdtri, gammaincinv  # f.ppf, chi2.ppf of scipy.stats, bit for bit

from rhofit.fit.optimize import FitOptions

__all__ = [
    "Profile",
    "profile",
    "interval_threshold",
    "gauss_newton_hessian",
    "gauss_newton_of",
    "Information",
    "classify",
    "null_directions",
    "flat_profile",
    "refit",
]


@dataclass
class Profile:
    name: str
    values: list = field(default_factory=list)  # log10 of the coordinate
    delta: list = field(default_factory=list)  # f - f_best
    better: float = 0.0  # lowest delta seen (< 0: the profile found a better optimum)
    ci: tuple = (np.nan, np.nan)  # log10 bounds (-inf/+inf: open)
    closed: tuple = (False, False)
    identifiability: str = ""


def interval_threshold(level: float, n: int, p: int) -> float:
    r"""The rise of :math:`f = n\log(\mathrm{RSS}/n)` that bounds a profile interval.

    The noise variance is not known but estimated from the residuals, so the asymptotic
    :math:`\chi^2_1` threshold is too small for a few hundred points and tens of fitted
    values: with :math:`p` fitted values (coordinates and nuisances) the likelihood-ratio
    region that is exact for linear least squares (Bates & Watts 1988, sec. 6.1, the
    profile t) is :math:`\mathrm{RSS}(\theta) \le \mathrm{RSS}_{min}(1 + F_{1,n-p}/(n-p))`,

    .. math:: \Delta f \le n \log\left(1 + \frac{F_{1,\,n-p}(\text{level})}{n-p}\right),

    which tends to :math:`\chi^2_1(\text{level})` as n grows (3.84 at 95 %). For n = 130
    marks and p = 7 + 10 (a kymograph cell of 10 paths) it is 4.44: intervals 8 % wider.
    """
    dof = n - p
    if dof < 1:
        raise ValueError(f"{n} data points cannot bound {p} fitted values")
    return float(n * np.log1p(fdtri(1, dof, level) / dof))


def gauss_newton_hessian(
    res_fun: Callable[[np.ndarray], np.ndarray], x: np.ndarray, h: float = 1e-4
) -> np.ndarray:
    r"""Hessian of :math:`f = n\log(\mathrm{RSS}/n)` at an optimum from the residuals' Jacobian.

    :math:`\nabla^2 f \approx (2n/\mathrm{RSS})\, J^T J` (the gradient term vanishes at the
    optimum, the residuals' curvature is neglected as in Gauss–Newton). Only first
    derivatives are differenced (central, step h in the units of x), so the result is
    positive semi-definite and exactly singular along directions that leave every residual
    unchanged, unlike a second-difference Hessian of a slightly noisy f.
    """
    return gauss_newton_of(*residual_jacobian(res_fun, x, h))


def gauss_newton_of(J: np.ndarray, r0: np.ndarray) -> np.ndarray:
    """The Gauss–Newton Hessian (2n/RSS) JᵀJ of f from the residuals ``r0`` and their
    Jacobian ``J`` (:func:`gauss_newton_hessian`)."""
    return (2 * r0.size / float(r0 @ r0)) * (J.T @ J)


@dataclass(frozen=True, eq=False)
class Information:
    """The Gauss–Newton information JᵀJ of residuals: its pseudo-inverse over the
    directions the data see (``plus``) and a basis of those no residual moves along
    (``unseen``, columns; eigenvalues below 1e-10 of the largest)."""

    plus: np.ndarray
    unseen: np.ndarray

    @classmethod
    def of(cls, J: np.ndarray) -> Information:
        w, V = np.linalg.eigh(J.T @ J)
        keep = w > 1e-10 * max(float(w.max()), 1e-300)
        return cls((V[:, keep] / w[keep]) @ V[:, keep].T, V[:, ~keep])

    def sees(self, a: np.ndarray) -> bool:
        """c = a . theta is estimable: ``a`` has no share (1e-6 of its norm) in the unseen."""
        return not np.any(np.abs(self.unseen.T @ a) > 1e-6 * np.linalg.norm(a))

    def variance(self, a: np.ndarray) -> float:
        """aᵀ(JᵀJ)⁺a, the variance of c = a . theta per unit noise variance; inf where the
        data do not see c."""
        return float(a @ self.plus @ a) if self.sees(a) else float("inf")


def residual_jacobian(
    res_fun: Callable[[np.ndarray], np.ndarray], x: np.ndarray, h: float = 1e-4
) -> tuple[np.ndarray, np.ndarray]:
    """Central differences of the residuals at x (step h in the units of x): (J, r(x))."""
    x = np.asarray(x, dtype=float)
    r0 = res_fun(x)
    J = np.empty((r0.size, x.size))
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = h
        J[:, i] = (res_fun(x + e) - res_fun(x - e)) / (2 * h)
    return J, r0


def null_directions(H: np.ndarray, flat: float = 0.1) -> np.ndarray:
    """Eigenvectors (columns) of the Hessian of f along which f is flat.

    H is in log10 units and f in chi-square units: along an eigenvector with eigenvalue w, a
    step of one decade changes f by w/2. Directions with w < ``flat`` (a tenfold change
    costs less than 0.05) are returned; they are then checked by profiles. Use the
    Gauss–Newton Hessian (:func:`gauss_newton_hessian`): a second-difference Hessian of f
    has errors of the order of f's third derivatives along strongly correlated directions.
    """
    w, v = np.linalg.eigh(0.5 * (H + H.T))
    return v[:, np.abs(w) < flat]


#: how closely a profile point's f is minimised (chi-square units): f = n log(RSS/n) moves by
#: about n times a relative change of RSS, so the solver's ftol is this over n
F_TOL = 0.01
#: tolerance on the step of the other coordinates: scipy's test is relative to their norm
#: (log10 units, a few), so steps of a few thousandths of a decade; f's test decides first
X_TOL = 1e-3


def refit(
    res_of: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    jac_of: Callable[[np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, float]:
    """Minimise the residuals over x within bounds; returns (x, f = n log(RSS/n)).

    The solver stops when f would change by less than about :data:`F_TOL` (a profile
    crosses a threshold of about 4 in f, so its interval moves by well under 1 % of its
    width; on the shipped cells by at most 4e-4 of it, against tolerances 100 times
    tighter, with 40 % fewer evaluations). ``jac_of``: the residuals' Jacobian at x (asked
    right after ``res_of`` at the same x); else forward differences (step 1e-4, relative).
    """
    x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
    if x0.size == 0:
        r = res_of(x0)
    else:
        first, r0 = x0.copy(), res_of(x0)

        def fun(x):  # the solver's first call is at x0: reuse it
            return r0 if np.array_equal(x, first) else res_of(x)

        sol = least_squares(
            fun,
            x0,
            jac="2-point" if jac_of is None else (lambda x, *_: jac_of(x)),
            bounds=(lo, hi),
            method="trf",
            diff_step=1e-4,
            xtol=X_TOL,
            ftol=min(1e-4, F_TOL / max(r0.size, 1)),
            max_nfev=40 * x0.size,
        )
        x0, r = sol.x, sol.fun
    n = r.size
    return x0, n * float(np.log(max(float(r @ r), 1e-300) / n))


def profile(
    res_of: Callable[[float, np.ndarray], np.ndarray],
    name: str,
    x_best: float,
    others_best: np.ndarray,
    f_best: float,
    bounds: tuple[float, float],
    others_lo: np.ndarray,
    others_hi: np.ndarray,
    se: float,
    options: FitOptions,
    slope: np.ndarray | None = None,
    threshold: float | None = None,
    jac_of: Callable[[float, np.ndarray], np.ndarray] | None = None,
) -> Profile:
    """Walk both sides of ``x_best``; ``res_of(x, others)`` gives the residuals and
    ``jac_of(x, others)``, if given, their Jacobian in the others (:func:`refit`).

    ``slope``: d(others)/dx along the valley (from the Hessian), for the warm starts. A side
    whose profile stays flat over several of the longest steps is stopped early (open).
    ``threshold``: the rise of f that bounds the interval (:func:`interval_threshold`;
    default the asymptotic chi-square quantile of ``options.level``).
    """
    thr = 2.0 * gammaincinv(0.5, options.level) if threshold is None else threshold
    prof = Profile(name, [x_best], [0.0])
    lo_b, hi_b = bounds
    slope = np.zeros(others_best.size) if slope is None else np.nan_to_num(slope)
    base = float(np.clip(0.8 * se, 0.02, 0.5)) if np.isfinite(se) else 0.3
    max_step = 0.6
    for direction in (-1.0, 1.0):
        x, others, step = x_best, others_best.copy(), base
        last, flat_steps = 0.0, 0
        for _ in range(options.profile_max_steps):
            x_new = float(np.clip(x + direction * step, lo_b, hi_b))
            if x_new == x:
                break
            start = np.clip(others + slope * (x_new - x), others_lo, others_hi)
            x = x_new
            jac = None if jac_of is None else (lambda o, x=x: jac_of(x, o))
            others, fx = refit(lambda o, x=x: res_of(x, o), start, others_lo, others_hi, jac)
            d = fx - f_best
            prof.values.append(x)
            prof.delta.append(d)
            prof.better = min(prof.better, d)
            if d >= thr:  # bracketed: the interval ends at the first crossing from x_best
                break
            flat_steps = flat_steps + 1 if step >= max_step and d - last < 0.1 else 0
            if flat_steps >= 3:
                break
            if d - last < 0.7:
                step = min(1.6 * step, max_step)
            last = d
    order = np.argsort(prof.values)
    prof.values = list(np.asarray(prof.values)[order])
    prof.delta = list(np.asarray(prof.delta)[order])
    prof.ci, prof.closed = _interval(np.asarray(prof.values), np.asarray(prof.delta), x_best, thr)
    prof.identifiability = classify(prof, options.identifiable_max_ratio)
    return prof


def _interval(x: np.ndarray, d: np.ndarray, x0: float, thr: float):
    """Threshold crossings either side of x0; open (+-inf) if none.

    Interpolated linearly in sqrt(delta f), the profile's signed root, which is linear in x
    where the profile is quadratic; linear interpolation of delta f itself would put the
    crossing of a quadratic too close to x0 (intervals too narrow) between far-apart points.
    """
    i0 = int(np.argmin(np.abs(x - x0)))
    d = np.sqrt(np.maximum(d, 0.0))
    thr = float(np.sqrt(thr))
    lo, hi = -np.inf, np.inf
    closed_lo = closed_hi = False
    for i in range(i0, 0, -1):
        if d[i - 1] >= thr > d[i]:
            lo = x[i] + (x[i - 1] - x[i]) * (thr - d[i]) / (d[i - 1] - d[i])
            closed_lo = True
            break
    for i in range(i0, x.size - 1):
        if d[i + 1] >= thr > d[i]:
            hi = x[i] + (x[i + 1] - x[i]) * (thr - d[i]) / (d[i + 1] - d[i])
            closed_hi = True
            break
    return (lo, hi), (closed_lo, closed_hi)


def classify(prof: Profile, max_ratio: float = np.inf) -> str:
    """``identifiable`` if the interval closes on both sides within a factor ``max_ratio``.

    A profile that closes only far from the estimate (the 95 % interval spans more than
    ``max_ratio``, config ``fit.identifiable_max_ratio``) bounds the quantity but does not
    measure it: practically non-identifiable, interval kept.
    """
    if all(prof.closed) and prof.ci[1] - prof.ci[0] <= np.log10(max_ratio):
        return "identifiable"
    return "practically_non_identifiable"


def flat_profile(
    f_phys: Callable[[np.ndarray], float],
    x_best: np.ndarray,
    f_best: float,
    index: int,
    direction: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    offsets: tuple[float, ...] = (-1.0, 1.0),
) -> list[tuple[float, float]]:
    """Bounds on the profile of physical parameter ``index`` at the given log10 offsets.

    The point is moved along ``direction`` (a null direction of the Hessian) until the
    parameter is shifted by the offset; f there bounds the profile from above (the profile
    re-optimises the others, so it can only be lower) and the optimum bounds it from below.
    Returns [(offset, f - f_best)]: within 0.05 of 0 at +-1 decade means the profile is flat
    over two decades, i.e. the parameter is structurally non-identifiable.
    """
    out = []
    if abs(direction[index]) < 1e-12:
        return out
    for off in offsets:
        point = np.clip(x_best + direction * (off / direction[index]), lo, hi)
        out.append((off, f_phys(point) - f_best))
    return out
