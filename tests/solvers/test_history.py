"""A record that starts after a history of the background stress (StressProtocol.history_s).

Independent checks: a finite history is the same bar started from rest history_s earlier
(the Laplace-domain reference, with the pulses shifted), with the displacements counted from
the record's start; an infinite history on glass is the closed-form steady state.
"""

import dataclasses

import numpy as np
import pytest

from laplace_reference import reference
from params import bar, protocol
from rhofit import Pulse, StressProtocol
from rhofit.solvers import Request, SolverOptions, simulate

T = np.array([0.0, 50.0, 250.0, 310.0, 700.0, 1250.0, 1600.0, 2000.0])
X = np.array([0.5, 3.0, 6.0, 15.0, 24.0])


def shifted(prot: StressProtocol, by: float) -> StressProtocol:
    """The same protocol started from rest ``by`` seconds earlier."""
    pulses = tuple(
        dataclasses.replace(p, t_on_s=p.t_on_s + by, t_off_s=p.t_off_s + by) for p in prot.pulses
    )
    return StressProtocol(prot.sigma_out_Pa, pulses)


@pytest.mark.parametrize("solver", ["exact", "fe-bdf2"])
@pytest.mark.parametrize("scene", ["glass", "substrate", "full"])
def test_finite_history_is_an_earlier_start_from_rest(scene, solver):
    history = 4000.0
    b = bar(scene)
    prot = dataclasses.replace(protocol(), history_s=history)
    u_ref, w_ref = reference(b, shifted(prot, history), np.concatenate([[history], T + history]), X)
    u_ref = u_ref[1:] - u_ref[:1]  # displacements since the record's start
    req = Request(t_s=T, x_um=X, strain_energy=b.has_springs)
    opts = SolverOptions(tol=1e-9) if solver == "exact" else SolverOptions(n_elements=400, dt_s=2)
    sol = simulate(b, prot, req, solver, opts)
    tol = 1e-8 if solver == "exact" else 2e-3
    scale = np.max(np.abs(u_ref))
    assert np.max(np.abs(sol.displacement_um - u_ref)) / scale < tol
    assert np.all(sol.displacement_um[0] == 0.0) or np.max(np.abs(sol.displacement_um[0])) < 1e-12
    if w_ref is not None:
        w_ref = w_ref[1:]
        assert np.max(np.abs(sol.strain_energy_pJ - w_ref)) / np.max(w_ref) < tol
        assert sol.strain_energy_pJ[0] > 0.0  # the background's energy is there at t = 0


@pytest.mark.parametrize("solver", ["exact", "fe-bdf2"])
def test_infinite_history_on_glass_is_the_steady_flow(solver):
    """Before the light the velocity is the steady one, u_t = Sigma_x / gamma with
    Sigma = sigma_out (1 - cosh(x/ell)/cosh(L/ell)) (free end), constant in time."""
    b = bar("glass")
    s_out = 500.0
    prot = StressProtocol(s_out, (Pulse(300.0, 1200.0, 3000.0, 60.0, 120.0),), history_s=np.inf)
    t = np.array([0.0, 60.0, 150.0, 299.0])
    x = np.array([4.0, 10.0, 20.0, 28.0])
    sol = simulate(b, prot, Request(t_s=t, x_um=x, velocity=True), solver)
    ell, L = b.ell_um, b.L_um
    v = -s_out * np.sinh(x / ell) / (ell * np.cosh(L / ell)) / b.gamma_Pa_s_per_um2
    tol = 1e-7 if solver == "exact" else 1e-3
    assert np.max(np.abs(sol.velocity_um_per_s - v[None, :])) / np.max(np.abs(v)) < tol
    # the material moves at that velocity from the record's start (u(0) = 0)
    u_expected = np.outer(t, v)
    assert np.max(np.abs(sol.displacement_um - u_expected)) / np.max(np.abs(u_expected)) < tol


def test_infinite_history_tends_to_long_finite_history():
    b = bar("full")
    req = Request(t_s=T, x_um=X, strain_energy=True)
    inf = simulate(b, dataclasses.replace(protocol(), history_s=np.inf), req, "exact")
    long = simulate(b, dataclasses.replace(protocol(), history_s=1e7), req, "exact")
    assert np.allclose(inf.displacement_um, long.displacement_um, rtol=1e-7, atol=1e-9)
    assert np.allclose(inf.strain_energy_pJ, long.strain_energy_pJ, rtol=1e-7)


def test_no_history_is_the_start_from_rest():
    b = bar("glass")
    req = Request(t_s=T, x_um=X)
    a = simulate(b, protocol(), req, "exact")
    c = simulate(b, dataclasses.replace(protocol(), history_s=0.0), req, "exact")
    assert np.array_equal(a.displacement_um, c.displacement_um)


def test_substrate_has_no_steady_state():
    prot = dataclasses.replace(protocol(), history_s=np.inf)
    req = Request(t_s=T, strain_energy=True)
    for solver in ("exact", "fe-bdf2"):
        with pytest.raises(ValueError, match="substrate scene has none.*finite history_s"):
            simulate(bar("substrate"), prot, req, solver)


def test_seed_scheme_refuses_a_history():
    prot = dataclasses.replace(protocol(), history_s=100.0)
    with pytest.raises(ValueError, match="seed's scheme starts from rest"):
        simulate(bar("glass"), prot, Request(t_s=T, x_um=X), "seed")


@pytest.mark.parametrize("bad", [-1.0, float("nan")])
def test_history_must_be_nonnegative(bad):
    with pytest.raises(ValueError, match="history_s must be >= 0"):
        StressProtocol(100.0, (), history_s=bad)


