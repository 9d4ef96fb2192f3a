"""Verification problems: the two observables of the seed, stiff and extreme cases.

* :func:`kymograph_problem`: glass scene, 3T3-like parameters of the seed, one 900 s pulse,
  10 material paths x 13 marked points (the seed's kymograph marking).
* :func:`strain_energy_problem`: substrate scene, three pulses, a trace of 360 samples.
* :func:`stiff_cases`: each problem pushed to an extreme (τ ≪ Δt, τ ≫ record, ℓ ≪ h, ℓ ≫ L,
  l_p ≪ h, l_p ≫ L, step-like activation, the σ_out step at t = 0, stresses 1 Pa … 1 MPa),
  for the Maxwell bar or, with ``rheology``, the same cases for another rheology
  (:func:`as_rheology`: the problem's bar with that rheology's added elements).

The observable of a problem is the displacement of the marked points (glass) or the strain
energy (substrate); errors are relative to the largest magnitude of the exact observable.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from rhofit.models.bar import MaxwellBar
from rhofit.models.protocol import Pulse, StressProtocol
from rhofit.models.rheology import make_bar
from rhofit.solvers import NonFiniteSolutionError, Request, Solution, SolverOptions, simulate

__all__ = [
    "Problem",
    "kymograph_problem",
    "strain_energy_problem",
    "stiff_cases",
    "as_rheology",
    "RHEOLOGY_TIMES",
    "observable",
    "relative_error",
    "timed",
    "fastest",
    "TIMING_BUDGET_S",
]

#: 3T3 glass fit of the seed (E_c, eta_c, gamma_c with gamma in Pa s/um^2, see docs/model.md)
SEED_GLASS = dict(E_Pa=2300.0, eta_Pa_s=6.8e6, gamma_Pa_s_per_um2=3e4)
#: strain-energy fit: Maxwell time of 5454 s (seed, Suppl. Note Table 2), l_p = 13.6 um
SEED_SUBSTRATE = dict(E_Pa=2300.0, eta_Pa_s=2300.0 * 5454.0, lp_um=13.6)

T = TypeVar("T")
#: a solution is timed ``repeats`` times (the minimum is kept), but no more once its
#: solves have taken this long (s): the slow ones are timed once or twice
TIMING_BUDGET_S = 1.0


@dataclass(frozen=True)
class Problem:
    """A bar, a protocol and what to observe."""

    name: str
    bar: MaxwellBar
    protocol: StressProtocol
    request: Request
    note: str = ""

    @property
    def rheology(self) -> str:
        return getattr(self.bar, "rheology", "maxwell")

    @property
    def observable(self) -> str:
        return "strain_energy_pJ" if self.request.strain_energy else "displacement_um"


def kymograph_problem(n_paths: int = 10, n_points: int = 13) -> Problem:
    """Glass scene of the seed's kymographs: activation 5 µm wide, on for 900 s."""
    bar = MaxwellBar("glass", L_um=30.0, l0_um=2.5, **SEED_GLASS)
    prot = StressProtocol(300.0, (Pulse(300.0, 1200.0, 3000.0, 60.0, 120.0, 150.0),))
    half = n_paths // 2
    x = np.linspace(4.0, 22.0, half)
    x = np.concatenate([-x[::-1], x])[:n_paths]
    t = np.linspace(0.0, 2400.0, n_points)
    return Problem("kymograph", bar, prot, Request(t_s=t, x_um=x), "10 paths x 13 points")


def strain_energy_problem(n_samples: int = 360) -> Problem:
    """Substrate scene with three successive pulses (seed Fig. 2f), sampled every 10 s."""
    bar = MaxwellBar("substrate", L_um=25.0, l0_um=5.0, width_um=20.0, **SEED_SUBSTRATE)
    pulses = (
        Pulse(300.0, 600.0, 4000.0, 60.0, 150.0),
        Pulse(1500.0, 1800.0, 3500.0, 50.0, 200.0),
        Pulse(2700.0, 3000.0, 3000.0, 80.0, 250.0),
    )
    prot = StressProtocol(2000.0, pulses)
    t = np.linspace(10.0, 3600.0, n_samples)
    return Problem("strain_energy", bar, prot, Request(t_s=t, strain_energy=True), "3 pulses")


