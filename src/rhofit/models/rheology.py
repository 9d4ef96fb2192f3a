r"""The bar of :mod:`rhofit.models.bar` with other rheologies: elastic, Kelvin–Voigt, SLS, Burgers.

Every rheology is the same 1D bar, with the same scenes (``glass``: friction; ``substrate``:
springs; ``full``: both), the same protocol and history (:mod:`rhofit.models.protocol`) and the
same active stress. Only the passive law between the passive stress and the strain changes.
The active stress acts **in parallel** with the passive element, as in the seed's Maxwell bar
(docs/model.md, item 12): the total stress is

.. math::

    \Sigma = \sigma_p + \sigma_m, \qquad \hat\sigma_p = c\,E^*(s)\,\hat\varepsilon,
    \qquad \varepsilon = \partial_x u ,

with :math:`E^*(s)` the complex modulus of the rheology (Laplace variable s, from rest),
:math:`J(s) = 1/E^*(s)` its creep compliance and :math:`c = \lambda + 2\mu` the seed's Lamé
factor (so E is the seed's "E = 2G", docs/model.md item 15). Force balance is unchanged
(seed eq. 1.3, 1.4): :math:`\partial_x\Sigma = kN u_k = \gamma \dot u_\gamma`.

* ``elastic``: :math:`\sigma_p = cE\varepsilon`, :math:`J = 1/E`;
* ``kelvin_voigt``: :math:`\sigma_p = c(E\varepsilon + \eta\dot\varepsilon)`,
  :math:`J = 1/(E + \eta s)`;
* ``maxwell`` (the seed's, seed eq. 1.5): :math:`\tau\dot\sigma_p + \sigma_p =
  c\eta\dot\varepsilon`, :math:`J = 1/E + 1/(\eta s)`, :math:`\tau = \eta/E`;
* ``sls``: a spring :math:`E_\infty` in parallel with the Maxwell element (E, η),
  :math:`J = 1/(E_\infty + \eta s/(1 + \tau s))`;
* ``burgers``: the Maxwell element (E, η) in series with a Kelvin–Voigt element
  (:math:`E_2, \eta_2`), :math:`J = 1/E + 1/(\eta s) + 1/(E_2 + \eta_2 s)`.

The standard linear solid is written in its **Zener (Maxwell) form**, the seed's Maxwell
element with a spring :math:`E_\infty` beside it, because then the seed's parameters keep
their meaning (E, η, τ = η/E of the Maxwell element) and the Maxwell bar is the boundary
:math:`E_\infty = 0` of one added parameter (the solid component that a flat strain-energy
baseline asks for). It is the same model as a spring in series with a Kelvin–Voigt element:
:math:`E_1 = E + E_\infty`, :math:`E_2 = E_\infty(E + E_\infty)/E`,
:math:`\eta_2 = \eta (E + E_\infty)^2/E^2`. Nesting limits:

* sls, :math:`E_\infty \to 0`: maxwell (E, η) (exactly, :math:`E_\infty = 0` is allowed);
* sls, :math:`E \to \infty` at fixed η: kelvin_voigt (:math:`E_\infty`, η);
* sls, :math:`\eta \to \infty`: elastic (:math:`E + E_\infty`); :math:`\eta \to 0`: elastic
  (:math:`E_\infty`);
* kelvin_voigt, :math:`\eta \to 0`: elastic (E);
* maxwell, :math:`\eta \to \infty`: elastic (E);
* burgers, :math:`E_2 \to \infty` or :math:`\eta_2 \to 0` (the latter with
  :math:`E \to E E_2/(E + E_2)`): maxwell; :math:`\eta \to \infty`: sls in series form.

The penetration length of the scenes with springs is :math:`l_p = \sqrt{cE/kN}` with each
rheology's ``E_Pa`` (as for the Maxwell bar, seed eq. 1.13); to compare rheologies on the
same substrate, give ``kN_Pa_per_um2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from rhofit.models._checks import require_choice, require_nonnegative, require_positive
from rhofit.models.bar import MaxwellBar, MaxwellMaterial

__all__ = [
    "RHEOLOGIES",
    "ElasticBar",
    "KelvinVoigtBar",
    "StandardLinearSolidBar",
    "BurgersBar",
    "Compliance",
    "compliance",
    "RHEOLOGY_PARAMETERS",
    "bar_class",
    "make_bar",
]

#: the rheologies, simplest first; ``maxwell`` is :class:`~rhofit.models.bar.MaxwellBar`
RHEOLOGIES = ("elastic", "kelvin_voigt", "sls", "maxwell", "burgers")


@dataclass(frozen=True)
class Compliance:
    r"""Creep compliance in the series form :math:`J(s) = j_1 + f_1/s + 1/(E_2 + \eta_2 s)`.

    ``j1`` (1/Pa): instantaneous compliance of a spring in series; ``f1`` (1/(Pa s)):
    fluidity of a dashpot in series; ``E2``, ``eta2``: a Kelvin–Voigt element in series
    (``eta2`` None: none). Every rheology of this module is one of these (seed units: the
    physical law carries c, :math:`\sigma_p = (c/J)\,\varepsilon`).
    """

    j1: float
    f1: float
    E2: float | None = None
    eta2: float | None = None

    @property
    def fluid(self) -> bool:
        """True when the bar flows for ever under a constant stress (a dashpot in series)."""
        return self.f1 > 0.0 or (self.eta2 is not None and self.E2 == 0.0)


def compliance(bar) -> Compliance:
    """The series-form compliance of any bar of :data:`RHEOLOGIES` (module docstring)."""
    rheology = getattr(bar, "rheology", "maxwell")
    E = bar.E_Pa
    if rheology == "elastic":
        return Compliance(1.0 / E, 0.0)
    if rheology == "kelvin_voigt":
        return Compliance(0.0, 0.0, E, bar.eta_Pa_s)
    if rheology == "maxwell":
        return Compliance(1.0 / E, 1.0 / bar.eta_Pa_s)
    if rheology == "sls":
        Ei, eta = bar.E_inf_Pa, bar.eta_Pa_s
        return Compliance(1.0 / (E + Ei), 0.0, Ei * (E + Ei) / E, eta * ((E + Ei) / E) ** 2)
    if rheology == "burgers":
        return Compliance(1.0 / E, 1.0 / bar.eta_Pa_s, bar.E2_Pa, bar.eta2_Pa_s)
    msg = f"unknown rheology {rheology!r}; expected one of {', '.join(RHEOLOGIES)}"
    raise ValueError(msg)


class _SceneBar(MaxwellMaterial):
    """Scene, geometry and derived quantities shared by the rheologies (MaxwellBar's rules).

    The scene's fields are checked by building the equivalent :class:`MaxwellBar` (same E,
    a placeholder viscosity), so every rheology accepts and refuses them exactly as it does.
    """

    rheology: ClassVar[str]

    def _check_scene(self) -> None:
        require_choice("scene", self.scene, ("glass", "substrate", "full"))
        eta = getattr(self, "eta_Pa_s", 1.0)
        geometry = MaxwellBar(
            self.scene,
            E_Pa=self.E_Pa,
            eta_Pa_s=eta if isinstance(eta, int | float) and eta > 0 else 1.0,
            L_um=self.L_um,
            l0_um=self.l0_um,
            gamma_Pa_s_per_um2=self.gamma_Pa_s_per_um2,
            lp_um=self.lp_um,
            kN_Pa_per_um2=self.kN_Pa_per_um2,
            width_um=self.width_um,
            height_um=self.height_um,
            nu=self.nu,
            mu=self.mu,
            end=self.end,
        )
        for name in ("E_Pa", "L_um", "l0_um", "gamma_Pa_s_per_um2", "lp_um", "kN_Pa_per_um2"):
            object.__setattr__(self, name, getattr(geometry, name))
        object.__setattr__(self, "width_um", geometry.width_um)
        object.__setattr__(self, "height_um", geometry.height_um)
        object.__setattr__(self, "_geometry", geometry)

    @property
    def has_friction(self) -> bool:
        return self._geometry.has_friction

    @property
    def has_springs(self) -> bool:
        return self._geometry.has_springs

    @property
    def penetration_length_um(self) -> float:
        """:math:`l_p = \\sqrt{cE/kN}` in µm with this bar's ``E_Pa`` (0 on glass)."""
        return self._geometry.penetration_length_um

    @property
    def kN(self) -> float:
        """Spring density in Pa/µm² (inf on glass)."""
        return self._geometry.kN

    def energy_factor(self) -> float:
        """Factor :math:`w h / kN` of the strain energy (:meth:`MaxwellBar.energy_factor`)."""
        return self._geometry.energy_factor()

    def compliance(self) -> Compliance:
        return compliance(self)

    @property
    def tau_s(self) -> float:
        """The rheology's time :math:`\\eta/E` in s (Maxwell, Kelvin–Voigt retardation)."""
        if not hasattr(self, "eta_Pa_s"):
            return math.inf if self.rheology == "elastic" else 0.0
        return self.eta_Pa_s / self.E_Pa


