"""The reported point is the best one found: a fit restarts from any better point that its
later stages meet (stage three of :func:`rhofit.fit.cell.fit_cell`).

The multistart ends at the lowest f its starts reached, under the error model of the
time; the stages after it walk far from that point. A profile re-optimises every other
coordinate at each of its points, the Gauss–Newton Hessian differences the residuals
around the estimate, and the likelihood-ratio test of an optional term (the drift, the
lag) fits the model without it. Each of these can meet an f lower than the estimate's: the
multistart missed a basin (or, under AR(1) errors, refined the independent-error optimum
into a worse basin of the correlated-error objective). The estimate is then not the
maximum-likelihood point, and neither are the intervals and classes computed around it.

So the budget's wrapper keeps the lowest point that any evaluation met since the profile
stage began (:class:`~rhofit.fit.budget.Lowest`, with the stage that met it), a fit without
a term maps its optimum into this model (the term at 0, or at the lag's lower bound) and
evaluates it there, and when that point is lower than the estimate's f by more than
:data:`REPAIR_TOL`, :func:`repair` restarts the local search from it (one Nelder–Mead run,
:func:`~rhofit.fit.estimate.refine`), adopts the better optimum and the fit computes again
everything that depends on the point: the residual tests, the bounds, the Hessian, the
profiles, the null directions and the terms' tests. At most ``fit.max_repairs`` times
(default 3); each restart is a row of the fit's ``starts`` table (``origin`` names the stage
that met the point) and an entry of ``meta["repairs"]``. A better point still met after the
last restart (or met when the repairs are off, ``fit.max_repairs: 0``) is named in the
status: ``a profile of tau_s found a better optimum (delta f = -3.51)``.

A null-direction walk (:func:`~rhofit.fit.intervals._null_directions`) moves the physical
parameters, not the coordinates; its lower point is restarted from where it has coordinates
(every coordinate is a reported quantity of those parameters), else named in the status.
"""

from __future__ import annotations

import numpy as np

from rhofit.fit.budget import Budgeted, Lowest
from rhofit.fit.estimate import _assessed, _Estimate, refine

__all__ = ["REPAIR_TOL", "repair", "better_note"]

#: how much lower than the estimate (chi-square units of f = n log(RSS/n)) a point met later
#: must be to restart from it: above the profiles' own tolerance (they minimise each point
#: to about 0.01, :data:`~rhofit.fit.profiles.F_TOL`) and far below what moves an interval
#: (its threshold is about 4)
REPAIR_TOL = 0.05


def repair(raw, obj: Budgeted, est: _Estimate, low: Lowest, options, progress) -> _Estimate | None:
    """The estimate moved to the optimum the local search reaches from ``low`` (the lowest
    point met after the estimate), assessed again (:func:`~rhofit.fit.estimate._assessed`) and
    its restart recorded in ``repairs``; None when that optimum is not lower than the
    estimate by :data:`REPAIR_TOL` (the point's f did not survive its inner solve)."""
    obj.unwatch()  # the restart's evaluations are its own (``low`` stays as it was met)
    if progress:
        progress(f"{low.source} met f {low.f - est.ev.f:+.3g} below the estimate: restarting there")
    nl = raw.nl_pos
    best, ev, status = refine(raw, obj, est.best, low.theta[nl], est.lo[nl], est.hi[nl], options)
    if not ev.f < est.ev.f - REPAIR_TOL:
        return None
    new = _assessed(raw, obj.budget, est, best, ev, status, options)
    entry = {
        "origin": f"repair: {low.source}",
        "f_before": float(est.ev.f),
        "f_met": float(low.f),
        "f": float(ev.f),
        "nfev": int(best.nfev - est.best.nfev),
        "status": status,
    }
    new.repairs = [*est.repairs, entry]
    return new


def better_note(low: Lowest | None, f_best: float) -> str | None:
    """The status note of a better point met and not adopted (the repairs used up or off)."""
    if low is None or not low.below(f_best, REPAIR_TOL):
        return None
    who = low.source or "a later stage"
    return f"{who} found a better optimum (delta f = {low.f - f_best:.3g})"


def theta_of_physical(coords, phys: dict[str, float]) -> np.ndarray | None:
    """The coordinates (log10) of physical parameters where each coordinate is one of the
    quantities reported of them (a parameter or a combination); None where one is not."""
    values = phys | coords.combinations(phys)
    out = []
    for name in coords.names:
        v = values.get(name)
        if v is None or not v > 0:
            return None
        out.append(np.log10(v))
    return np.array(out)