def _with(problem: Problem, name: str, note: str, bar=None, protocol=None, request=None):
    return Problem(
        name,
        bar or problem.bar,
        protocol or problem.protocol,
        request or problem.request,
        note,
    )


def _scale_stresses(prot: StressProtocol, k: float) -> StressProtocol:
    pulses = tuple(
        dataclasses.replace(p, sigma_act_Pa=p.sigma_act_Pa * k, sigma_rel_Pa=p.sigma_rel_Pa * k)
        for p in prot.pulses
    )
    return StressProtocol(prot.sigma_out_Pa * k, pulses)


def _fast_pulses(prot: StressProtocol, tau: float) -> StressProtocol:
    pulses = tuple(dataclasses.replace(p, tau_act_s=tau, tau_rel_s=tau) for p in prot.pulses)
    return StressProtocol(prot.sigma_out_Pa, pulses)


#: the added elements of each rheology relative to the Maxwell bar (E, eta): Kelvin-Voigt
#: retardation time, SLS parallel spring as a fraction of E, Burgers' Kelvin-Voigt element
RHEOLOGY_TIMES = {"kelvin_voigt_s": 300.0, "sls_E_inf": 0.2, "burgers_E2": 0.5, "burgers_s": 300.0}


def as_rheology(bar: MaxwellBar, rheology: str):
    """The Maxwell ``bar`` as a bar of ``rheology`` with the same scene and geometry.

    elastic: E; kelvin_voigt: E and eta = E x 300 s; sls: the Maxwell element and
    E_inf = 0.2 E; burgers: the Maxwell element in series with E2 = 0.5 E,
    eta2 = E2 x 300 s (:data:`RHEOLOGY_TIMES`). The springs keep their kN.
    """
    if rheology == "maxwell":
        return bar
    f = {k.name: getattr(bar, k.name) for k in dataclasses.fields(bar)}
    if bar.has_springs:
        f["kN_Pa_per_um2"], f["lp_um"] = bar.kN, None
    scene, E = f.pop("scene"), bar.E_Pa
    r = RHEOLOGY_TIMES
    if rheology == "elastic":
        f.pop("eta_Pa_s")
    elif rheology == "kelvin_voigt":
        f["eta_Pa_s"] = E * r["kelvin_voigt_s"]
    elif rheology == "sls":
        f["E_inf_Pa"] = r["sls_E_inf"] * E
    elif rheology == "burgers":
        f["E2_Pa"] = r["burgers_E2"] * E
        f["eta2_Pa_s"] = f["E2_Pa"] * r["burgers_s"]
    return make_bar(rheology, scene, **f)


