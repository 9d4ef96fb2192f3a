"""The rheologies' exact solver against the Laplace reference, its nesting limits and physics."""

import dataclasses

import numpy as np
import pytest

from laplace_reference import reference
from params import FULL, GLASS, SUBSTRATE, bar, protocol
from rhofit import MaxwellBar, Pulse, StressProtocol
from rhofit.models.rheology import RHEOLOGIES, make_bar
from rhofit.solvers import Request, SolverOptions, modal_field, simulate
from rhofit.solvers.rheology import RheologyField, solve_rheology

T = np.array([50.0, 250.0, 310.0, 700.0, 1250.0, 1600.0, 2000.0, 2400.0])
X = np.array([0.5, 3.0, 4.0, 6.0, 10.0, 15.0, 24.0])
OTHERS = [r for r in RHEOLOGIES if r != "maxwell"]
#: extra parameters of each rheology on top of the Maxwell sets of params.py
EXTRA = {
    "elastic": {},
    "kelvin_voigt": {"eta_Pa_s": 2300.0 * 600.0},
    "sls": {"E_inf_Pa": 500.0},
    "maxwell": {},
    "burgers": {"E2_Pa": 1000.0, "eta2_Pa_s": 3e5},
}


def rbar(rheology: str, scene: str, end: str = "free", **over):
    base = {"glass": GLASS, "substrate": SUBSTRATE, "full": FULL}[scene]
    params = {**base, **EXTRA[rheology], **over}
    if rheology == "elastic":
        params.pop("eta_Pa_s")
    return make_bar(rheology, scene, **params, end=end)


def shifted(prot: StressProtocol, by: float) -> StressProtocol:
    """The same protocol started from rest ``by`` seconds earlier."""
    pulses = tuple(
        dataclasses.replace(p, t_on_s=p.t_on_s + by, t_off_s=p.t_off_s + by) for p in prot.pulses
    )
    return StressProtocol(prot.sigma_out_Pa, pulses)


