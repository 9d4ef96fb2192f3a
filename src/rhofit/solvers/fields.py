r"""The modal solution at fixed times as a field of material points (the fits' unit
responses): :class:`ModalField`, and :class:`SteadyFlowField`, the glass bar's steady flow
in closed form.

The coefficients of :mod:`rhofit.solvers.exact`'s series depend on the parameters and the
times only; once known (truncated by that module's rule on probe points), the displacement
and strain at new points cost a small matrix product each.
"""

from __future__ import annotations

import types

import numpy as np

from rhofit.models.bar import MaxwellBar
from rhofit.models.protocol import StressProtocol
from rhofit.solvers.base import Request, SolverOptions, check_history, field_request
from rhofit.solvers.elastic import ElasticShapes
from rhofit.solvers.exact import _at_rest_start, _check_truncation, _converge, _with_start
from rhofit.solvers.kernel import bar_solve
from rhofit.solvers.modal import sin_over_k
from rhofit.solvers.transfer import wavenumbers

__all__ = ["ModalField", "SteadyFlowField"]


class ModalField:
    """One modal solution at fixed times, evaluated at any material points.

    The coefficients depend on the parameters and the times only, so once they are known
    (truncated by the rule of this module on ``probe_x``), the displacement
    :math:`u(X, t)` and the strain :math:`\\partial_X u` at new points cost one small
    matrix product each. Used by the kymograph fit, which solves for each path's reference
    position X.

    .. math::

        c\\eta\\,\\partial_X u = \\tau(\\Sigma - \\sigma_m) + \\int_0^t (\\Sigma - \\sigma_m)\\,dt'
    """

    def __init__(
        self,
        bar: MaxwellBar,
        protocol: StressProtocol,
        t_s: np.ndarray,
        probe_x_um: np.ndarray,
        options: SolverOptions | None = None,
    ) -> None:
        options = options or SolverOptions()
        self.t, request = field_request("ModalField", bar, t_s, probe_x_um)
        check_history(bar, protocol)
        self.bar, self.protocol = bar, protocol
        t_all, self._shift = _with_start(protocol, self.t)
        if options.kernel:
            a, ia, sig0, isig0 = self._compiled(t_all, request.x_um, options)
        else:
            a, ia, sig0, isig0 = self._numpy(t_all, request, options)
        # c eta u = tau (S - M - ref) + (IS - IM) with S = a sk, IS = ia sk, M = sigma_out x
        # + sigma_0 min(x, l0), IM = sigma_out t x + int sigma_0 min(x, l0), and ref the row
        # at t = 0 after a history (r0 = 1) or 0 from rest (r0 = 0); so, formed once here,
        #   c eta u = P sk - alpha x - beta min(x, l0)  (+ G w_int(x) with springs),
        #   c eta e = P ck - alpha - beta H(l0 - x)     (+ G w(x)),
        # P = tau (a - r0 a_0) + ia, alpha = sigma_out (t + tau (1 - r0)),
        # beta = tau (sigma_0 - r0 sigma_0(0)) + int sigma_0, G likewise of the closed form
        tau = bar.tau_s
        r0 = 0.0 if protocol.starts_at_rest else 1.0
        ceta, keep = bar.c * bar.eta_Pa_s, slice(self._shift, None)
        t = t_all[:, None]
        self._P = ((tau * (a - r0 * a[:1]) + ia) / ceta)[keep]
        self._alpha = (protocol.sigma_out_Pa * (t + tau * (1.0 - r0)) / ceta)[keep]
        sig0, isig0 = sig0[:, None], isig0[:, None]
        self._beta = ((tau * (sig0 - r0 * sig0[:1]) + isig0) / ceta)[keep]
        el = self._el
        self._G = None if el is None else ((tau * (el.g - r0 * el.g[:1]) + el.ig) / ceta)[keep]
        at0 = _at_rest_start(bar, protocol, t_all)[keep]
        self._at0 = at0 if at0.any() else None

    def _numpy(self, t_all: np.ndarray, request: Request, options: SolverOptions) -> tuple:
        """a_n and their integrals over all modes, (n_t, N) each (the elastic part taken
        out), and sigma_0 with its integral at ``t_all``: the NumPy path."""
        res = _converge(self.bar, self.protocol, request, t_all, options, keep=True)
        self.modes = res.n
        self.estimated_error = res.worst
        self._el = res.elastic
        a, ia, k = [], [], []
        for modes, coef, cols in res.chunks:
            ac, iac = coef["a"][:, cols], coef["Ia"][:, cols]
            if self._el is not None:
                ac = ac - self._el.coefficients(modes, cols, "g")
                iac = iac - self._el.coefficients(modes, cols, "ig")
            a.append(ac)
            ia.append(iac)
            k.append(modes.k[cols])
        self._k = np.concatenate(k)
        return np.hstack(a), np.hstack(ia), res.tl.sig0, res.tl.isig0

    def _compiled(self, t_all: np.ndarray, x_um: np.ndarray, options: SolverOptions) -> tuple:
        """What :meth:`_numpy` gives, from the compiled kernel."""
        bar, protocol = self.bar, self.protocol
        later = ~_at_rest_start(bar, protocol, t_all)
        empty = np.empty(0)
        _, _, _, _, n, worst, a, ia, g, ig, sig0, isig0 = bar_solve(
            bar, protocol, t_all, later, np.abs(x_um), empty, False, False, options.tol,
            options.max_modes, keep=True,
        )  # fmt: skip
        _check_truncation(n, worst, options)
        self.modes, self.estimated_error, self._el = n, worst, None
        if bar.has_springs:
            shapes = ElasticShapes.of(bar.L_um, bar.l0_um, bar.penetration_length_um, bar.end)
            self._el = types.SimpleNamespace(g=g, ig=ig, shapes=shapes)
        self._k = wavenumbers(bar.L_um, bar.l0_um, bar.end, 0, n)[0]
        return a, ia, sig0, isig0

    def kernel_arrays(self) -> tuple:
        r"""The field as the compiled kymograph kernel takes it
        (:mod:`rhofit.fit.kernel_kymograph`): the wave numbers k (N,), and over the times P
        (n_t, N), alpha, beta, the steady flow's weight w (0 here) and the rows at rest at
        t = 0, with the steady flow's ell and :math:`1 + e^{-2L/\ell}` (unused here):
        :math:`u = P\,\sin(kX)/k - \alpha X - \beta\min(X, l_0)` for X >= 0 (the form
        :meth:`displacement_and_strain` evaluates). Bars without substrate springs only."""
        if self._G is not None:
            raise ValueError("kernel_arrays: a bar with substrate springs has a closed-form part")
        nt = self._P.shape[0]
        at0 = self._at0 if self._at0 is not None else np.zeros(nt, dtype=bool)
        return (self._k, self._P, self._alpha[:, 0], self._beta[:, 0], np.zeros(nt), at0,
                1.0, 1.0)  # fmt: skip

    def _check_x(self, x_um) -> np.ndarray:
        x_um = np.asarray(x_um, dtype=float)
        if x_um.size and np.abs(x_um).max() > self.bar.L_um * (1 + 1e-12):
            msg = f"material points must lie in [-L_um, L_um] = +-{self.bar.L_um:g} um"
            raise ValueError(msg)
        return x_um

    def displacement(self, x_um: np.ndarray) -> np.ndarray:
        """u(X, t), shape (n_t, n_x), X signed."""
        return self.displacement_and_strain(x_um, strain=False)[0]

    def strain(self, x_um: np.ndarray) -> np.ndarray:
        """:math:`\\partial_X u(X, t)`, shape (n_t, n_x) (even in X)."""
        return self.displacement_and_strain(x_um)[1]

    def trig(self, x_um: np.ndarray, n_modes: int | None = None) -> tuple:
        """sin(k_n |X|)/k_n and cos(k_n |X|) for the first ``n_modes`` modes (default: all).

        Fields of the same bar share their wave numbers; pass the result of the field with
        the most modes to :meth:`displacement_and_strain` of the others.
        """
        x_um = self._check_x(x_um)
        xs = np.abs(x_um)
        n = n_modes or self._k.size
        k = self._k[:n] if n <= self._k.size else self._wavenumbers(n)
        kx = k[:, None] * xs[None, :]
        return x_um, sin_over_k(k, xs, kx), np.cos(kx)

    def _wavenumbers(self, n: int) -> np.ndarray:
        idx = np.arange(n, dtype=float)
        shift = 0.5 if self.bar.end == "free" else 0.0
        return (idx + shift) * np.pi / self.bar.L_um

    def displacement_and_strain(
        self, x_um: np.ndarray, strain: bool = True, trig: tuple | None = None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """u(X, t) and (with ``strain``) its derivative in X, each (n_t, n_x).

        ``trig``: the result of :meth:`trig` at the same X for at least as many modes.
        """
        x_um, sk, ck = trig if trig is not None else self.trig(x_um)
        xs = np.abs(x_um)
        nk = self._k.size
        l0 = self.bar.l0_um
        u = self._P @ sk[:nk] - self._alpha * xs[None, :] - self._beta * np.minimum(xs, l0)[None, :]
        if self._G is not None:
            u += self._G @ self._el.shapes.integral(xs)
        if self._at0 is not None:
            u[self._at0] = 0.0
        u *= np.where(x_um < 0, -1.0, 1.0)[None, :]
        if not strain:
            return u, None
        e = self._P @ ck[:nk] - self._alpha - self._beta * (xs < l0)[None, :]
        if self._G is not None:
            e += self._G @ self._el.shapes.value(xs)
        if self._at0 is not None:
            e[self._at0] = 0.0
        return u, e


class SteadyFlowField:
    r"""The steady flow of a Maxwell bar on glass under its background stress alone.

    After an infinite history of :math:`\sigma_{out}` (``history_s = inf``, no pulses) the
    glass bar (seed eq. 1.3, 1.5, 1.6 and 1.7 with :math:`\sigma_m = \sigma_{out}` on the
    whole bar) is in its steady state: the stress no longer changes, so eq. 1.6 leaves
    :math:`(\lambda + 2\mu)\eta\,\partial_{xx}v = \partial_x(\Sigma - \sigma_{out})` and
    eq. 1.3 :math:`\partial_x\Sigma = \gamma v`. With a free end (:math:`\Sigma(L) = 0`) and
    the symmetry :math:`\partial_x\Sigma(0) = 0` the solution is

    .. math::

        \Sigma = \sigma_{out}\Bigl(1 - \frac{\cosh(x/\ell)}{\cosh(L/\ell)}\Bigr), \qquad
        v = \frac{\partial_x\Sigma}{\gamma}
          = -\frac{\sigma_{out}}{\gamma\ell}\,\frac{\sinh(x/\ell)}{\cosh(L/\ell)},

    and since the record's start :math:`u(X, t) = t\,v(X)`, :math:`\partial_X u = t\,v'(X)`:
    the limit that the modal series of :class:`ModalField` reaches, summed in closed form
    (exact: no modes, no truncation). The interface of :class:`ModalField`.
    """

    modes = 0
    estimated_error = 0.0

    def __init__(self, bar: MaxwellBar, protocol: StressProtocol, t_s: np.ndarray) -> None:
        if not self.applies(bar, protocol):
            msg = (
                "SteadyFlowField: needs a Maxwell bar on glass with a free end under its "
                "background stress alone, after an infinite history"
            )
            raise ValueError(msg)
        self.bar, self.protocol = bar, protocol
        self.t = np.asarray(t_s, dtype=float)
        if (np.diff(self.t) <= 0).any():
            raise ValueError("SteadyFlowField needs strictly increasing times")
        self._ell = bar.ell_um
        self._v = -protocol.sigma_out_Pa / (bar.gamma_Pa_s_per_um2 * self._ell)
        self._cosh_L = 1.0 + np.exp(-2.0 * bar.L_um / self._ell)  # 2 cosh(L/ell) e^(-L/ell)

    @staticmethod
    def applies(bar, protocol: StressProtocol) -> bool:
        """Is the field of ``bar`` under ``protocol`` this steady flow?"""
        return (
            getattr(bar, "rheology", None) == "maxwell"
            and bar.scene == "glass"
            and bar.end == "free"
            and not protocol.pulses
            and np.isinf(protocol.history_s)
        )

    _check_x = ModalField._check_x  # points within the bar

    def kernel_arrays(self) -> tuple:
        """The field as :meth:`ModalField.kernel_arrays` gives it: no modes, the steady
        flow's weight :math:`t v` at each time, its ell and :math:`1 + e^{-2L/\\ell}`."""
        nt = self.t.size
        zero = np.zeros(nt)
        return (np.zeros(0), np.zeros((nt, 0)), zero, zero, self.t * self._v,
                np.zeros(nt, dtype=bool), self._ell, float(self._cosh_L))  # fmt: skip

    def trig(self, x_um: np.ndarray, n_modes: int | None = None) -> tuple:
        """No modes: the points alone (the interface of :meth:`ModalField.trig`)."""
        x_um = self._check_x(x_um)
        empty = np.zeros((0, x_um.size))
        return x_um, empty, empty

    # u(X, t) and its derivative in X alone, as ModalField's
    displacement, strain = ModalField.displacement, ModalField.strain

    def displacement_and_strain(
        self, x_um: np.ndarray, strain: bool = True, trig: tuple | None = None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """u(X, t) and (with ``strain``) its derivative in X, each (n_t, n_x).

        sinh(X/ell)/cosh(L/ell) and cosh(X/ell)/cosh(L/ell) are written with exponentials
        of arguments <= 0, so that no ratio of two large numbers is formed when L >> ell.
        """
        x_um = trig[0] if trig is not None else self._check_x(x_um)
        ell, L = self._ell, self.bar.L_um
        xs = np.abs(x_um)
        near = np.exp((xs - L) / ell) / self._cosh_L
        back = -2.0 * xs / ell  # the exponent of the image term e^(-|x|/ell) / e^(|x|/ell)
        t = self.t[:, None]
        sinh = np.where(x_um < 0, -1.0, 1.0) * near * -np.expm1(back)
        u = t * (self._v * sinh)[None, :]
        if not strain:
            return u, None
        return u, t * (self._v / ell * near * (1.0 + np.exp(back)))[None, :]