def stiff_cases(rheology: str = "maxwell") -> list[Problem]:
    """The extreme cases of the verification report, on both observables.

    ``rheology``: the same cases for the bar of another rheology (:func:`as_rheology`);
    the E and eta of a case scale those of that bar.
    """
    k, s = kymograph_problem(), strain_energy_problem()
    if rheology != "maxwell":
        k = dataclasses.replace(k, bar=as_rheology(k.bar, rheology))
        s = dataclasses.replace(s, bar=as_rheology(s.bar, rheology))
    kb, sb = k.bar, s.bar
    out = [
        _with(k, "kymograph", "baseline (3T3 glass fit)"),
        _with(s, "strain_energy", "baseline (strain-energy fit)"),
    ]
    for p, b in ((k, kb), (s, sb)):
        tag = p.name
        out += [
            _with(
                p,
                f"{tag}/viscous",
                "tau << dt: E x 1e4 (tau = 0.3-0.5 s)",
                bar=dataclasses.replace(b, E_Pa=b.E_Pa * 1e4),
            ),
            _with(
                p,
                f"{tag}/elastic",
                "tau >> record: eta x 1e4",
                bar=dataclasses.replace(b, eta_Pa_s=b.eta_Pa_s * 1e4)
                if hasattr(b, "eta_Pa_s")
                else b,
            ),
            _with(
                p,
                f"{tag}/step",
                "tau_act, tau_rel = 0.01 s << dt (step-like activation)",
                protocol=_fast_pulses(p.protocol, 0.01),
            ),
            _with(
                p,
                f"{tag}/1Pa",
                "stresses scaled to ~1 Pa",
                protocol=_scale_stresses(p.protocol, 1.0 / 3000.0),
            ),
            _with(
                p,
                f"{tag}/1MPa",
                "stresses scaled to ~1 MPa",
                protocol=_scale_stresses(p.protocol, 1e6 / 3000.0),
            ),
        ]
    out += [
        _with(
            k,
            "kymograph/ell<<h",
            "gamma x 1.25e5: ell = 0.1 um; points in the layers",
            bar=dataclasses.replace(kb, gamma_Pa_s_per_um2=kb.gamma_Pa_s_per_um2 * 1.25e5),
            request=Request(
                t_s=k.request.t_s, x_um=np.array([2.55, 2.6, 2.7, 2.9, 29.6, 29.8, 29.9, 29.95])
            ),
        ),
        _with(
            k,
            "kymograph/ell>>L",
            "gamma x 1e-4: ell = 3500 um",
            bar=dataclasses.replace(kb, gamma_Pa_s_per_um2=kb.gamma_Pa_s_per_um2 * 1e-4),
        ),
        _with(
            s,
            "strain_energy/lp<<h",
            "lp = 0.01 um",
            bar=dataclasses.replace(sb, lp_um=0.01, kN_Pa_per_um2=None),
        ),
        _with(
            s,
            "strain_energy/lp>>L",
            "lp = 1000 um",
            bar=dataclasses.replace(sb, lp_um=1e3, kN_Pa_per_um2=None),
        ),
        _with(
            k,
            "kymograph/t0-step",
            "sigma_out step at t = 0, paths at t = 1 ... 60 s",
            request=Request(t_s=np.array([1.0, 3.0, 10.0, 30.0, 60.0]), x_um=k.request.x_um),
        ),
        _with(
            s,
            "strain_energy/t0-step",
            "sigma_out step at t = 0, energy at t = 1 ... 60 s",
            request=Request(t_s=np.array([1.0, 3.0, 10.0, 30.0, 60.0]), strain_energy=True),
        ),
    ]
    return out


def observable(problem: Problem, sol: Solution) -> np.ndarray:
    return getattr(sol, problem.observable)


def relative_error(problem: Problem, sol: Solution, ref: Solution) -> float:
    a, b = observable(problem, sol), observable(problem, ref)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def fastest(run: Callable[[], T], repeats: int, budget_s: float = math.inf) -> tuple[T, float]:
    """Call ``run`` up to ``repeats`` times, and no more once the calls have taken
    ``budget_s`` together (at least once; a slow call is timed fewer times, the machine's
    noise being a smaller share of it); (the last result, the fastest wall time in s)."""
    best, spent, out = math.inf, 0.0, None
    for i in range(repeats):
        if i and spent >= budget_s:
            break
        t0 = time.perf_counter()
        out = run()
        took = time.perf_counter() - t0
        best, spent = min(best, took), spent + took
    return out, best


def timed(
    problem: Problem,
    solver: str,
    options: SolverOptions | None = None,
    repeats: int = 3,
    budget_s: float = math.inf,
) -> tuple[Solution | None, float, str]:
    """Solve as :func:`fastest` calls; (solution, minimum wall time in s, failure message or
    "", with the time to the failure)."""
    t0 = time.perf_counter()
    try:
        with np.errstate(all="ignore"):
            sol, best = fastest(
                lambda: simulate(problem.bar, problem.protocol, problem.request, solver, options),
                repeats,
                budget_s,
            )
    except (NonFiniteSolutionError, FloatingPointError, np.linalg.LinAlgError) as exc:
        return None, time.perf_counter() - t0, str(exc)
    return sol, best, ""