def _positive(bar, names: tuple[tuple[str, str], ...]) -> None:
    for name, unit in names:
        object.__setattr__(bar, name, require_positive(name, getattr(bar, name), unit))


@dataclass(frozen=True)
class ElasticBar(_SceneBar):
    r"""The bar as an elastic solid: :math:`\Sigma - \sigma_m = cE\,\partial_x u`.

    On glass the modal ODE is first order (friction), on a substrate the bar responds
    instantly; see :mod:`rhofit.solvers.rheology`.
    """

    rheology: ClassVar[str] = "elastic"
    scene: str
    E_Pa: float
    L_um: float
    l0_um: float
    gamma_Pa_s_per_um2: float | None = None
    lp_um: float | None = None
    kN_Pa_per_um2: float | None = None
    width_um: float | None = None
    height_um: float | None = None
    nu: float = 0.45
    mu: float = 0.5
    end: str = "free"

    def __post_init__(self) -> None:
        _positive(self, (("E_Pa", "Pa"),))
        self._check_scene()


@dataclass(frozen=True)
class KelvinVoigtBar(_SceneBar):
    r"""Kelvin–Voigt solid.

    .. math::

        \Sigma - \sigma_m = c(E\,\partial_x u + \eta\,\partial_x\dot u).
    """

    rheology: ClassVar[str] = "kelvin_voigt"
    scene: str
    E_Pa: float
    eta_Pa_s: float
    L_um: float
    l0_um: float
    gamma_Pa_s_per_um2: float | None = None
    lp_um: float | None = None
    kN_Pa_per_um2: float | None = None
    width_um: float | None = None
    height_um: float | None = None
    nu: float = 0.45
    mu: float = 0.5
    end: str = "free"

    def __post_init__(self) -> None:
        _positive(self, (("E_Pa", "Pa"), ("eta_Pa_s", "Pa s")))
        self._check_scene()


