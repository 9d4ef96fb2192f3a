r"""Fit coordinates: the combinations of the parameters that the data of a scene can identify.

**Kymographs (glass).** The paths depend on the physical parameters only through

.. math::

    \tau = \eta/E, \quad \ell = \sqrt{c\eta/\gamma}, \quad s_j = \sigma_j/\gamma
    \ (j = act, rel, out), \quad \tau_{act}, \quad \tau_{rel},

because scaling :math:`E, \eta, \gamma` and every stress by one factor changes no path.
Nelder–Mead runs on the log10 of the non-linear coordinates (τ, ℓ, τ_act, τ_rel); the
:math:`s_j` (µm²/s) enter the paths linearly and are solved inside the objective. Derived
combinations, reported and profiled as well: the diffusivity :math:`D = \ell^2/\tau =
cE/\gamma` (µm²/s), which is what the paths fix when the Maxwell time exceeds the record
(τ and ℓ then slide together along :math:`\ell^2 \propto \tau`), and
:math:`r_j = \sigma_j/(c\eta) = s_j/\ell^2` (1/s), fixed by the paths of a fibre shorter than
its hydrodynamic length (which flows like a free viscous bar). Physical values follow from
one *scale choice* (config ``fit.scale``): one of :math:`E, \eta, \gamma, \sigma_{act},
\sigma_{rel}, \sigma_{out}` is set to a value; every one of them is
:math:`\gamma f_p(\text{coords})` (:math:`f_E = \ell^2/(c\tau)`, :math:`f_\eta = \ell^2/c`,
:math:`f_\gamma = 1`, :math:`f_{\sigma_j} = s_j`), so the scale fixes γ and with it the rest.

**Strain energy (substrate, l_p fixed).** The energy depends on
:math:`\tau = \eta/E`, :math:`q_j = \sigma_j^2/E` and the time constants (scaling
:math:`E, \eta` by k and the stresses by :math:`\sqrt k` changes nothing); the scale choice
fixes E. With ``lp = banerjee_marchetti`` the penetration length follows E (seed eq.
1.26), which breaks that symmetry: the coordinates are then E itself, :math:`\tau`, the
stresses and the time constants.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from rhofit.models.bar import BanerjeeMarchetti, lame_factor
from rhofit.models.parameters import ParameterSpec

__all__ = [
    "Coordinate",
    "LagCoordinate",
    "KymographCoords",
    "EnergyCoords",
    "STRESSES",
    "rate_name",
    "friction_name",
    "energy_name",
    "glass_combinations",
    "substrate_combinations",
]

STRESSES = ("sigma_act_Pa", "sigma_rel_Pa", "sigma_out_Pa")
_L10 = math.log10


def rate_name(stress: str) -> str:
    """``sigma_act_Pa`` -> ``sigma_act_over_c_eta_per_s`` (derived r_j = s_j / ell^2)."""
    return stress.replace("_Pa", "_over_c_eta_per_s")


def friction_name(stress: str) -> str:
    """``sigma_act_Pa`` -> ``sigma_act_over_gamma_um2_per_s`` (the fit coordinate s_j)."""
    return stress.replace("_Pa", "_over_gamma_um2_per_s")


def energy_name(stress: str) -> str:
    """``sigma_act_Pa_1`` -> ``sigma_act_sq_over_E_Pa_1`` (what a strain energy sees)."""
    return stress.replace("_Pa", "_sq_over_E_Pa")


def glass_combinations(phys: dict[str, float], stresses, c: float) -> dict[str, float]:
    """The scale-free combinations of the glass scene (kymographs), seed eq. 1.6-1.8 in units
    of gamma: ``tau_s`` = eta/E (the Maxwell time; the retardation time of a Kelvin–Voigt
    bar), ``ell_um`` = sqrt(c eta/gamma), each stress over gamma, ``diffusivity_um2_per_s``
    = c E/gamma, each stress over c eta. A bar without a viscosity (elastic) has no
    ``tau_s``, ``ell_um`` or stress over c eta."""
    g, E, eta = phys["gamma_Pa_s_per_um2"], phys["E_Pa"], phys.get("eta_Pa_s")
    out = {} if eta is None else {"tau_s": eta / E, "ell_um": math.sqrt(c * eta / g)}
    out |= {friction_name(s): phys[s] / g for s in stresses}
    out["diffusivity_um2_per_s"] = c * E / g
    if eta is not None:
        out |= {rate_name(s): phys[s] / (c * eta) for s in stresses}
    return out


def substrate_combinations(phys: dict[str, float], stresses) -> dict[str, float]:
    """The combinations a strain energy sees (substrate scene, l_p fixed): ``tau_s`` = eta/E
    and each stress squared over E."""
    E = phys["E_Pa"]
    out = {"tau_s": phys["eta_Pa_s"] / E} if "eta_Pa_s" in phys else {}
    return out | {energy_name(s): phys[s] ** 2 / E for s in stresses}


@dataclass(frozen=True)
class Coordinate:
    """One fit coordinate, fitted as log10 within [lower, upper] (log10 units)."""

    name: str
    unit: str
    lower: float
    upper: float
    nominal: float


def _clipped(name: str, unit: str, lo: float, hi: float, nominal: float) -> Coordinate:
    """A coordinate with its nominal value moved inside [lo, hi]."""
    return Coordinate(name, unit, lo, hi, min(max(nominal, lo), hi))


def _spec_log(spec: ParameterSpec) -> tuple[float, float, float]:
    return _L10(spec.lower), _L10(spec.upper), _L10(spec.nominal)


class LagCoordinate:
    """The optional light-to-stress lag ``lag_s`` (a delay of the protocol behind the light):
    a log10 coordinate where the table fits it, else its nominal value (0 if the table has no
    row). :meth:`without_lag`: the same coordinates for the model without a lag (its
    likelihood-ratio test), where the lag is 0 whatever its coordinate says."""

    def _set_up_lag(self, specs: dict[str, ParameterSpec], coords: list[Coordinate]) -> None:
        spec = specs.get("lag_s")
        self.has_lag = spec is not None
        self.lag_fitted = bool(spec is not None and spec.estimate)
        self.lag_nominal = spec.nominal if spec is not None else 0.0
        self.lag_off = False
        if self.lag_fitted:
            coords.append(Coordinate("lag_s", "s", *_spec_log(spec)))

    def without_lag(self):
        """A copy of these coordinates in which the lag is 0 (``lag_off``)."""
        reduced = copy.copy(self)
        reduced.lag_off = True
        return reduced

    def lag_value(self, v: dict[str, float]) -> float:
        """The lag of the coordinates' values ``v`` (linear units): fitted, nominal or 0."""
        return 0.0 if self.lag_off else v.get("lag_s", self.lag_nominal)

    def _add_lag(self, out: dict[str, float], v: dict[str, float]) -> dict[str, float]:
        """``out`` with ``lag_s`` where the table has a lag row (physical parameters)."""
        if self.has_lag:
            out["lag_s"] = self.lag_value(v)
        return out


