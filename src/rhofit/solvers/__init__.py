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
    "warm_kernels",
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


def warm_kernels() -> None:
    """Compile the numba kernels of ``exact`` (or load them from their disk cache): one tiny
    solve of each entry point, so that later processes, run in parallel, load them."""
    import numpy as np

    from rhofit.models.protocol import Pulse
    from rhofit.models.rheology import make_bar
    from rhofit.solvers.fields import ModalField
    from rhofit.solvers.gram import EnergyGram
    from rhofit.solvers.rheology import RheologyField

    prot = StressProtocol(100.0, (Pulse(10.0, 20.0, 100.0, 5.0, 5.0),))
    t = np.array([5.0, 30.0])
    glass = MaxwellBar("glass", E_Pa=1e3, eta_Pa_s=1e5, gamma_Pa_s_per_um2=1e3, L_um=20.0,
                       l0_um=2.0)  # fmt: skip
    springs = MaxwellBar("substrate", E_Pa=1e3, eta_Pa_s=1e5, kN_Pa_per_um2=1e2, L_um=20.0,
                         l0_um=2.0, width_um=10.0)  # fmt: skip
    fast = SolverOptions(tol=1e-3, strict=False, max_modes=64)
    for bar in (glass, springs):
        req = Request(t_s=t, x_um=[3.0], profile_x_um=[1.0], velocity=True,
                      strain_energy=bar.has_springs)  # fmt: skip
        simulate(bar, prot, req, "exact", fast)
        ModalField(bar, prot, t, np.array([3.0]), fast)
    EnergyGram(springs, prot, t)
    sls = make_bar("sls", "glass", E_Pa=1e3, eta_Pa_s=1e5, E_inf_Pa=1e2,
                   gamma_Pa_s_per_um2=1e3, L_um=20.0, l0_um=2.0)  # fmt: skip
    simulate(sls, prot, Request(t_s=t, x_um=[3.0], profile_x_um=[1.0], velocity=True),
             "exact", fast)  # fmt: skip
    RheologyField(sls, prot, t, np.array([3.0]), fast)
