"""The parameter table (``config/parameters.tsv``): PEtab-like, one row per parameter and scene.

Columns: ``parameter_id, scene, scale (log10 | lin), lower, upper, nominal, estimate (0 | 1),
unit, description``. Parameter ids are those of the registry
(:mod:`rhofit.models.parameters`), the keys of ``rhofit simulate``'s P.yaml; the
strain-energy pulse parameters apply to every pulse. Optional nuisance terms
(``NUISANCE_IDS``) may be listed: they are linear, signed, solved inside the objective
(scale ``lin``, fitted with estimate 1), and a table without them does not fit them. So may
the optional parameters (``OPTIONAL_IDS``: the light-to-stress lag ``lag_s``, fixed at 0 by
``lin 0 0 0 0`` or fitted in log10 with estimate 1); without a row the lag is 0.
"""

from __future__ import annotations

import math
from pathlib import Path

from rhofit.io.errors import InputError
from rhofit.io.tables import csv_rows, read_text_checked
from rhofit.models.parameters import NUISANCE_IDS, OPTIONAL_IDS, PARAMETER_IDS, ParameterSpec

__all__ = ["read_parameter_table"]

_COLUMNS = (
    "parameter_id",
    "scene",
    "scale",
    "lower",
    "upper",
    "nominal",
    "estimate",
    "unit",
    "description",
)


def read_parameter_table(path: str | Path) -> dict[str, dict[str, ParameterSpec]]:
    """``{scene: {parameter_id: spec}}``; every bad entry names the file and the line."""
    path = Path(path)
    rows = csv_rows(path, read_text_checked(path), delimiter="\t")
    if not rows:
        raise InputError(path, "empty parameter table")
    header_line, header = rows[0]
    header = [h.strip() for h in header]
    missing = [c for c in _COLUMNS[:7] if c not in header]
    if missing:
        raise InputError(path, f"missing column(s) {', '.join(missing)}", header_line)
    table: dict[str, dict[str, ParameterSpec]] = {"kymograph": {}, "strain_energy": {}}
    known = {
        scene: PARAMETER_IDS[scene] + NUISANCE_IDS[scene] + OPTIONAL_IDS
        for scene in ("kymograph", "strain_energy")
    }
    for n, r in rows[1:]:
        rec = dict(zip(header, (v.strip() for v in r), strict=False))
        scene, pid = rec.get("scene", ""), rec.get("parameter_id", "")
        if scene not in table:
            raise InputError(path, f"scene must be kymograph or strain_energy, got {scene!r}", n)
        if pid not in known[scene]:
            raise InputError(
                path,
                f"unknown parameter {pid!r} for the {scene} scene; known: "
                f"{', '.join(known[scene])}",
                n,
            )
        if pid in table[scene]:
            raise InputError(path, f"{pid} listed twice for the {scene} scene", n)
        scale = rec.get("scale", "")
        if scale not in ("log10", "lin"):
            raise InputError(path, f"{pid}: scale must be log10 or lin, got {scale!r}", n)
        try:
            lo, hi, nom = (float(rec[c]) for c in ("lower", "upper", "nominal"))
        except (KeyError, ValueError):
            raise InputError(path, f"{pid}: lower, upper and nominal must be numbers", n) from None
        if not all(map(math.isfinite, (lo, hi, nom))) or not lo <= nom <= hi:
            raise InputError(
                path, f"{pid}: need lower <= nominal <= upper, got {lo:g}, {nom:g}, {hi:g}", n
            )
        if scale == "log10" and lo <= 0:
            raise InputError(path, f"{pid}: a log10 parameter needs lower > 0, got {lo:g}", n)
        est = rec.get("estimate", "")
        if est not in ("0", "1"):
            raise InputError(path, f"{pid}: estimate must be 0 or 1, got {est!r}", n)
        if est == "1" and scale != "log10" and pid not in NUISANCE_IDS[scene]:
            raise InputError(
                path,
                f"{pid}: fitted parameters are fitted in log10 (positive "
                "and scale-free); set scale log10 or estimate 0",
                n,
            )
        table[scene][pid] = ParameterSpec(
            pid,
            scene,
            scale,
            lo,
            hi,
            nom,
            est == "1",
            rec.get("unit", ""),
            rec.get("description", ""),
        )
    for scene, ids in known.items():
        optional = NUISANCE_IDS[scene] + OPTIONAL_IDS
        absent = [p for p in ids if p not in table[scene] and p not in optional]
        if absent:
            raise InputError(path, f"the {scene} scene lacks {', '.join(absent)}")
    return table
