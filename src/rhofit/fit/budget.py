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

__all__ = ["FitTimeLimit", "Budget", "Budgeted"]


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


class Budgeted:
    """An objective whose evaluations are counted against a :class:`Budget`.

    Every other attribute is the wrapped objective's.
    """

    def __init__(self, objective, budget: Budget) -> None:
        self._objective = objective
        self.budget = budget

    def __getattr__(self, name: str):
        return getattr(self._objective, name)

    @property
    def unwrapped(self):
        return self._objective

    def evaluate(self, *args, **kwargs):
        t0 = time.perf_counter()
        ev = self._objective.evaluate(*args, **kwargs)
        self.budget.record(time.perf_counter() - t0, ev.f)
        return ev

    def jacobian(self, *args, **kwargs):
        """The objective's Jacobian (:meth:`KymographObjective.jacobian`), counted as one
        evaluation per non-linear column (each a solve of the unit fields, without the inner
        problem)."""
        t0 = time.perf_counter()
        J, _ = out = self._objective.jacobian(*args, **kwargs)
        self.budget.record(time.perf_counter() - t0, count=J.shape[1])
        return out

    def profiled(self, *args, **kwargs):
        """The strain-energy objective with its stresses solved inside
        (:meth:`EnergyObjective.profiled`), counted as one evaluation."""
        t0 = time.perf_counter()
        f, theta = out = self._objective.profiled(*args, **kwargs)
        self.budget.record(time.perf_counter() - t0, f)
        return out

    def evaluate_physical(self, *args, **kwargs):
        t0 = time.perf_counter()
        res = self._objective.evaluate_physical(*args, **kwargs)
        self.budget.record(time.perf_counter() - t0)
        return res
