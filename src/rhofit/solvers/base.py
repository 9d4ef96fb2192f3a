r"""What every solver takes and gives: the request, the options and the solution.

All solvers evaluate the same observables of the 1D active Maxwell bar
(:mod:`rhofit.models.bar`): displacement :math:`u(X, t)` of material points X (signed, measured
from the centre of the activation region), material paths :math:`X + u(X, t)`, flow velocity
:math:`\dot u(X, t)`, stress profiles :math:`\Sigma(x, t)` and the strain energy
:math:`W(t)` in pJ. The displacement is computed from the integrated Maxwell law

.. math::

    c\eta\,\partial_x u = \tau(\Sigma - \sigma_m) + \int_0^t (\Sigma - \sigma_m)\,dt' ,

so :math:`u(X) = [\tau (S - M) + \int_0^t (S - M)]/(c\eta)` with
:math:`S = \int_0^X \Sigma\,dx` and :math:`M = \int_0^X \sigma_m\,dx` (closed form); it holds in
every scene and needs no derivative of :math:`\Sigma`.

With a history (``StressProtocol.history_s`` > 0) the bar is not at rest at t = 0; the
displacement is then counted from the record's start, the state just before t = 0,

.. math::

    c\eta\,[u(X, t) - u(X, 0)] = \tau\,[(S - M)(t) - (S - M)(0)] + \int_0^t (S - M)\,dt',

which for no history (the seed's start from rest, :math:`S = M = 0` before t = 0) is the
formula above.

At a break point of the protocol the velocity is the left derivative, the limit from before
(on glass the velocity is continuous in time; with substrate springs it jumps with the motor
stress rate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rhofit.models._checks import require_positive
from rhofit.models.bar import MaxwellBar
from rhofit.models.protocol import StressProtocol

__all__ = [
    "Request",
    "Solution",
    "SolverOptions",
    "NonFiniteSolutionError",
    "motor_stress_integrals",
    "check_history",
    "field_request",
    "require_maxwell",
    "solution_from",
]


class NonFiniteSolutionError(FloatingPointError):
    """A solver produced NaN or infinity."""


def _array(name: str, value: object, *, allow_empty: bool = True) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float)).ravel()
    if arr.size == 0 and not allow_empty:
        msg = f"{name} must not be empty"
        raise ValueError(msg)
    if not np.isfinite(arr).all():
        bad = arr[~np.isfinite(arr)][0]
        msg = f"{name} must be finite, got {bad!r}"
        raise ValueError(msg)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Request:
    """What to compute.

    ``t_s``: output times (s, >= 0; t = 0 means 0+, just after the background stress is on).
    ``x_um``: material points X (µm, signed, |X| <= L) for displacement and velocity.
    ``profile_x_um``: positions for stress profiles. ``velocity`` and ``strain_energy`` switch
    those observables on; a scene computes only what is asked.
    """

    t_s: np.ndarray
    x_um: np.ndarray = field(default_factory=lambda: np.empty(0))
    profile_x_um: np.ndarray = field(default_factory=lambda: np.empty(0))
    velocity: bool = False
    strain_energy: bool = False

    def __post_init__(self) -> None:
        t = _array("t_s", self.t_s, allow_empty=False)
        if (t < 0).any():
            msg = f"t_s must be >= 0 (the model starts at t = 0), got {t.min():g}"
            raise ValueError(msg)
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "x_um", _array("x_um", self.x_um))
        object.__setattr__(self, "profile_x_um", _array("profile_x_um", self.profile_x_um))
        if self.velocity and self.x_um.size == 0:
            msg = "velocity requested but no material points x_um given"
            raise ValueError(msg)

    def check_against(self, bar: MaxwellBar) -> None:
        for name in ("x_um", "profile_x_um"):
            arr = getattr(self, name)
            if arr.size and np.max(np.abs(arr)) > bar.L_um * (1 + 1e-12):
                msg = (
                    f"{name} must lie in [-L_um, L_um] = [-{bar.L_um:g}, {bar.L_um:g}] um, "
                    f"got {arr[np.argmax(np.abs(arr))]:g}"
                )
                raise ValueError(msg)
        if self.strain_energy and not bar.has_springs:
            msg = "strain energy requested in the glass scene, which has no substrate springs"
            raise ValueError(msg)

    @property
    def wants_u(self) -> bool:
        return self.x_um.size > 0


@dataclass(frozen=True)
class SolverOptions:
    """Resolution and accuracy options; ``None`` means the solver's documented default.

    ``n_elements``, ``dt_s``: finite elements and time step (``fe-bdf1``, ``fe-bdf2``,
    ``seed``). ``grade``: FE only; after each break point of the protocol the steps start small
    (resolving the fastest time constant) and grow geometrically by ``grade_ratio`` to ``dt_s``.
    ``tol``: ``exact`` only; the requested accuracy of every observable relative to its
    largest magnitude. ``max_modes``: ``exact`` only; the largest truncation it may use.
    ``strict``: ``exact`` only; if the tolerance is not reached within ``max_modes``, raise
    (True) or return the result of ``max_modes`` modes with its estimated error in
    ``info["estimated_error"]`` (False; the fits use it at extreme trial parameters).
    ``kernel``: ``exact`` only; solve with the compiled kernels (:mod:`rhofit.solvers.kernel`,
    every scene and rheology, the fits' fields and the strain energy's Gram matrix; True) or
    with the NumPy path, their test oracle (False).
    """

    n_elements: int | None = None
    dt_s: float | None = None
    grade: bool = True
    grade_ratio: float = 1.3
    tol: float = 1e-8
    max_modes: int = 1 << 18
    strict: bool = True
    kernel: bool = True

    def __post_init__(self) -> None:
        if self.n_elements is not None and (
            int(self.n_elements) != self.n_elements or self.n_elements < 2
        ):
            msg = f"n_elements must be an integer >= 2, got {self.n_elements!r}"
            raise ValueError(msg)
        if self.dt_s is not None:
            require_positive("dt_s", self.dt_s, "s")
        if not (math.isfinite(self.grade_ratio) and 1.0 < self.grade_ratio <= 2.0):
            msg = f"grade_ratio must be in (1, 2], got {self.grade_ratio!r}"
            raise ValueError(msg)
        if not (math.isfinite(self.tol) and 1e-14 <= self.tol < 1):
            msg = f"tol must be in [1e-14, 1), got {self.tol!r}"
            raise ValueError(msg)
        if int(self.max_modes) != self.max_modes or self.max_modes < 8:
            msg = f"max_modes must be an integer >= 8, got {self.max_modes!r}"
            raise ValueError(msg)


@dataclass(frozen=True, eq=False)
class Solution:
    """Observables on the requested times (rows) and points (columns).

    ``displacement_um`` and ``velocity_um_per_s``: shape (n_t, n_x), or None;
    ``stress_Pa``: (n_t, n_profile), or None; ``strain_energy_pJ``: (n_t,), or None.
    """

    solver: str
    t_s: np.ndarray
    x_um: np.ndarray
    profile_x_um: np.ndarray
    displacement_um: np.ndarray | None = None
    velocity_um_per_s: np.ndarray | None = None
    stress_Pa: np.ndarray | None = None
    strain_energy_pJ: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("displacement_um", "velocity_um_per_s", "stress_Pa", "strain_energy_pJ"):
            arr = getattr(self, name)
            if arr is None:
                continue
            if not np.isfinite(arr).all():
                idx = np.argwhere(~np.isfinite(arr))[0]
                t = self.t_s[idx[0]]
                msg = (
                    f"solver {self.solver!r} produced a non-finite {name} at t = {t:g} s "
                    f"({self.info.get('resolution', '')}); it is unstable or diverged here"
                )
                raise NonFiniteSolutionError(msg)


def solution_from(
    solver: str, request: Request, observables: dict[str, np.ndarray], info: dict
) -> Solution:
    """The :class:`Solution` of ``request`` from ``observables`` keyed ``u``, ``v``,
    ``stress`` and ``W`` (a missing key: not computed)."""
    return Solution(
        solver=solver,
        t_s=request.t_s,
        x_um=request.x_um,
        profile_x_um=request.profile_x_um,
        displacement_um=observables.get("u"),
        velocity_um_per_s=observables.get("v"),
        stress_Pa=observables.get("stress"),
        strain_energy_pJ=observables.get("W"),
        info=info,
    )


def motor_stress_integrals(
    protocol: StressProtocol,
    l0_um: float,
    x: np.ndarray,
    t: np.ndarray,
    left: bool = False,
    samples: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Closed forms on (t, x >= 0) of :math:`M = \int_0^x \sigma_m`, its time integral and rate.

    :math:`M(x,t) = \sigma_{out} x + \sigma_0(t) \min(x, l_0)` for :math:`t \ge 0`; the rate
    is the right derivative at break points, or the left one with ``left``. ``samples``:
    :math:`\sigma_0`, its integral and its rate at ``t`` if already known.
    """
    xin = np.minimum(x, l0_um)[None, :]
    t = np.asarray(t, dtype=float)
    if samples is None:
        samples = protocol.samples(t, left=left)
    sig0, isig0, dsig0 = (np.asarray(a)[:, None] for a in samples)
    s_out = protocol.sigma_out_Pa
    m = s_out * x[None, :] + sig0 * xin
    im = s_out * t[:, None] * x[None, :] + isig0 * xin
    mt = dsig0 * xin
    return m, im, mt


