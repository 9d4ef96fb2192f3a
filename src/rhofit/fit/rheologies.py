r"""The objectives and coordinates of the other rheologies of the comparison
(:mod:`rhofit.fit.compare`): the Maxwell objectives with another rheology's unit responses.

Glass (kymographs): each model is fitted in the units of γ, its moduli and viscosities over
γ and the stresses over γ (linear, solved inside the objective); substrate (strain energy):
E fixed at the scale value, the springs' kN that of the Maxwell fit, the rest in log10
(:mod:`rhofit.fit.compare`'s docstring). Both objectives are
:class:`~rhofit.fit.objective.Objective`\ s; the kymograph one reports the background stress
of a solid at rest after an infinite history as :attr:`~rhofit.fit.objective.Objective.unseen`.
"""

from __future__ import annotations

import math

import numpy as np

from rhofit.fit.coords import STRESSES, Coordinate, LagCoordinate, friction_name
from rhofit.fit.energy import EnergyObjective
from rhofit.fit.kymograph import KymographObjective
from rhofit.models.bar import lame_factor
from rhofit.models.parameters import build_model, unit_of
from rhofit.models.rheology import RHEOLOGY_PARAMETERS, make_bar
from rhofit.solvers import AtRestField, modal_field

#: the parameter table's rows the new moduli and viscosities take their bounds from
_BOUNDS_FROM = {"E_inf_Pa": "E_Pa", "E2_Pa": "E_Pa", "eta2_Pa_s": "eta_Pa_s"}


class _Coords(LagCoordinate):
    """Log10 coordinates of one rheology's fit (module docstring), the stresses linear."""

    def __init__(self, rheology: str, scene: str, specs: dict, n_pulses: int, scale: float):
        self.rheology, self.scene, self.specs, self.n = rheology, scene, specs, n_pulses
        self.c = lame_factor()
        self.scale_value = scale  # gamma (glass) or E (substrate), physical units
        self.free_stresses = [s for s in STRESSES if specs[s].estimate]
        if any(not specs[s].estimate and specs[s].nominal != 0.0 for s in STRESSES):
            msg = "the rheology comparison needs every stress fitted or fixed at 0"
            raise ValueError(msg)
        coords = []
        moduli = RHEOLOGY_PARAMETERS[rheology]
        for pid in moduli:
            if scene == "strain_energy" and pid == "E_Pa":
                continue  # the scale
            spec = specs[_BOUNDS_FROM.get(pid, pid)]
            lo, hi, nom = (math.log10(v) for v in (spec.lower, spec.upper, spec.nominal))
            if pid == "E_inf_Pa":  # a solid part well below E to start from (near Maxwell)
                nom -= 1.0
            if scene == "kymograph":  # over gamma
                g = math.log10(scale)
                coords.append(Coordinate(f"{pid}/gamma", "", lo - g, hi - g, nom - g))
            else:
                coords.append(Coordinate(pid, unit_of(pid), lo, hi, nom))
        per = range(1, n_pulses + 1) if scene == "strain_energy" else [None]
        for base in ("tau_act_s", "tau_rel_s"):
            spec = specs[base]
            if spec.estimate:
                lo, hi, nom = (math.log10(v) for v in (spec.lower, spec.upper, spec.nominal))
                for i in per:
                    name = base if i is None else f"{base}_{i}"
                    coords.append(Coordinate(name, "s", lo, hi, nom))
        if scene == "strain_energy":
            for sid in ("sigma_out_Pa", *(f"sigma_act_Pa_{i}" for i in per)):
                spec = specs["sigma_out_Pa" if sid == "sigma_out_Pa" else "sigma_act_Pa"]
                if spec.estimate:
                    lo, hi, nom = (math.log10(v) for v in (spec.lower, spec.upper, spec.nominal))
                    coords.append(Coordinate(sid, "Pa", lo, hi, nom))
        else:  # the linear stresses over gamma, solved inside the objective
            g = math.log10(scale)
            for s in self.free_stresses:
                spec = specs[s]
                lo, hi, nom = (math.log10(v) for v in (spec.lower, spec.upper, spec.nominal))
                coords.append(Coordinate(friction_name(s), "um^2/s", lo - g, hi - g, nom - g))
        self._set_up_lag(specs, coords)
        self.coords = coords
        self.names = [c.name for c in coords]
        self.physical_ids = self.names

    def to_physical(self, theta: np.ndarray) -> dict[str, float]:
        v = dict(zip(self.names, (10.0 ** np.asarray(theta, dtype=float)).tolist(), strict=True))
        out: dict[str, float] = {}
        for base in ("tau_act_s", "tau_rel_s", "sigma_rel_Pa"):
            out[base] = self.specs[base].nominal
        if self.scene == "kymograph":
            g = self.scale_value
            out["gamma_Pa_s_per_um2"] = g
            for pid in RHEOLOGY_PARAMETERS[self.rheology]:
                out[pid] = v[f"{pid}/gamma"] * g
            for s in STRESSES:
                name = friction_name(s)
                out[s] = v[name] * g if name in v else self.specs[s].nominal
            out |= {k: x for k, x in v.items() if k.startswith("tau_")}
            return self._add_lag(out, v)
        out["E_Pa"] = self.scale_value
        out |= {k: x for k, x in v.items()}
        for i in range(1, self.n + 1):
            for base in ("tau_act_s", "tau_rel_s", "sigma_act_Pa"):
                out.setdefault(f"{base}_{i}", self.specs[base].nominal)
            out[f"sigma_rel_Pa_{i}"] = self.specs["sigma_rel_Pa"].nominal
        out.setdefault("sigma_out_Pa", self.specs["sigma_out_Pa"].nominal)
        return self._add_lag(out, v)


