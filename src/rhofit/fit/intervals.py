"""Intervals of one cell's fit: the Gauss–Newton Hessian of the coordinates, the profiles of
every coordinate and reported combination, and the null directions of the physical
parameters (stage two of :func:`rhofit.fit.cell.fit_cell`; the nuisance terms'
intervals and tests are :mod:`rhofit.fit.nuisance`'s).

A profile re-optimises the other coordinates with the objective's exact Jacobian where it
:attr:`~rhofit.fit.objective.Objective.has_jacobian` (the kymograph's variable projection)
and by differences of the residuals otherwise (:func:`_profile_combination`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rhofit.fit.budget import FitTimeLimit, Lowest
from rhofit.fit.profiles import (
    flat_profile,
    gauss_newton_hessian,
    gauss_newton_of,
    null_directions,
    profile,
    residual_jacobian,
)
from rhofit.fit.repair import REPAIR_TOL, theta_of_physical


@dataclass(eq=False)
class _Profiles:
    """What the profile stage found: intervals, covariance, null directions, nuisance terms."""

    threshold: float
    n_par: int
    targets: dict
    profiles: dict
    cov: np.ndarray
    phys: dict
    pspecs: dict
    structural: set
    flat: dict
    null: np.ndarray
    nuisance: dict
    nuisance_tests: dict
    notes: list  # appended to the status (time limits, too few points, a better optimum)
    timed_out: bool
    late_notes: list = field(default_factory=list)  # appended after bounds and misfit (drift)
    #: the whitened residuals' Jacobian in the coordinates at the estimate (None: not formed)
    jacobian: np.ndarray | None = None
    #: the lowest point the evaluations met (:mod:`rhofit.fit.repair`); None: not watched
    lowest: Lowest | None = None

    def stage(self, text: str) -> None:
        """Name what evaluates next, for the lowest point it may meet."""
        if self.lowest is not None:
            self.lowest.stage = text


def _targets(coords, theta) -> dict[str, np.ndarray]:
    """Every coordinate and every combination of them that the tables report, as the
    weights a of c = a . theta (log10)."""
    targets = {name: np.eye(theta.size)[i] for i, name in enumerate(coords.names)}
    for name in coords.combinations(coords.to_physical(theta)):
        if name in targets or name in coords.physical_ids:
            continue
        grad = _log_gradient(
            lambda th, name=name: coords.combinations(coords.to_physical(th))[name], theta
        )
        if grad is not None:
            targets[name] = grad
    return targets


def _profile_targets(obj, est, out: _Profiles, options, progress) -> None:
    """Gauss–Newton covariance, then the profile of every target (coordinates and the
    reported combinations of them)."""
    theta, lo, hi = est.ev.theta, est.lo, est.hi
    try:
        if progress:
            progress("Gauss-Newton Hessian of the coordinates")
        out.stage("the Hessian's differences")
        J, r0 = coordinate_jacobian(obj, theta, lo, hi)
        H = gauss_newton_of(J, r0)
        out.jacobian, out.cov = J, 2.0 * np.linalg.pinv(0.5 * (H + H.T))
        for i, (name, a) in enumerate(out.targets.items()):
            if progress:
                progress(f"profile {i + 1}/{len(out.targets)}: {name}")
            out.stage(f"the profile of {name}")
            prof = _profile_combination(
                obj, a, name, theta, est.ev.f, lo, hi, out.cov, options, out.threshold
            )
            if np.count_nonzero(a) == 1:  # the coordinate itself; combinations of it
                _open_at_bounds(prof, a, est.at_lo, est.at_hi)  # keep what their profile found
            out.profiles[name] = prof
    except FitTimeLimit as exc:
        out.timed_out = True
        out.notes.append(f"time_limit (profiles: {exc})")


def coordinate_hessian(obj, theta: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The Gauss–Newton Hessian of f in every coordinate (log10), the linear ones included
    (held at their values rather than solved inside), at ``theta`` moved 1e-3 decades
    inside its bounds (:func:`~rhofit.fit.profiles.gauss_newton_hessian`); symmetric.
    2 evaluations per coordinate. Half the inverse is the coordinates' covariance."""
    H = gauss_newton_of(*coordinate_jacobian(obj, theta, lo, hi))
    return 0.5 * (H + H.T)


