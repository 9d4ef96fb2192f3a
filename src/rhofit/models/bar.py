r"""The one-dimensional active Maxwell bar of the seed and its three scenes.

Units: lengths µm, times s, stresses Pa. Friction :math:`\gamma` in Pa·s/µm², spring density
:math:`kN` in Pa/µm², energies in Pa·µm³ (1 Pa·µm³ = 1e-18 J = 1e-6 pJ).

Constitutive law (seed eq. 1.2, 1.5), with the motor stress :math:`\sigma_m` written as an
additive active stress and :math:`c = \lambda + 2\mu` the dimensionless Lamé factor:

.. math::

    \tau\,\partial_t(\Sigma - \sigma_m) + (\Sigma - \sigma_m) = c\,\eta\,\partial_x \dot u,
    \qquad \tau = \eta / E .

Force balance with substrate springs and cytoplasmic friction in series
(seed eq. 1.3, 1.4; :math:`u = u_k + u_\gamma`):

.. math::

    \partial_x \Sigma = kN\, u_k = \gamma\, \dot u_\gamma .

Eliminating :math:`u` gives one PDE for the total stress on the half bar :math:`0 < x < L`
(spec ``model-1d.md``; it contains seed eq. 1.9–1.12 as limits):

.. math::

    \tau\,\partial_t(\Sigma - l_p^2 \partial_{xx}\Sigma)
        = \ell^2 \partial_{xx}\Sigma - \Sigma + \sigma_m + \tau\,\partial_t\sigma_m ,

with the penetration length :math:`l_p = \sqrt{cE/kN}` (seed eq. 1.13) and the hydrodynamic
length :math:`\ell = \sqrt{c\eta/\gamma}`; :math:`\partial_x\Sigma(0) = 0` (symmetry) and
:math:`\Sigma(L) = 0` (free end; ``end="fixed"``: :math:`u(L) = 0`, i.e.
:math:`\partial_x\Sigma(L) = 0`).

Scenes keep only what they need:

* ``glass`` (kymographs; seed eq. 1.9, 1.11): rigid substrate, :math:`kN \to \infty`,
  :math:`l_p = 0`. Parameters E, η, γ.
* ``substrate`` (strain energy; seed eq. 1.10, 1.12): friction locked, :math:`\gamma \to \infty`,
  :math:`\ell = 0`. Parameters E, η and l_p (or kN); width and height for the energy.
* ``full``: both elements in series.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from rhofit.models._checks import require_choice, require_positive

__all__ = [
    "SCENES",
    "MaxwellBar",
    "MaxwellMaterial",
    "BanerjeeMarchetti",
    "lame_factor",
    "PJ_PER_PA_UM3",
]

SCENES = ("glass", "substrate", "full")
ENDS = ("free", "fixed")
#: 1 Pa·µm³ = 1e-18 J = 1e-6 pJ
PJ_PER_PA_UM3 = 1e-6

# Which optional fields each scene uses. kN and lp are two spellings of one parameter.
_USES = {
    "glass": {"gamma_Pa_s_per_um2"},
    "substrate": {"lp_um", "kN_Pa_per_um2", "width_um", "height_um"},
    "full": {"gamma_Pa_s_per_um2", "lp_um", "kN_Pa_per_um2", "width_um", "height_um"},
}
_OPTIONAL = ("gamma_Pa_s_per_um2", "lp_um", "kN_Pa_per_um2", "width_um", "height_um")


def lame_factor(nu: float = 0.45, mu: float = 0.5) -> float:
    r"""Dimensionless :math:`c = \lambda + 2\mu` with :math:`\lambda = \nu/(1 - 2\nu)`.

    The seed (after Edwards and Schwarz) takes :math:`\nu = 0.45`, :math:`\mu = 1/2`, so
    :math:`c = 4.5 + 1 = 5.5`. Valid for :math:`-1 < \nu < 1/2` and :math:`\mu > 0`.
    """
    nu = float(nu)
    if not (math.isfinite(nu) and -1.0 < nu < 0.5):
        msg = f"nu (Poisson ratio) must be in (-1, 0.5), got {nu!r}"
        raise ValueError(msg)
    mu = require_positive("mu", mu)
    c = nu / (1.0 - 2.0 * nu) + 2.0 * mu
    if not c > 0.0:
        msg = f"lambda + 2 mu must be > 0, got {c:g} for nu = {nu:g}, mu = {mu:g}"
        raise ValueError(msg)
    return c


@dataclass(frozen=True)
class BanerjeeMarchetti:
    r"""Penetration length of a contractile layer on an elastic substrate.

    Seed eq. 1.26–1.27 (after Banerjee and Marchetti):

    .. math::

        l_p = \sqrt{\frac{E_c h_c L_c l_{sarc}}{k_a} + \frac{E_c h_c h_{eff}}{\pi E_s}},
        \qquad h_{eff}^{-1} = \frac{1}{2\pi h_s (1 + \nu_s)} + \frac{1}{L_c}.

    The seed's Table 1 (the values it used) is not in the Supplementary Note's text, so the
    defaults here are illustrative values for a fibroblast on a soft gel, with the adhesion
    stiffness :math:`k_a` (Pa·µm) chosen so that :math:`l_p = 13.6` µm, the seed's value, at
    :math:`E_c = 2.3` kPa.
    """

    h_c_um: float = 1.0  # cell height
    L_c_um: float = 50.0  # cell length
    l_sarc_um: float = 1.0  # sarcomere length
    k_a_Pa_um: float = 633.05  # adhesion stiffness (chosen: l_p = 13.6 µm at E_c = 2.3 kPa)
    E_s_Pa: float = 10_000.0  # substrate Young's modulus
    h_s_um: float = 50.0  # substrate thickness
    nu_s: float = 0.45  # substrate Poisson ratio

    def __post_init__(self) -> None:
        for name in ("h_c_um", "L_c_um", "l_sarc_um", "k_a_Pa_um", "E_s_Pa", "h_s_um"):
            require_positive(name, getattr(self, name))
        if not (math.isfinite(self.nu_s) and -1.0 < self.nu_s < 0.5):
            msg = f"nu_s (substrate Poisson ratio) must be in (-1, 0.5), got {self.nu_s!r}"
            raise ValueError(msg)

    def h_eff_um(self) -> float:
        inv = 1.0 / (self.h_s_um * 2.0 * math.pi * (1.0 + self.nu_s)) + 1.0 / self.L_c_um
        return 1.0 / inv

    def substrate_share(self) -> float:
        r"""The substrate's share of the coupling spring's energy, :math:`l_{sub}^2 / l_p^2`.

        The coupling spring kN of the 1D model is the adhesion in series with the substrate
        (eq. 1.26: :math:`l_p^2 = l_{adh}^2 + l_{sub}^2`, compliances add); the energy of
        springs in series splits as their compliances, so the substrate, which is what
        traction-force microscopy measures, holds

        .. math::

            \frac{l_{sub}^2}{l_p^2} = \frac{h_{eff}/(\pi E_s)}
                {L_c l_{sarc}/k_a + h_{eff}/(\pi E_s)},

        independent of the cell's :math:`E_c` and :math:`h_c` (1.8 % with the defaults).
        """
        sub = self.h_eff_um() / (math.pi * self.E_s_Pa)
        adh = self.L_c_um * self.l_sarc_um / self.k_a_Pa_um
        return sub / (adh + sub)

    def penetration_length_um(self, E_c_Pa: float) -> float:
        """:math:`l_p` in µm for a cell of Young's modulus ``E_c_Pa``."""
        E = require_positive("E_Pa", E_c_Pa, "Pa")
        a = E * self.h_c_um * self.L_c_um * self.l_sarc_um / self.k_a_Pa_um
        b = E * self.h_c_um * self.h_eff_um() / (math.pi * self.E_s_Pa)
        return math.sqrt(a + b)


