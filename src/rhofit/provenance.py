"""What produced a set of results: package versions, Python, platform, seeds and options.

Written next to the pooled tables (``results/provenance.json``) so that a result can be
traced and rerun. No time stamps: two runs of the same inputs with the same software give
byte-identical files.
"""

from __future__ import annotations

import platform
import sys
from importlib import metadata

__all__ = ["PACKAGES", "environment", "provenance"]

#: the packages whose versions can change a number in the results
PACKAGES = (
    "rhofit",
    "numpy",
    "scipy",
    "pandas",
    "pyarrow",
    "matplotlib",
    "seaborn",
    "snakemake",
    "roifile",
    "tifffile",
    "PyYAML",
)


def environment() -> dict:
    """Python, platform and the installed versions of :data:`PACKAGES`."""
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {
        "python": sys.version.split()[0],
        "implementation": platform.python_implementation(),
        "platform": f"{platform.system()} {platform.machine()}",
        "packages": versions,
    }


def provenance(fit_config: dict, fits_meta) -> dict:
    """The environment, the ``fit`` options of the config, and every cell's seed and status.

    ``fits_meta``: the pooled per-cell table (``results/fits.parquet``).
    """
    cells = {
        str(r.cell_id): {
            "seed_entropy": int(r.seed_entropy),
            "seed_spawn_key": int(r.seed_spawn_key),
            "status": str(r.status),
        }
        for r in fits_meta.sort_values("cell_id").itertuples()
    }
    return {"environment": environment(), "fit": fit_config, "cells": cells}
