r"""The seed's two-dimensional active Maxwell half cell (Suppl. Note, "Two-dimensional active
Maxwell model", eq. 1.28–1.39, Suppl. Note Fig. 5–6).

A rectangle :math:`0 < x < L_x`, :math:`-L_y < y < L_y` (µm). Outside the activation region
(:math:`\Omega_1`, :math:`x > l_0`) a Maxwell material (seed eq. 1.28), inside it
(:math:`\Omega_2`, :math:`x < l_0`) a Newtonian fluid (eq. 1.29), so that material crossing
into the activation region is "lost" as in a cable network:

.. math::

    \tau\,\dot\sigma + \sigma = \eta\,\partial_t D(\epsilon) \quad (\Omega_1), \qquad
    \sigma = \eta\,\partial_t D(\epsilon) \quad (\Omega_2),

    D(\epsilon) = 2\mu\,\epsilon + \lambda\,\operatorname{tr}(\epsilon)\,\mathbb{I}, \qquad
    \epsilon = \tfrac12(\nabla u + \nabla u^T) \quad \text{(eq. 1.30)},

with :math:`\tau = \eta/E`, λ = ν/(1 − 2ν), μ = 1/2 (dimensionless, as in 1D). Force balance
with friction (eq. 1.3 in 2D; eq. 1.31–1.32 after eliminating σ), the active stress a body
force as in the seed's weak form (eq. 1.38, the term :math:`\int\nabla\sigma_0\cdot v`):

.. math::

    \nabla\cdot\sigma + \nabla\sigma_a = \gamma\,\dot u ,
    \qquad \nabla\sigma_a = \partial_x\sigma_a\, e_x ,

where the active stress :math:`\sigma_a(x, t) = \sigma_{out}(t) + \sigma_0(t)\,[x < l_0]`
acts along x (Suppl. Note Fig. 6; the seed's 2D runs have :math:`\sigma_{out} = 0`); its
gradient is a line force :math:`-\sigma_0 e_x` on the edge x = l0 of the region. Initial
state at rest (eq. 1.33–1.34). Boundaries: fixed at :math:`x = L_x` (eq. 1.35) and at
:math:`y = \pm L_y` (eq. 1.36); the left boundary x = 0 is the open cut of the half cell
("Material can 'vanish' through this unspecified boundary"): ``cut="passive"`` (default,
the seed's natural condition) makes the passive traction vanish there, σn = 0;
``cut="total"`` (rhofit's condition before issue 14, kept for comparison) makes the total
traction :math:`(\sigma + \sigma_a e_x\otimes e_x)n` vanish, which adds a line force
:math:`\sigma_a(0, t)` pulling the cut into the cell. See :mod:`rhofit.solvers.twod` for the
weak form and docs/twod.md.

Options beyond the seed, for checks and comparisons (besides ``cut="total"``):
``activation="maxwell"`` makes the activation region Maxwell too, and ``left="symmetric"``
(u_x = 0 at x = 0, a mirrored full cell) with ``sides="slip"`` (only u_y = 0 at
y = ±L_y) gives a y-independent solution that is exactly the 1D glass bar of
:mod:`rhofit.models.bar` with a fixed end (c = λ + 2μ). With the open cut (``cut="passive"``),
a Maxwell activation region and sliding sides the strip is the 1D glass bar with a free
end, turned round: :math:`u_x(x) = u_{bar}(L_x - x)` for a bar of length L_x with the
activation region :math:`|x'| < L_x - l_0` (for :math:`\sigma_{out} = 0`: only the
gradient of the active stress acts, and −σ0 outside the region has the gradient of σ0
inside it).
"""

from __future__ import annotations

from dataclasses import dataclass

from rhofit.models._checks import require_choice, require_positive
from rhofit.models.bar import MaxwellBar, MaxwellMaterial, lame_factor

__all__ = ["HalfCell2D", "ACTIVATION", "LEFT", "SIDES", "CUT"]

ACTIVATION = ("newtonian", "maxwell")
LEFT = ("open", "symmetric")
SIDES = ("fixed", "slip")
CUT = ("passive", "total")


@dataclass(frozen=True)
class HalfCell2D(MaxwellMaterial):
    """Parameters of the 2D half cell (µm, s, Pa; γ in Pa·s/µm²); ``c``, ``lam``, ``tau_s``
    as for the 1D bar. ``activation``, ``left``, ``sides`` and ``cut``: see the module
    docstring (``cut`` matters only with ``left="open"``)."""

    E_Pa: float
    eta_Pa_s: float
    gamma_Pa_s_per_um2: float
    Lx_um: float
    Ly_um: float
    l0_um: float
    nu: float = 0.45
    mu: float = 0.5
    activation: str = "newtonian"
    left: str = "open"
    sides: str = "fixed"
    cut: str = "passive"

    def __post_init__(self) -> None:
        for name, unit in (
            ("E_Pa", "Pa"),
            ("eta_Pa_s", "Pa s"),
            ("gamma_Pa_s_per_um2", "Pa s/um^2"),
            ("Lx_um", "um"),
            ("Ly_um", "um"),
            ("l0_um", "um"),
            ("mu", ""),
        ):
            object.__setattr__(self, name, require_positive(name, getattr(self, name), unit))
        lame_factor(self.nu, self.mu)  # validates nu
        if not self.l0_um < self.Lx_um:
            msg = f"l0_um must be < Lx_um (0 < l0 < Lx), got l0_um={self.l0_um}, Lx_um={self.Lx_um}"
            raise ValueError(msg)
        require_choice("activation", self.activation, ACTIVATION)
        require_choice("left", self.left, LEFT)
        require_choice("sides", self.sides, SIDES)
        require_choice("cut", self.cut, CUT)

    def bar_1d(self) -> MaxwellBar:
        """The 1D glass bar of the same material and length with a fixed end: the
        y-independent strip (``left="symmetric"``, ``sides="slip"``) is exactly this bar."""
        return MaxwellBar(
            "glass",
            E_Pa=self.E_Pa,
            eta_Pa_s=self.eta_Pa_s,
            gamma_Pa_s_per_um2=self.gamma_Pa_s_per_um2,
            L_um=self.Lx_um,
            l0_um=self.l0_um,
            nu=self.nu,
            mu=self.mu,
            end="fixed",
        )
