"""Time budgets of a fit: every fit ends, with its best point and a status.

A fit has a wall-time budget (config ``fit.time_budget_s``) and each objective evaluation
one of its own (``fit.evaluation_budget_s``). :class:`Budgeted` wraps an objective: after
every evaluation it checks both and raises :class:`FitTimeLimit` once either is exceeded;
the multistart and the profiles catch it, keep the best point seen and report the status
``time_limit``. While a fit runs, a progress line is printed every ``report_every_s``
seconds (evaluations, the best f so far), so a slow fit is never silent.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rhofit.fit.objective import Objective

__all__ = ["FitTimeLimit", "Budget", "Budgeted", "Lowest"]


class FitTimeLimit(RuntimeError):
    """The fit's time budget (or one evaluation's) is used up."""


class Budget:
    """Wall-time budget of one fit and of each of its evaluations (s; inf: none)."""

    def __init__(
        self,
        total_s: float = math.inf,
        per_evaluation_s: float = math.inf,
        progress: Callable[[str], None] | None = None,
        report_every_s: float = 10.0,
    ) -> None:
        self.total_s, self.per_evaluation_s = float(total_s), float(per_evaluation_s)
        self.progress, self.report_every_s = progress, report_every_s
        self.start = time.perf_counter()
        self.last_report = self.start
        self.evaluations = 0
        self.best_f = math.inf
        self.exceeded: str | None = None  # why the budget ran out, once it has

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def record(self, seconds: float, f: float | None = None, count: int = 1) -> None:
        """Account for ``count`` evaluations (one call) of ``seconds`` together; raise once
        the budget is used up."""
        self.evaluations += count
        if f is not None and f < self.best_f:
            self.best_f = f
        now = time.perf_counter()
        if self.progress and now - self.last_report >= self.report_every_s:
            self.last_report = now
            self.progress(
                f"... {now - self.start:.0f} s, {self.evaluations} evaluations, "
                f"best f = {self.best_f:.4f}"
            )
        if self.exceeded is None and seconds / max(count, 1) > self.per_evaluation_s:
            self.exceeded = (
                f"one evaluation took {seconds / max(count, 1):.1f} s, over the budget of "
                f"{self.per_evaluation_s:g} s per evaluation (fit.evaluation_budget_s)"
            )
        elif self.exceeded is None and now - self.start > self.total_s:
            self.exceeded = (
                f"the fit used its budget of {self.total_s:g} s (fit.time_budget_s) "
                f"after {self.evaluations} evaluations"
            )
        if self.exceeded is not None:
            raise FitTimeLimit(self.exceeded)


@dataclass(eq=False)
class Lowest:
    """The lowest f a :class:`Budgeted` objective met since :meth:`Budgeted.watch`: its value,
    every coordinate there (``theta``, None while nothing went below the reference) and the
    ``stage`` that was evaluating then (``profile of tau_s``: set by the caller, as it
    goes)."""

    f: float
    theta: np.ndarray | None = None
    source: str = ""
    stage: str = ""

    def below(self, f_ref: float, tol: float) -> bool:
        """A point lower than ``f_ref`` by more than ``tol`` was met."""
        return self.theta is not None and self.f < f_ref - tol


class Budgeted(Objective):
    """An objective whose evaluations are counted against a :class:`Budget`.

    The interface (:class:`~rhofit.fit.objective.Objective`) forwarded member by member:
    the wrapped objective's data, its values with their run times recorded (one evaluation
    each; a Jacobian one per non-linear column), and the reduced objectives of
    :meth:`without` counted against the same budget.

    It also keeps the lowest point its evaluations met since :meth:`watch` (:attr:`lowest`):
    a profile, a Hessian's differences or a test that walks past the estimate to a lower f
    leaves that point here, for the fit to restart from (:mod:`rhofit.fit.repair`). The
    reduced objectives of :meth:`without` are another model: not watched.
    """

    def __init__(self, objective: Objective, budget: Budget) -> None:
        self._objective = objective
        self.budget = budget
        self.lowest: Lowest | None = None

    def watch(self, f_ref: float) -> Lowest:
        """Keep, from now on, the lowest point below ``f_ref`` (f of the estimate, under the
        error model it will be compared in)."""
        self.lowest = Lowest(float(f_ref))
        return self.lowest

    def unwatch(self) -> None:
        """Keep no lowest point (the restart's own evaluations are not the stages')."""
        self.lowest = None

    def _seen(self, f: float, theta) -> None:
        low = self.lowest
        if low is not None and f < low.f:
            low.f, low.theta, low.source = float(f), np.array(theta, dtype=float), low.stage

    @property
    def unwrapped(self) -> Objective:
        return self._objective

    # --- the wrapped objective's data ------------------------------------------------------
    record = property(lambda self: self._objective.record)
    coords = property(lambda self: self._objective.coords)
    n = property(lambda self: self._objective.n)
    n_nuisance = property(lambda self: self._objective.n_nuisance)
    noise = property(lambda self: self._objective.noise)
    nonlinear = property(lambda self: self._objective.nonlinear)
    nl_pos = property(lambda self: self._objective.nl_pos)
    linear = property(lambda self: self._objective.linear)
    lin_pos = property(lambda self: self._objective.lin_pos)
    outer_pos = property(lambda self: self._objective.outer_pos)
    terms = property(lambda self: self._objective.terms)
    state = property(lambda self: self._objective.state)
    has_jacobian = property(lambda self: self._objective.has_jacobian)
    solves_inside = property(lambda self: self._objective.solves_inside)
    unseen = property(lambda self: self._objective.unseen)

    # --- values, counted -------------------------------------------------------------------
    def evaluate(self, theta_nl, fixed=None):
        t0 = time.perf_counter()
        ev = self._objective.evaluate(theta_nl, fixed)
        self._seen(ev.f, ev.theta)
        self.budget.record(time.perf_counter() - t0, ev.f)
        return ev

    def jacobian(self, theta_nl, fixed=None):
        """The objective's Jacobian (:meth:`KymographObjective.jacobian`), counted as one
        evaluation per non-linear column (each a solve of the unit fields, without the inner
        problem)."""
        t0 = time.perf_counter()
        J, _ = out = self._objective.jacobian(theta_nl, fixed)
        self.budget.record(time.perf_counter() - t0, count=J.shape[1])
        return out

    def profiled(self, theta_outer):
        """The strain-energy objective with its stresses solved inside
        (:meth:`EnergyObjective.profiled`), counted as one evaluation."""
        t0 = time.perf_counter()
        f, theta = out = self._objective.profiled(theta_outer)
        self._seen(f, theta)
        self.budget.record(time.perf_counter() - t0, f)
        return out

    def evaluate_physical(self, phys):
        t0 = time.perf_counter()
        res = self._objective.evaluate_physical(phys)
        self.budget.record(time.perf_counter() - t0)
        return res

    # --- not counted -----------------------------------------------------------------------
    def null_rss(self):
        return self._objective.null_rss()

    def without(self, name: str) -> Budgeted:
        """The wrapped objective's reduced objective, on the same budget."""
        return Budgeted(self._objective.without(name), self.budget)

    def model(self, phys):
        return self._objective.model(phys)

    def curves(self, ev):
        return self._objective.curves(ev)

    def residual_table(self, ev):
        return self._objective.residual_table(ev)
