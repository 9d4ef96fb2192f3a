"""The multistart: its starts, the early stop when two starts agree, and the restart."""

import dataclasses

import numpy as np

from rhofit.fit.optimize import FitOptions, multistart


def _bowl(x):
    """One basin at (1, -1), f = 0 there."""
    return float(np.sum((x - np.array([1.0, -1.0])) ** 2))


def _run(options, fun=_bowl, extra=()):
    lo, hi = np.full(2, -3.0), np.full(2, 3.0)
    seed = np.random.SeedSequence(5)
    return multistart(fun, np.zeros(2), lo, hi, options, seed, extra_starts=extra)


def test_every_start_runs_by_default_and_the_best_is_the_minimum():
    results, best, _ = _run(FitOptions(n_starts=4))
    assert len(results) == 4
    np.testing.assert_allclose(best.x, [1.0, -1.0], atol=2e-3)


def test_two_agreeing_starts_end_the_random_ones_but_never_the_given_ones():
    options = FitOptions(n_starts=4, starts_agree=0.05)
    results, best, _ = _run(options)
    assert len(results) == 2  # the nominal start and the first random one found the basin
    np.testing.assert_allclose(best.x, [1.0, -1.0], atol=2e-3)
    extra = (np.array([2.0, 2.0]), np.array([-2.0, 2.0]))
    results, _, _ = _run(options, extra=extra)
    assert len(results) == 3  # nominal, both given starts (they agree), no random one
    off = dataclasses.replace(options, starts_agree=0.0)
    assert len(_run(off, extra=extra)[0]) == 6


def test_starts_agreeing_above_the_lowest_f_do_not_stop_the_search():
    """Only agreement on the lowest f found ends the search. (On a cell it may still end in
    a basin above one no start has found: that is why the default runs every start.)"""

    def two_basins(x):  # a shallow basin around the nominal start, the deep one far away
        return min(float(np.sum(x**2)) + 1.0, float(np.sum((x - 2.5) ** 2)))

    options = FitOptions(n_starts=6, starts_agree=0.05, start_spread=3.0)
    results, best, _ = _run(options, fun=two_basins)
    assert best.f < 1e-3  # one start found the deep basin...
    assert sum(abs(r.f - 1.0) < 0.05 for r in results) >= 2  # ...many agree on the shallow
    assert len(results) == 6  # and none of those ended the search
