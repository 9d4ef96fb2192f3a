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


def pytest_collection_modifyitems(config, items):
    """The end-to-end pipeline tests first (stable otherwise): the longest file, one run of
    the tiny configuration shared by its tests, so that with two workers (pytest-xdist,
    --dist loadfile) it runs beside the rest instead of after most of it."""
    items.sort(key=lambda item: item.path.name != "test_pipeline.py")
