"""The verification report runs end to end and says what it should (quick sweep)."""

import numpy as np
import pandas as pd

from rhofit.verification.report import build_report


def test_quick_report(tmp_path):
    out = build_report(tmp_path / "verification", quick=True, repeats=1)
    for name in ("work_precision", "stiff_cases", "stability"):
        assert (out / f"{name}.parquet").is_file()
    for name in ("work_precision", "stiff_cases", "stability"):
        assert (out / f"{name}.png").stat().st_size > 10_000
        assert (out / f"{name}.svg").is_file()
    wp = pd.read_parquet(out / "work_precision.parquet")
    exact = wp[wp.solver == "exact"]
    assert exact.error.min() < 1e-6
    # the compiled kernel and its NumPy oracle: the same modes and errors at every tolerance
    oracle = wp[wp.solver == "exact (NumPy)"]
    keys = ["problem", "tol"]
    both = exact.merge(oracle, on=keys, suffixes=("", "_numpy"))
    assert len(both) == len(exact) == 4
    assert (both.modes == both.modes_numpy).all()
    np.testing.assert_allclose(both.error, both.error_numpy, rtol=1e-3, atol=1e-12)
    st = pd.read_parquet(out / "stiff_cases.parquet")
    default = st[(st.solver == "fe-bdf2") & (st.resolution == "default")]
    assert len(default) == 18 and default.bounded.all() and (default.error < 1e-3).all()
    stab = pd.read_parquet(out / "stability.parquet")
    seed = stab[stab.solver == "seed"].set_index("dt_over_bound")
    assert seed.loc[0.95, "stable"] and not seed.loc[1.05, "stable"]
    implicit = stab[stab.solver.str.startswith("fe-bdf")]
    assert implicit.stable.all() and np.all(implicit.error < 0.1)
    text = (out / "summary.md").read_text()
    assert "Stiff cases" in text and "diverged" in text


def test_timed_stops_repeating_at_its_budget(monkeypatch):
    """A solve is repeated ``repeats`` times, but once the solves have taken ``budget_s`` no
    more (a zero budget still solves once); the solution and the fastest time come back."""
    from rhofit.verification import bar

    calls = []
    inner = bar.simulate

    def counted(*args, **kwargs):
        calls.append(1)
        return inner(*args, **kwargs)

    monkeypatch.setattr(bar, "simulate", counted)
    problem = bar.kymograph_problem()
    sol, t, msg = bar.timed(problem, "exact", repeats=4)
    assert len(calls) == 4 and sol is not None and t > 0 and msg == ""
    calls.clear()
    sol, t, msg = bar.timed(problem, "exact", repeats=4, budget_s=0.0)
    assert len(calls) == 1 and sol is not None and t > 0