class KymographCoords(LagCoordinate):
    """Coordinates of the glass scene and the map back to physical parameters."""

    scene = "kymograph"

    def __init__(self, specs: dict[str, ParameterSpec], scale: tuple[str, float]) -> None:
        self.specs = specs
        self.c = lame_factor()
        for pid in ("E_Pa", "eta_Pa_s", "gamma_Pa_s_per_um2"):
            if not specs[pid].estimate:
                msg = (
                    f"fixing {pid} besides the scale choice over-determines the scale of "
                    "the kymograph fit; set estimate 1 and choose the scale in fit.scale"
                )
                raise ValueError(msg)
        self.scale_id, self.scale_value = scale
        if self.scale_id not in ("E_Pa", "eta_Pa_s", "gamma_Pa_s_per_um2", *STRESSES):
            msg = (
                f"fit.scale.kymograph: {self.scale_id!r} is not a modulus, viscosity, "
                "friction or stress"
            )
            raise ValueError(msg)
        if not specs[self.scale_id].estimate:
            msg = f"fit.scale.kymograph: {self.scale_id} must be a fitted parameter (estimate 1)"
            raise ValueError(msg)
        E, eta, gam = (_spec_log(specs[p]) for p in ("E_Pa", "eta_Pa_s", "gamma_Pa_s_per_um2"))
        lc = _L10(self.c)
        coords = [
            Coordinate("tau_s", "s", eta[0] - E[1], eta[1] - E[0], eta[2] - E[2]),
            Coordinate(
                "ell_um",
                "um",
                0.5 * (lc + eta[0] - gam[1]),
                0.5 * (lc + eta[1] - gam[0]),
                0.5 * (lc + eta[2] - gam[2]),
            ),
        ]
        self.free_stresses = [s for s in STRESSES if specs[s].estimate]
        for s in self.free_stresses:
            lo, hi, nom = _spec_log(specs[s])
            coords.append(
                Coordinate(friction_name(s), "um^2/s", lo - gam[1], hi - gam[0], nom - gam[2])
            )
        for t in ("tau_act_s", "tau_rel_s"):
            if specs[t].estimate:
                lo, hi, nom = _spec_log(specs[t])
                coords.append(Coordinate(t, "s", lo, hi, nom))
        self._set_up_lag(specs, coords)
        self.coords = coords
        self.names = [c.name for c in coords]

    @property
    def physical_ids(self) -> list[str]:
        """Physical parameters that are fitted (in log10), in table order."""
        return [p for p in self.specs if self.specs[p].estimate]

    def to_physical(self, theta: np.ndarray) -> dict[str, float]:
        """Physical parameters from log10 coordinates under the scale choice."""
        v = dict(zip(self.names, (10.0 ** np.asarray(theta, dtype=float)).tolist(), strict=True))
        tau, ell = v["tau_s"], v["ell_um"]
        f = {
            "E_Pa": ell**2 / (self.c * tau),
            "eta_Pa_s": ell**2 / self.c,
            "gamma_Pa_s_per_um2": 1.0,
        }
        for s in self.free_stresses:
            f[s] = v[friction_name(s)]
        gamma = self.scale_value / f[self.scale_id]
        out = {p: gamma * fp for p, fp in f.items()}
        out[self.scale_id] = self.scale_value  # by the convention, not (v / f) f to rounding
        for s in STRESSES:
            if s not in self.free_stresses:
                out[s] = self.specs[s].nominal  # fixed, in the units of the scale choice
        for t in ("tau_act_s", "tau_rel_s"):
            out[t] = v[t] if self.specs[t].estimate else self.specs[t].nominal
        return self._add_lag(out, v)

    def combinations(self, phys: dict[str, float]) -> dict[str, float]:
        """Every identifiable combination (including those of fixed parameters)."""
        # a stress fixed at 0 (sigma_rel by default) has no combination to report
        stresses = [s for s in STRESSES if self.specs[s].estimate or phys[s] != 0.0]
        out = glass_combinations(phys, stresses, self.c)
        out["tau_act_s"], out["tau_rel_s"] = phys["tau_act_s"], phys["tau_rel_s"]
        return out