@pytest.mark.parametrize("first", [0.0, 30.0])
@pytest.mark.parametrize("history", [2000.0, 0.0])
@pytest.mark.parametrize("end", ["free", "fixed"])
@pytest.mark.parametrize("scene", ["glass", "substrate"])
def test_modal_field_counts_displacements_from_the_record_start(scene, end, history, first):
    """ModalField (the kymograph fit's field) against simulate: on glass and on springs (its
    closed-form elastic part), both ends, from rest or after a history (the t = 0 row added
    as the reference when the record starts later), and its strain against a difference."""
    from rhofit.solvers.fields import ModalField

    b = dataclasses.replace(bar(scene), end=end)
    prot = dataclasses.replace(protocol(), history_s=history)
    t = np.array([first, 400.0, 1500.0])
    field = ModalField(b, prot, t, np.array([3.0, 20.0]))
    u, e = field.displacement_and_strain(np.array([-6.0, 6.0, 15.0]))
    req = Request(t_s=t, x_um=[-6.0, 6.0, 15.0])
    ref = simulate(b, prot, req, "exact", SolverOptions(tol=1e-9))
    assert np.allclose(u, ref.displacement_um, rtol=1e-6, atol=1e-9)
    h = 1e-4
    up = simulate(b, prot, Request(t_s=t, x_um=[6.0 + h]), "exact", SolverOptions(tol=1e-10))
    um = simulate(b, prot, Request(t_s=t, x_um=[6.0 - h]), "exact", SolverOptions(tol=1e-10))
    fd = (up.displacement_um - um.displacement_um)[:, 0] / (2 * h)
    assert np.allclose(e[:, 1], fd, rtol=1e-4, atol=1e-8)


def _unit_glass_bar(ell: float, tau: float = 300.0, L: float = 25.0):
    from rhofit.models.bar import MaxwellBar, lame_factor

    eta = ell**2 / lame_factor()
    return MaxwellBar("glass", E_Pa=eta / tau, eta_Pa_s=eta, gamma_Pa_s_per_um2=1.0, L_um=L,
                      l0_um=5.0)  # fmt: skip


@pytest.mark.parametrize("ell", [0.8, 5.0, 30.0, 200.0])
def test_steady_flow_field_is_the_modal_field_summed_in_closed_form(ell):
    """SteadyFlowField (closed form) against ModalField's series to 1e-10, at signed points,
    the ends and the centre; its strain against a central difference of its displacement."""
    from rhofit.solvers.fields import ModalField, SteadyFlowField

    b = _unit_glass_bar(ell)
    prot = StressProtocol(1.0, history_s=np.inf)
    t = np.array([10.0, 200.0, 900.0])
    x = np.array([-25.0, -13.0, -2.0, 0.0, 0.5, 5.0, 12.0, 19.99, 25.0])
    opts = SolverOptions(tol=1e-10, max_modes=1 << 16, strict=False)
    um, em = ModalField(b, prot, t, np.abs(x), opts).displacement_and_strain(x)
    field = SteadyFlowField(b, prot, t)
    us, es = field.displacement_and_strain(x)
    assert field.modes == 0 and field.estimated_error == 0.0
    assert np.max(np.abs(us - um)) / np.max(np.abs(us)) < 1e-9
    assert np.max(np.abs(es - em)) / np.max(np.abs(es)) < 1e-7  # the strain series is slower
    h = 1e-5
    xi = np.array([-13.0, 0.5, 12.0])
    fd = (field.displacement(xi + h) - field.displacement(xi - h)) / (2 * h)
    assert np.allclose(field.strain(xi), fd, rtol=1e-6, atol=1e-12)
    # odd in X, u(X, 0) = 0, and linear in time (a steady velocity)
    assert np.allclose(field.displacement(-x), -us)
    assert np.allclose(us / t[:, None], us[:1] / t[0])


def test_steady_flow_field_stays_finite_far_beyond_cosh_overflow():
    """L/ell = 2500: cosh(L/ell) overflows, sinh(x/ell)/cosh(L/ell) is exp((|x| - L)/ell)."""
    from rhofit.solvers.fields import SteadyFlowField

    ell = 0.01
    field = SteadyFlowField(_unit_glass_bar(ell), StressProtocol(1.0, history_s=np.inf),
                            np.array([100.0]))  # fmt: skip
    x = np.array([24.95, 24.99, 25.0, 10.0])
    u, e = field.displacement_and_strain(x)
    assert np.all(np.isfinite(u)) and np.all(np.isfinite(e))
    expected = -100.0 * np.exp((x - 25.0) / ell) / ell
    assert np.allclose(u[0], expected, rtol=1e-12, atol=1e-300)
    assert np.allclose(e[0], expected / ell, rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize(
    "change",
    [
        {"history_s": 5000.0},
        {"pulses": (Pulse(300.0, 1200.0, 1.0, 60.0, 120.0),)},
    ],
)
def test_steady_flow_field_refuses_what_is_no_steady_flow(change):
    from rhofit.solvers.fields import SteadyFlowField

    prot = dataclasses.replace(StressProtocol(1.0, history_s=np.inf), **change)
    b = _unit_glass_bar(5.0)
    assert not SteadyFlowField.applies(b, prot)
    with pytest.raises(ValueError, match="infinite history"):
        SteadyFlowField(b, prot, np.array([1.0]))
    fixed = dataclasses.replace(b, end="fixed")
    assert not SteadyFlowField.applies(fixed, StressProtocol(1.0, history_s=np.inf))
    assert not SteadyFlowField.applies(bar("full"), StressProtocol(1.0, history_s=np.inf))