class MaxwellMaterial:
    """Derived quantities of a material with E_Pa, eta_Pa_s, nu and mu (1D bar, 2D cell)."""

    @property
    def c(self) -> float:
        """Dimensionless Lamé factor :math:`\\lambda + 2\\mu`."""
        return lame_factor(self.nu, self.mu)

    @property
    def lam(self) -> float:
        """Dimensionless :math:`\\lambda = \\nu/(1 - 2\\nu)`."""
        return self.nu / (1.0 - 2.0 * self.nu)

    @property
    def tau_s(self) -> float:
        """Maxwell time :math:`\\tau = \\eta/E` in s."""
        return self.eta_Pa_s / self.E_Pa


@dataclass(frozen=True)
class MaxwellBar(MaxwellMaterial):
    """Material and geometry of the half bar in one scene.

    ``gamma_Pa_s_per_um2`` is required by ``glass`` and ``full`` and forbidden in ``substrate``;
    ``lp_um`` or ``kN_Pa_per_um2`` (exactly one) and ``width_um`` are required by ``substrate``
    and ``full`` and forbidden in ``glass``. ``height_um`` (cell height, default 1 µm, the seed's
    system height h) converts the 1D spring energy into an energy; see :meth:`energy_factor`.
    A parameter the scene does not use raises ``ValueError`` naming it. The other rheologies
    of the same bar are in :mod:`rhofit.models.rheology`.
    """

    rheology: ClassVar[str] = "maxwell"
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
        scene = require_choice("scene", self.scene, SCENES)
        require_choice("end", self.end, ENDS)
        for name, unit in (("E_Pa", "Pa"), ("eta_Pa_s", "Pa s"), ("L_um", "um"), ("l0_um", "um")):
            object.__setattr__(self, name, require_positive(name, getattr(self, name), unit))
        if not self.l0_um < self.L_um:
            msg = (
                f"l0_um must be < L_um = {self.L_um:g} um (the activation region lies inside "
                f"the bar), got {self.l0_um:g}"
            )
            raise ValueError(msg)
        lame_factor(self.nu, self.mu)
        uses = _USES[scene]
        for name in _OPTIONAL:
            value = getattr(self, name)
            if value is None:
                continue
            if name not in uses:
                msg = f"{name} is not a parameter of the {scene} scene; remove it"
                if name == "gamma_Pa_s_per_um2":
                    msg += " (on a substrate the friction element is locked: gamma -> inf)"
                elif name in ("lp_um", "kN_Pa_per_um2"):
                    msg += " (on glass the substrate springs are rigid: kN -> inf, lp = 0)"
                raise ValueError(msg)
            object.__setattr__(self, name, require_positive(name, value))
        if "gamma_Pa_s_per_um2" in uses and self.gamma_Pa_s_per_um2 is None:
            msg = f"gamma_Pa_s_per_um2 is required by the {scene} scene"
            raise ValueError(msg)
        if "lp_um" in uses:
            if (self.lp_um is None) == (self.kN_Pa_per_um2 is None):
                msg = f"the {scene} scene needs exactly one of lp_um or kN_Pa_per_um2"
                raise ValueError(msg)
            if self.width_um is None:
                msg = f"width_um is required by the {scene} scene (it scales the strain energy)"
                raise ValueError(msg)
            if self.height_um is None:
                object.__setattr__(self, "height_um", 1.0)

    # --- derived quantities -------------------------------------------------------------

    @property
    def has_friction(self) -> bool:
        return self.scene in ("glass", "full")

    @property
    def has_springs(self) -> bool:
        return self.scene in ("substrate", "full")

    @property
    def ell_um(self) -> float:
        """Hydrodynamic length :math:`\\ell = \\sqrt{c\\eta/\\gamma}` (0 on a substrate)."""
        if not self.has_friction:
            return 0.0
        return math.sqrt(self.c * self.eta_Pa_s / self.gamma_Pa_s_per_um2)

    @property
    def penetration_length_um(self) -> float:
        """:math:`l_p = \\sqrt{cE/kN}` in µm (0 on glass)."""
        if not self.has_springs:
            return 0.0
        if self.lp_um is not None:
            return self.lp_um
        return math.sqrt(self.c * self.E_Pa / self.kN_Pa_per_um2)

    @property
    def kN(self) -> float:
        """Spring density :math:`kN = cE/l_p^2` in Pa/µm² (inf on glass)."""
        if not self.has_springs:
            return math.inf
        if self.kN_Pa_per_um2 is not None:
            return self.kN_Pa_per_um2
        return self.c * self.E_Pa / self.lp_um**2

    def energy_factor(self) -> float:
        r"""Factor :math:`w h / kN` (µm⁴/Pa) of the strain energy.

        The spring energy of the whole bar is

        .. math::

            W = w h \int_{-L}^{L} \tfrac12 kN u_k^2\,dx
              = \frac{w h}{kN} \int_0^L (\partial_x\Sigma)^2\,dx .

        The spec writes :math:`W = w\int \ldots` with :math:`kN` in Pa/µm², which has the unit
        Pa·µm², not an energy: :math:`kN` is a stiffness per volume, so the cross-section
        :math:`w h` is needed. We take the seed's system height h = 1 µm as default.
        """
        if not self.has_springs:
            msg = "the glass scene has no substrate springs: its strain energy is undefined"
            raise ValueError(msg)
        return self.width_um * self.height_um / self.kN
