from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rhofit.io.errors import InputError
from rhofit.io.parameter_table import read_parameter_table
from rhofit.studies.pool import coverage_by_condition, overall_coverage, recovery, scaled_truth
from rhofit.studies.report_text import recovery_markdown

ROOT = Path(__file__).resolve().parents[2]


def test_shipped_table():
    table = read_parameter_table(ROOT / "config" / "parameters.tsv")
    assert table["kymograph"]["sigma_act_Pa"].estimate
    assert not table["strain_energy"]["lp_um"].estimate
    for scene in ("kymograph", "strain_energy"):  # the optional lag, held at 0
        lag = table[scene]["lag_s"]
        assert (lag.nominal, lag.estimate) == (0.0, False)


def test_the_optional_rows_may_be_left_out(tmp_path):
    lines = (ROOT / "config" / "parameters.tsv").read_text().splitlines(keepends=True)
    p = tmp_path / "p.tsv"
    p.write_text("".join(ln for ln in lines if not ln.startswith(("lag_s", "drift_"))))
    table = read_parameter_table(p)
    assert "lag_s" not in table["kymograph"] and "drift_pJ_per_h" not in table["strain_energy"]


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            ("E_Pa\tkymograph\tlog10\t10", "E_Pa\tkymograph\tlog10\t-10"),
            "a log10 parameter needs lower > 0",
        ),
        (
            ("tau_act_s\tkymograph\tlog10\t1\t3000\t60", "tau_act_s\tkymograph\tlog10\t1\t30\t60"),
            "need lower <= nominal <= upper",
        ),
        (("E_Pa\tkymograph", "E_mod\tkymograph"), "unknown parameter 'E_mod'"),
        (("\t1\tPa\tactivation stress", "\tyes\tPa\tactivation stress"), "estimate must be 0"),
        (
            ("lag_s\tkymograph\tlin\t0\t0\t0\t0", "lag_s\tkymograph\tlin\t0\t300\t0\t1"),
            "lag_s: fitted parameters are fitted in log10",
        ),
    ],
)
def test_bad_tables(tmp_path, edit, message):
    text = (ROOT / "config" / "parameters.tsv").read_text().replace(*edit, 1)
    p = tmp_path / "p.tsv"
    p.write_text(text)
    with pytest.raises(InputError, match=message):
        read_parameter_table(p)


def test_scaled_truth_follows_the_scale_choice():
    truth = pd.DataFrame(
        [
            dict(cell_id="k", condition="3T3", scene="kymograph", parameter=p, value=v, unit="")
            for p, v in (
                ("E_Pa", 2000.0),
                ("sigma_act_Pa", 4000.0),
                ("tau_s", 3000.0),
                ("tau_act_s", 60.0),
            )
        ]
        + [
            dict(cell_id="s", condition="3T3", scene="strain_energy", parameter=p, value=v, unit="")
            for p, v in (("E_Pa", 1000.0), ("sigma_act_Pa_1", 4000.0), ("tau_s", 5000.0))
        ]
    )
    out = (
        scaled_truth(
            truth, {"kymograph": ("sigma_act_Pa", 5000.0), "strain_energy": ("E_Pa", 2000.0)}
        )
        .set_index(["cell_id", "parameter"])
        .scaled
    )
    assert out["k", "E_Pa"] == pytest.approx(2500.0)  # x 5/4
    assert out["k", "tau_s"] == 3000.0 and out["k", "tau_act_s"] == 60.0
    assert out["s", "E_Pa"] == pytest.approx(2000.0)
    assert out["s", "sigma_act_Pa_1"] == pytest.approx(4000.0 * np.sqrt(2.0))
    assert out["s", "tau_s"] == 5000.0


def _row(cell_id, value, lo, hi, ident):
    return dict(
        cell_id=cell_id,
        condition="c",
        scene="kymograph",
        parameter="tau_s",
        kind="combination",
        value=value,
        ci_low=lo,
        ci_high=hi,
        identifiability=ident,
        truth=100.0,
    )


def test_recovery_reports_conditional_and_unconditional_coverage():
    df = pd.DataFrame(
        [
            _row("a", 110.0, 90.0, 130.0, "identifiable"),
            _row("b", 150.0, 140.0, 160.0, "identifiable"),
            _row("c", 900.0, 50.0, np.inf, "practically_non_identifiable"),
            _row("d", 300.0, 200.0, 400.0, "practically_non_identifiable"),
            _row("e", 100.0, 100.0, 100.0, "fixed"),  # no interval: not counted
        ]
    )
    rec = recovery(df).iloc[0]
    assert rec.n_cells == 2 and rec.n_total == 4
    assert rec.median_rel_error == pytest.approx(0.3)
    assert rec.coverage == pytest.approx(0.5)  # a covers, b does not
    assert rec.coverage_all == pytest.approx(0.5)  # a and c cover, b and d do not
    assert overall_coverage(df) == pytest.approx(0.5)
    assert overall_coverage(df, conditional=False) == pytest.approx(0.5)
    by = coverage_by_condition(df).iloc[0]
    assert (by.n_pairs, by.n_identifiable) == (4, 2)
    assert by.coverage_all == pytest.approx(0.5)
    text = recovery_markdown(recovery(df), 0.5, 0.5, coverage_by_condition(df))
    assert "50.0% of all (cell, quantity) pairs" in text and "| kymograph | c | 4 |" in text


