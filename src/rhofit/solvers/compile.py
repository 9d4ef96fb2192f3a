"""Compiling the exact solvers' kernels with numba: one place for the decorator, the disk
cache's upkeep and the arrays the kernels take (docs/verification.md, "The compiled
kernels")."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["jit", "plain"]


def jit(namespace: dict, functions: dict, depends: tuple[str, ...] = ()) -> None:
    """Bind each of ``functions`` in ``namespace`` (a module's globals) as compiled code
    (numba, cached on disk), all of them before any is compiled, so that the callers call
    machine code; the modules of the other kernels reach these helpers as attributes of
    ``rhofit.solvers.kernel``, after its ``compiled()``, and name its file in ``depends``."""
    import numba

    if depends:
        _drop_stale_cache(namespace["__file__"], depends)
    for name, fn in functions.items():
        namespace[name] = numba.njit(cache=True, error_model="numpy")(fn)


def _drop_stale_cache(module_file: str, depends: tuple[str, ...]) -> None:
    """numba checks a cache entry against its own source file alone (numba issue 1833), but
    a kernel compiled in another module holds this module's helpers too: its entries (in
    the default place, ``__pycache__`` beside the source) are dropped when a file it
    depends on is newer, so that an edit of a helper recompiles its callers."""
    src = Path(module_file)
    cache_dir = src.parent / "__pycache__"
    newest = max(Path(d).stat().st_mtime for d in depends)
    for index in cache_dir.glob(f"{src.stem}.*.nbi"):
        try:
            if index.stat().st_mtime < newest:
                for data in cache_dir.glob(index.name[: -len(".nbi")] + ".*.nbc"):
                    data.unlink(missing_ok=True)
                index.unlink(missing_ok=True)
        except OSError:  # another process dropped or rewrote it meanwhile
            continue


def plain(a, dtype=np.float64) -> np.ndarray:
    """``a`` as a writable C-contiguous array of ``dtype`` (a copy if it is read-only or
    strided): numba compiles a kernel once per argument type, and a read-only array is
    another type."""
    return np.require(a, dtype, ["C", "W"])
