"""The optional terms of a fit (:attr:`~rhofit.fit.objective.Objective.terms`: the drift, the
lag): a nuisance's profile interval, and the likelihood-ratio test of every term against
the fit of the objective without it (:meth:`~rhofit.fit.objective.Objective.without`).

Each term of the registry is profiled and tested here with no code of its own: a nuisance
solved inside (a :class:`~rhofit.fit.objective.Term` with a ``column``) is profiled by
holding it (``evaluate(..., fixed={name: value})``); a term that is a coordinate has its
coordinate's profile (:mod:`rhofit.fit.intervals`). The results go into ``nuisance`` (the
nuisance rows of the tables) and ``nuisance_tests`` (the fit's metadata) of the profiles.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import chdtrc  # chi2.sf of scipy.stats, without its import

from rhofit.fit.budget import FitTimeLimit
from rhofit.fit.intervals import _Profiles
from rhofit.fit.objective import Term
from rhofit.fit.optimize import nelder_mead
from rhofit.fit.profiles import profile
from rhofit.fit.repair import REPAIR_TOL


def _profile_nuisance(raw, obj, est, out: _Profiles, options, progress, term: Term) -> None:
    """A nuisance's estimate, its profile interval and whether it improved the fit."""
    ev = est.ev
    b = ev.extra[term.name]
    out.nuisance[term.name] = (b, -math.inf, math.inf, "not_profiled")
    if out.timed_out:
        return
    try:
        if options.profiles and not est.no_signal:
            if progress:
                progress(f"profile of the {term.label}")
            out.stage(f"the profile of the {term.label}")
            lo_b, hi_b, ident = _profile_held(obj, ev, est.lo, est.hi, options, out.threshold, term)
            out.nuisance[term.name] = (b, lo_b, hi_b, ident)
    except FitTimeLimit as exc:
        out.timed_out = True
        out.late_notes.append(f"time_limit ({term.label}: {exc})")
        return
    out.stage(f"the fit without the {term.label}")
    _record_test(raw, obj, est, out, options, term)


def _test_term(raw, obj, est, out: _Profiles, options, progress, term: Term) -> None:
    """Whether a term that is a coordinate (the lag) improved the fit (its interval is its
    coordinate's profile)."""
    if progress:
        progress(f"fit without the {term.label} (its likelihood ratio)")
    out.stage(f"the fit without the {term.label}")
    _record_test(raw, obj, est, out, options, term)


def _record_test(raw, obj, est, out: _Profiles, options, term: Term) -> None:
    """:func:`_nuisance_test` of ``term`` into ``out.nuisance_tests``; a time limit is noted
    in the status (the fit without the term did not end in time, or the fit's budget ran
    out)."""
    try:
        test = _nuisance_test(raw, obj, est.best, est.ev, est.lo, est.hi, options, term)
        out.nuisance_tests[term.name] = test
        if test.get("time_limit"):
            out.late_notes.append(
                f"time_limit (the {term.label}'s test: no fit without it in time)"
            )
    except FitTimeLimit as exc:
        out.timed_out = True
        out.late_notes.append(f"time_limit ({term.label}: {exc})")


def _profile_held(obj, ev, lo, hi, options, threshold, term: Term) -> tuple[float, float, str]:
    """Profile interval of a nuisance b (the drift): b held
    (``evaluate(..., fixed={name: b})``), the other coordinates re-optimised.

    The walk runs in units of ``term.unit`` (the drift's: the trace's spread per hour, so
    that its steps suit any scale); ``identifiable`` when it closes on both sides (a signed
    nuisance has no factor rule).
    """
    nl = obj.nl_pos
    b0, unit = ev.extra[term.name], term.unit
    se = ev.extra[f"{term.name}_se"] / unit

    def res_of(c, o):
        return obj.evaluate(o, fixed={term.name: c * unit}).residuals

    prof = profile(
        res_of, term.name, b0 / unit, ev.theta[nl], ev.f, (-1e6, 1e6), lo[nl], hi[nl],
        3.0 * se, options, None, threshold,
    )  # fmt: skip
    lo_c, hi_c = prof.ci
    ident = "identifiable" if all(prof.closed) else "practically_non_identifiable"
    return lo_c * unit, hi_c * unit, ident


def _nuisance_test(raw, obj, best, ev, lo, hi, options, term: Term) -> dict:
    """Did an optional term (the drift ``drift_pJ_per_h``, the lag ``lag_s``) improve the
    fit? Likelihood ratio and AICc against the fit without it.

    The fit without the term (:meth:`~rhofit.fit.objective.Objective.without`: no drift; a
    lag of 0, its coordinate dropped from the walk) is refined from this one's estimate (one
    Nelder–Mead run under the same error model, over the coordinates the fit walked);
    LR = f(without) - f(with), p from chi2 with 1 degree of freedom. A lag of 0 is the edge
    of what a lag can be (a delay, not an advance), where the ratio follows half chi2_0 and
    half chi2_1: that p is half this one, so this p is conservative for the lag.
    """
    nl = raw.nl_pos
    x_full = np.asarray(best.x, dtype=float)
    reduced = obj.without(term.name)
    if raw.solves_inside:  # as the fit: the stresses solved inside
        out = raw.outer_pos
        names = [raw.coords.names[i] for i in out]
        x_start, lo, hi = x_full[out], lo[out], hi[out]

        def value(y):
            return reduced.profiled(y)[0]
    else:
        names, x_start, lo, hi = raw.nonlinear, x_full, lo[nl], hi[nl]

        def value(y):
            return reduced.evaluate(y).f

    keep = np.array([name != term.name for name in names])  # a coordinate term: not walked

    def f_without(x):
        y = x_start.copy()
        y[keep] = x
        return value(y)

    try:
        x0, f0, *_ = nelder_mead(
            f_without, x_start[keep], lo[keep], hi[keep], options, step=0.5 * options.simplex_step
        )
        if f0 < ev.f - REPAIR_TOL:  # the nested model beats this one: the fit missed its
            # optimum; its point in this model (a dropped coordinate at its lower bound, the
            # lag's nearest to 0; a nuisance solved inside) is met by the watched objective
            y = x_start.copy()
            y[keep], y[~keep] = x0, lo[~keep]
            obj.profiled(y) if raw.solves_inside else obj.evaluate(y)
    except FitTimeLimit:  # no optimum without the term in time: no test (its f at this
        # estimate only bounds that optimum from above and would inflate the ratio)
        return {"lr": math.nan, "p": math.nan, "delta_aicc": math.nan, "time_limit": True}
    n, k = raw.n, len(raw.coords.names) + raw.n_nuisance
    lr = max(f0 - ev.f, 0.0)

    def aicc(f, k):
        return f + 2 * k + 2 * k * (k + 1) / max(n - k - 1, 1)

    return {
        "lr": lr,
        "p": float(chdtrc(1, lr)),
        "delta_aicc": aicc(ev.f, k) - aicc(f0, k - 1),  # < 0: the term improves the fit
    }
