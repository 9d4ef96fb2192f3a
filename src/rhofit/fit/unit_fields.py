r"""The kymograph fit's unit fields as plain arrays, built without objects per evaluation.

A kymograph evaluation needs the glass bar's response :math:`U_j(X, t)` to a unit of each
stress (:mod:`rhofit.fit.kymograph`) at the marks' times. :class:`UnitFieldPlan` holds
what does not change within a fit (the times, the probe points of the truncation rule,
the geometry, the light pulses, which stresses are not fixed at 0) and, for each
evaluation's τ, ℓ, τ_act, τ_rel and lag, calls the compiled modal kernel
(:func:`rhofit.solvers.kernel.compiled`) directly and forms the arrays that
:meth:`rhofit.solvers.fields.ModalField.kernel_arrays` gives, without building a
``MaxwellBar``, a ``StressProtocol`` or a field (the same numbers: tested against
:class:`~rhofit.solvers.fields.ModalField` and
:class:`~rhofit.solvers.fields.SteadyFlowField`, which the objective's NumPy oracle uses).

For a unit of stress the glass bar has (seed eq. 1.3-1.7; :mod:`rhofit.solvers.fields`)
:math:`u = P\,\sin(k|X|)/k - \alpha|X| - \beta\min(|X|, l_0)` with
:math:`P = (\tau(a - r_0 a_0) + I_a)/(c\eta)`,
:math:`\alpha = \sigma_{out}(t + \tau(1 - r_0))/(c\eta)`,
:math:`\beta = (\tau(\sigma_0 - r_0\sigma_0(0)) + \int\sigma_0)/(c\eta)`, where
:math:`r_0 = 1` after a history (the displacement counted from t = 0) and 0 from rest; the
background alone after an infinite history is the steady flow
:math:`u = t\,v(X)`, :math:`v = -\sigma_{out}\sinh(X/\ell)/(\gamma\ell\cosh(L/\ell))`.
"""

from __future__ import annotations

import math

import numpy as np

from rhofit.models.protocol import Pulse, delayed
from rhofit.solvers.kernel import compiled

__all__ = ["UnitFieldPlan", "UnitFields", "pack", "weights"]


class UnitFields:
    r"""The unit fields of one evaluation: their ``names``, the kernel's ``arrays`` (P (F,
    n_t, N) padded with zeros, the modes of each, the widest one's wave numbers, alpha,
    beta, the steady weights and the rows at rest, each (F, n_t), and each field's ell and
    :math:`1 + e^{-2L/\ell}`), the most ``modes`` and the largest ``estimated_error``."""

    __slots__ = ("names", "arrays", "modes", "estimated_error")

    def __init__(self, names: list[str], fields: list[tuple], errors: list[float]) -> None:
        nk = np.array([f[1].shape[1] for f in fields], dtype=np.int64)
        F, nt = len(fields), fields[0][1].shape[0]
        P = np.zeros((F, nt, int(nk.max())))
        for i, f in enumerate(fields):
            P[i, :, : nk[i]] = f[1]
        k = np.ascontiguousarray(fields[int(np.argmax(nk))][0], dtype=float)

        def rows(i, dtype=float):
            return np.ascontiguousarray(np.array([f[i] for f in fields], dtype=dtype))

        ell = np.array([f[6] for f in fields], dtype=float)
        cosh_l = np.array([f[7] for f in fields], dtype=float)
        self.names = names
        self.arrays = (P, nk, k, rows(2), rows(3), rows(4), rows(5, np.bool_), ell, cosh_l)
        self.modes = int(nk.max())
        self.estimated_error = max(errors)


def pack(fields: dict) -> UnitFields:
    """:class:`UnitFields` of ModalField/SteadyFlowField objects (name -> field)."""
    return UnitFields(
        list(fields),
        [fld.kernel_arrays() for fld in fields.values()],
        [fld.estimated_error for fld in fields.values()],
    )


def weights(names: list, free, fixed, const, prop) -> tuple[np.ndarray, np.ndarray]:
    r"""The model as weights of the unit fields ``names``:
    :math:`u = \sum_j (w^0_j + \sum_c W_{cj} s_c) U_j`, the held and constant stresses in
    w0, each free one in its row of W; a stress fixed proportional to another (``prop``:
    name -> (base, w)) goes with its base."""
    idx = {name: f for f, name in enumerate(names)}
    w0, Wf = np.zeros(len(names)), np.zeros((len(free), len(names)))

    def add(row: np.ndarray, name: str, val: float) -> None:
        row[idx[name]] += val
        for dep, (base, w) in prop.items():
            if base == name:
                row[idx[dep]] += val * w

    for c, name in enumerate(free):
        add(Wf[c], name, 1.0)
    for name, val in list(fixed.items()) + list(const.items()):
        add(w0, name, val)
    return w0, Wf