def field_request(kind: str, bar, t_s, probe_x_um) -> tuple[np.ndarray, Request]:
    """The times and the request of probe points of a field (``kind``: its class's name),
    refused naming it unless the times strictly increase and there is a probe point within
    the bar (the truncation rule judges the field's u there)."""
    t = np.asarray(t_s, dtype=float)
    if (np.diff(t) <= 0).any():
        msg = f"{kind} needs strictly increasing times"
        raise ValueError(msg)
    request = Request(t_s=t, x_um=probe_x_um)
    if not request.x_um.size:
        msg = f"{kind} needs at least one probe point (the truncation rule judges u there)"
        raise ValueError(msg)
    request.check_against(bar)
    return t, request


def check_history(bar: MaxwellBar, protocol: StressProtocol) -> None:
    r"""Refuse a history that has no state to start from.

    ``history_s = inf`` asks for the steady state of the background stress. On glass and in
    the full scene it exists (friction: :math:`\ell^2\Sigma_{xx} = \Sigma - \sigma_{out}`,
    e.g. :math:`\Sigma = \sigma_{out}(1 - \cosh(x/\ell)/\cosh(L/\ell))` with a free end).
    In the substrate scene there is none: a Maxwell fluid on springs creeps for ever, the stress
    tends to :math:`\sigma_{out}` with ever thinner layers at the free end and W grows like
    :math:`\sqrt{t/\tau}` (docs/model.md), so a finite history is needed.
    """
    if math.isinf(protocol.history_s) and not bar.has_friction:
        msg = (
            "history_s = inf asks for the steady state of the background stress, but the "
            f"{bar.scene} scene has none (a Maxwell fluid on springs creeps for ever: the "
            "strain energy keeps growing); give a finite history_s in s, e.g. the time the "
            "cell has been adhered before the record"
        )
        raise ValueError(msg)


def require_maxwell(bar, solver: str) -> None:
    """Refuse a bar of another rheology than Maxwell in a solver that only knows Maxwell."""
    rheology = getattr(bar, "rheology", "maxwell")
    if rheology != "maxwell":
        msg = (
            f"solver {solver!r} solves the Maxwell bar only, not the {rheology} bar; use "
            "solver='exact', which solves every rheology"
        )
        raise ValueError(msg)