def _err(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("end", ["free", "fixed"])
@pytest.mark.parametrize("scene", ["glass", "substrate", "full"])
@pytest.mark.parametrize("rheology", OTHERS)
def test_exact_matches_laplace_reference(rheology, scene, end):
    b = rbar(rheology, scene, end)
    prot = protocol()
    u_ref, w_ref = reference(b, prot, T, X)
    req = Request(t_s=T, x_um=X, strain_energy=b.has_springs)
    sol = simulate(b, prot, req, "exact", SolverOptions(tol=1e-9))
    assert sol.info["rheology"] == rheology
    assert _err(sol.displacement_um, u_ref) < 1e-8
    if w_ref is not None:
        assert _err(sol.strain_energy_pJ, w_ref) < 1e-8


@pytest.mark.parametrize("scene", ["glass", "substrate", "full"])
@pytest.mark.parametrize("rheology", OTHERS)
def test_history_is_an_earlier_start_from_rest(rheology, scene):
    history = 4000.0
    b = rbar(rheology, scene)
    prot = dataclasses.replace(protocol(), history_s=history)
    t_ref = np.concatenate([[history], T + history])
    u_ref, w_ref = reference(b, shifted(prot, history), t_ref, X)
    u_ref = u_ref[1:] - u_ref[:1]
    sol = simulate(b, prot, Request(t_s=T, x_um=X, strain_energy=b.has_springs), "exact")
    assert _err(sol.displacement_um, u_ref) < 1e-6
    if w_ref is not None:
        assert _err(sol.strain_energy_pJ, w_ref[1:]) < 1e-6


@pytest.mark.parametrize("scene", ["glass", "substrate", "full"])
def test_general_solver_reproduces_the_maxwell_solver(scene):
    """The same modal method written for any compliance, on the seed's bar."""
    b = bar(scene)
    req = Request(
        t_s=np.concatenate([[0.0], T]),
        x_um=X,
        velocity=True,
        profile_x_um=np.linspace(0.0, b.L_um, 6),
        strain_energy=b.has_springs,
    )
    opts = SolverOptions(tol=1e-10)
    ref = simulate(b, protocol(), req, "exact", opts)
    sol = solve_rheology(b, protocol(), req, opts)
    for key in ("displacement_um", "velocity_um_per_s", "stress_Pa", "strain_energy_pJ"):
        if getattr(ref, key) is not None:
            assert _err(getattr(sol, key), getattr(ref, key)) < 1e-9, key


def test_maxwell_bar_still_takes_the_maxwell_solver():
    b = bar("glass")
    req = Request(t_s=T, x_um=X)
    sol = simulate(b, protocol(), req, "exact")
    assert "rheology" not in sol.info  # solvers.exact, untouched


# --- nesting limits, solver against solver ----------------------------------------------

KN = 2300.0 * 5.5 / 13.6**2  # the substrate springs held fixed while E changes


def _solve(b, prot=None):
    prot = prot or protocol()
    req = Request(t_s=T, x_um=X, strain_energy=b.has_springs)
    sol = simulate(b, prot, req, "exact", SolverOptions(tol=1e-10))
    return sol.strain_energy_pJ if b.has_springs else sol.displacement_um


def _springs(scene):
    if scene == "glass":
        return {}
    return {"lp_um": None, "kN_Pa_per_um2": KN}


@pytest.mark.parametrize("scene", ["glass", "substrate", "full"])
def test_sls_with_no_parallel_spring_is_maxwell(scene):
    mx = _solve(bar(scene, **_springs(scene)))
    assert _err(_solve(rbar("sls", scene, E_inf_Pa=0.0, **_springs(scene))), mx) < 1e-9
    errs = [_err(_solve(rbar("sls", scene, E_inf_Pa=e, **_springs(scene))), mx) for e in (1.0, 0.1)]
    assert 1e-7 < errs[0] < 1e-2
    assert 8.0 < errs[0] / errs[1] < 12.0  # first order in E_inf


@pytest.mark.parametrize("scene", ["glass", "substrate", "full"])
def test_sls_with_a_stiff_maxwell_spring_is_kelvin_voigt(scene):
    """E -> inf at fixed eta: the Maxwell arm becomes a dashpot beside E_inf."""
    eta, e_inf = 6.8e5, 500.0
    sp = _springs(scene)
    kv = _solve(rbar("kelvin_voigt", scene, E_Pa=e_inf, eta_Pa_s=eta, **sp))
    errs = [
        _err(_solve(rbar("sls", scene, E_Pa=E, eta_Pa_s=eta, E_inf_Pa=e_inf, **sp)), kv)
        for E in (2.3e6, 2.3e7)
    ]
    assert errs[1] < 1e-4
    assert 5.0 < errs[0] / errs[1] < 15.0


@pytest.mark.parametrize("scene", ["glass", "substrate", "full"])
def test_kelvin_voigt_without_viscosity_is_elastic(scene):
    sp = _springs(scene)
    el = _solve(rbar("elastic", scene, **sp))
    errs = [_err(_solve(rbar("kelvin_voigt", scene, eta_Pa_s=e, **sp)), el) for e in (230.0, 23.0)]
    assert errs[1] < 1e-3
    assert 5.0 < errs[0] / errs[1] < 15.0


@pytest.mark.parametrize("scene", ["glass", "full"])
def test_burgers_with_a_stiff_kelvin_voigt_element_is_maxwell(scene):
    sp = _springs(scene)
    mx = _solve(bar(scene, **sp))
    b = rbar("burgers", scene, E2_Pa=2300.0 * 1e7, eta2_Pa_s=1.0, **sp)
    assert _err(_solve(b), mx) < 1e-6


# --- physics and interface ---------------------------------------------------------------


def _backflow(rheology):
    """Displacement of a point at the end of the light and long after it (glass, no s_out)."""
    b = rbar(rheology, "glass")
    prot = StressProtocol(0.0, (Pulse(300.0, 1200.0, 3000.0, 60.0, 120.0),))
    sol = simulate(b, prot, Request(t_s=[1200.0, 1e6], x_um=[6.0]), "exact")
    return sol.displacement_um[:, 0]


@pytest.mark.parametrize("rheology", ["elastic", "kelvin_voigt", "sls"])
def test_solids_return_to_their_initial_configuration(rheology):
    """The seed's argument against solids: once the stress is gone, they come back."""
    inflow, late = _backflow(rheology)
    assert inflow < -1e-3  # pulled inwards by the light
    assert abs(late) < 1e-6 * abs(inflow)


def test_maxwell_keeps_part_of_the_inflow():
    inflow, late = _backflow("maxwell")
    assert inflow < 0 and late < 0.1 * inflow  # a lasting inward displacement


def test_solid_on_springs_has_a_flat_baseline_where_maxwell_creeps():
    """After 1e5 s of background (SLS retardation time 3e4 s) the SLS energy is flat to
    6e-4 over an hour; the Maxwell bar's still grows by 2 % (like sqrt(t/tau))."""
    prot = StressProtocol(500.0, history_s=1e5)
    req = Request(t_s=[0.0, 3600.0], strain_energy=True)
    sls = simulate(rbar("sls", "substrate"), prot, req, "exact").strain_energy_pJ
    mx = simulate(bar("substrate"), prot, req, "exact").strain_energy_pJ
    assert abs(sls[1] / sls[0] - 1) < 1e-3
    assert mx[1] / mx[0] - 1 > 0.01


def test_infinite_history_of_a_solid_on_springs_is_the_elastic_state():
    """KV on springs after an infinite history: the Edwards-Schwarz profile with E."""
    b = rbar("kelvin_voigt", "substrate")
    x = np.linspace(0.0, b.L_um, 11)
    prot = StressProtocol(500.0, history_s=np.inf)
    sol = simulate(b, prot, Request(t_s=[0.0, 100.0], profile_x_um=x), "exact")
    lp = b.penetration_length_um
    es = 500.0 * (1 - np.cosh(x / lp) / np.cosh(b.L_um / lp))
    np.testing.assert_allclose(sol.stress_Pa, np.vstack([es, es]), atol=1e-6 * 500)


def test_infinite_history_refused_for_a_fluid_on_springs():
    prot = StressProtocol(500.0, history_s=np.inf)
    with pytest.raises(ValueError, match="burgers bar has none"):
        simulate(rbar("burgers", "substrate"), prot, Request(t_s=T, strain_energy=True), "exact")


@pytest.mark.parametrize("solver", ["fe-bdf1", "fe-bdf2", "seed"])
@pytest.mark.parametrize("rheology", OTHERS)
def test_fe_solvers_refuse_other_rheologies(rheology, solver):
    with pytest.raises(ValueError, match=f"Maxwell bar only, not the {rheology} bar"):
        simulate(rbar(rheology, "glass"), protocol(), Request(t_s=T, x_um=X), solver)


@pytest.mark.parametrize("history", [0.0, 2000.0])
@pytest.mark.parametrize("rheology", ["kelvin_voigt", "sls"])
@pytest.mark.parametrize("end", ["free", "fixed"])
def test_field_matches_simulate_and_its_strain_is_the_derivative(rheology, history, end):
    b = rbar(rheology, "glass", end=end)
    prot = dataclasses.replace(protocol(), history_s=history)
    t = np.array([30.0, 400.0, 1500.0])
    field = modal_field(b, prot, t, np.array([3.0, 20.0]))
    assert isinstance(field, RheologyField)
    xs = np.array([-6.0, 6.0, 15.0])
    u, e = field.displacement_and_strain(xs)
    ref = simulate(b, prot, Request(t_s=t, x_um=xs), "exact", SolverOptions(tol=1e-10))
    assert _err(u, ref.displacement_um) < 1e-6
    h = 1e-4
    opts = SolverOptions(tol=1e-11)
    up = simulate(b, prot, Request(t_s=t, x_um=[6.0 + h]), "exact", opts).displacement_um
    um = simulate(b, prot, Request(t_s=t, x_um=[6.0 - h]), "exact", opts).displacement_um
    fd = (up - um)[:, 0] / (2 * h)
    assert np.allclose(e[:, 1], fd, rtol=1e-4, atol=1e-8)


def test_unit_responses_add_up():
    """u is linear in sigma_out and sigma_act for every rheology (what a fit builds on)."""
    b = rbar("sls", "glass")
    t = np.array([100.0, 800.0, 2000.0])
    pulse = (300.0, 1200.0)
    both = StressProtocol(400.0, (Pulse(*pulse, 3000.0, 60.0, 120.0),))
    out = modal_field(b, StressProtocol(1.0), t, np.array([6.0]))
    act = modal_field(b, StressProtocol(0.0, (Pulse(*pulse, 1.0, 60.0, 120.0),)), t, [6.0])
    u = modal_field(b, both, t, np.array([6.0])).displacement([6.0, 12.0])
    lin = 400.0 * out.displacement([6.0, 12.0]) + 3000.0 * act.displacement([6.0, 12.0])
    assert _err(lin, u) < 1e-6


def test_rheology_bars_check_their_scene_as_the_maxwell_bar():
    with pytest.raises(ValueError, match="gamma_Pa_s_per_um2 is not a parameter"):
        make_bar("elastic", "substrate", E_Pa=1.0, L_um=10.0, l0_um=1.0, lp_um=5.0,
                 width_um=1.0, gamma_Pa_s_per_um2=1.0)  # fmt: skip
    with pytest.raises(ValueError, match="E_inf_Pa must be finite and >= 0"):
        rbar("sls", "glass", E_inf_Pa=-1.0)
    with pytest.raises(ValueError, match="rheology must be one of"):
        make_bar("jeffreys", "glass")
    assert isinstance(make_bar("maxwell", "glass", **GLASS), MaxwellBar)


@pytest.mark.parametrize(
    ("rheology", "extra"),
    [
        ("elastic", {}),
        ("kelvin_voigt", {"eta_Pa_s": 30.0}),
        ("sls", {"eta_Pa_s": 30.0, "E_inf_Pa": 0.01}),
    ],
)
def test_a_solid_after_an_infinite_history_of_a_constant_stress_does_not_move(rheology, extra):
    """Its steady state is static: the field since the record's start is 0 exactly (the
    modal series sums only rounding errors of it, 1e-14, which no relative test accepts)."""
    from rhofit.models.protocol import Pulse, StressProtocol
    from rhofit.models.rheology import make_bar
    from rhofit.solvers import SolverOptions, modal_field
    from rhofit.solvers.rheology import AtRestField, RheologyField

    bar = make_bar(
        rheology, "glass", E_Pa=0.05, gamma_Pa_s_per_um2=1.0, L_um=25.0, l0_um=2.5, **extra
    )
    t, X = np.linspace(10.0, 2700.0, 13), np.array([-18.0, -4.0, 1.0, 10.0, 17.0])
    steady = StressProtocol(1.0, history_s=np.inf)
    field = modal_field(bar, steady, t, np.abs(X))
    assert isinstance(field, AtRestField) and field.modes == 0
    series = RheologyField(bar, steady, t, np.abs(X), SolverOptions(tol=1e-3, strict=False))
    np.testing.assert_allclose(series.displacement(X), 0.0, atol=1e-12)
    u, e = field.displacement_and_strain(X)
    assert u.shape == e.shape == (t.size, X.size) and not u.any() and not e.any()
    with pytest.raises(ValueError, match="material points must lie in"):
        field.displacement(np.array([30.0]))  # outside the bar, as for a series
    pulsed = StressProtocol(1.0, (Pulse(600.0, 1500.0, 1.0, 60.0, 120.0),), np.inf)
    assert not isinstance(modal_field(bar, pulsed, t, np.abs(X)), AtRestField)
    maxwell = make_bar("maxwell", "glass", E_Pa=0.05, eta_Pa_s=30.0, gamma_Pa_s_per_um2=1.0,
                       L_um=25.0, l0_um=2.5)  # fmt: skip
    assert np.abs(modal_field(maxwell, steady, t, np.abs(X)).displacement(X)).max() > 1e-3


@pytest.mark.parametrize("scene", ["glass", "substrate"])
@pytest.mark.parametrize("rheology", ["kelvin_voigt", "burgers"])
def test_the_first_pass_in_one_block_is_the_two_half_blocks(rheology, scene):
    """The truncation rule's first pass forms its modes in one block and sums them in the
    two halves it compares: the same coefficients as two separate blocks."""
    from rhofit.solvers.rheology import _N0, _modes_of, _Problem

    prob = _Problem(rbar(rheology, scene), protocol(), T)
    req = Request(t_s=T, x_um=X, velocity=True)
    whole = prob.block(0, _N0, req)
    for n0, n1 in ((0, _N0 // 2), (_N0 // 2, _N0)):
        part, alone = _modes_of(whole, slice(n0, n1)), prob.block(n0, n1, req)
        assert part.keys() == alone.keys()
        for key in part:
            np.testing.assert_allclose(part[key], alone[key], rtol=1e-14, atol=0.0)


@pytest.mark.parametrize("rheology", ["kelvin_voigt", "sls", "burgers"])
def test_the_creep_filters_solved_with_the_first_block_are_those_solved_alone(rheology):
    """The retarded element's filters are solved in one call with the first block's modes:
    the same creep as solved on their own."""
    from rhofit.solvers.rheology import _N0, _Problem

    joint = _Problem(rbar(rheology, "glass"), protocol(), T)
    joint.block(0, _N0, Request(t_s=T, x_um=X))
    alone = _Problem(rbar(rheology, "glass"), protocol(), T)
    for a, b in ((joint.creep, alone.creep), (joint.creep_rate, alone.creep_rate)):
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-300)
    assert np.any(joint.creep != 0.0)