@dataclass(frozen=True)
class StandardLinearSolidBar(_SceneBar):
    r"""Standard linear solid, Zener form: a spring :math:`E_\infty` beside the Maxwell element.

    .. math::

        \sigma_p = c E_\infty \varepsilon + \sigma_M, \qquad
        \tau\dot\sigma_M + \sigma_M = c\eta\dot\varepsilon, \qquad \tau = \eta/E,

    so :math:`\tau\dot\sigma_p + \sigma_p = cE_\infty\varepsilon + c(\eta + \tau E_\infty)
    \dot\varepsilon`. ``E_inf_Pa = 0`` is the Maxwell bar (module docstring for the other
    limits).
    """

    rheology: ClassVar[str] = "sls"
    scene: str
    E_Pa: float
    eta_Pa_s: float
    E_inf_Pa: float
    L_um: float
    l0_um: float
    gamma_Pa_s_per_um2: float | None = None
    lp_um: float | None = None
    kN_Pa_per_um2: float | None = None
    width_um: float | None = None
    height_um: float | None = None
    nu: float = 0.45
    mu: float = 0.5
    end: str = "free"

    def __post_init__(self) -> None:
        _positive(self, (("E_Pa", "Pa"), ("eta_Pa_s", "Pa s")))
        object.__setattr__(self, "E_inf_Pa", require_nonnegative("E_inf_Pa", self.E_inf_Pa, "Pa"))
        self._check_scene()


@dataclass(frozen=True)
class BurgersBar(_SceneBar):
    r"""Burgers fluid: the Maxwell element (E, η) in series with a Kelvin–Voigt element.

    .. math::

        \varepsilon = \varepsilon_M + \varepsilon_K, \qquad
        \tau\dot\sigma_p + \sigma_p = c\eta\dot\varepsilon_M, \qquad
        \sigma_p = c(E_2\varepsilon_K + \eta_2\dot\varepsilon_K).
    """

    rheology: ClassVar[str] = "burgers"
    scene: str
    E_Pa: float
    eta_Pa_s: float
    E2_Pa: float
    eta2_Pa_s: float
    L_um: float
    l0_um: float
    gamma_Pa_s_per_um2: float | None = None
    lp_um: float | None = None
    kN_Pa_per_um2: float | None = None
    width_um: float | None = None
    height_um: float | None = None
    nu: float = 0.45
    mu: float = 0.5
    end: str = "free"

    def __post_init__(self) -> None:
        _positive(
            self, (("E_Pa", "Pa"), ("eta_Pa_s", "Pa s"), ("E2_Pa", "Pa"), ("eta2_Pa_s", "Pa s"))
        )
        self._check_scene()


#: the moduli and viscosities of each rheology (beside the scene's friction or springs): the
#: keyword fields of its bar that a fit sets
RHEOLOGY_PARAMETERS = {
    "elastic": ("E_Pa",),
    "kelvin_voigt": ("E_Pa", "eta_Pa_s"),
    "sls": ("E_Pa", "eta_Pa_s", "E_inf_Pa"),
    "maxwell": ("E_Pa", "eta_Pa_s"),
    "burgers": ("E_Pa", "eta_Pa_s", "E2_Pa", "eta2_Pa_s"),
}

_CLASSES = {
    "elastic": ElasticBar,
    "kelvin_voigt": KelvinVoigtBar,
    "sls": StandardLinearSolidBar,
    "maxwell": MaxwellBar,
    "burgers": BurgersBar,
}


def bar_class(rheology: str) -> type:
    """The bar class of a rheology of :data:`RHEOLOGIES`."""
    return _CLASSES[require_choice("rheology", rheology, RHEOLOGIES)]


def make_bar(rheology: str, scene: str, **params):
    """Build the bar of ``rheology`` in ``scene`` from keyword parameters (each class's fields).

    >>> make_bar("sls", "glass", E_Pa=2300, eta_Pa_s=6.8e6, E_inf_Pa=100,
    ...          gamma_Pa_s_per_um2=3e4, L_um=30, l0_um=2.5).rheology
    'sls'
    """
    return bar_class(rheology)(scene, **params)
