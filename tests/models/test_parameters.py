"""The parameter registry: one vocabulary for the table, the fit, pool, plots and synth."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rhofit.fit.coords import EnergyCoords, KymographCoords
from rhofit.fit.record import CellRecord
from rhofit.io.parameter_table import read_parameter_table
from rhofit.models.bar import MaxwellBar
from rhofit.models.parameters import (
    QUANTITIES,
    base_id,
    build_model,
    label_of,
    pulse_number,
    quantity,
    scaling_of,
    unit_of,
)
from rhofit.models.protocol import Pulse, StressProtocol

ROOT = Path(__file__).resolve().parents[2]
TABLE = read_parameter_table(ROOT / "config" / "parameters.tsv")


def test_every_row_of_the_shipped_table_is_in_the_registry_with_its_unit():
    for scene, specs in TABLE.items():
        for pid, spec in specs.items():
            q = QUANTITIES[pid]
            assert scene in q.scenes, (scene, pid)
            assert q.unit == spec.unit, (pid, q.unit, spec.unit)


def test_pulse_numbers_are_parsed_only_for_per_pulse_quantities():
    assert base_id("tau_act_s_2") == "tau_act_s" and pulse_number("tau_act_s_2") == 2
    assert base_id("gamma_Pa_s_per_um2") == "gamma_Pa_s_per_um2"  # '2' is no pulse
    assert pulse_number("gamma_Pa_s_per_um2") is None
    assert base_id("sigma_out_Pa_1") == "sigma_out_Pa_1"  # the background is not per pulse
    assert unit_of("sigma_act_sq_over_E_Pa_3") == "Pa" and unit_of("no_such_id") == ""
    assert label_of("tau_rel_s_2") == "tau_rel (s), pulse 2"
    with pytest.raises(KeyError):
        quantity("no_such_id")


def test_the_scaling_follows_the_scene():
    """Kymograph: stresses, E, eta and gamma scale as k; strain energy: E and eta as k and
    the stresses as sqrt(k) (W ~ sigma^2/E); the identified combinations do not scale."""
    assert scaling_of("sigma_act_Pa_2", "strain_energy") == 0.5
    assert scaling_of("sigma_act_Pa", "kymograph") == 1.0
    assert scaling_of("gamma_Pa_s_per_um2", "kymograph") == 1.0
    assert scaling_of("tau_s", "kymograph") == scaling_of("ell_um", "kymograph") == 0.0


def test_every_quantity_the_fit_reports_has_a_registry_entry():
    kym = KymographCoords(TABLE["kymograph"], ("E_Pa", 2300.0))
    phys = kym.to_physical(np.array([c.nominal for c in kym.coords]))
    names = set(phys) | set(kym.combinations(phys))
    en = EnergyCoords(TABLE["strain_energy"], ("E_Pa", 2300.0), 2)
    phys = en.to_physical(np.array([c.nominal for c in en.coords]))
    names |= set(phys) | set(en.combinations(phys))
    missing = sorted(n for n in names if base_id(n) not in QUANTITIES)
    assert not missing


def test_build_model_is_the_bar_and_protocol_written_out():
    phys = dict(E_Pa=2300.0, eta_Pa_s=6.8e6, gamma_Pa_s_per_um2=3e4, sigma_act_Pa=5e3,
                sigma_out_Pa=500.0, tau_act_s=60.0, tau_rel_s=120.0)  # fmt: skip
    bar, prot = build_model(phys, "kymograph", 25.0, 2.5, ((600.0, 1500.0),), np.inf)
    assert bar == MaxwellBar("glass", E_Pa=2300.0, eta_Pa_s=6.8e6, gamma_Pa_s_per_um2=3e4,
                             L_um=25.0, l0_um=2.5)  # fmt: skip
    assert prot == StressProtocol(500.0, (Pulse(600.0, 1500.0, 5e3, 60.0, 120.0, 0.0),), np.inf)
    energy = {"E_Pa": 2300.0, "eta_Pa_s": 1e7, "lp_um": 13.6, "sigma_out_Pa": 3e3,
              "tau_rel_s": 150.0, "sigma_act_Pa_1": 6e3, "sigma_act_Pa_2": 5e3,
              "tau_act_s_1": 60.0, "tau_act_s_2": 80.0}  # fmt: skip
    bar, prot = build_model(energy, "strain_energy", 25.0, 8.0, ((300, 600), (1500, 1800)),
                            3600.0, width_um=30.0)  # fmt: skip
    assert bar.scene == "substrate" and bar.width_um == 30.0 and bar.lp_um == 13.6
    assert [p.sigma_act_Pa for p in prot.pulses] == [6e3, 5e3]  # numbered per pulse
    assert [p.tau_rel_s for p in prot.pulses] == [150.0, 150.0]  # or shared
    with pytest.raises(KeyError, match="tau_act_s"):
        build_model({k: v for k, v in phys.items() if k != "tau_act_s"}, "kymograph", 25.0,
                    2.5, ((600.0, 1500.0),))  # fmt: skip


def test_a_record_refuses_what_no_fit_can_use():
    paths = pd.DataFrame({"path_id": ["a", "a"], "t_s": [0.0, 10.0], "x_um": [4.0, np.nan]})
    with pytest.raises(ValueError, match="cell k1: the kymograph table holds non-finite"):
        CellRecord("k1", "3T3", "kymograph", 25.0, 2.5, ((600.0, 1500.0),), paths)
    with pytest.raises(ValueError, match="lacks strain_energy_pJ"):
        CellRecord("s1", "3T3", "strain_energy", 25.0, 8.0, (), paths)
    with pytest.raises(ValueError, match="scene must be one of"):
        CellRecord("x", "3T3", "glass", 25.0, 2.5, (), paths)


@pytest.mark.parametrize("left", [False, True])
def test_protocol_samples_are_its_three_time_functions_bit_for_bit(left):
    """StressProtocol.samples (one pass per pulse, used by every modal solve) gives what
    sigma_0, sigma_0_integral and sigma_0_rate give, to the last bit, at break points too."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        starts = np.sort(rng.uniform(0.0, 500.0, 3))
        pulses = []
        for i, a in enumerate(starts):
            end = a + rng.uniform(1.0, 60.0)
            if i + 1 < len(starts):
                end = min(end, starts[i + 1])
            pulses.append(
                Pulse(a, end, *rng.uniform(10.0, 500.0, 1), *rng.uniform(1.0, 90.0, 2),
                      rng.uniform(0.0, 50.0))
            )  # fmt: skip
        prot = StressProtocol(rng.uniform(0.0, 300.0), tuple(pulses))
        t = np.sort(np.concatenate([rng.uniform(0.0, 700.0, 40), [0.0], prot.breakpoints]))
        for times in (t, t[:40].reshape(8, 5), t[:1], t[:0]):
            value, integral, rate = prot.samples(times, left=left)
            assert np.array_equal(value, prot.sigma_0(times))
            assert np.array_equal(integral, prot.sigma_0_integral(times))
            assert np.array_equal(rate, prot.sigma_0_rate(times, left=left))
    t = np.linspace(0.0, 10.0, 5)
    assert all(np.array_equal(v, np.zeros(5)) for v in StressProtocol(30.0).samples(t))
