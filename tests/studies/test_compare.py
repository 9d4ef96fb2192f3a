"""The comparison pooled: the verdict per condition, the confusion on cells of known rheology,
every model's parameters with the truth of the model a cell was drawn from."""

import numpy as np
import pandas as pd
import pytest

from rhofit.fit.compare import comparison_table
from rhofit.studies.compare import (
    comparison_markdown,
    confusion,
    pool_model_parameters,
    pooled_verdict,
)


def _table():
    rows = []
    # two Maxwell cells (one won by Maxwell, one by Kelvin-Voigt) and one Kelvin-Voigt control
    for cid, cond, ll_kv, ll_mx in (("a", "3T3", -20.0, -10.0), ("b", "3T3", -10.0, -11.0),
                                    ("k", "kv_control", -5.0, -30.0)):  # fmt: skip
        cell = [
            dict(cell_id=cid, condition=cond, scene="kymograph", model="kelvin_voigt",
                 loglik=ll_kv, n_params=6, n_points=100),
            dict(cell_id=cid, condition=cond, scene="kymograph", model="maxwell",
                 loglik=ll_mx, n_params=6, n_points=100),
        ]  # fmt: skip
        rows.append(comparison_table(cell))
    return pd.concat(rows, ignore_index=True)


TRUTH = pd.DataFrame(
    dict(cell_id=["a", "b", "k", "k"], condition=["3T3", "3T3", "kv_control", "kv_control"],
         scene="kymograph", model=["maxwell", "maxwell", "kelvin_voigt", "kelvin_voigt"],
         parameter=["tau_s", "tau_s", "tau_s", "E_Pa"], value=[3000.0, 2000.0, 600.0, 2300.0],
         unit=["s", "s", "s", "Pa"])
)  # fmt: skip


def test_confusion_counts_the_winners_per_rheology_drawn_from():
    conf = confusion(_table(), TRUTH).set_index(["truth_model", "model"])
    assert conf.loc[("maxwell", "maxwell"), ["cells", "wins"]].tolist() == [2, 1]
    assert conf.loc[("maxwell", "kelvin_voigt"), "share"] == pytest.approx(0.5)
    assert conf.loc[("kelvin_voigt", "kelvin_voigt"), "share"] == 1.0
    assert conf.loc[("kelvin_voigt", "maxwell"), "wins"] == 0
    assert confusion(_table(), None).empty
    # a truth table without a model column (written before the controls): every cell Maxwell
    old = confusion(_table(), TRUTH.drop(columns="model"))
    assert set(old.truth_model) == {"maxwell"} and old.cells.max() == 3


def test_model_parameters_take_the_truth_of_their_own_model_only():
    rows = pd.DataFrame(
        dict(cell_id=["k", "k", "a", "a"], condition=["kv_control", "kv_control", "3T3", "3T3"],
             scene="kymograph", model=["kelvin_voigt", "maxwell", "kelvin_voigt", "maxwell"],
             parameter="tau_s", kind="combination", value=[610.0, 1e9, 500.0, 2900.0],
             ci_low=[450.0, 1e8, 400.0, 2000.0], ci_high=[800.0, 1e10, 700.0, 4000.0],
             interval=["wald", "profile", "wald", "profile"])
    )  # fmt: skip
    out = pool_model_parameters([rows], TRUTH, {}).set_index(["cell_id", "model"])
    assert out.truth[("k", "kelvin_voigt")] == 600.0 and out.truth[("a", "maxwell")] == 3000.0
    assert out.truth[["k", "a"]].isna().sum() == 2  # the other model's rows: no truth
    text = comparison_markdown(
        pooled_verdict(_table()), confusion(_table(), TRUTH), out.reset_index()
    )
    assert "| kymograph | kv_control | 1 | kelvin_voigt |" in text
    # |610 - 600| / 600, and its interval 450-800 s covers the truth
    assert "| kymograph | kelvin_voigt | tau_s | 1 | 1.7% | 1 of 1 |" in text
    # without intervals (comparison.intervals: none) the coverage is not claimed
    bare = out.reset_index().assign(ci_low=np.nan, ci_high=np.nan, interval="")
    text = comparison_markdown(pooled_verdict(_table()), confusion(_table(), TRUTH), bare)
    assert "| kymograph | kelvin_voigt | tau_s | 1 | 1.7% | – |" in text


def test_a_tie_counts_one_win_and_a_failed_cell_none():
    tie = comparison_table(
        [dict(cell_id="t", condition="3T3", scene="kymograph", model=m, loglik=-5.0,
              n_params=6, n_points=100) for m in ("kelvin_voigt", "maxwell")]
    )  # fmt: skip
    failed = comparison_table(
        [dict(cell_id="f", condition="3T3", scene="kymograph", model=m, loglik=float("nan"),
              n_params=6, n_points=100) for m in ("kelvin_voigt", "maxwell")]
    )  # fmt: skip
    truth = pd.DataFrame(dict(cell_id=["t", "f"], model="maxwell", scene="kymograph",
                              condition="3T3", parameter="tau_s", value=1.0, unit="s"))  # fmt: skip
    conf = confusion(pd.concat([tie, failed], ignore_index=True), truth).set_index("model")
    assert conf.cells.max() == 2 and conf.wins.sum() == 1  # the tie once, the failure never
    assert conf.wins.kelvin_voigt == 1  # the first model of the tie in the table's order


def test_the_maxwell_pool_takes_only_the_truth_of_maxwell_cells(tmp_path):
    from rhofit.studies.pool import in_condition_order, pool_parameters

    rows = pd.DataFrame(
        dict(cell_id=["k", "a"], condition=["kv_control", "3T3"], scene="kymograph",
             parameter="tau_s", kind="combination", value=[1e9, 2900.0])
    )  # fmt: skip
    rows.to_parquet(tmp_path / "fits.parquet")
    pooled = pool_parameters([tmp_path / "fits.parquet"], TRUTH, {}, ["3T3", "kv_control"])
    assert pooled.cell_id.tolist() == ["a", "k"]  # the conditions, then the controls
    assert pooled.truth.tolist()[0] == 3000.0 and pd.isna(pooled.truth.tolist()[1])
    mixed = pd.DataFrame(dict(condition=["x", "kv_control", "3T3", "3T3"], n=[1, 2, 3, 4]))
    assert in_condition_order(mixed, ["3T3", "kv_control"]).n.tolist() == [3, 4, 2, 1]
