"""Shared test set-up: headless plotting, strict floating point, a seeded generator."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
np.seterr(all="raise", under="ignore")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20170619)


def pytest_configure(config):
    """Compile (or load) the numba kernels once, in the controlling process, before pytest's
    workers start: two workers compiling at once may each compile, and numba's cache index
    is updated without a lock (docs/verification.md)."""
    if hasattr(config, "workerinput"):  # an xdist worker: the controller has done it
        return
    from rhofit.fit import kernel_energy, kernel_kymograph
    from rhofit.solvers import warm_kernels

    warm_kernels()
    kernel_kymograph.warm()
    kernel_energy.warm()
