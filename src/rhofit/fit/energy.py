r"""The strain-energy objective (substrate scene).

.. math::

    r_i = W_i - W(t_i), \qquad f = n \log(\lVert A r\rVert^2/n) \quad (\mathrm{pJ}^2),

with W from the modal solution (:func:`rhofit.solvers.simulate`, ``exact``) for the physical
parameters of the coordinates (:class:`~rhofit.fit.coords.EnergyCoords`), after the cell's
history of the background stress. ``observable="substrate"`` compares the data with the
substrate's share of W (what traction-force microscopy measures,
:meth:`rhofit.models.bar.BanerjeeMarchetti.substrate_share`), ``"coupling"`` with all of it.
The multistart solves the stresses' coordinates inside each evaluation
(:meth:`EnergyObjective.profiled`: W is a quadratic form in the stresses) and walks the
others; :meth:`EnergyObjective.evaluate` takes every coordinate (the reported point, the
Hessian, the profiles). :math:`f` is :math:`-2\log` of the Gaussian likelihood with the
noise variance profiled out (up to a constant); A is the Prais–Winsten transform of the
AR(1) error model in time (:mod:`rhofit.fit.noise`; the identity while its rho is 0).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from rhofit.fit import kernel_energy
from rhofit.fit.coords import EnergyCoords, energy_name
from rhofit.fit.evaluation import Evaluation, check_finite
from rhofit.fit.noise import AR1
from rhofit.fit.objective import EvaluationState, Objective, Term, lag_term
from rhofit.fit.record import CellRecord
from rhofit.models.bar import BanerjeeMarchetti, MaxwellBar
from rhofit.models.parameters import TERM_NAMES, build_model
from rhofit.models.protocol import StressProtocol
from rhofit.solvers import Request, SolverOptions, simulate
from rhofit.solvers.compile import plain
from rhofit.solvers.gram import EnergyGram

__all__ = ["EnergyObjective", "OBSERVABLES"]

#: what a strain-energy trace measures: the whole coupling spring, or the substrate's share
OBSERVABLES = ("coupling", "substrate")
#: the optional linear baseline drift b t (pJ/h), a nuisance solved inside
DRIFT = "drift_pJ_per_h"


def _drop_drift(objective: EnergyObjective) -> None:
    objective.drift, objective.n_nuisance = False, 0


class EnergyObjective(Objective):
    """A strain-energy trace of one cell against the substrate scene (an
    :class:`~rhofit.fit.objective.Objective`; its stresses solved inside by :meth:`profiled`
    where :attr:`solves_inside`)."""

    #: the stresses' inner problem compiled (fit.kernel_energy) or in NumPy, its test oracle
    kernel = True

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
        spec = coords.specs.get(DRIFT)
        self.drift = bool(spec is not None and spec.estimate)
        self.t = trace["t_s"].to_numpy()
        self.w = plain(trace["strain_energy_pJ"].to_numpy())  # writable: the kernel's type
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
        self.state = EvaluationState()
        # the optional terms, in the order they are tested: the drift (its profile walks in
        # units of the trace's spread per hour), then the lag
        unit = max(float(np.std(self.w)), 1e-12)
        drift = Term(DRIFT, TERM_NAMES[DRIFT], _drop_drift, self._hours, unit)
        self.terms = ({DRIFT: drift} if self.drift else {}) | lag_term(coords)
        # the stresses' coordinates q = sigma^2/E, solved inside by the multistart
        # (:meth:`profiled`): with l_p fixed and E not set by sigma_out, E is known from the
        # other coordinates and W is a quadratic form in the stresses
        self.amp_ids = [sid for sid in coords.stress_ids if energy_name(sid) in coords.names]
        self.amp_pos = [coords.names.index(energy_name(sid)) for sid in self.amp_ids]
        self.outer_pos = [i for i in range(len(coords.names)) if i not in self.amp_pos]
        self.solves_inside = bool(
            self.amp_pos and coords.lp_mode == "fixed" and coords.scale_id != "sigma_out_Pa"
        )
        if not self.solves_inside:
            self.outer_pos = self.nl_pos
        # the Gram matrix's times: the record's, sorted, and t = 0 after a history, as
        # solve_exact takes them (its truncation rule sees that row too)
        self._times, self._order = np.unique(self.t, return_inverse=True)
        if history_s > 0.0 and self._times.size and self._times[0] != 0.0:
            self._times, self._order = np.concatenate([[0.0], self._times]), self._order + 1
        elif self._times.size == self.t.size and (self._times == self.t).all():
            self._order = None  # the record's times are the Gram matrix's
        amp = [coords.coords[i] for i in self.amp_pos]
        self._amp_lo, self._amp_hi = (
            np.array([c.lower for c in amp]),
            np.array([c.upper for c in amp]),
        )
        self._amp_warm = np.array([c.nominal for c in amp])  # the previous inner solution
        # the Gram matrix's sources: sigma_out, then the protocol's pulses, which
        # StressProtocol sorts by their start; and where the solved stresses are among them
        order = sorted(range(len(record.pulses)), key=lambda i: record.pulses[i][0])
        self._source_ids = ["sigma_out_Pa"] + [f"sigma_act_Pa_{i + 1}" for i in order]
        self._free = np.array([self._source_ids.index(sid) for sid in self.amp_ids], dtype=int)

    @property
    def _amp_warm(self) -> np.ndarray:
        """The stresses' coordinates of the previous :meth:`profiled` (the fit's
        :class:`~rhofit.fit.objective.EvaluationState`)."""
        return self.state.warm

    @_amp_warm.setter
    def _amp_warm(self, value: np.ndarray) -> None:
        self.state.warm = value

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

    def evaluate(self, theta: np.ndarray, fixed: dict[str, float] | None = None) -> Evaluation:
        """f at every coordinate; the drift, if fitted, solved inside or held at
        ``fixed[DRIFT]``."""
        held = dict(fixed or {})
        b = held.pop(DRIFT, None) if self.drift else None
        if held:
            msg = f"cell {self.record.cell_id}: nothing to hold of {', '.join(held)}"
            raise ValueError(msg)
        self.nevals += 1
        theta = np.asarray(theta, dtype=float)
        phys = self.coords.to_physical(theta)
        raw = self.w - self.predict(phys)
        extra = {}
        if self.drift:
            raw, extra = self._remove_drift(raw, b)
        res = self.noise.whiten(raw)
        rss = float(res @ res)
        check_finite(rss, self.record.cell_id, phys)
        f = self.n * math.log(max(rss, 1e-300) / self.n)
        return Evaluation(f, rss, theta, res, {"raw_residuals": raw, **extra})

    def profiled(self, theta_outer: np.ndarray) -> tuple[float, np.ndarray]:
        r"""f with the stresses' coordinates solved inside, and the whole coordinate vector.

        Variable projection of the amplitudes: with :math:`c` the stresses (σ_out, then each
        pulse's σ_act) and :math:`G(t)` the energy's Gram matrix of their unit responses
        (:class:`rhofit.solvers.gram.EnergyGram`), the model is
        :math:`W(t) = c^\top G(t)\, c` (times :attr:`share`), and

        .. math::

            \tilde f(\theta_{outer}) = \min_{c_{lo} \le c \le c_{hi},\, b}
            n \log(\lVert A(w - c^\top G c - b h)\rVert^2 / n),

        the bounds those of the coordinates :math:`q = c^2/E` (E from the other coordinates),
        b the drift if it is fitted. The inner problem is a small non-linear least-squares
        problem (quartic in c), solved by projected Gauss–Newton from the previous solution
        (:meth:`_solve_amplitudes`). The truncation rule of the exact solver is applied to W
        at the solved amplitudes; N modes are doubled and the amplitudes solved again when it
        fails. Only for :attr:`solves_inside`; the multistart walks ``theta_outer``.
        """
        self.nevals += 1
        theta = np.empty(len(self.coords.names))
        theta[self.outer_pos] = theta_outer
        theta[self.amp_pos] = self._amp_warm
        phys = self.coords.to_physical(theta)
        E = phys["E_Pa"]
        bar, prot = self.model(phys)
        c = np.array([phys[sid] for sid in self._source_ids])
        free, lo, hi = self._free, self._amp_lo, self._amp_hi
        c_lo, c_hi = np.sqrt(E * 10.0**lo), np.sqrt(E * 10.0**hi)
        opts = self._solver_options
        gram = EnergyGram(bar, prot, self._times)
        # the modes the previous solution needs here; then the rule at the solved amplitudes
        while not gram.converged(c, opts.tol) and 2 * gram.n <= opts.max_modes:
            gram.refine()
        while True:
            G = gram.G if self._order is None else gram.G[:, :, self._order]
            c, rss = self._solve_amplitudes(self.share * G, c, free, c_lo, c_hi)
            if gram.converged(c, opts.tol) or 2 * gram.n > opts.max_modes:
                break
            gram.refine()
        check_finite(rss, self.record.cell_id, phys)
        self._amp_warm = np.clip(np.log10(c[free] ** 2 / E), lo, hi)  # a bound, not an ulp past
        theta[self.amp_pos] = self._amp_warm
        return self.n * math.log(max(rss, 1e-300) / self.n), theta

    def _solve_amplitudes(self, G, c0, free, c_lo, c_hi) -> tuple[np.ndarray, float]:
        """Projected Gauss–Newton for :meth:`profiled`: the amplitudes and the RSS.

        ``c0``: every source's amplitude, of which those at the indices ``free`` are solved
        within [c_lo, c_hi] (the others are held). A step that does not lower the RSS is
        halved; an amplitude at a bound whose step points out is held there and the step
        solved again without it. A fitted drift is solved exactly at every step. Compiled
        (:mod:`rhofit.fit.kernel_energy`, the same steps) unless ``kernel=False``.
        """
        if self.kernel:
            w = self.noise
            return kernel_energy.compiled().solve_amplitudes(
                plain(G), plain(c0), free, c_lo, c_hi, self.w, self._hours,
                self.drift, float(w.rho), w.prev, w.first,
            )  # fmt: skip
        k = free.size
        h = self._hours
        fit_drift = self.drift
        base = self.w
        hw = self.noise.whiten(h) if fit_drift else None

        S = G.shape[0]
        flat = G.reshape(S, -1)

        def residual(c):
            Gc = (c @ flat).reshape(S, -1)  # (S, n_t): (G c)_i(t), G symmetric
            return base - c @ Gc, Gc

        def rss_of(raw):
            rw = self.noise.whiten(raw)
            if fit_drift:  # the drift b t solved exactly for these amplitudes
                rw = rw - (hw @ rw) / (hw @ hw) * hw
            return float(rw @ rw)

        c = np.array(c0, dtype=float)
        c[free] = np.clip(c[free], c_lo, c_hi)
        raw, Gc = residual(c)
        rss = rss_of(raw)
        for _ in range(100):
            J = 2.0 * Gc[free].T  # d(model)/dc of the free amplitudes; raw = w - model
            if fit_drift:
                J = np.hstack([J, h[:, None]])
            Jw, rw = self.noise.whiten(J), self.noise.whiten(raw)
            x = c[free]
            use = np.ones(J.shape[1], dtype=bool)
            for _ in range(k + 1):
                step = np.zeros(J.shape[1])
                A = Jw[:, use]
                try:  # normal equations: a handful of columns, solved at every step
                    step[use] = np.linalg.solve(A.T @ A, A.T @ rw)
                except np.linalg.LinAlgError:
                    step[use] = np.linalg.lstsq(A, rw, rcond=None)[0]
                d = step[:k]
                out = ((x <= c_lo) & (d < 0)) | ((x >= c_hi) & (d > 0))
                if not (out & use[:k]).any():
                    break
                use[:k] &= ~out
            if not (np.abs(d) > 1e-12 * x).any():  # converged: no step left to try
                break
            alpha, improved = 1.0, False
            while alpha > 1e-6:
                trial = c.copy()
                trial[free] = np.clip(x + alpha * d, c_lo, c_hi)
                raw_t, Gc_t = residual(trial)
                rss_t = rss_of(raw_t)
                if rss_t <= rss:
                    improved = True
                    break
                alpha *= 0.5
            if not improved:
                break
            change = rss - rss_t
            moved = float(np.max(np.abs(trial[free] - x) / x))
            c, raw, Gc, rss = trial, raw_t, Gc_t, rss_t
            if change <= 1e-13 * rss or moved <= 1e-12:
                break
        return c, rss

    def _remove_drift(self, raw: np.ndarray, held: float | None = None) -> tuple[np.ndarray, dict]:
        r"""The residuals less the best drift :math:`b\,t` (generalised least squares in b;
        ``held``: b given instead).

        :math:`b = (A h)\cdot(A r) / \lVert A h\rVert^2` with h the time in hours and A the
        error model's whitening; its standard error, conditional on the other parameters, is
        :math:`\hat\sigma_{innov} / \lVert A h\rVert` (a start for the drift's profile).
        """
        aw, rw = self.noise.whiten(self._hours), self.noise.whiten(raw)
        norm2 = float(aw @ aw)
        b = float(aw @ rw) / norm2 if held is None else held
        rest = raw - b * self._hours
        rw = rw - b * aw
        dof = max(self.n - len(self.coords.names) - 1, 1)
        se = math.sqrt(float(rw @ rw) / dof / norm2)
        return rest, {DRIFT: b, f"{DRIFT}_se": se}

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
        w = self.predict(phys, t) + ev.extra.get(DRIFT, 0.0) * t / 3600.0
        return pd.DataFrame({"t_s": t, "strain_energy_pJ": w})
