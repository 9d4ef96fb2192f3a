import math

import numpy as np
import pytest

from params import GLASS, SUBSTRATE
from rhofit import BanerjeeMarchetti, MaxwellBar, Pulse, StressProtocol, lame_factor


def test_lame_factor_of_the_seed():
    # lambda = nu / (1 - 2 nu) = 4.5 for nu = 0.45, plus 2 mu = 1
    assert lame_factor(0.45, 0.5) == pytest.approx(5.5, rel=1e-14)


@pytest.mark.parametrize("nu", [0.5, 0.7, -1.0, math.nan])
def test_lame_factor_rejects_poisson_ratio(nu):
    with pytest.raises(ValueError, match="nu"):
        lame_factor(nu, 0.5)


def test_banerjee_marchetti_default_gives_seed_penetration_length():
    assert BanerjeeMarchetti().penetration_length_um(2300.0) == pytest.approx(13.6, abs=1e-3)


def test_banerjee_marchetti_grows_like_sqrt_E():
    bm = BanerjeeMarchetti()
    assert bm.penetration_length_um(4 * 2300.0) == pytest.approx(
        2 * bm.penetration_length_um(2300.0), rel=1e-12
    )


def test_derived_lengths():
    bar = MaxwellBar("glass", **GLASS)
    assert bar.tau_s == pytest.approx(6.8e6 / 2300.0)
    assert bar.ell_um == pytest.approx(math.sqrt(5.5 * 6.8e6 / 3e4))
    assert bar.penetration_length_um == 0.0 and bar.kN == math.inf
    sub = MaxwellBar("substrate", **SUBSTRATE)
    assert sub.ell_um == 0.0
    assert sub.kN == pytest.approx(5.5 * 2300.0 / 13.6**2)
    same = MaxwellBar("substrate", **{**SUBSTRATE, "lp_um": None, "kN_Pa_per_um2": sub.kN})
    assert same.penetration_length_um == pytest.approx(13.6)
    assert sub.height_um == 1.0


@pytest.mark.parametrize(
    ("scene", "extra", "word"),
    [
        ("glass", {"lp_um": 10.0}, "lp_um is not a parameter of the glass scene"),
        ("glass", {"kN_Pa_per_um2": 10.0}, "kN_Pa_per_um2 is not a parameter of the glass"),
        ("glass", {"width_um": 10.0}, "width_um is not a parameter of the glass"),
        ("substrate", {"gamma_Pa_s_per_um2": 1.0}, "gamma_Pa_s_per_um2 is not a parameter"),
    ],
)
def test_a_parameter_the_scene_does_not_use_is_an_error(scene, extra, word):
    base = GLASS if scene == "glass" else SUBSTRATE
    with pytest.raises(ValueError, match=word):
        MaxwellBar(scene, **{**base, **extra})


def test_missing_and_doubled_parameters():
    with pytest.raises(ValueError, match="gamma_Pa_s_per_um2 is required"):
        MaxwellBar("glass", **{**GLASS, "gamma_Pa_s_per_um2": None})
    with pytest.raises(ValueError, match="exactly one of lp_um or kN_Pa_per_um2"):
        MaxwellBar("substrate", **{**SUBSTRATE, "kN_Pa_per_um2": 3.0})
    with pytest.raises(ValueError, match="width_um is required"):
        MaxwellBar("substrate", **{**SUBSTRATE, "width_um": None})


@pytest.mark.parametrize("name", ["E_Pa", "eta_Pa_s", "gamma_Pa_s_per_um2", "L_um", "l0_um"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf, "abc"])
def test_nonphysical_parameters_are_named(name, value):
    with pytest.raises(ValueError, match=f"{name} must be"):
        MaxwellBar("glass", **{**GLASS, name: value})


def test_activation_region_inside_bar():
    with pytest.raises(ValueError, match="l0_um must be < L_um"):
        MaxwellBar("glass", **{**GLASS, "l0_um": 30.0})


def test_unknown_scene_and_end():
    with pytest.raises(ValueError, match="scene must be one of glass, substrate, full"):
        MaxwellBar("water", **GLASS)
    with pytest.raises(ValueError, match="end must be one of free, fixed"):
        MaxwellBar("glass", **GLASS, end="loose")


def test_pulse_validation():
    with pytest.raises(ValueError, match="t_off_s must be > t_on_s"):
        Pulse(100.0, 100.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="tau_act_s must be finite and > 0"):
        Pulse(0.0, 100.0, 1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="sigma_act_Pa must be finite and >= 0"):
        Pulse(0.0, 100.0, -1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="pulses overlap"):
        StressProtocol(0.0, (Pulse(0.0, 100.0, 1.0, 1.0, 1.0), Pulse(50.0, 200.0, 1.0, 1.0, 1.0)))
    # touching pulses are fine, and they are sorted
    prot = StressProtocol(0.0, (Pulse(100.0, 200.0, 1, 1, 1), Pulse(0.0, 100.0, 1, 1, 1)))
    assert [p.t_on_s for p in prot.pulses] == [0.0, 100.0]


def test_pulse_shape_rate_and_integral():
    p = Pulse(100.0, 500.0, 1000.0, 50.0, 80.0, 150.0)
    t = np.linspace(0.0, 1500.0, 150001)
    f = p.stress(t)
    assert f[t < 100].max() == 0.0
    assert p.stress(np.array([500.0]))[0] == pytest.approx(1000.0 * (1 - math.exp(-8.0)))
    assert f[-1] == pytest.approx(150.0, rel=1e-4)  # relaxes towards sigma_rel
    # rate: finite differences away from the kinks
    mid = (t > 110) & (t < 490) | (t > 510)
    fd = np.gradient(f, t)
    np.testing.assert_allclose(p.rate(t)[mid], fd[mid], rtol=1e-3, atol=1e-6)
    # integral: trapezoid
    trap = np.concatenate([[0.0], np.cumsum(np.diff(t) * (f[1:] + f[:-1]) / 2)])
    np.testing.assert_allclose(p.integral(t), trap, rtol=1e-6, atol=1e-6)


def test_segments_reproduce_the_activation_stress():
    prot = StressProtocol(
        10.0,
        (Pulse(100.0, 500.0, 1000.0, 50.0, 80.0, 150.0), Pulse(600.0, 700.0, 300.0, 5.0, 9.0)),
    )
    for seg in prot.segments(1000.0):
        t = np.linspace(seg.t0, seg.t1, 50, endpoint=False)
        val = seg.constant + sum(
            c * np.exp(-m * (t - seg.t0)) for m, c in zip(seg.rates, seg.amplitudes, strict=True)
        )
        np.testing.assert_allclose(val, prot.sigma_0(t), rtol=1e-12, atol=1e-9)
