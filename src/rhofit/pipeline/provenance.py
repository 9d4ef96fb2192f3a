"""What produced a set of results: package versions, Python, platform, seeds and options.

Written next to the pooled tables (``results/provenance.json``) so that a result can be
traced and rerun. No time stamps: two runs of the same inputs with the same software give
byte-identical files.
"""

from __future__ import annotations

import platform
import sys
from importlib import metadata
from pathlib import Path

__all__ = ["PACKAGES", "environment", "provenance", "source_hash", "CODE_PARTS"]

#: which parts of the package each kind of job runs (a change in them reruns the job)
# every job imports these: io reads into the models' and the fit's value types
_BASE = (
    "__init__.py",
    "pipeline",
    "io",
    "models/__init__.py",
    "models/_checks.py",
    "models/parameters.py",
    "models/bar.py",
    "models/protocol.py",
    "fit/record.py",
)
_BAR = (
    "models/__init__.py",
    "models/bar.py",
    "models/protocol.py",
    "solvers/__init__.py",
    "solvers/base.py",
    "solvers/exact.py",
    "solvers/fields.py",
    "solvers/gram.py",
    "solvers/modal.py",
    # the compiled kernels the exact solvers call (SolverOptions.kernel)
    "solvers/compile.py",
    "solvers/kernel.py",
    "solvers/kernel_gram.py",
    "solvers/kernel_rheology.py",
    "solvers/elastic.py",
    "solvers/fe.py",
    "solvers/seed.py",
    "solvers/grid.py",
    # simulate dispatches the other rheologies to their solver: imported with the solvers
    "models/rheology.py",
    "solvers/rheology.py",
    "solvers/transfer.py",
)
#: the fit of one cell (the rheology comparison, _COMPARE, is its own part: changing it
#: reruns the comparisons, not the fits)
_FIT = tuple(
    f"fit/{m}.py"
    for m in (
        "__init__",
        "budget",
        "cell",
        "coords",
        "energy",
        "estimate",
        "evaluation",
        "intervals",
        "kernel_energy",
        "kernel_kymograph",
        "kymograph",
        "locate",
        "misfit",
        "noise",
        "nuisance",
        "objective",
        "optimize",
        "profiles",
        "record",
        "repair",
        "robust",
        "unit_fields",
    )
)
_COMPARE = ("fit/compare.py", "fit/rheologies.py", "fit/model_tables.py")
_TWOD = ("models/halfcell.py", "solvers/twod.py")
_NETWORK = ("models/network", "solvers/network.py")
CODE_PARTS = {
    "inputs": _BASE,
    "fit": (*_BASE, *_BAR, *_FIT),
    "compare": (*_BASE, *_BAR, *_FIT, *_COMPARE),
    "pool": (*_BASE, "fit/optimize.py", "studies/pool.py", "studies/report_text.py"),
    "comparison": (*_BASE, "fit/optimize.py", "studies/compare.py", "studies/pool.py", "plots"),
    "figures": (*_BASE, *_BAR, *_FIT, "plots", "studies/flow.py", "studies/stiffening.py",
                "studies/conditions.py"),
    "verification": (*_BASE, *_BAR, "verification/__init__.py", "verification/bar.py",
                     "verification/report.py", "plots"),
    "twod": (*_BASE, *_BAR, *_TWOD, "studies/twod_flow.py", "verification/twod.py", "plots"),
    "network": (*_BASE, *_BAR, *_TWOD, *_NETWORK, "studies/network.py",
                "verification/network.py", "plots"),
    "design": (*_BASE, *_BAR, *_FIT, "studies/design.py", "studies/synth.py"),
}  # fmt: skip


def source_hash(parts: tuple[str, ...], root: str | Path | None = None) -> str:
    """SHA-256 (16 hex digits) of the package's source files under ``parts``.

    Every byte counts, comments and docstrings too: a rerun more than strictly needed rather
    than results that silently belong to older code.

    ``parts``: subpackages or modules of ``rhofit`` (``"fit"``, ``"models/bar.py"``); ``root``: the
    package directory (default: the imported one). The pipeline gives each rule the hash of
    the parts it runs as a parameter, so that a change of the code reruns what it affects.
    """
    import hashlib

    base = Path(root) if root is not None else Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for part in sorted(parts):
        path = base / part
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for f in files:
            if f.is_file():
                digest.update(f.relative_to(base).as_posix().encode())
                digest.update(f.read_bytes())
    return digest.hexdigest()[:16]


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
    "scikit-fem",
    "statsmodels",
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
