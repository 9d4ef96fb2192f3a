r"""The objective interface: what the fitting code asks of an objective, written down.

Every objective of :mod:`rhofit.fit` is an :class:`Objective`: the kymograph paths
(:class:`~rhofit.fit.kymograph.KymographObjective`), the strain energy
(:class:`~rhofit.fit.energy.EnergyObjective`), each rheology of the comparison
(:mod:`rhofit.fit.rheologies`) and the budget's wrapper
(:class:`~rhofit.fit.budget.Budgeted`). The fitting code (:mod:`rhofit.fit.cell`,
:mod:`~rhofit.fit.estimate`, :mod:`~rhofit.fit.intervals`, :mod:`~rhofit.fit.nuisance`,
:mod:`~rhofit.fit.compare`) calls these members and nothing else; it never asks an
objective what it is.

* **Coordinates and bounds**: :attr:`~Objective.coords` (log10 coordinates, their names,
  boxes and the map to physical parameters), :meth:`~Objective.bounds`; the non-linear
  coordinates (:attr:`~Objective.nonlinear`, :attr:`~Objective.nl_pos`: what
  :meth:`~Objective.evaluate` takes) and the linear ones solved inside each evaluation
  (:attr:`~Objective.linear`, :attr:`~Objective.lin_pos`).
* **Values**: :meth:`~Objective.evaluate` (f = n log(RSS/n) of the whitened residuals, an
  :class:`~rhofit.fit.evaluation.Evaluation`), :meth:`~Objective.evaluate_physical`,
  :meth:`~Objective.null_rss`; :attr:`~Objective.n` points, :attr:`~Objective.n_nuisance`
  values solved inside that are no coordinate, the error model :attr:`~Objective.noise`,
  :attr:`~Objective.nevals` evaluations so far.
* **Capabilities**, declared: :attr:`~Objective.has_jacobian` (:meth:`~Objective.jacobian`
  gives the residuals' exact Jacobian), :attr:`~Objective.solves_inside`
  (:meth:`~Objective.profiled` solves more coordinates inside; the multistart walks
  :attr:`~Objective.outer_pos`); :attr:`~Objective.unseen`, the coordinates the data
  cannot see.
* **Optional terms**, a registry: :attr:`~Objective.terms` (``{parameter id: Term}``: the
  drift, the lag), :meth:`~Objective.without` the reduced objective a likelihood-ratio test
  fits.
* **Outputs**: :meth:`~Objective.model`, :meth:`~Objective.curves`,
  :meth:`~Objective.residual_table`.
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np
import pandas as pd

from rhofit.fit.evaluation import Evaluation
from rhofit.fit.noise import AR1
from rhofit.fit.record import CellRecord
from rhofit.models.parameters import TERM_NAMES

__all__ = ["Coordinates", "EvaluationState", "Objective", "Term", "lag_term"]


class Coordinates(Protocol):
    """What an objective's coordinates give (:class:`~rhofit.fit.coords.KymographCoords`,
    :class:`~rhofit.fit.coords.EnergyCoords`, the comparison's)."""

    coords: list  # of rhofit.fit.coords.Coordinate, in the order of names
    names: list[str]
    physical_ids: list[str]
    lag_fitted: bool

    def to_physical(self, theta: np.ndarray) -> dict[str, float]: ...

    def without_lag(self) -> Coordinates: ...


@dataclass(frozen=True, eq=False)
class Term:
    """An optional term of an objective's model: one entry of :attr:`Objective.terms`.

    ``name``: its parameter id (a row of the parameter table, :mod:`rhofit.models.parameters`);
    ``label``: how the status notes and the pooled columns name it (``drift``, ``lag``);
    ``drop``: switches the term off in a copy of the objective (:meth:`Objective.without`).
    A term that is a **nuisance** solved inside every evaluation (linear, like the drift)
    has a ``column``: the derivative of the raw residuals in its value (for the error
    model's estimate); it is reported in ``ev.extra[name]`` with its conditional standard
    error in ``ev.extra[name + "_se"]``, held with ``evaluate(..., fixed={name: value})`` for
    its profile, whose walk steps in units of ``unit``. A term without a column is a
    coordinate (the lag): its interval is its coordinate's profile.
    """

    name: str
    label: str
    drop: Callable[[Objective], None]
    column: np.ndarray | None = None
    unit: float = 1.0

    @property
    def nuisance(self) -> bool:
        return self.column is not None


def _drop_lag(objective: Objective) -> None:
    objective.coords = objective.coords.without_lag()


def lag_term(coords: Coordinates) -> dict[str, Term]:
    """The light-to-stress lag's entry of :attr:`Objective.terms` where the table fits it
    (a coordinate, :class:`~rhofit.fit.coords.LagCoordinate`); none otherwise."""
    return {"lag_s": Term("lag_s", TERM_NAMES["lag_s"], _drop_lag)} if coords.lag_fitted else {}


