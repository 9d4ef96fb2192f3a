"""One vocabulary of the quantities rhofit fits and reports: the parameter registry.

Every physical parameter, reported combination and nuisance term has one entry
(:class:`Quantity`): its id (the keys of ``rhofit simulate``'s P.yaml and the ``parameter``
column of the tables), unit, label for figures, kind, the scenes it belongs to, whether it
is numbered per pulse in the strain-energy scene (``tau_act_s_2``), and how it scales under
the scale choice of a fit. Fit, pool, plots, synth, readers and writers look quantities up
here (:func:`quantity`, :func:`base_id`, :func:`unit_of`, :func:`label_of`); nothing else
parses the suffixes of an id. A new model term needs one entry here (and a row in
``config/parameters.tsv`` if it is fitted).

Scale choice (docs/fitting.md): the kymograph scene identifies stresses, E, η and γ only up
to one common factor k (they all scale as k), and the strain-energy scene E and η as k and
the stresses as √k (the energy is σ²/E); ``scaling`` holds the exponent per scene.

>>> quantity("tau_act_s_2").per_pulse, unit_of("sigma_act_sq_over_E_Pa_1")
(True, 'Pa')
>>> base_id("tau_act_s_2"), base_id("ell_um")
('tau_act_s', 'ell_um')
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from rhofit.models.protocol import Pulse, StressProtocol, delayed
from rhofit.models.rheology import RHEOLOGY_PARAMETERS, make_bar

__all__ = [
    "Quantity",
    "ParameterSpec",
    "QUANTITIES",
    "SCENES",
    "STRESSES",
    "PARAMETER_IDS",
    "PULSE_IDS",
    "NUISANCE_IDS",
    "OPTIONAL_IDS",
    "TERM_NAMES",
    "quantity",
    "base_id",
    "pulse_number",
    "unit_of",
    "label_of",
    "scaling_of",
    "rescaled",
    "build_model",
]

#: the records rhofit fits: marked kymograph paths (glass) and strain-energy traces (substrate)
SCENES = ("kymograph", "strain_energy")
#: the stresses of the protocol (the active stress of a pulse, its relaxed value, background)
STRESSES = ("sigma_act_Pa", "sigma_rel_Pa", "sigma_out_Pa")


@dataclass(frozen=True)
class Quantity:
    """One quantity of the tables.

    ``kind``: ``parameter`` (physical, a key of P.yaml), ``combination`` (what the data
    identify, e.g. ``tau_s = eta/E``), ``nuisance`` (a term of the record, not of the
    model) or ``geometry`` (the sheet's). ``scenes``: where it is a parameter of the fit or
    reported. ``per_pulse``: in the strain-energy scene, one per pulse, numbered from 1.
    ``scaling``: ``(scene, exponent)`` pairs, the power of the scale factor k it goes with
    (absent: 0, scale-free).
    """

    id: str
    unit: str
    label: str
    kind: str
    scenes: tuple[str, ...]
    per_pulse: bool = False
    scaling: tuple[tuple[str, float], ...] = ()


_K = "kymograph"
_S = "strain_energy"


def _stress_entries() -> list[Quantity]:
    out = []
    for sid in STRESSES:
        name = sid.removesuffix("_Pa").replace("sigma_", "")
        pulse = sid != "sigma_out_Pa"
        out += [
            Quantity(sid, "Pa", f"sigma_{name} (Pa)", "parameter", (_K, _S), pulse,
                     ((_K, 1.0), (_S, 0.5))),
            Quantity(f"sigma_{name}_over_gamma_um2_per_s", "um^2/s",
                     f"sigma_{name}/gamma (um^2/s)", "combination", (_K,)),
            Quantity(f"sigma_{name}_over_c_eta_per_s", "1/s", f"sigma_{name}/(c eta) (1/s)",
                     "combination", (_K,)),
            Quantity(f"sigma_{name}_sq_over_E_Pa", "Pa", f"sigma_{name}^2/E (Pa)", "combination",
                     (_S,), pulse),
        ]  # fmt: skip
    return out


QUANTITIES: dict[str, Quantity] = {
    q.id: q
    for q in (
        # the seed's modulus E = 2G (docs/model.md, item 15)
        Quantity("E_Pa", "Pa", "E = 2G (Pa)", "parameter", (_K, _S), False, ((_K, 1.0), (_S, 1.0))),
        Quantity(
            "eta_Pa_s", "Pa s", "eta (Pa s)", "parameter", (_K, _S), False, ((_K, 1.0), (_S, 1.0))
        ),
        Quantity(
            "gamma_Pa_s_per_um2",
            "Pa s/um^2",
            "gamma (Pa s/um^2)",
            "parameter",
            (_K,),
            False,
            ((_K, 1.0),),
        ),
        *_stress_entries(),
        Quantity("tau_act_s", "s", "tau_act (s)", "parameter", (_K, _S), True),
        Quantity("tau_rel_s", "s", "tau_rel (s)", "parameter", (_K, _S), True),
        Quantity("lp_um", "um", "l_p (um)", "parameter", (_S,)),
        # the other rheologies' elements (rhofit.models.rheology; fitted by rhofit.fit.compare)
        Quantity(
            "E_inf_Pa",
            "Pa",
            "E_inf, SLS (Pa)",
            "parameter",
            (_K, _S),
            False,
            ((_K, 1.0), (_S, 1.0)),
        ),
        Quantity(
            "E2_Pa", "Pa", "E2, Burgers (Pa)", "parameter", (_K, _S), False, ((_K, 1.0), (_S, 1.0))
        ),
        Quantity(
            "eta2_Pa_s",
            "Pa s",
            "eta2, Burgers (Pa s)",
            "parameter",
            (_K, _S),
            False,
            ((_K, 1.0), (_S, 1.0)),
        ),
        Quantity("tau_s", "s", "tau = eta/E (s)", "combination", (_K, _S)),
        Quantity("ell_um", "um", "ell = sqrt(c eta/gamma) (um)", "combination", (_K,)),
        Quantity("diffusivity_um2_per_s", "um^2/s", "c E/gamma (um^2/s)", "combination", (_K,)),
        Quantity("drift_pJ_per_h", "pJ/h", "baseline drift (pJ/h)", "nuisance", (_S,)),
        # optional: the stress's delay behind the light (build_model; fitted in log10)
        Quantity("lag_s", "s", "light-to-stress lag (s)", "parameter", (_K, _S)),
        # the cell's geometry (the sheet's columns; in the truth tables of synthetic cells)
        Quantity("L_um", "um", "L (um)", "geometry", (_K, _S)),
        Quantity("l0_um", "um", "l0 (um)", "geometry", (_K, _S)),
        Quantity("width_um", "um", "fibre width (um)", "geometry", (_S,)),
    )  # fmt: skip
}

#: the physical parameters of each scene, in the order of the parameter table
PARAMETER_IDS = {
    _K: ("E_Pa", "eta_Pa_s", "gamma_Pa_s_per_um2", "sigma_act_Pa", "sigma_rel_Pa",
         "sigma_out_Pa", "tau_act_s", "tau_rel_s"),
    _S: ("E_Pa", "eta_Pa_s", "sigma_out_Pa", "sigma_act_Pa", "tau_act_s", "tau_rel_s",
         "sigma_rel_Pa", "lp_um"),
}  # fmt: skip
#: the parameters numbered per pulse in the strain-energy scene
PULSE_IDS = ("sigma_act_Pa", "tau_act_s", "tau_rel_s", "sigma_rel_Pa")
#: optional parameters (both scenes): a table without them fits without them (a lag of 0)
OPTIONAL_IDS = ("lag_s",)
#: the optional terms a fit tests against the fit without them (rhofit.fit.nuisance), by id:
#: their short name in the status notes and the pooled columns (``<name>_p``,
#: ``<name>_delta_aicc`` of results/fits.parquet)
TERM_NAMES = {"drift_pJ_per_h": "drift", "lag_s": "lag"}
#: optional nuisance terms per scene (a linear baseline drift of the strain energy, pJ/h)
NUISANCE_IDS = {
    s: tuple(q.id for q in QUANTITIES.values() if q.kind == "nuisance" and s in q.scenes)
    for s in SCENES
}


def pulse_number(name: str) -> int | None:
    """The pulse of a numbered id (``tau_act_s_2`` -> 2), None for an unnumbered one."""
    head, _, tail = name.rpartition("_")
    if tail.isdigit() and head in QUANTITIES and QUANTITIES[head].per_pulse:
        return int(tail)
    return None


def base_id(name: str) -> str:
    """The registry id of a table's name: ``tau_act_s_2`` -> ``tau_act_s``; others unchanged."""
    return name.rpartition("_")[0] if pulse_number(name) is not None else name


def quantity(name: str) -> Quantity:
    """The registry entry of a table's name (pulse numbers allowed); KeyError if unknown."""
    return QUANTITIES[base_id(name)]


def unit_of(name: str) -> str:
    """The unit of a table's name ('' for a name the registry does not hold)."""
    q = QUANTITIES.get(base_id(name))
    return q.unit if q else ""


def label_of(name: str) -> str:
    """The figure label of a table's name, with its pulse (the name itself if unknown)."""
    q = QUANTITIES.get(base_id(name))
    if q is None:
        return name
    n = pulse_number(name)
    return q.label if n is None else f"{q.label}, pulse {n}"


def scaling_of(name: str, scene: str) -> float:
    """The exponent of the scale factor k that ``name`` goes with in ``scene`` (0: none)."""
    q = QUANTITIES.get(base_id(name))
    return dict(q.scaling).get(scene, 0.0) if q else 0.0


def rescaled(values: Mapping[str, float], scene: str, scale: tuple[str, float]) -> dict:
    """``values`` (by name) under the scale choice ``scale = (parameter, value)`` of
    ``scene``: each quantity times k**power (:func:`scaling_of`), k such that the scale
    parameter takes ``value``. Where ``values`` has no positive value of the scale parameter,
    every quantity that goes with the scale is NaN; the others are unchanged."""
    pid, value = scale
    power = scaling_of(pid, scene)
    if not power:
        return dict(values)
    own = values.get(pid, 0.0)
    k = (value / own) ** (1.0 / power) if own > 0 else math.nan
    return {n: v * k**p if (p := scaling_of(n, scene)) else v for n, v in values.items()}


@dataclass(frozen=True)
class ParameterSpec:
    """One row of the parameter table (``config/parameters.tsv``): what is fitted in a scene,
    on which scale (``log10`` | ``lin``), within which bounds, from which nominal value."""

    parameter_id: str
    scene: str
    scale: str
    lower: float
    upper: float
    nominal: float
    estimate: bool
    unit: str = ""
    description: str = ""


def build_model(
    phys: Mapping[str, float],
    scene: str,
    L_um: float,
    l0_um: float,
    pulses: tuple[tuple[float, float], ...],
    history_s: float = 0.0,
    width_um: float | None = None,
    rheology: str = "maxwell",
):
    """The bar and the protocol of a parameter set: the one place a set of ids becomes a model.

    ``scene``: the record's, ``kymograph`` (the glass bar: friction γ) or ``strain_energy``
    (the substrate bar: springs of ``lp_um``, or of ``kN_Pa_per_um2`` if ``phys`` gives that
    instead, and the fibre's ``width_um``). ``rheology``: the bar's material
    (:data:`~rhofit.models.rheology.RHEOLOGIES`; its elements are read from ``phys``, e.g.
    ``E_inf_Pa`` for the standard linear solid). ``pulses``: ``(t_on_s, t_off_s)`` of the
    light each; a pulse's parameters are looked up numbered (``tau_act_s_2``) and else shared
    (``tau_act_s``); ``sigma_rel_Pa`` and ``sigma_out_Pa`` default to 0. ``lag_s`` (default
    0) delays the stress behind the light: every pulse of the protocol starts and ends that
    much after its light.

    >>> bar, prot = build_model({"E_Pa": 2300, "eta_Pa_s": 6.8e6, "gamma_Pa_s_per_um2": 3e4,
    ...     "sigma_act_Pa": 5000, "tau_act_s": 60, "tau_rel_s": 120, "lag_s": 30},
    ...     "kymograph", 30.0, 2.5, ((300.0, 900.0),))
    >>> prot.pulses[0].t_on_s, prot.pulses[0].t_off_s
    (330.0, 930.0)
    """
    if scene not in SCENES:
        msg = f"scene must be one of {', '.join(SCENES)}, got {scene!r}"
        raise ValueError(msg)
    material = {pid: phys[pid] for pid in RHEOLOGY_PARAMETERS[rheology]}
    if scene == "kymograph":
        bar = make_bar(
            rheology,
            "glass",
            gamma_Pa_s_per_um2=phys["gamma_Pa_s_per_um2"],
            L_um=L_um,
            l0_um=l0_um,
            **material,
        )
    else:
        springs = (
            {"lp_um": phys["lp_um"]}
            if "lp_um" in phys
            else {"kN_Pa_per_um2": phys["kN_Pa_per_um2"]}
        )
        bar = make_bar(
            rheology, "substrate", width_um=width_um, L_um=L_um, l0_um=l0_um, **springs, **material
        )

    def of_pulse(pid: str, i: int, default: float | None = None) -> float:
        for key in (f"{pid}_{i}", pid):
            if key in phys:
                return phys[key]
        if default is None:
            raise KeyError(f"{pid} (or {pid}_{i})")
        return default

    prot_pulses = tuple(
        Pulse(
            a,
            b,
            of_pulse("sigma_act_Pa", i),
            of_pulse("tau_act_s", i),
            of_pulse("tau_rel_s", i),
            of_pulse("sigma_rel_Pa", i, 0.0),
        )
        for i, (a, b) in enumerate(delayed(pulses, phys.get("lag_s", 0.0)), start=1)
    )
    return bar, StressProtocol(phys.get("sigma_out_Pa", 0.0), prot_pulses, history_s)