def test_substrate_observable_is_the_substrates_share_of_the_coupling_energy():
    """Traction-force microscopy sees the substrate's share s = l_sub^2/l_p^2 of W (seed eq.
    1.26); W scales as sigma^2/E, so fitting a measured substrate energy as if it were the
    whole coupling's gives sigma^2/E too small by the factor s (1.8 % with the defaults)."""

    import numpy as np
    import pandas as pd

    from rhofit.fit.coords import EnergyCoords
    from rhofit.fit.energy import EnergyObjective
    from rhofit.fit.record import CellRecord
    from rhofit.models.bar import BanerjeeMarchetti

    share = BanerjeeMarchetti().substrate_share()
    assert share == pytest.approx(0.0178, abs=5e-4)
    trace = pd.DataFrame({"t_s": np.arange(10.0, 1200.0, 10.0), "strain_energy_pJ": 0.0})
    cell = CellRecord("s1", "3T3", "strain_energy", 25.0, 8.0, ((300.0, 600.0),), trace, 30.0)
    table = read_parameter_table(ROOT / "config" / "parameters.tsv")
    coords = EnergyCoords(table["strain_energy"], ("E_Pa", 2300.0), 1)
    sub = EnergyObjective(cell, coords, 1e-7, 7200.0, "substrate")
    coup = EnergyObjective(cell, coords, 1e-7, 7200.0, "coupling")
    phys = coords.to_physical(np.array([c.nominal for c in coords.coords]))
    k = np.sqrt(share)
    scaled = {key: v * k if key.startswith("sigma_") else v for key, v in phys.items()}
    np.testing.assert_allclose(sub.predict(phys), coup.predict(scaled), rtol=1e-6)
    np.testing.assert_allclose(sub.predict(phys), share * coup.predict(phys), rtol=1e-12)
    with pytest.raises(ValueError, match="observable must be one of coupling, substrate"):
        EnergyObjective(cell, coords, observable="traction")


def test_the_fit_summary_counts_every_status():
    from rhofit.studies.report_text import fits_markdown, status_counts

    fits = pd.DataFrame(
        {
            "cell_id": ["a", "b", "c", "d"],
            "condition": ["x", "x", "x", "y"],
            "scene": "kymograph",
            "status": ["converged", "at_bound; misfit", "no_signal", "time_limit (budget)"],
            "rho": [0.0, 0.5, 0.1, 0.2],
        }
    )
    c = status_counts(fits).set_index("condition")
    assert c.loc["x", "cells"] == 3 and c.loc["x", "misfit"] == 1 and c.loc["x", "at_bound"] == 1
    assert c.loc["x", "no_signal"] == 1 and c.loc["y", "time_limit"] == 1
    assert c.loc["x", "median_rho"] == pytest.approx(0.1)
    text = fits_markdown(fits)
    assert "| b | at_bound; misfit |" in text and "| a |" not in text


@pytest.mark.parametrize(
    "scene, scale",
    [
        ("kymograph", ("sigma_act_Pa", 5000.0)),
        ("kymograph", ("E_Pa", 2300.0)),
        ("kymograph", ("eta_Pa_s", 6.8e6)),
        ("kymograph", ("gamma_Pa_s_per_um2", 3.0e4)),
        ("strain_energy", ("E_Pa", 2300.0)),
        ("strain_energy", ("eta_Pa_s", 6.8e6)),
        ("strain_energy", ("sigma_out_Pa", 150.0)),
    ],
)
def test_the_scale_parameter_is_its_value_exactly(scene, scale):
    """The scale choice fixes a parameter by convention: it is reported at that value to the
    last bit, not as (value / f) f to rounding. A value 1 ulp off made a zero-width interval
    miss the (scaled) truth and changed a coverage in the recovery table."""
    from rhofit.fit.coords import EnergyCoords, KymographCoords

    table = read_parameter_table(ROOT / "config" / "parameters.tsv")
    coords = (
        KymographCoords(table[scene], scale)
        if scene == "kymograph"
        else EnergyCoords(table[scene], scale, 2)
    )
    rng = np.random.default_rng(3)
    lo = np.array([c.lower for c in coords.coords])
    hi = np.array([c.upper for c in coords.coords])
    for _ in range(200):
        assert coords.to_physical(rng.uniform(lo, hi))[scale[0]] == scale[1]
