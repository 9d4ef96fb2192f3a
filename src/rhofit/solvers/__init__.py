"""Solvers of the 1D active bar, all with one interface.

``exact`` solves every rheology of :mod:`rhofit.models.rheology` (the Maxwell bar with
:mod:`rhofit.solvers.exact`, the others with :mod:`rhofit.solvers.rheology`); the finite
elements and the seed's scheme solve the Maxwell bar only and refuse the others.

>>> import numpy as np
>>> from rhofit import MaxwellBar, StressProtocol, Pulse
>>> from rhofit.solvers import Request, simulate
>>> bar = MaxwellBar("glass", E_Pa=2300, eta_Pa_s=6.8e6, gamma_Pa_s_per_um2=3e4,
...                  L_um=30, l0_um=2.5)
>>> protocol = StressProtocol(500.0, (Pulse(300, 1200, 3000, 60, 120),))
>>> request = Request(t_s=[600.0, 1800.0], x_um=[5.0, 10.0])
>>> exact = simulate(bar, protocol, request, solver="exact")
>>> fe = simulate(bar, protocol, request, solver="fe-bdf2")
>>> bool(np.allclose(fe.displacement_um, exact.displacement_um, rtol=1e-3, atol=1e-4))
True
"""

from __future__ import annotations

from rhofit.models.bar import MaxwellBar
from rhofit.models.protocol import StressProtocol
from rhofit.solvers.base import NonFiniteSolutionError, Request, Solution, SolverOptions
from rhofit.solvers.exact import TruncationError, solve_exact
from rhofit.solvers.fe import solve_fe
from rhofit.solvers.rheology import AtRestField, RheologyField, at_rest, solve_rheology
from rhofit.solvers.seed import solve_seed

__all__ = [
    "SOLVERS",
    "NonFiniteSolutionError",
    "RheologyField",
    "AtRestField",
    "at_rest",
    "Request",
    "Solution",
    "SolverOptions",
    "TruncationError",
    "modal_field",
    "simulate",
]

SOLVERS = ("exact", "fe-bdf1", "fe-bdf2", "seed")


def simulate(
    bar: MaxwellBar,
    protocol: StressProtocol,
    request: Request,
    solver: str = "fe-bdf2",
    options: SolverOptions | None = None,
) -> Solution:
    """Solve the 1D active bar with one of :data:`SOLVERS`.

    ``bar``: a :class:`~rhofit.models.bar.MaxwellBar` or any bar of
    :mod:`rhofit.models.rheology`; only ``exact`` solves rheologies other than Maxwell.
    """
    if solver == "exact":
        if getattr(bar, "rheology", "maxwell") != "maxwell":
            return solve_rheology(bar, protocol, request, options)
        return solve_exact(bar, protocol, request, options)
    if solver == "fe-bdf1":
        return solve_fe(bar, protocol, request, options, order=1)
    if solver == "fe-bdf2":
        return solve_fe(bar, protocol, request, options, order=2)
    if solver == "seed":
        return solve_seed(bar, protocol, request, options)
    msg = f"solver must be one of {', '.join(SOLVERS)}; got {solver!r}"
    raise ValueError(msg)


def modal_field(bar, protocol: StressProtocol, t_s, probe_x_um, options=None):
    """The exact solution at fixed times as a field of material points, any rheology.

    :class:`~rhofit.solvers.fields.ModalField` for the Maxwell bar,
    :class:`~rhofit.solvers.rheology.RheologyField` otherwise (the same interface), or
    :class:`~rhofit.solvers.rheology.AtRestField` (0 exactly) for a solid under a constant
    stress borne for ever (:func:`~rhofit.solvers.rheology.at_rest`). The
    displacement is linear in the stresses: a field of ``StressProtocol(1.0, ...)`` is the
    unit response to sigma_out, one with unit pulses that to sigma_act (as the kymograph fit
    builds them), for every rheology.
    """
    from rhofit.solvers.fields import ModalField

    if getattr(bar, "rheology", "maxwell") == "maxwell":
        return ModalField(bar, protocol, t_s, probe_x_um, options)
    if at_rest(bar, protocol):  # a solid after an infinite history of a constant stress
        return AtRestField(bar, protocol, t_s)
    return RheologyField(bar, protocol, t_s, probe_x_um, options)