def coordinate_jacobian(obj, theta, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """The whitened residuals' Jacobian in every coordinate (central differences, the
    linear coordinates held) and the residuals, at ``theta`` moved 1e-3 decades inside its
    bounds (:func:`coordinate_hessian`; the misfit's information shares,
    :func:`~rhofit.fit.locate.information_share`)."""
    nl, lin = obj.nl_pos, obj.lin_pos

    def res_full(th):
        fixed = {name: 10.0 ** th[pos] for name, pos in zip(obj.linear, lin, strict=True)}
        return obj.evaluate(th[nl], fixed=fixed).residuals

    return residual_jacobian(res_full, np.clip(theta, lo + 1e-3, hi - 1e-3))


def _null_directions(obj, ev, out: _Profiles, progress) -> None:
    """Directions of the physical parameters the data do not see (a scale choice, a
    structural non-identifiability), and the flat profiles along them."""
    if progress:
        progress("null directions of the physical parameters")
    phys, pspecs = out.phys, out.pspecs
    pids = list(pspecs)
    psi = np.log10([phys[p] for p in pids])
    plo = np.log10([max(pspecs[p].lower, 1e-300) for p in pids])
    phi = np.log10([pspecs[p].upper for p in pids])

    def res_phys(x):
        return obj.evaluate_physical(phys | dict(zip(pids, (10.0**x).tolist(), strict=True)))

    def f_phys(x):
        r = res_phys(x)
        f = r.size * math.log(max(float(r @ r), 1e-300) / r.size)
        if f < ev.f - REPAIR_TOL:  # a better point: in the coordinates, for the repair
            moved = dict(zip(pids, (10.0**x).tolist(), strict=True))
            theta = theta_of_physical(obj.coords, phys | moved)
            lo_c, hi_c, _ = obj.bounds()
            if theta is not None and np.all((theta >= lo_c) & (theta <= hi_c)):
                obj.evaluate(theta[obj.nl_pos])
            elif not any(n.startswith("a null-direction walk") for n in out.notes):
                where = "no coordinates" if theta is None else "coordinates beyond their bounds"
                out.notes.append(
                    f"a null-direction walk met a lower f (delta f = {f - ev.f:.3g}) at "
                    f"parameters with {where}: not adopted"
                )
        return f

    out.stage("a null-direction walk")
    try:
        null = null_directions(gauss_newton_hessian(res_phys, psi))
        for k in range(null.shape[1]):
            v = null[:, k]
            for j in np.flatnonzero(np.abs(v) > 0.1):
                pts = flat_profile(f_phys, psi, ev.f, j, v, plo - 3, phi + 3)
                out.flat[pids[j]] = pts
                if pts and max(abs(d) for _, d in pts) < 0.05:
                    out.structural.add(pids[j])
        out.null = null
    except FitTimeLimit as exc:
        out.timed_out = True
        out.notes.append(f"time_limit (null directions: {exc})")
        out.structural, out.flat = set(), {}


def _open_at_bounds(prof, a: np.ndarray, at_lo: np.ndarray, at_hi: np.ndarray) -> None:
    """An optimum on a coordinate's bound is no interior estimate: open the interval there.

    The side of the quantity c = a . theta that the bound stops is set to -inf/+inf (log10;
    0 and inf in the tables), and the quantity is not identifiable.
    """
    up = ((a > 0) & at_hi) | ((a < 0) & at_lo)  # c cannot grow: the bound stops it above
    down = ((a > 0) & at_lo) | ((a < 0) & at_hi)
    if not (np.any(up) or np.any(down)):
        return
    low, high = prof.ci
    prof.ci = (-np.inf if np.any(down) else low, np.inf if np.any(up) else high)
    prof.identifiability = "practically_non_identifiable"


def combination_range(a: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
    """The range of c = a . theta over the coordinates' box [lo, hi]."""
    return float(np.sum(np.minimum(a * lo, a * hi))), float(np.sum(np.maximum(a * lo, a * hi)))


def _profile_combination(obj, a, name, theta, f_best, lo, hi, cov, options, threshold):
    """Profile of c = a . theta (log10 of a coordinate or of a combination of them).

    Every reported combination is linear in the log coordinates. One coordinate with a
    non-zero weight (a linear one if there is one, solved for inside the objective; else
    the non-linear one of largest weight) is eliminated, c is stepped, and the other
    non-linear coordinates are re-optimised, with the other linear coordinates of non-zero
    weight (a stress over another, as sigma_out_Pa under the scale choice sigma_act):
    those are held at the solver's values rather than solved inside, so that c stays the
    profiled value. The linear coordinates without weight are solved inside. The
    re-optimisation takes the objective's Jacobian where it has one (``has_jacobian``: the
    kymograph's, :meth:`~rhofit.fit.kymograph.KymographObjective.jacobian`, by the chain rule
    through the pivot), and differences the residuals otherwise.
    """
    nl, lin = list(obj.nl_pos), list(obj.lin_pos)
    names = obj.coords.names
    a = np.asarray(a, dtype=float)
    c0 = float(a @ theta)
    bounds = combination_range(a, lo, hi)
    used_lin = [j for j in lin if abs(a[j]) > 1e-9]
    if used_lin:  # pivot on the linear coordinate: hold it at the value that gives c
        k, held = used_lin[0], used_lin[1:]
        pivot_name = names[k]
        o_idx = nl + held
        w = a[o_idx]

        def fixed_of(c, o):
            fixed = {names[j]: 10.0 ** o[len(nl) + i] for i, j in enumerate(held)}
            fixed[pivot_name] = 10.0 ** ((c - float(w @ o)) / a[k])
            return fixed

        def res_of(c, o):
            return obj.evaluate(o[: len(nl)], fixed=fixed_of(c, o)).residuals

        def jac_of(c, o):
            # d log10 s_held / d o: 1 for its own o, -w / a_k for the pivot (the objective
            # gives a 0 column where the bounds clip a held value)
            J_nl, J_held = obj.jacobian(o[: len(nl)], fixed_of(c, o))
            J = np.zeros((J_nl.shape[0], o.size))
            J[:, : len(nl)] = J_nl
            for name, col in J_held.items():
                if name == pivot_name:
                    J -= np.outer(col, w / a[k])
                else:
                    J[:, len(nl) + held.index(names.index(name))] += col
            return J

        start = theta[o_idx]
    else:
        k = max(nl, key=lambda j: abs(a[j]))
        others = [j for j in nl if j != k]

        def theta_of(c, o):
            th = theta.copy()
            th[others] = o
            th[k] = (c - float(a[others] @ o)) / a[k]
            inside = lo[k] <= th[k] <= hi[k]
            th[k] = float(np.clip(th[k], lo[k], hi[k]))
            return th, inside

        def res_of(c, o):
            return obj.evaluate(theta_of(c, o)[0][nl]).residuals

        def jac_of(c, o):
            # theta_nl = (o on the others, the pivot (c - a_o . o) / a_k, clipped)
            th, inside = theta_of(c, o)
            J_nl, _ = obj.jacobian(th[nl])
            col = {j: i for i, j in enumerate(nl)}
            J = J_nl[:, [col[j] for j in others]]
            if inside:
                J = J - np.outer(J_nl[:, col[k]], a[others] / a[k])
            return J

        o_idx = others
        start = theta[others]
    var = float(a @ cov @ a)
    se = math.sqrt(var) if np.isfinite(var) and var > 0 else np.inf
    slope = (cov[o_idx] @ a) / var if np.isfinite(se) else None
    jac = jac_of if obj.has_jacobian else None
    return profile(
        res_of, name, c0, start, f_best, bounds, lo[o_idx], hi[o_idx], se, options, slope,
        threshold, jac,
    )  # fmt: skip


def _log_gradient(fun, theta: np.ndarray, h: float = 1e-6) -> np.ndarray | None:
    """d log10 fun / d theta (theta in log10 units); None if fun does not depend on theta.

    Every quantity the tables report is a power law of the coordinates, so its weights are
    exact (0, 1/2, 1, 2, ...): entries below 1e-6 are the rounding of the differences
    (about 1e-9 where a scale factor cancels) and are set to 0. Left in, such a weight made
    a linear coordinate the profile's pivot (``_profile_combination``), whose value is then
    10^(c/1e-9): an overflow, and a profile point that failed by ~200 in f.
    """
    base = math.log10(fun(theta))
    grad = np.empty(theta.size)
    for j in range(theta.size):
        th = theta.copy()
        th[j] += h
        grad[j] = (math.log10(fun(th)) - base) / h
    grad[np.abs(grad) < 1e-6] = 0.0  # exact power laws: what is left is rounding
    return grad if np.any(grad) else None
