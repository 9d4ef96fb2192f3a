"""The compiled modal kernel against the NumPy modal path, its test oracle."""

import dataclasses

import numpy as np
import pytest

from params import bar, protocol
from rhofit import Pulse, StressProtocol
from rhofit.solvers import Request, SolverOptions, TruncationError, simulate
from rhofit.solvers.fields import ModalField
from rhofit.solvers.gram import EnergyGram
from rhofit.solvers.transfer import wavenumbers
from rhofit.verification.bar import stiff_cases, strain_energy_problem


def _rel(a, b) -> float:
    scale = np.max(np.abs(b))
    return float(np.max(np.abs(a - b)) / scale) if scale > 0 else float(np.max(np.abs(a)))


def _both(b, prot, req, tol=1e-10, **kw):
    sols = [
        simulate(b, prot, req, "exact", SolverOptions(tol=tol, kernel=k, **kw))
        for k in (True, False)
    ]
    return sols


def _assert_same(new, old, tol=1e-10, tol_velocity=1e-10):
    assert new.info["modes"] == old.info["modes"]
    for name in ("displacement_um", "velocity_um_per_s", "stress_Pa", "strain_energy_pJ"):
        a, b = getattr(new, name), getattr(old, name)
        assert (a is None) == (b is None), name
        if a is not None:
            assert a.shape == b.shape
            bound = tol_velocity if name == "velocity_um_per_s" else tol
            assert _rel(a, b) <= bound, (name, _rel(a, b))


CASES = stiff_cases()


@pytest.mark.parametrize("problem", CASES, ids=[p.name for p in CASES])
def test_kernel_matches_numpy_path_on_the_verification_matrix(problem):
    """Every case of the verification report (stiff, extreme, the t = 0 step; glass and
    substrate), with velocity, stress profiles and the strain energy too: the same modes
    and the same values to 1e-10 of each observable's largest magnitude."""
    b, req = problem.bar, problem.request
    x = req.x_um if req.x_um.size else np.array([3.0, 10.0, b.L_um])
    full = Request(t_s=req.t_s, x_um=x, profile_x_um=np.abs(x), velocity=True,
                   strain_energy=b.has_springs)  # fmt: skip
    new, old = _both(b, problem.protocol, full, strict=False, max_modes=1 << 14)
    tol, tol_v = 1e-10, 1e-10
    if problem.name.endswith("ell>>L"):
        # a_n' = (beta s - lambda z + tau s')/B cancels to (ell k)^2 ~ 1e8 of its terms;
        # 5.7e-10 between the paths, both 1.2-1.3e-9 from a reference of 16x the modes
        tol_v = 1e-9
    if problem.name.endswith("strain_energy/viscous"):
        # tau = 0.3 s, 8192 modes: W differs by 2.1e-10; both paths are 1.3-1.5e-10 from
        # the independent Laplace reference (tests/laplace_reference.py)
        tol = 3e-10
    _assert_same(new, old, tol=tol, tol_velocity=tol_v)


# an infinite history needs friction: on springs alone there is no steady state
SCENES = [
    (scene, end, history)
    for scene in ("glass", "substrate", "full")
    for end in ("free", "fixed")
    for history in (0.0, 900.0, np.inf)
    if scene != "substrate" or np.isfinite(history)
]


@pytest.mark.parametrize(("scene", "end", "history"), SCENES)
def test_kernel_ends_histories_and_relaxing_pulses(scene, end, history):
    """Every scene, both ends, a start from rest, a finite and an infinite history, two
    pulses of which one relaxes towards sigma_rel > 0, times on break points and at t = 0,
    points on the edge of the activated region, at the end and negative."""
    b = bar(scene, end)
    pulses = (
        Pulse(200.0, 500.0, 2500.0, 40.0, 90.0, 300.0),
        Pulse(900.0, 1300.0, 1800.0, 70.0, 150.0),
    )
    prot = StressProtocol(400.0, pulses, history_s=history)
    t = np.array([0.0, 100.0, 200.0, 350.0, 500.0, 700.0, 900.0, 1300.0, 2000.0])
    x = np.array([-12.0, 0.0, 1.0, b.l0_um, 7.5, b.L_um])
    req = Request(t_s=t, x_um=x, profile_x_um=np.abs(x), velocity=True, strain_energy=b.has_springs)
    new, old = _both(b, prot, req)
    _assert_same(new, old)


