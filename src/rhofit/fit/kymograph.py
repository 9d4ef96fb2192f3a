r"""The kymograph objective with its linear parameters and nuisances solved inside.

Marked points :math:`x_{pi}` (path p, time :math:`t_{pi}`) against the material path
through the reference position :math:`X_p`:

.. math::

    r_{pi} = x_{pi} - X_p - u(X_p, t_{pi}), \qquad f = n \log(\lVert W r\rVert^2/n),

with W the Prais–Winsten transform of the AR(1) error model along each path
(:mod:`rhofit.fit.noise`; the identity while its rho is 0, the independent-error fit).

On glass u is linear in the stresses divided by the friction,
:math:`s_j = \sigma_j/\gamma` (µm²/s), :math:`u = \sum_j s_j U_j(X, t; \tau, \ell,
\tau_{act}, \tau_{rel})`, where :math:`U_j` is the response to a unit :math:`s_j` (after
an infinite history, that of :math:`s_{out}` is the steady flow in closed form,
:class:`~rhofit.solvers.fields.SteadyFlowField`). The
objective takes the non-linear coordinates (log10 of τ, ℓ, τ_act, τ_rel: Nelder–Mead's
dimensions) and solves, for them, the reference positions :math:`X_p` and the
:math:`s_j` by Gauss–Newton on the joint least-squares problem (variable projection;
Jacobian :math:`\partial r/\partial X_p = -(1 + \partial_X u)`,
:math:`\partial r/\partial s_j = -U_j`), the :math:`s_j` kept within their bounds (a
step that would take one past its bound holds it there and solves X and the others again:
the X are then the best for the s that is kept), warm-started from the previous
evaluation. Any :math:`s_j` can be held fixed instead (for its profile). The Gauss–Newton
steps solve the whitened problem (W J, W r).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from rhofit.fit import kernel_kymograph, unit_fields
from rhofit.fit.coords import STRESSES, KymographCoords, friction_name
from rhofit.fit.evaluation import Evaluation, check_finite
from rhofit.fit.noise import AR1
from rhofit.fit.objective import EvaluationState, Objective, lag_term
from rhofit.fit.record import CellRecord
from rhofit.models.bar import MaxwellBar
from rhofit.models.parameters import build_model
from rhofit.models.protocol import Pulse, StressProtocol, delayed
from rhofit.solvers import Request, SolverOptions, simulate
from rhofit.solvers.compile import plain
from rhofit.solvers.fields import ModalField, SteadyFlowField

__all__ = ["KymographObjective", "LINEAR"]

LINEAR = tuple(friction_name(s) for s in STRESSES)
_MAX_MODES = 4096  # of a unit field (the truncation rule is not strict)


class KymographObjective(Objective):
    """Marked paths of one kymograph cell against the glass scene (an
    :class:`~rhofit.fit.objective.Objective` with the exact Jacobian of its variable
    projection, :meth:`jacobian`)."""

    has_jacobian = True
    #: the inner problem compiled (fit.kernel_kymograph) or in NumPy, its test oracle
    #: (``kernel=False``; the class's default, for a test that fits through fit_cell)
    kernel = True

    def __init__(
        self,
        record: CellRecord,
        coords: KymographCoords,
        tol: float = 1e-5,
        history_s: float = 0.0,
        kernel: bool | None = None,
    ) -> None:
        self.record, self.coords, self.tol = record, coords, tol
        if kernel is not None:
            self.kernel = kernel
        paths = record.table
        self.history_s = history_s  # of the background stress before t = 0 (s, or inf)
        self.path_ids = list(dict.fromkeys(paths["path_id"]))
        self.t = np.unique(paths["t_s"].to_numpy())
        index = {pid: j for j, pid in enumerate(self.path_ids)}
        # writable int64/float64 arrays (pandas may give read-only ones): the kernels'
        # one compiled signature
        self.p_idx = plain(paths["path_id"].map(index).to_numpy(), np.int64)
        self.t_idx = plain(np.searchsorted(self.t, paths["t_s"].to_numpy()), np.int64)
        self.x_obs = plain(paths["x_um"].to_numpy())
        self.n = self.x_obs.size
        first = paths.groupby("path_id", sort=False)["x_um"].first()
        self.X0 = first.reindex(self.path_ids).to_numpy()
        self.n_nuisance = len(self.path_ids)
        # the error model: AR(1) along each path in the order of its marks (rho = 0: iid)
        self.noise = AR1(self.p_idx, paths["t_s"].to_numpy())
        self._onehot = np.zeros((self.n, len(self.path_ids)))  # mark -> its path
        self._onehot[np.arange(self.n), self.p_idx] = 1.0
        names = coords.names
        self.linear = [n for n in names if n in LINEAR]
        self.nonlinear = [n for n in names if n not in LINEAR]
        self.lin_pos = [names.index(n) for n in self.linear]
        self.nl_pos = [names.index(n) for n in self.nonlinear]
        self.outer_pos = self.nl_pos  # the multistart walks what evaluate takes
        self.terms = lag_term(coords)
        self.state = EvaluationState()
        lo, hi, _ = self.bounds()
        self.lin_lo, self.lin_hi = 10.0 ** lo[self.lin_pos], 10.0 ** hi[self.lin_pos]
        #: stresses fixed at 0 (sigma_rel by default): they add nothing, their fields are skipped
        self.zero = {
            friction_name(s)
            for s in STRESSES
            if s not in coords.free_stresses and coords.specs[s].nominal == 0.0
        }
        self._plan = self._unit_field_plan() if self.kernel else None
        # warm start of the inner Gauss-Newton: the X and s of the previous evaluation (the
        # sequence of evaluations of a fit is deterministic, and so are its results)
        self._warm = {}
        # the inner optimum of the last evaluation, for the Jacobian (:meth:`jacobian`)
        self._inner: tuple | None = None

    @property
    def _warm(self) -> dict:
        """The X and s of the previous evaluation (the fit's :class:`EvaluationState`)."""
        return self.state.warm

    @_warm.setter
    def _warm(self, value: dict) -> None:
        self.state.warm = value

    def _copy(self) -> KymographObjective:
        reduced = super()._copy()
        reduced._inner = None  # the last evaluation's, of the other model
        return reduced

    # --- the model of unit stresses --------------------------------------------------------
    def _nonlinear_values(self, theta_nl: np.ndarray) -> dict[str, float]:
        v = dict(zip(self.nonlinear, (10.0 ** np.asarray(theta_nl)).tolist(), strict=True))
        for t in ("tau_act_s", "tau_rel_s"):
            v.setdefault(t, self.coords.specs[t].nominal)
        v["lag_s"] = self.coords.lag_value(v)  # not fitted: the table's value, or none
        return v

    def _unit_field_plan(self) -> unit_fields.UnitFieldPlan:
        """What the unit fields of this fit share, for the compiled path."""
        kinds = {"sigma_out_Pa": "out", "sigma_act_Pa": "act", "sigma_rel_Pa": "rel"}
        c_bar = self._unit_bar({"ell_um": 1.0, "tau_s": 1.0}).c  # the bar's lambda + 2 mu
        r = self.record
        return unit_fields.UnitFieldPlan(
            {friction_name(s): k for s, k in kinds.items() if friction_name(s) not in self.zero},
            self.t, np.clip(np.abs(self.X0), 0.0, r.L_um), r.L_um, r.l0_um, self.coords.c,
            c_bar, self.history_s, r.pulses, self.tol, _MAX_MODES,
        )  # fmt: skip

    def _fields(self, theta_nl: np.ndarray):
        """The unit fields of an evaluation: as arrays for the compiled inner problem
        (:class:`~rhofit.fit.unit_fields.UnitFields`), or the field objects of
        :meth:`unit_fields` with ``kernel=False``."""
        if not self.kernel:
            return self.unit_fields(theta_nl)
        v = self._nonlinear_values(theta_nl)
        if not (0.0 < v["tau_s"] < math.inf and 0.0 < v["ell_um"] < math.inf):
            self._unit_bar(v)  # MaxwellBar's own message
        return self._plan.solve(v)

    @staticmethod
    def _truncation(fields) -> float:
        """The largest estimated truncation error of an evaluation's unit fields."""
        if isinstance(fields, unit_fields.UnitFields):
            return fields.estimated_error
        return max(fld.estimated_error for fld in fields.values())

    def unit_fields(self, theta_nl: np.ndarray) -> dict[str, ModalField]:
        """Responses to a unit s_j (gamma = 1: a unit stress) for every stress."""
        v = self._nonlinear_values(theta_nl)
        bar = self._unit_bar(v)
        probe = np.clip(np.abs(self.X0), 0.0, self.record.L_um)
        opts = SolverOptions(tol=self.tol, max_modes=_MAX_MODES, strict=False)
        return {k: self._field(bar, p, probe, opts) for k, p in self._unit_protocols(v).items()}

    def _unit_bar(self, v: dict[str, float]) -> MaxwellBar:
        """The bar of the non-linear coordinates with gamma = 1 (eta = ell^2/c, E = eta/tau)."""
        eta = v["ell_um"] ** 2 / self.coords.c
        return MaxwellBar(
            "glass",
            E_Pa=eta / v["tau_s"],
            eta_Pa_s=eta,
            gamma_Pa_s_per_um2=1.0,
            L_um=self.record.L_um,
            l0_um=self.record.l0_um,
        )

    def _field(self, bar, protocol: StressProtocol, probe: np.ndarray, opts: SolverOptions):
        # the background alone after an infinite history (the kymographs' default) is the
        # steady flow, known in closed form: no modes to sum
        if SteadyFlowField.applies(bar, protocol):
            return SteadyFlowField(bar, protocol, self.t)
        return ModalField(bar, protocol, self.t, probe, opts)

    def _unit_protocols(self, v: dict[str, float]) -> dict[str, StressProtocol]:
        """A unit of each stress that is not fixed at 0, the pulses delayed by the lag."""
        ta, tr, lag = v["tau_act_s"], v["tau_rel_s"], v["lag_s"]
        pulses = delayed(self.record.pulses, lag)
        protocols = {
            friction_name("sigma_out_Pa"): StressProtocol(1.0, history_s=self.history_s),
            friction_name("sigma_act_Pa"): StressProtocol(
                0.0, tuple(Pulse(a, b, 1.0, ta, tr, 0.0) for a, b in pulses)
            ),
            friction_name("sigma_rel_Pa"): StressProtocol(
                0.0, tuple(Pulse(a, b, 0.0, ta, tr, 1.0) for a, b in pulses)
            ),
        }
        for name in self.zero:  # a stress fixed at 0 moves nothing: no field to solve
            del protocols[name]
        return protocols

    def _fixed_stress_weights(self, theta_nl: np.ndarray) -> tuple[dict, dict]:
        """Fixed stresses as s_j = w * s_scale (the scale is a free stress) or s_j = const."""
        co = self.coords
        v = self._nonlinear_values(theta_nl)
        prop, const = {}, {}
        for s in STRESSES:
            if s in co.free_stresses or friction_name(s) in self.zero:
                continue
            sigma = co.specs[s].nominal
            if co.scale_id in co.free_stresses:
                prop[friction_name(s)] = (friction_name(co.scale_id), sigma / co.scale_value)
            else:  # gamma follows from the non-linear coordinates alone
                f = {
                    "E_Pa": v["ell_um"] ** 2 / (co.c * v["tau_s"]),
                    "eta_Pa_s": v["ell_um"] ** 2 / co.c,
                    "gamma_Pa_s_per_um2": 1.0,
                }
                gamma = co.scale_value / f[co.scale_id]
                const[friction_name(s)] = sigma / gamma
        return prop, const

    # --- the inner problem ------------------------------------------------------------------
    def _bounds(self, names) -> tuple[np.ndarray, np.ndarray]:
        """The bounds (lo, hi) of the linear coordinates ``names``."""
        idx = [self.linear.index(name) for name in names]
        return np.array([self.lin_lo[i] for i in idx]), np.array([self.lin_hi[i] for i in idx])

    def _held(self, fixed: dict[str, float] | None) -> dict[str, float]:
        """Held s_j, each moved within its coordinate's bounds."""
        names = list(fixed or {})
        lo, hi = self._bounds(names)
        return {name: float(np.clip(fixed[name], lo[i], hi[i])) for i, name in enumerate(names)}

    @staticmethod
    def _with_dependents(name: str, cols: dict, prop: dict) -> np.ndarray:
        """The column of s_j: its own, plus w times each fixed stress proportional to it."""
        col = cols[name]
        for dep, (base, w) in prop.items():
            if base == name:
                col = col + w * cols[dep]
        return col

    @staticmethod
    def _linear_columns(U, E, free, fixed, const, prop, n: int):
        r"""Displacement and strain columns of the free s_j (a fixed stress proportional to
        the scale stress added to the scale's column) and the offsets of the held ones:
        :math:`u = \text{offset} + A s`, :math:`\partial_X u = \text{eoff} + A_e s`."""
        cols = [KymographObjective._with_dependents(name, U, prop) for name in free]
        ecols = [KymographObjective._with_dependents(name, E, prop) for name in free]
        offset = np.zeros(n)
        eoff = np.zeros(n)
        for name, val in list(fixed.items()) + list(const.items()):
            offset += val * U[name]
            eoff += val * E[name]
            for dep, (base, w) in prop.items():
                if base == name:
                    offset += val * w * U[dep]
                    eoff += val * w * E[dep]
        A = np.column_stack(cols) if cols else np.zeros((n, 0))
        Ae = np.column_stack(ecols) if ecols else np.zeros((n, 0))
        return A, Ae, offset, eoff

    def _gauss_newton(self, theta_nl, fields, fixed, prop, const, free):
        r"""The reference positions :math:`X_p` and the free :math:`s_j` by Gauss–Newton on
        the whitened joint least squares (module docstring: :math:`\partial r/\partial X_p
        = -(1 + \partial_X u)`, :math:`\partial r/\partial s_j = -U_j`), warm-started from
        the previous evaluation, the s_j kept within their bounds; X, s, the iterations,
        the last Jacobian of the raw residuals in (X, s) (for the error model's estimate) and
        each unit field at the marks for the solution's X. Compiled
        (:mod:`rhofit.fit.kernel_kymograph`) unless ``kernel=False``."""
        lo, hi = self._bounds(free)
        L = self.record.L_um
        X = np.clip(self._warm.get("X", self.X0).copy(), -L, L)
        warm_s = self._warm.get("s", {})
        s = np.clip([warm_s.get(name, 0.1) for name in free], lo, hi) if free else np.empty(0)
        if self.kernel:
            return self._gauss_newton_compiled(theta_nl, fields, fixed, prop, const, free, X, s)
        widest = max(fields.values(), key=lambda fld: fld.modes)
        p, ti, n = self.p_idx, self.t_idx, self.n
        iterations = 0
        for _ in range(30):
            iterations += 1
            U, E = {}, {}
            trig = widest.trig(X)
            for name, fld in fields.items():
                u, e = fld.displacement_and_strain(X, trig=trig)
                U[name], E[name] = u[ti, p], e[ti, p]
            A, Ae, offset, eoff = self._linear_columns(U, E, free, fixed, const, prop, n)
            r = self.x_obs - X[p] - offset - A @ s
            dudx = 1.0 + eoff + Ae @ s
            if not (np.isfinite(r).all() and np.isfinite(dudx).all()):
                check_finite(math.nan, self.record.cell_id, self._nonlinear_values(theta_nl))
            dX, ds = self._step(dudx, A, r)
            if free:
                dX, ds = self._bounded(dudx, A, r, s, ds, lo, hi, dX)
            X_new = np.clip(X + dX, -L, L)
            s_new = np.clip(s + ds, lo, hi) if free else s
            # Gauss-Newton converges quadratically here: after a step below 1e-5 um (and 1e-5
            # relative) the remaining error is ~1e-9, far below the optimiser's tolerance
            done = np.max(np.abs(X_new - X)) < 1e-5 and (
                not free or np.max(np.abs(s_new - s) / np.maximum(np.abs(s), 1e-30)) < 1e-5
            )
            X, s = X_new, s_new
            if done:
                break
        return X, s, iterations, self._inner_jacobian(dudx, A), self._displacements(fields, X)

    def _inner_jacobian(self, dudx: np.ndarray, A: np.ndarray) -> np.ndarray:
        """The Jacobian of the raw residuals in (X, the free s_j)."""
        m = self.X0.size
        J = np.zeros((self.n, m + A.shape[1]))
        J[np.arange(self.n), self.p_idx] = dudx
        J[:, m:] = A
        return -J

    def _gauss_newton_compiled(self, theta_nl, fields, fixed, prop, const, free, X, s):
        """:meth:`_gauss_newton` by the compiled kernel, from X and s."""
        w0, Wf = unit_fields.weights(fields.names, free, fixed, const, prop)
        w = self.noise
        X, s, iterations, dudx, A, U = kernel_kymograph.compiled().gauss_newton(
            *fields.arrays, float(self.record.L_um), float(self.record.l0_um), self.t_idx,
            self.p_idx, self.x_obs, plain(X), plain(s), *self._bounds(free), w0, Wf,
            float(w.rho), w.prev, w.first,
        )  # fmt: skip
        if iterations < 0:  # a residual or a strain that is not finite
            check_finite(math.nan, self.record.cell_id, self._nonlinear_values(theta_nl))
        units = dict(zip(fields.names, U, strict=True))
        return X, s, iterations, self._inner_jacobian(dudx, A), units

    def _bounded(self, dudx, A, r, s, ds, lo, hi, dX) -> tuple:
        """The step with every s_j that it would take past a bound held there: the other
        s_j and X solved again for that (an active set), so that X is the best for the s
        that is kept, not for the one the bound refused."""
        past = (s + ds < lo) | (s + ds > hi)
        if not past.any():
            return dX, ds
        d_held = np.clip(s + ds, lo, hi) - s
        rest = ~past
        dX, d_rest = self._step(dudx, A[:, rest], r - A[:, past] @ d_held[past])
        ds = d_held.copy()
        ds[rest] = d_rest
        return dX, ds

    def _step(self, dudx: np.ndarray, A: np.ndarray, r: np.ndarray) -> tuple:
        r"""The Gauss–Newton step (δX, δs) of the whitened least squares
        :math:`\min \lVert W(r - c_X\,\delta X - A\,\delta s)\rVert`, with the column of
        :math:`X_p` nonzero only on path p's marks (:math:`1 + \partial_X u` there).

        W acts within each path, so each :math:`X_p` is eliminated in closed form: its whitened
        column :math:`\hat c_p` is projected out of W A and W r on path p's rows, the small
        problem in δs is solved by least squares, and
        :math:`\delta X_p = \hat c_p\cdot(W r - W A\,\delta s)/\lVert \hat c_p\rVert^2`
        (the solution of the joint problem, without forming its n × (paths + stresses)
        matrix). A path whose column vanishes gets no step (the joint least-squares
        solution of least norm). ``r`` may be a matrix (n, k): k right-hand sides at once.
        """
        w, onehot = self.noise, self._onehot
        c, wr = w.whiten(dudx), w.whiten(r)
        cc = onehot.T @ (c * c)
        inv = 1.0 / np.where(cc > 0, cc, np.inf)  # 0 where the column vanishes
        cw, iw = (c, inv) if r.ndim == 1 else (c[:, None], inv[:, None])  # per right side
        cr = onehot.T @ (cw * wr)
        if not A.shape[1]:
            return cr * iw, np.empty((0,) + r.shape[1:])
        wa = w.whiten(A)
        ca = onehot.T @ (c[:, None] * wa)  # (paths, stresses)
        p = self.p_idx
        ds, *_ = np.linalg.lstsq(
            wa - c[:, None] * (ca * inv[:, None])[p], wr - cw * (cr * iw)[p], rcond=None
        )
        return (cr - ca @ ds) * iw, ds

    @staticmethod
    def _all_stresses(solved: dict, fixed: dict, prop: dict, const: dict) -> dict[str, float]:
        """Every s_j: solved, held, proportional to the scale stress, or constant."""
        svals = solved | fixed
        for name, (base, w) in prop.items():
            svals[name] = w * svals[base]
        svals |= const
        return svals

    def evaluate(self, theta_nl: np.ndarray, fixed: dict[str, float] | None = None) -> Evaluation:
        """f at the non-linear coordinates, X and the free s_j solved; ``fixed``: s_j held."""
        self.nevals += 1
        fixed = self._held(fixed)
        fields = self._fields(theta_nl)
        prop, const = self._fixed_stress_weights(theta_nl)
        free = [n for n in self.linear if n not in fixed]
        X, s, iterations, J, U = self._gauss_newton(theta_nl, fields, fixed, prop, const, free)
        p, n = self.p_idx, self.n
        self._warm = {"X": X.copy(), "s": dict(zip(free, s.tolist(), strict=True))}
        solved = dict(zip(free, s.tolist(), strict=True))
        svals = self._all_stresses(solved, fixed, prop, const)
        model = sum(svals[name] * U[name] for name in U)
        # the inner optimum, for the Jacobian in the coordinates (:meth:`jacobian`)
        self._inner = (self._key(theta_nl, fixed), X, solved, fixed, U, model, J)
        raw = self.x_obs - X[p] - model
        res = self.noise.whiten(raw)
        rss = float(res @ res)
        theta = np.empty(len(self.coords.names))
        theta[self.nl_pos] = theta_nl
        for name, pos in zip(self.linear, self.lin_pos, strict=True):
            theta[pos] = math.log10(svals[name])
        values = dict(zip(self.coords.names, 10.0**theta, strict=True))
        check_finite(rss, self.record.cell_id, values)
        f = n * math.log(max(rss, 1e-300) / n)
        trunc = self._truncation(fields)
        return Evaluation(
            f,
            rss,
            theta,
            res,
            {
                "X_um": X,
                "iterations": iterations,
                "truncation": trunc,
                "raw_residuals": raw,
                "inner_jacobian": J,  # of the raw residuals in X and the free s_j
            },
        )

    def _displacements(self, fields: dict, X: np.ndarray) -> dict[str, np.ndarray]:
        """Each unit field's displacement at the marks, for the reference positions X."""
        p, ti = self.p_idx, self.t_idx
        if self.kernel:
            U = kernel_kymograph.compiled().fields_at(
                *fields.arrays, float(self.record.L_um), float(self.record.l0_um), X, ti, p
            )
            return dict(zip(fields.names, U, strict=True))
        trig = max(fields.values(), key=lambda fld: fld.modes).trig(X)
        return {
            name: fld.displacement_and_strain(X, strain=False, trig=trig)[0][ti, p]
            for name, fld in fields.items()
        }

    @staticmethod
    def _key(theta_nl: np.ndarray, fixed: dict[str, float]) -> tuple:
        return (np.asarray(theta_nl, dtype=float).tobytes(), tuple(sorted(fixed.items())))

    def jacobian(
        self, theta_nl: np.ndarray, fixed: dict[str, float] | None = None
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        r"""Jacobian of the whitened residuals in the non-linear coordinates (log10) and in
        log10 of each held s_j, with X and the free s_j solved inside (variable projection).

        Kaufman's form (Kaufman 1975; Golub & Pereyra 2003, sec. 3): with the inner
        columns :math:`B = W[\partial r/\partial X, \partial r/\partial s_{free}]` at the
        inner optimum and :math:`P^\perp` the projection off them,
        :math:`J = -P^\perp W\,\partial m/\partial\theta` at fixed X and s, m the model's
        displacement at the marks. The term it leaves out is of the order of the residuals;
        :math:`J^T r` is the exact gradient of f's residual sum, since :math:`P^\perp r = r`
        at the inner optimum. :math:`\partial m/\partial\theta_k` is a forward difference
        of the unit fields alone (step 1e-4 max(1, |θ_k|), as the profiles' differences of
        the whole residual were): no inner solve per column. At the point of the last
        :meth:`evaluate` (evaluated again otherwise). Returns (J in theta_nl, {held s_j:
        column in the log10 of the value asked}); the column of a held value that its
        bounds clip is 0 (the residuals do not move with it). Counted
        in :attr:`nevals` as one evaluation per non-linear column (a solve of the unit
        fields each, without the inner problem).
        """
        asked, held = fixed or {}, self._held(fixed)
        theta_nl = np.asarray(theta_nl, dtype=float)
        if self._inner is None or self._inner[0] != self._key(theta_nl, held):
            self.evaluate(theta_nl, fixed)
        _, X, solved, held, U0, model0, Jin = self._inner
        free = list(solved)
        # the inner columns: X (1 + du/dX on its path) and the free s_j off their bounds
        dudx = -Jin[np.arange(self.n), self.p_idx]
        lo, hi = self._bounds(free)
        active = [i for i, nm in enumerate(free) if lo[i] < solved[nm] < hi[i]]
        A = -Jin[:, X.size + np.array(active, dtype=int)] if active else np.zeros((self.n, 0))
        cols = []
        self.nevals += theta_nl.size
        for k in range(theta_nl.size):
            step = 1e-4 * max(1.0, abs(theta_nl[k]))
            th = theta_nl.copy()
            th[k] += step
            prop, const = self._fixed_stress_weights(th)
            U = self._displacements(self._fields(th), X)
            svals = self._all_stresses(solved, held, prop, const)
            cols.append((sum(svals[nm] * U[nm] for nm in U) - model0) / (th[k] - theta_nl[k]))
        prop, const = self._fixed_stress_weights(theta_nl)
        dfixed = {}
        for name, val in held.items():  # d m / d log10 s_j: s_j ln10 (U_j + its dependents)
            dfixed[name] = math.log(10.0) * val * self._with_dependents(name, U0, prop)
        names = list(dfixed)
        M = np.column_stack(cols + [dfixed[nm] for nm in names]) if cols or names else None
        out = np.zeros((self.n, 0)) if M is None else self._project(dudx, A, M)
        J = -out[:, : theta_nl.size]
        return J, {
            nm: -out[:, theta_nl.size + i] if held[nm] == asked[nm] else np.zeros(self.n)
            for i, nm in enumerate(names)
        }

    def _project(self, dudx: np.ndarray, A: np.ndarray, M: np.ndarray) -> np.ndarray:
        """W M with the inner columns (X on each path, A) projected out: the residual of
        :meth:`_step`'s least squares, every column of M at once."""
        dX, ds = self._step(dudx, A, M)
        return self.noise.whiten(M - dudx[:, None] * dX[self.p_idx] - A @ ds)

    def residual_table(self, ev: Evaluation) -> pd.DataFrame:
        """Per mark: the marked and the fitted position, the residual and its whitened value."""
        raw = ev.extra["raw_residuals"]
        return pd.DataFrame(
            {
                "path_id": [self.path_ids[j] for j in self.p_idx],
                "t_s": self.t[self.t_idx],
                "x_um": self.x_obs,
                "fit_um": self.x_obs - raw,
                "residual_um": raw,
                "whitened_um": ev.residuals,
            }
        )

    def null_rss(self) -> tuple[float, int]:
        """RSS and fitted values of the model without motion: each path at its mean."""
        m = len(self.path_ids)
        means = np.bincount(self.p_idx, self.x_obs, m) / np.bincount(self.p_idx, minlength=m)
        r = self.x_obs - means[self.p_idx]
        return float(r @ r), m

    def evaluate_physical(self, phys: dict[str, float]) -> np.ndarray:
        """Residuals at physical parameters, computed with them directly (X solved only).

        Used to find non-identifiable directions of the physical parameters from the data.
        """
        self.nevals += 1
        bar, prot = self.model(phys)
        probe = np.clip(np.abs(self.X0), 0.0, self.record.L_um)
        fld = ModalField(
            bar, prot, self.t, probe, SolverOptions(tol=self.tol, max_modes=4096, strict=False)
        )
        L = self.record.L_um
        X = np.clip(self.X0.copy(), -L, L)
        p, ti = self.p_idx, self.t_idx
        w = self.noise
        for _ in range(30):
            u, e = fld.displacement_and_strain(X)
            step, _ = self._step(
                1.0 + e[ti, p], np.zeros((self.n, 0)), self.x_obs - X[p] - u[ti, p]
            )
            X = np.clip(X + step, -L, L)
            if np.max(np.abs(step)) < 1e-5:
                break
        res = w.whiten(self.x_obs - X[p] - fld.displacement(X)[ti, p])
        check_finite(float(res @ res), self.record.cell_id, phys)
        return res

    # --- outputs ------------------------------------------------------------------------------
    def model(self, phys: dict[str, float]) -> tuple[MaxwellBar, StressProtocol]:
        r = self.record
        return build_model(phys, "kymograph", r.L_um, r.l0_um, r.pulses, self.history_s)

    def curves(self, ev: Evaluation, dt: float = 10.0) -> pd.DataFrame:
        """Fitted material paths on a regular time grid, one row per path and time."""
        phys = self.coords.to_physical(ev.theta)
        X = ev.extra["X_um"]
        t = np.arange(0.0, self.t.max() + dt / 2, dt)
        bar, prot = self.model(phys)
        sol = simulate(
            bar,
            prot,
            Request(t_s=t, x_um=X, velocity=True),
            "exact",
            # for figures: 1e-6 of the largest value; early velocities after the stress step
            # at t = 0 converge slowly and are taken at up to 8192 modes as they are
            SolverOptions(tol=1e-6, max_modes=8192, strict=False),
        )
        frames = []
        for j, pid in enumerate(self.path_ids):
            frames.append(
                pd.DataFrame(
                    {
                        "path_id": pid,
                        "t_s": t,
                        "X_um": X[j],
                        "x_um": X[j] + sol.displacement_um[:, j],
                        "v_um_per_s": sol.velocity_um_per_s[:, j],
                    }
                )
            )
        return pd.concat(frames, ignore_index=True)
