import numpy as np
import pandas as pd
import pytest
from test_fit_cell import ROOT

from rhofit.fit.parameters import read_parameter_table
from rhofit.io.errors import InputError
from rhofit.pool import overall_coverage, recovery, scaled_truth


def test_shipped_table():
    table = read_parameter_table(ROOT / "config" / "parameters.tsv")
    assert table["kymograph"]["sigma_act_Pa"].estimate
    assert not table["strain_energy"]["lp_um"].estimate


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


def test_recovery_counts_only_identifiable_pairs():
    df = pd.DataFrame(
        [
            _row("a", 110.0, 90.0, 130.0, "identifiable"),
            _row("b", 150.0, 140.0, 160.0, "identifiable"),
            _row("c", 900.0, 50.0, np.inf, "practically_non_identifiable"),
        ]
    )
    rec = recovery(df).iloc[0]
    assert rec.n_cells == 2 and rec.n_total == 3
    assert rec.median_rel_error == pytest.approx(0.3)
    assert rec.coverage == pytest.approx(0.5)
    assert overall_coverage(df) == pytest.approx(0.5)
