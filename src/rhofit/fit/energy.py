r"""The strain-energy objective (substrate scene).

.. math::

    r_i = W_i - W(t_i), \qquad f = n \log(\lVert A r\rVert^2/n) \quad (\mathrm{pJ}^2),

with W from the modal solution (:func:`rhofit.solvers.simulate`, ``exact``) for the physical
parameters of the coordinates (:class:`~rhofit.fit.coords.EnergyCoords`), after the cell's
history of the background stress. ``observable="substrate"`` compares the data with the
substrate's share of W (what traction-force microscopy measures,
:meth:`rhofit.models.bar.BanerjeeMarchetti.substrate_share`), ``"coupling"`` with all of it.
Every coordinate is a Nelder–Mead dimension. :math:`f` is :math:`-2\log` of the Gaussian
likelihood with the noise variance profiled out (up to a constant); A is the Prais–Winsten
transform of the AR(1) error model in time (:mod:`rhofit.fit.noise`; the identity while its
rho is 0).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from rhofit.fit.coords import EnergyCoords
from rhofit.fit.evaluation import Evaluation, check_finite
from rhofit.fit.noise import AR1
from rhofit.fit.record import CellRecord
from rhofit.models.bar import BanerjeeMarchetti, MaxwellBar
from rhofit.models.parameters import build_model
from rhofit.models.protocol import StressProtocol
from rhofit.solvers import Request, SolverOptions, simulate

__all__ = ["EnergyObjective", "OBSERVABLES"]

#: what a strain-energy trace measures: the whole coupling spring, or the substrate's share
OBSERVABLES = ("coupling", "substrate")


class EnergyObjective:
    """A strain-energy trace of one cell against the substrate scene."""

    def __init__(
        self,
        record: CellRecord,
        coords: EnergyCoords,
        tol: float = 1e-5,
        history_s: float = 0.0,
        observable: str = "coupling",
    ) -> None:
        self.record, self.coords, self.tol = record, coords, tol
        trace = record.table
        self.history_s = history_s  # of the background stress before t = 0 (s)
        if observable not in OBSERVABLES:
            msg = f"observable must be one of {', '.join(OBSERVABLES)}, got {observable!r}"
            raise ValueError(msg)
        self.observable = observable
        self.share = BanerjeeMarchetti().substrate_share() if observable == "substrate" else 1.0
        # optional nuisance: a linear baseline drift b t (pJ/h), solved inside (linear)
        spec = coords.specs.get("drift_pJ_per_h")
        self.drift = bool(spec is not None and spec.estimate)
        self.fixed_drift: float | None = None  # held at this value instead (its profile)
        self.t = trace["t_s"].to_numpy()
        self.w = trace["strain_energy_pJ"].to_numpy()
        self._hours = self.t / 3600.0
        # what every evaluation asks of the solver (the record's times are fixed)
        self._request = Request(t_s=self.t, strain_energy=True)
        self._solver_options = SolverOptions(tol=tol, max_modes=4096, strict=False)
        self.n = self.t.size
        self.noise = AR1(np.zeros(self.n, dtype=int), self.t)  # AR(1) in time; rho = 0: iid
        self.n_nuisance = int(self.drift)
        self.nonlinear = list(coords.names)
        self.linear: list[str] = []
        self.nl_pos = list(range(len(coords.names)))
        self.lin_pos: list[int] = []
        self.nevals = 0

    def model(self, phys: dict[str, float]) -> tuple[MaxwellBar, StressProtocol]:
        r = self.record
        return build_model(
            phys, "strain_energy", r.L_um, r.l0_um, r.pulses, self.history_s, r.width_um
        )

    def predict(self, phys: dict[str, float], t: np.ndarray | None = None) -> np.ndarray:
        bar, prot = self.model(phys)
        request = self._request if t is None else Request(t_s=t, strain_energy=True)
        sol = simulate(bar, prot, request, "exact", self._solver_options)
        return self.share * sol.strain_energy_pJ

    def evaluate(self, theta: np.ndarray, fixed: dict | None = None) -> Evaluation:
        self.nevals += 1
        theta = np.asarray(theta, dtype=float)
        phys = self.coords.to_physical(theta)
        raw = self.w - self.predict(phys)
        extra = {}
        if self.drift:
            raw, extra = self._remove_drift(raw)
        res = self.noise.whiten(raw)
        rss = float(res @ res)
        check_finite(rss, self.record.cell_id, phys)
        f = self.n * math.log(max(rss, 1e-300) / self.n)
        return Evaluation(f, rss, theta, res, {"raw_residuals": raw, **extra})

    def _remove_drift(self, raw: np.ndarray) -> tuple[np.ndarray, dict]:
        r"""The residuals less the best drift :math:`b\,t` (generalised least squares in b).

        :math:`b = (A h)\cdot(A r) / \lVert A h\rVert^2` with h the time in hours and A the
        error model's whitening; its standard error, conditional on the other parameters, is
        :math:`\hat\sigma_{innov} / \lVert A h\rVert` (a start for the drift's profile).
        """
        aw, rw = self.noise.whiten(self._hours), self.noise.whiten(raw)
        norm2 = float(aw @ aw)
        b = float(aw @ rw) / norm2 if self.fixed_drift is None else self.fixed_drift
        rest = raw - b * self._hours
        rw = rw - b * aw
        dof = max(self.n - len(self.coords.names) - 1, 1)
        se = math.sqrt(float(rw @ rw) / dof / norm2)
        return rest, {"drift_pJ_per_h": b, "drift_se": se}

    def residual_table(self, ev: Evaluation) -> pd.DataFrame:
        """Per sample: the measured and the fitted energy, the residual and its whitened value."""
        raw = ev.extra["raw_residuals"]
        return pd.DataFrame(
            {
                "t_s": self.t,
                "strain_energy_pJ": self.w,
                "fit_pJ": self.w - raw,
                "residual_pJ": raw,
                "whitened_pJ": ev.residuals,
            }
        )

    def null_rss(self) -> tuple[float, int]:
        """RSS and fitted values of the model without a light response: a constant."""
        r = self.w - self.w.mean()
        return float(r @ r), 1

    def evaluate_physical(self, phys: dict[str, float]) -> np.ndarray:
        """Residuals at physical parameters, computed with them directly."""
        self.nevals += 1
        raw = self.w - self.predict(phys)
        if self.drift:
            raw, _ = self._remove_drift(raw)
        res = self.noise.whiten(raw)
        check_finite(float(res @ res), self.record.cell_id, phys)
        return res

    def curves(self, ev: Evaluation, dt: float = 5.0) -> pd.DataFrame:
        phys = self.coords.to_physical(ev.theta)
        t = np.arange(dt, self.t.max() + dt / 2, dt)
        w = self.predict(phys, t) + ev.extra.get("drift_pJ_per_h", 0.0) * t / 3600.0
        return pd.DataFrame({"t_s": t, "strain_energy_pJ": w})
