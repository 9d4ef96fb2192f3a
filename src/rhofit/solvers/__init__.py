"""Solvers of the 1D active Maxwell bar, all with one interface.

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
from rhofit.solvers.seed import solve_seed

__all__ = [
    "SOLVERS",
    "NonFiniteSolutionError",
    "Request",
    "Solution",
    "SolverOptions",
    "TruncationError",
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
    """Solve the 1D active Maxwell bar with one of :data:`SOLVERS`."""
    if solver == "exact":
        return solve_exact(bar, protocol, request, options)
    if solver == "fe-bdf1":
        return solve_fe(bar, protocol, request, options, order=1)
    if solver == "fe-bdf2":
        return solve_fe(bar, protocol, request, options, order=2)
    if solver == "seed":
        return solve_seed(bar, protocol, request, options)
    msg = f"solver must be one of {', '.join(SOLVERS)}; got {solver!r}"
    raise ValueError(msg)