def test_kernel_at_a_resonance():
    """A pulse time constant equal to a mode's relaxation time (lambda_n = 1/tau_act), and
    one 1e-7 apart: the NumPy path takes its general branch for that mode, the kernel its
    stable divided differences for every mode; both agree to 1e-10."""
    b = bar("glass")
    k, _, _ = wavenumbers(b.L_um, b.l0_um, b.end, 0, 8)
    lam = (1.0 + (b.ell_um * k) ** 2) / b.tau_s
    t = np.linspace(0.0, 2400.0, 13)
    req = Request(t_s=t, x_um=[3.0, 10.0, 20.0], velocity=True)
    for tau_act in (1.0 / lam[3], (1.0 + 1e-7) / lam[3]):
        prot = StressProtocol(300.0, (Pulse(300.0, 1200.0, 3000.0, tau_act, 1.0 / lam[5]),))
        new, old = _both(b, prot, req)
        _assert_same(new, old)


@pytest.mark.parametrize("scene", ["glass", "substrate", "full"])
def test_modal_field_from_the_kernel(scene):
    """ModalField (the kymograph fit's unit responses) from the kernel: the same modes,
    displacements and strains as the NumPy path, at points other than its probes."""
    b = bar(scene)
    t = np.linspace(0.0, 2400.0, 25)
    probe = np.linspace(0.05, 0.85, 8) * b.L_um
    pts = np.array([-0.8, -0.11, 0.02, 0.1, 0.3, 0.97]) * b.L_um
    for prot in (protocol(), StressProtocol(1.0, history_s=600.0)):
        fields = [
            ModalField(b, prot, t, probe, SolverOptions(tol=1e-8, kernel=k)) for k in (True, False)
        ]
        assert fields[0].modes == fields[1].modes
        (u1, e1), (u0, e0) = (f.displacement_and_strain(pts) for f in fields)
        assert _rel(u1, u0) <= 1e-10
        assert _rel(e1, e0) <= 1e-10


def test_kernel_truncation_fails_loudly_and_reports_its_error():
    b = bar("glass")
    req = Request(t_s=[1e-3], x_um=[29.9])
    with pytest.raises(TruncationError, match="short of tol"):
        simulate(b, protocol(), req, "exact", SolverOptions(tol=1e-10, max_modes=256))
    lax = SolverOptions(tol=1e-10, max_modes=256, strict=False)
    new = simulate(b, protocol(), req, "exact", lax)
    old = simulate(b, protocol(), req, "exact", dataclasses.replace(lax, kernel=False))
    assert new.info["modes"] == old.info["modes"] == 256
    assert new.info["estimated_error"] == pytest.approx(old.info["estimated_error"], rel=1e-6)
    assert new.info["estimated_error"] > 1e-10


def test_energy_gram_from_the_kernel():
    """EnergyGram (the strain-energy fit's quadratic form): G, its first half and the
    closed-form parts equal to the NumPy path's, after the first pass and after two
    doublings, for the three-pulse protocol after a history and from rest."""
    pb = strain_energy_problem()
    for prot in (pb.protocol, dataclasses.replace(pb.protocol, history_s=0.0)):
        new = EnergyGram(pb.bar, prot, pb.request.t_s)
        old = EnergyGram(pb.bar, prot, pb.request.t_s, kernel=False)
        for _ in range(3):
            assert new.n == old.n
            assert _rel(new.G, old.G) <= 1e-12
            assert _rel(new.half, old.half) <= 1e-12
            new.refine()
            old.refine()
        assert _rel(new.g, old.g) <= 1e-12


RHEOLOGY_CASES = [
    (rheology, p) for rheology in ("elastic", "kelvin_voigt", "sls", "burgers")
    for p in stiff_cases(rheology)
]  # fmt: skip


