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