@dataclass(eq=False)
class EvaluationState:
    """What the evaluations of one fit share: their count and the inner solve's warm start
    (the previous evaluation's solution). The reduced objectives of
    :meth:`Objective.without` and the budget's wrapper share it with the objective they come
    from, so that a fit counts every evaluation once and its sequence of evaluations (and so
    its results) does not depend on which of them ran."""

    nevals: int = 0
    warm: Any = None


class Objective(ABC):
    """One cell's record against a model: the interface of every objective (module
    docstring). Subclasses set the declared attributes in ``__init__``."""

    record: CellRecord
    coords: Coordinates
    #: data points; values solved inside that are no coordinate (paths' X, the drift)
    n: int
    n_nuisance: int
    #: the error model (AR(1); rho = 0: independent errors)
    noise: AR1
    #: the coordinates :meth:`evaluate` takes (non-linear) and those it solves inside
    nonlinear: list[str]
    nl_pos: list[int]
    linear: list[str]
    lin_pos: list[int]
    #: the coordinates the multistart walks: ``nl_pos``, or with :attr:`solves_inside` fewer
    outer_pos: list[int]
    #: the optional terms of the model (:class:`Term`), in the order they are tested
    terms: Mapping[str, Term]
    state: EvaluationState

    #: :meth:`jacobian` gives the exact Jacobian of the whitened residuals
    has_jacobian: ClassVar[bool] = False
    #: :meth:`profiled` solves the coordinates outside :attr:`outer_pos` inside
    solves_inside: bool = False
    #: coordinates the data cannot see at the last evaluation (they count as no fitted value)
    unseen: frozenset[str] = frozenset()

    # --- values ---------------------------------------------------------------------------
    @abstractmethod
    def evaluate(self, theta_nl: np.ndarray, fixed: dict[str, float] | None = None) -> Evaluation:
        """f at the non-linear coordinates (log10), the linear ones and the nuisances solved
        inside; ``fixed``: values held instead of solved (a linear coordinate's value, not
        log10; a nuisance term's by its name)."""

    @abstractmethod
    def evaluate_physical(self, phys: dict[str, float]) -> np.ndarray:
        """The whitened residuals at physical parameters, computed with them directly."""

    @abstractmethod
    def null_rss(self) -> tuple[float, int]:
        """RSS and fitted values of the model without a response (the signal test)."""

    def jacobian(
        self, theta_nl: np.ndarray, fixed: dict[str, float] | None = None
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The whitened residuals' Jacobian in ``theta_nl`` and in log10 of each held value
        (only where :attr:`has_jacobian`; the others are differenced)."""
        msg = f"{type(self).__name__} gives no Jacobian (has_jacobian is False)"
        raise NotImplementedError(msg)

    def profiled(self, theta_outer: np.ndarray) -> tuple[float, np.ndarray]:
        """f with the coordinates outside :attr:`outer_pos` solved inside, and the whole
        coordinate vector (only where :attr:`solves_inside`)."""
        msg = f"{type(self).__name__} solves no coordinates inside (solves_inside is False)"
        raise NotImplementedError(msg)

    @property
    def nevals(self) -> int:
        """Evaluations so far (the fit's, :class:`EvaluationState`)."""
        return self.state.nevals

    @nevals.setter
    def nevals(self, value: int) -> None:
        self.state.nevals = value

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Lower and upper bounds and nominal values of every coordinate (log10)."""
        allc = self.coords.coords
        return (
            np.array([c.lower for c in allc]),
            np.array([c.upper for c in allc]),
            np.array([c.nominal for c in allc]),
        )

    # --- optional terms -------------------------------------------------------------------
    def without(self, name: str) -> Objective:
        """The objective of the model without the optional term ``name`` (its
        likelihood-ratio test): the same coordinates (a dropped coordinate is ignored), the
        same error model, and this objective's :attr:`state` (one count of evaluations, one
        warm start)."""
        if name not in self.terms:
            known = ", ".join(self.terms) or "none"
            msg = f"cell {self.record.cell_id}: no optional term {name!r} to drop (terms: {known})"
            raise KeyError(msg)
        reduced = self._copy()
        reduced.terms = {k: t for k, t in self.terms.items() if k != name}
        self.terms[name].drop(reduced)
        return reduced

    def _copy(self) -> Objective:
        """A copy sharing the state; caches of the last evaluation are reset by subclasses."""
        return copy.copy(self)

    # --- outputs --------------------------------------------------------------------------
    @abstractmethod
    def model(self, phys: dict[str, float]) -> tuple[Any, Any]:
        """The bar and the protocol of physical parameters."""

    @abstractmethod
    def curves(self, ev: Evaluation) -> pd.DataFrame:
        """The fitted model on a regular time grid."""

    @abstractmethod
    def residual_table(self, ev: Evaluation) -> pd.DataFrame:
        """Per point: the data, the fit, the residual and its whitened value."""