@pytest.mark.parametrize(
    ("rheology", "problem"), RHEOLOGY_CASES, ids=[f"{r}-{p.name}" for r, p in RHEOLOGY_CASES]
)
def test_rheology_kernel_matches_numpy_path(rheology, problem):
    """The other rheologies' kernel (solvers/kernel_rheology.py) on the verification matrix:
    the same modes, displacements, stress profiles and strain energies to 1e-10. The
    velocity series (terms falling like k^-2) cancels where the bar is stiff against its
    drag (ell >> L, and the viscous elastic bar: 5-6e-10 between the paths, as the Maxwell
    bar's, which are 1.3e-9 from a finer reference); where the NumPy path itself says its
    series has not converged (estimated error > 1e-6 at max_modes), only that verdict is
    compared."""
    b, req = problem.bar, problem.request
    x = req.x_um if req.x_um.size else np.array([3.0, 10.0, b.L_um])
    full = Request(t_s=req.t_s, x_um=x, profile_x_um=np.abs(x), velocity=True,
                   strain_energy=b.has_springs)  # fmt: skip
    new, old = _both(b, problem.protocol, full, strict=False, max_modes=1 << 14)
    assert new.info["modes"] == old.info["modes"]
    for name in ("displacement_um", "stress_Pa", "strain_energy_pJ"):
        a, ref = getattr(new, name), getattr(old, name)
        if ref is not None:
            assert _rel(a, ref) <= 1e-10, name
    if old.info["estimated_error"] > 1e-6:  # not converged at max_modes: no solution
        assert new.info["estimated_error"] > 1e-6
        return
    stiff = problem.name.endswith("ell>>L") or (
        rheology == "elastic" and problem.name.endswith("viscous")
    )
    assert _rel(new.velocity_um_per_s, old.velocity_um_per_s) <= (1e-9 if stiff else 1e-10)


@pytest.mark.parametrize("rheology", ["elastic", "kelvin_voigt", "sls", "burgers"])
def test_rheology_field_from_the_kernel(rheology):
    """RheologyField (the comparison's unit responses) from the kernel: the same modes,
    displacements and strains as the NumPy path, from rest and after a history."""
    from rhofit.solvers.rheology import RheologyField
    from rhofit.verification.bar import as_rheology

    for scene in ("glass", "substrate"):
        b = as_rheology(bar(scene), rheology)
        t = np.linspace(0.0, 2400.0, 25)
        probe = np.linspace(0.05, 0.85, 8) * b.L_um
        pts = np.array([-0.8, -0.11, 0.02, 0.1, 0.3, 0.97]) * b.L_um
        for prot in (protocol(), StressProtocol(1.0, protocol().pulses, history_s=600.0)):
            opts = [SolverOptions(tol=1e-8, kernel=k) for k in (True, False)]
            fields = [RheologyField(b, prot, t, probe, o) for o in opts]
            assert fields[0].modes == fields[1].modes
            (u1, e1), (u0, e0) = (f.displacement_and_strain(pts) for f in fields)
            assert _rel(u1, u0) <= 1e-10
            assert _rel(e1, e0) <= 1e-10


@pytest.mark.parametrize("scene", ["glass", "substrate"])
@pytest.mark.parametrize("history", [0.0, 600.0])
def test_a_pulse_from_t0_has_its_left_rate_there(scene, history):
    """A pulse that starts at t = 0: at the row t = 0 the velocity takes the left rate (the
    pulse has not risen yet, as Pulse.rate(left=True) and the motor term have it), in the
    kernel and in the NumPy path's general branch; the series converge as without it."""
    from rhofit.solvers.modal import Modes, Timeline, coefficients_fast, coefficients_general

    b = bar(scene)
    prot = StressProtocol(500.0, (Pulse(0.0, 100.0, 1000.0, 20.0, 30.0),), history_s=history)
    t = np.array([0.0, 100.0, 300.0])
    req = Request(t_s=t, x_um=[3.0, 10.0, 20.0], velocity=True, strain_energy=b.has_springs)
    new, old = _both(b, prot, req, tol=1e-8)
    _assert_same(new, old, tol=1e-8, tol_velocity=1e-8)
    assert new.info["modes"] <= 1024
    modes, tl = Modes(b, 0, 8), Timeline(prot, t)
    fast, general = coefficients_fast(modes, tl, True), coefficients_general(modes, tl, True)
    np.testing.assert_allclose(general["da"], fast["da"], rtol=1e-9, atol=1e-12)


def test_a_field_needs_probe_points():
    """Without probe points the truncation rule has nothing to judge the field by."""
    from rhofit.solvers.rheology import RheologyField
    from rhofit.verification.bar import as_rheology

    t = np.linspace(0.0, 600.0, 5)
    with pytest.raises(ValueError, match="probe point"):
        ModalField(bar("glass"), protocol(), t, np.empty(0))
    with pytest.raises(ValueError, match="probe point"):
        RheologyField(as_rheology(bar("glass"), "sls"), protocol(), t, np.empty(0))
