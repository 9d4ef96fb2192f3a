"""Parameter sets used across the tests (3T3-like values of the seed)."""

from __future__ import annotations

from rhofit import MaxwellBar, Pulse, StressProtocol

GLASS = dict(E_Pa=2300.0, eta_Pa_s=6.8e6, gamma_Pa_s_per_um2=3e4, L_um=30.0, l0_um=2.5)
SUBSTRATE = dict(E_Pa=2300.0, eta_Pa_s=1.25e7, lp_um=13.6, width_um=20.0, L_um=25.0, l0_um=5.0)
FULL = dict(
    E_Pa=2300.0,
    eta_Pa_s=6.8e6,
    gamma_Pa_s_per_um2=3e4,
    lp_um=13.6,
    width_um=20.0,
    L_um=25.0,
    l0_um=5.0,
)


def bar(scene: str, end: str = "free", **over) -> MaxwellBar:
    base = {"glass": GLASS, "substrate": SUBSTRATE, "full": FULL}[scene]
    return MaxwellBar(scene, **{**base, **over}, end=end)


def protocol(sigma_out: float = 500.0, two: bool = True) -> StressProtocol:
    pulses = [Pulse(300.0, 1200.0, 3000.0, 60.0, 120.0, 200.0)]
    if two:
        pulses.append(Pulse(1500.0, 1800.0, 2000.0, 30.0, 100.0))
    return StressProtocol(sigma_out, tuple(pulses))