class _Kymograph(KymographObjective):
    """The Maxwell kymograph objective (paths, X and the stresses solved inside) with the
    unit responses of another rheology (as field objects: the compiled inner problem takes
    the Maxwell bar's unit fields only)."""

    kernel = False

    def __init__(self, record, rheology, coords, tol, history_s):
        self.rheology = rheology
        super().__init__(record, coords, tol, history_s)

    def _unit_bar(self, v: dict[str, float]):
        args = {pid: v[f"{pid}/gamma"] for pid in RHEOLOGY_PARAMETERS[self.rheology]}
        r = self.record
        return make_bar(
            self.rheology, "glass", gamma_Pa_s_per_um2=1.0, L_um=r.L_um, l0_um=r.l0_um, **args
        )

    def _field(self, bar, protocol, probe, opts):
        return modal_field(bar, protocol, self.t, probe, opts)

    def unit_fields(self, theta_nl: np.ndarray) -> dict:
        fields = super().unit_fields(theta_nl)
        # a solid at rest under the background stress: its s_out moves nothing, the data
        # cannot see it, and it is no fitted value (n_params)
        self.unseen = frozenset(
            name for name, fld in fields.items() if isinstance(fld, AtRestField)
        )
        return fields

    def model(self, phys: dict[str, float]):
        r = self.record
        return build_model(
            phys, "kymograph", r.L_um, r.l0_um, r.pulses, self.history_s, rheology=self.rheology
        )


class _Energy(EnergyObjective):
    """The Maxwell strain-energy objective with another rheology on the same springs."""

    def __init__(self, record, rheology, coords, tol, history_s, observable, kN):
        self.rheology, self.kN = rheology, kN
        super().__init__(record, coords, tol, history_s, observable)

    def model(self, phys: dict[str, float]):
        r = self.record
        springs = {"kN_Pa_per_um2": self.kN}  # the Maxwell fit's, for every rheology
        return build_model(
            phys | springs, "strain_energy", r.L_um, r.l0_um, r.pulses, self.history_s,
            r.width_um, self.rheology,
        )  # fmt: skip