class UnitFieldPlan:
    r"""What the unit fields of a fit share (module docstring); :meth:`solve` per evaluation.

    ``kinds``: name -> ``"out"`` (a unit background stress), ``"act"`` or ``"rel"`` (a unit
    sigma_act or sigma_rel of every pulse), in the objective's order; ``t`` the marks'
    distinct times, increasing; ``probe`` the points of the truncation rule, in [0, L];
    ``c`` the coordinates' :math:`\lambda + 2\mu` factor (eta = ell^2/c) and ``c_bar``
    the bar's (MaxwellBar.c, the same number); ``light`` the pulses (t_on, t_off)."""

    def __init__(self, kinds: dict[str, str], t, probe, L_um: float, l0_um: float, c: float,
                 c_bar: float, history_s: float, light, tol: float,
                 max_modes: int) -> None:  # fmt: skip
        self.kinds, self.L, self.l0, self.c, self.c_bar = kinds, L_um, l0_um, c, c_bar
        self.history, self.light, self.tol, self.max_modes = history_s, light, tol, max_modes
        self.t = np.ascontiguousarray(t, dtype=float)
        self.probe = np.ascontiguousarray(np.abs(probe), dtype=float)
        self._shp = (np.zeros((2, self.probe.size)), np.zeros((2, 0)), np.zeros((2, 2)))
        self._xp = np.empty(0)
        # from rest (act, rel, and out without a history): glass at 0+ is set exactly
        self._rest_at0 = self.t == 0.0
        self._rest_later = np.ascontiguousarray(~self._rest_at0)
        # after a finite history the displacement's reference row t = 0 leads the times
        self._shift = 0 if (history_s == 0.0 or (self.t.size and self.t[0] == 0.0)) else 1
        self._t_hist = np.concatenate([[0.0], self.t]) if self._shift else self.t
        self._hist_later = np.ones(self._t_hist.size, dtype=bool)

    def pulse_rows(self, kind: str, tau_act: float, tau_rel: float, lag: float) -> np.ndarray:
        """The kernel's pulses (solvers.kernel.pulse_rows) of a unit sigma_act or sigma_rel,
        checked as :class:`~rhofit.models.protocol.Pulse` checks them."""
        act = 1.0 if kind == "act" else 0.0
        light = delayed(self.light, lag)
        rows = np.array([[a, b, act, tau_act, tau_rel, 1.0 - act] for a, b in light], dtype=float)
        rows = rows.reshape(-1, 6)
        ok = (rows[:, 0] >= 0.0) & (rows[:, 1] > rows[:, 0]) & np.isfinite(rows[:, 1])
        if not (ok.all() and 0.0 < tau_act < math.inf and 0.0 < tau_rel < math.inf):
            for a, b in light:  # the Pulse's own message
                Pulse(a, b, act, tau_act, tau_rel, 1.0 - act)
        return rows

    def solve(self, v: dict[str, float]) -> UnitFields:
        """The unit fields at the non-linear values ``v`` (tau_s, ell_um, tau_act_s,
        tau_rel_s, lag_s), gamma = 1: eta = ell^2/c, E = eta/tau (as the objective's
        ``_unit_bar``)."""
        eta = v["ell_um"] ** 2 / self.c
        E = eta / v["tau_s"]
        cb = self.c_bar
        tau, ell, ceta = eta / E, math.sqrt(cb * eta), cb * eta  # MaxwellBar's tau_s, ell_um
        fields, errors = [], []
        for kind in self.kinds.values():
            if kind == "out" and math.isinf(self.history):
                fields.append(self._steady(ell))
                errors.append(0.0)
                continue
            f, err = self._modal(kind, tau, ell, ceta, v)
            fields.append(f)
            errors.append(err)
        return UnitFields(list(self.kinds), fields, errors)

    def _steady(self, ell: float) -> tuple:
        """The steady flow of a unit background stress (SteadyFlowField.kernel_arrays)."""
        nt = self.t.size
        zero = np.zeros(nt)
        weight = self.t * (-1.0 / ell)
        return (np.zeros(0), np.zeros((nt, 0)), zero, zero, weight, np.zeros(nt, bool), ell,
                1.0 + math.exp(-2.0 * self.L / ell))  # fmt: skip

    def _modal(self, kind: str, tau: float, ell: float, ceta: float, v: dict) -> tuple:
        """One modal unit field (ModalField.kernel_arrays) and its estimated error."""
        if kind == "out":
            s_out, history = 1.0, self.history
            pulses = np.zeros((0, 6))
        else:
            s_out, history = 0.0, 0.0
            pulses = self.pulse_rows(kind, v["tau_act_s"], v["tau_rel_s"], v["lag_s"])
        after_history = history != 0.0
        if after_history:
            t, later, shift, r0 = self._t_hist, self._hist_later, self._shift, 1.0
        else:
            t, later, shift, r0 = self.t, self._rest_later, 0, 0.0
        g = np.array([self.L, self.l0, 1.0, tau, ell, 0.0, s_out, history, ceta, 0.0, 0.0])
        out = compiled().bar_solve(g, pulses, t, later, self.probe, self._xp, self._shp, False,
                                   False, self.tol, self.max_modes, True)  # fmt: skip
        n, worst, a, ia, sig0, isig0 = out[4], out[5], out[6], out[7], out[10], out[11]
        P = ((tau * (a - r0 * a[:1]) + ia) / ceta)[shift:]
        alpha = (s_out * (t + tau * (1.0 - r0)) / ceta)[shift:]
        beta = ((tau * (sig0 - r0 * sig0[:1]) + isig0) / ceta)[shift:]
        at0 = self._rest_at0 if not after_history else np.zeros(self.t.size, bool)
        k = (np.arange(n, dtype=float) + 0.5) * math.pi / self.L
        return (k, P, alpha, beta, np.zeros(self.t.size), at0, 1.0, 1.0), worst
