"""Figures. They consume results only (tables written by the fits and the pool)."""

from __future__ import annotations

from pathlib import Path

from rhofit.io.tables import write_atomic

__all__ = ["save"]


def save(fig, path: str | Path, formats: tuple[str, ...] = ("png", "svg")) -> list[Path]:
    """Save ``fig`` as PNG and SVG next to each other (``path`` with any suffix)."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for ext in formats:
        p = path.with_suffix(f".{ext}")
        write_atomic(
            p, lambda tmp, ext=ext: fig.savefig(tmp, format=ext, dpi=150, bbox_inches="tight")
        )
        out.append(p)
    plt.close(fig)
    return out
