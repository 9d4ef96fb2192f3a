"""Tests between conditions: Mann–Whitney U p-values, Holm corrected per quantity, as a table
the boxplots draw from."""

import numpy as np
import pandas as pd
import pytest

from rhofit.io.tables import write_parquet
from rhofit.studies.conditions import TEST_COLUMNS, condition_tests, holm


def test_holm_on_p_values_checked_by_hand():
    # sorted 0.01 < 0.02 < 0.03 < 0.04 with m = 4: 4*0.01 = 0.04, 3*0.02 = 0.06,
    # 2*0.03 = 0.06, 1*0.04 = 0.04 -> running maximum 0.04, 0.06, 0.06, 0.06
    p = np.array([0.03, 0.01, 0.04, 0.02])
    np.testing.assert_allclose(holm(p), [0.06, 0.04, 0.06, 0.06])
    # capped at 1, and monotone in the raw p
    np.testing.assert_allclose(holm(np.array([0.5, 0.6])), [1.0, 1.0])
    assert holm(np.array([])).size == 0


def _params(values: dict[str, list[float]], parameter="tau_s") -> pd.DataFrame:
    rows = [
        {"cell_id": f"{c}_{i}", "condition": c, "scene": "kymograph", "parameter": parameter,
         "value": v}
        for c, vs in values.items()
        for i, v in enumerate(vs)
    ]  # fmt: skip
    return pd.DataFrame(rows)


def test_condition_tests_by_hand():
    # a entirely below b (3 x 3 cells): U = 0, exact two-sided p = 2 / C(6, 3) = 0.1;
    # b entirely above c: U = 9, p = 0.1; a and c interleaved. Three pairs: the smallest p
    # is multiplied by 3.
    params = _params({"a": [1, 2, 3], "b": [10, 11, 12], "c": [1.5, 2.5, 3.5]})
    t = condition_tests(params, ("tau_s",), ["a", "b", "c"])
    assert list(t.columns) == list(TEST_COLUMNS)
    assert list(zip(t.condition_a, t.condition_b, strict=True)) == [
        ("a", "b"),
        ("a", "c"),
        ("b", "c"),
    ]
    ab = t.iloc[0]
    assert ab.U == 0 and ab.p == pytest.approx(0.1)
    bc = t.iloc[2]
    assert bc.U == 9 and bc.p == pytest.approx(0.1)
    ac = t.iloc[1]
    assert ac.U == 3  # a > c in 3 of the 9 pairs: 2 > 1.5, 3 > 1.5, 3 > 2.5
    np.testing.assert_allclose(t.p_holm, holm(t.p.to_numpy()))
    assert t.p_holm.iloc[0] == pytest.approx(0.3)  # 3 x 0.1, the smallest of three


def test_a_condition_with_one_cell_and_a_fixed_stress_are_left_out():
    params = _params({"a": [1, 2], "b": [3], "c": [0.0, 0.0]})
    assert condition_tests(params, ("tau_s",), ["a", "b", "c"]).empty
    tied = condition_tests(_params({"a": [2, 2], "c": [2, 2]}), ("tau_s",), ["a", "c"])
    assert tied.U.tolist() == [2.0] and tied.p.tolist() == [1.0]


def test_the_table_is_written_and_read_back(tmp_path):
    params = pd.concat([
        _params({"a": [1, 2, 3], "b": [10, 11, 12]}),
        _params({"a": [5, 6], "b": [5.5, 7]}, parameter="ell_um"),
    ])  # fmt: skip
    t = condition_tests(params, ("tau_s", "ell_um", "tau_s"), ["a", "b"])
    assert t.parameter.tolist() == ["tau_s", "ell_um"]  # once each, in the order asked
    path = write_parquet(t, tmp_path / "condition_tests.parquet")
    pd.testing.assert_frame_equal(pd.read_parquet(path), t)


def test_the_boxplots_write_the_table_p_values():
    from rhofit.plots.boxplots import boxplots

    params = _params({"a": [1, 2, 3], "b": [10, 11, 12]}).assign(
        ci_low=np.nan, ci_high=np.nan, identifiability="identifiable"
    )
    tests = condition_tests(params, ("tau_s",), ["a", "b"])
    fig = boxplots(params, ("tau_s",), ["a", "b"], "t", tests=tests)
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert "a vs b: p = 0.1" in texts