class EnergyCoords(LagCoordinate):
    """Coordinates of the substrate scene (strain energy) with ``n_pulses`` pulses."""

    scene = "strain_energy"

    def __init__(
        self,
        specs: dict[str, ParameterSpec],
        scale: tuple[str, float],
        n_pulses: int,
        lp: str = "fixed",
        banerjee_marchetti: BanerjeeMarchetti | None = None,
    ) -> None:
        self.specs, self.n = specs, n_pulses
        self.lp_mode = lp
        self.bm = banerjee_marchetti or BanerjeeMarchetti()
        if lp not in ("fixed", "banerjee_marchetti"):
            msg = f"fit.lp must be fixed or banerjee_marchetti, got {lp!r}"
            raise ValueError(msg)
        for pid in ("E_Pa", "eta_Pa_s"):
            if not specs[pid].estimate:
                msg = f"{pid} must be fitted (estimate 1) in the strain_energy scene"
                raise ValueError(msg)
        if specs["sigma_rel_Pa"].estimate:
            msg = (
                "sigma_rel_Pa cannot be fitted in the strain_energy scene (the issue's model "
                "relaxes each pulse to the background); set estimate 0"
            )
            raise ValueError(msg)
        self.scale_id, self.scale_value = scale
        E, eta = _spec_log(specs["E_Pa"]), _spec_log(specs["eta_Pa_s"])
        coords = []
        if lp == "banerjee_marchetti":
            coords.append(Coordinate("E_Pa", "Pa", *E))
        elif self.scale_id not in ("E_Pa", "eta_Pa_s", "sigma_out_Pa"):
            msg = (
                f"fit.scale.strain_energy: {self.scale_id!r} must be E_Pa, eta_Pa_s or sigma_out_Pa"
            )
            raise ValueError(msg)
        # with E (or eta) the scale choice, the table's bounds of eta (or E) bound tau, and
        # those of the stresses bound q = sigma^2/E: so no reported parameter leaves its bounds
        e_fixed = None
        if lp != "banerjee_marchetti" and self.scale_id == "E_Pa":
            e_fixed = _L10(self.scale_value)
            t_lo, t_hi = max(eta[0] - E[1], eta[0] - e_fixed), min(eta[1] - E[0], eta[1] - e_fixed)
        elif lp != "banerjee_marchetti" and self.scale_id == "eta_Pa_s":
            v = _L10(self.scale_value)
            t_lo, t_hi = max(eta[0] - E[1], v - E[1]), min(eta[1] - E[0], v - E[0])
        else:
            t_lo, t_hi = eta[0] - E[1], eta[1] - E[0]
        coords.append(_clipped("tau_s", "s", t_lo, t_hi, eta[2] - E[2]))
        self.stress_ids = ["sigma_out_Pa"] + [f"sigma_act_Pa_{i}" for i in range(1, n_pulses + 1)]
        for sid in self.stress_ids:
            base = "sigma_out_Pa" if sid == "sigma_out_Pa" else "sigma_act_Pa"
            spec = specs[base]
            if not spec.estimate:
                continue
            lo, hi, nom = _spec_log(spec)
            if lp == "banerjee_marchetti":
                coords.append(Coordinate(sid, "Pa", lo, hi, nom))
            else:
                name = energy_name(sid)
                q_lo, q_hi = 2 * lo - E[1], 2 * hi - E[0]
                if e_fixed is not None:
                    q_lo, q_hi = max(q_lo, 2 * lo - e_fixed), min(q_hi, 2 * hi - e_fixed)
                coords.append(_clipped(name, "Pa", q_lo, q_hi, 2 * nom - E[2]))
        for base in ("tau_act_s", "tau_rel_s"):
            if specs[base].estimate:
                lo, hi, nom = _spec_log(specs[base])
                for i in range(1, n_pulses + 1):
                    coords.append(Coordinate(f"{base}_{i}", "s", lo, hi, nom))
        self._set_up_lag(specs, coords)
        self.coords = coords
        self.names = [c.name for c in coords]

    @property
    def physical_ids(self) -> list[str]:
        ids = ["E_Pa", "eta_Pa_s"]
        ids += [
            s
            for s in self.stress_ids
            if self.specs["sigma_out_Pa" if s == "sigma_out_Pa" else "sigma_act_Pa"].estimate
        ]
        for base in ("tau_act_s", "tau_rel_s"):
            if self.specs[base].estimate:
                ids += [f"{base}_{i}" for i in range(1, self.n + 1)]
        if self.lag_fitted:
            ids.append("lag_s")
        return ids

    def to_physical(self, theta: np.ndarray) -> dict[str, float]:
        v = dict(zip(self.names, (10.0 ** np.asarray(theta, dtype=float)).tolist(), strict=True))
        tau = v["tau_s"]
        out: dict[str, float] = {}
        if self.lp_mode == "banerjee_marchetti":
            E = v["E_Pa"]
            for sid in self.stress_ids:
                out[sid] = v.get(sid, self._fixed_stress(sid))
            out["lp_um"] = self.bm.penetration_length_um(E)
        else:
            q = {sid: v[energy_name(sid)] for sid in self.stress_ids if energy_name(sid) in v}
            if self.scale_id == "E_Pa":
                E = self.scale_value
            elif self.scale_id == "eta_Pa_s":
                E = self.scale_value / tau
            else:
                E = self.scale_value**2 / q["sigma_out_Pa"]
            for sid in self.stress_ids:
                out[sid] = math.sqrt(q[sid] * E) if sid in q else self._fixed_stress(sid)
            out["lp_um"] = self.specs["lp_um"].nominal
        out["E_Pa"], out["eta_Pa_s"] = E, E * tau
        if self.lp_mode != "banerjee_marchetti":  # the scale by its convention, not to rounding
            out[self.scale_id] = self.scale_value
        for base in ("tau_act_s", "tau_rel_s"):
            for i in range(1, self.n + 1):
                key = f"{base}_{i}"
                out[key] = v[key] if key in v else self.specs[base].nominal
        for i in range(1, self.n + 1):
            out[f"sigma_rel_Pa_{i}"] = self.specs["sigma_rel_Pa"].nominal
        return self._add_lag(out, v)

    def _fixed_stress(self, sid: str) -> float:
        return self.specs["sigma_out_Pa" if sid == "sigma_out_Pa" else "sigma_act_Pa"].nominal

    def combinations(self, phys: dict[str, float]) -> dict[str, float]:
        out = substrate_combinations(phys, self.stress_ids)
        for base in ("tau_act_s", "tau_rel_s"):
            for i in range(1, self.n + 1):
                out[f"{base}_{i}"] = phys[f"{base}_{i}"]
        return out
