r"""The seed's discrete cable-Maxwell network (Suppl. Note, "Discrete Model", eq. 2.1–2.8).

Links are cables (springs in extension, slack in compression) in series with dashpots; the
vertices feel a Stokes drag from the cytoplasm. Per link ν of rest length :math:`l_{0,ν}`,
length :math:`l_ν`, spring constant :math:`k_ν` (force per extension) and dashpot
coefficient :math:`H_ν` (force × time; the seed's "viscosity defined per length", so that
halving a link keeps it, "Triangle refinement"):

.. math::

    F^e_ν = k_ν \max(l_ν - l_{0,ν}, 0), \qquad F_ν = F^e_ν + w_ν F^a(t),

    \dot l_{0,ν} = l_{0,ν} F^e_ν / H_ν \quad \text{(eq. 2.5, 2.7, 2.8; never decreases)},

and per vertex i with area :math:`A_i` (a third of its triangles) and drag per area
:math:`\gamma_n` (seed step 3 with :math:`\alpha_i = \tilde l / A_i`, so
:math:`\gamma_n = \eta^*/\tilde l`):

.. math::

    \vec F_i = \sum_ν F_ν \vec e_ν \ \text{(step 2)}, \qquad
    \Delta \vec x_i = \Delta t\, \vec F_i / (\gamma_n A_i) \ \text{(step 3)}.

Parameters from the continuum ones (seed, "Parameter Choice", after Caillerie et al.), with
h = 1 µm: :math:`k_{SF} = (\sqrt3/2) h\, c E_c` and :math:`H_{SF} = (\sqrt3/2) h\, c\eta_c
l_0`, so every fibre link has the continuum Maxwell time :math:`H/(k l_0) = \eta_c/E_c`.
Two readings are ours and said so in the issue note:

* the factor :math:`c = \lambda + 2\mu` of the 1D bar (``c=1`` is the seed's literal
  mapping): the bar's paths depend on :math:`cE_c` and :math:`c\eta_c`, the longitudinal
  modulus and viscosity of the fibre, so a fibre built from a 1D fit gets those;
* the drag :math:`\gamma_n = h \gamma_c` (friction per volume times the vertex's volume
  :math:`h A_i`). With it a straight fibre of the lattice, of cross-section
  :math:`A_f = k l_0 / (cE_c) = (\sqrt3/2) h \bar l_0`, has exactly the continuum
  hydrodynamic length :math:`\ell^2 = c\eta_c/\gamma_c` (the seed's :math:`\eta_{SF}/\gamma
  = \eta_c/\gamma_c`); with the seed's :math:`(\sqrt3/2) h\gamma_c` it would be 15 % longer.

Units: µm, s, Pa; forces in pN (1 Pa·µm² = 1 pN).

The background network is softer and remodels faster than the fibres (``background_E``,
``background_eta``, fractions of the fibre values: the seed chose its background
"differently" without giving numbers; ours).

Active contraction (seed, "Active contraction"): force dipoles on the stress fibre links
in the activation region only (the seed's conclusion), ramped with the exponential profile
of :class:`rhofit.models.protocol.Pulse`. A dipole stands for the activation stress over the
fibre's cross-section, :math:`F^a = \sigma_0(t) A_f`; the uniform motor stress
:math:`\sigma_{out}` of the protocol acts on every fibre link. :math:`w_ν` counts the
fibre links a link stands for; the region is fixed in space (eq. 1.17, "in the Eulerian
frame"), a link activated over the share of its segment inside, or, as an option of ours,
holds its material (:math:`w^a_ν`, the link's share of the activated material, see
:class:`Activation`); merged parallel links add their weights (seed "Cable properties
during triangle removal"). Ours, where the seed gives no numbers:

* ``Activation(background=True)`` adds the background links of the region (the seed's
  Fig. 3e,f) with dipoles scaled by ``background_E``: the fibres' active strain;
* on a link shorter than the collapse length :math:`\bar l_0/S` a dipole fades linearly
  with the length: the seed collapses such links, and where its checks refuse a collapse,
  a force that does not depend on the length would pull the link to a point in finite
  time.

Time stepping (seed steps 1–5): explicit Euler with the step chosen from the stability bound
of the linearised system (:meth:`CableNetwork.stable_dt`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from rhofit.models._checks import read_only, require_choice, require_positive
from rhofit.models.network.mesh import TriMesh, edge_key
from rhofit.models.protocol import StressProtocol

__all__ = ["NetworkParameters", "CableNetwork", "LinkGeometry", "NetworkError", "SQRT3_2"]

SQRT3_2 = math.sqrt(3.0) / 2.0
#: a cable shorter than (1 - SLACK_MARGIN) l0 counts as slack in the step bound
SLACK_MARGIN = 0.1


class NetworkError(FloatingPointError):
    """The network blew up (non-finite position or an inverted triangle); names step and time."""


@dataclass(frozen=True)
class NetworkParameters:
    """Continuum values, the mapping's factors, and how the background differs.

    ``E_c_Pa``, ``eta_c_Pa_s``, ``gamma_c_Pa_s_per_um2``: the continuum values (seed Fig. 4h:
    2.3 kPa, 6.8 MPa·s, 3e4 Pa·s/µm²); ``c``: the 1D bar's Lamé factor (1: the seed's
    literal mapping, see the module docstring); ``h_um``: the system height.
    ``fibre_dashpot=False`` makes fibre links pure cables whose rest lengths are not
    adjusted (the seed's step 4, last sentence). ``links="spring"`` lets links resist
    compression too (linear Maxwell links, whose rest lengths also shrink): not the seed's
    network but its linear twin, the discrete version of the continuum it is compared with.
    """

    E_c_Pa: float = 2300.0
    eta_c_Pa_s: float = 6.8e6
    gamma_c_Pa_s_per_um2: float = 3e4
    c: float = 1.0
    h_um: float = 1.0
    background_E: float = 0.2
    background_eta: float = 0.02
    fibre_dashpot: bool = True
    links: str = "cable"

    def __post_init__(self) -> None:
        require_choice("links", self.links, ("cable", "spring"))
        for name in (
            "E_c_Pa", "eta_c_Pa_s", "gamma_c_Pa_s_per_um2", "c", "h_um",
            "background_E", "background_eta",
        ):  # fmt: skip
            require_positive(name, getattr(self, name))

    @classmethod
    def from_bar(cls, bar, **kw) -> NetworkParameters:
        """The parameters of a 1D glass bar (its E, η, γ and c)."""
        return cls(bar.E_Pa, bar.eta_Pa_s, bar.gamma_Pa_s_per_um2, c=bar.c, **kw)

    def k(self, fibre: bool) -> float:
        """Spring constant (pN/µm) of a lattice link: (√3/2) h c E (any length)."""
        return SQRT3_2 * self.h_um * self.c * self.E_c_Pa * (1.0 if fibre else self.background_E)

    def H(self, fibre: bool, l0: float) -> float:
        """Dashpot coefficient (pN·s) of a link of rest length l0 (inf: pure cable)."""
        if fibre and not self.fibre_dashpot:
            return math.inf
        eta = self.eta_c_Pa_s * (1.0 if fibre else self.background_eta)
        return SQRT3_2 * self.h_um * self.c * eta * l0

    @property
    def drag_per_area(self) -> float:
        """γ_n (pN·s/µm³): vertex drag = γ_n A_i."""
        return self.h_um * self.gamma_c_Pa_s_per_um2

    def fibre_area(self, l0_mean: float) -> float:
        """Effective cross-section (µm²) of a fibre: k l̄0 / (c E_c)."""
        return SQRT3_2 * self.h_um * l0_mean


@dataclass(frozen=True)
class Activation:
    """The activated rectangle |x| < halfwidth_x, |y| < halfwidth_y (µm) and who contracts.

    ``material=False`` (default): the seed's region, "a constant interior boundary stress
    which is applied at a distance l0 < L from the center of the layer in the Eulerian
    frame" (eq. 1.17), a light pattern fixed in space. A link's dipole is the share of its
    current segment inside the rectangle (:func:`rectangle_share`; a link crossing the
    border is activated over the part inside, as a linear element whose active stress
    covers a part of it), so material that flows in is activated and material that leaves
    is not: the region is a sink, as the seed says of the continuum ("once material
    crosses the border to the activation region, it is 'lost', which is equivalent to the
    behavior in cable Maxwell networks").
    ``material=True`` (ours, an option): the rectangle holds the material that is in it at
    t = 0, as the 1D model's sigma_act(X) acts on material points. At t = 0 a link's dipole
    is the share of its segment inside the rectangle; then the links carry their dipoles by
    the seed's transfer rules (both halves of a split keep it, merged parallel links carry
    the sum, "the new edge will carry the summed force", a collapsed fibre link's piece
    joins its neighbours in series); a link made anew (a flip, the side links of a split)
    gets the share of its reference segment (the vertices' positions at t = 0, interpolated
    through splits) in the rectangle. The two agree for small displacements; slack cables
    let an activated fibre contract by micrometres, and the fixed region then keeps
    activating the fibre flowing in and reels it in.
    """

    halfwidth_x_um: float = 2.5
    halfwidth_y_um: float = math.inf
    background: bool = False
    #: background dipoles only on links within 30° of x: a uniaxial active stress σ0 along
    #: x, as in the 2D continuum; on all links of the lattice it is isotropic, 1.5 σ0
    along_x: bool = False
    material: bool = False

    def __post_init__(self) -> None:
        require_positive("halfwidth_x_um", self.halfwidth_x_um, "µm")
        if not self.halfwidth_y_um > 0:  # inf: the whole width
            msg = f"halfwidth_y_um must be > 0 µm (inf: the whole width), got {self.halfwidth_y_um}"
            raise ValueError(msg)


def rectangle_share(a: np.ndarray, b: np.ndarray, hx: float, hy: float) -> np.ndarray:
    """Share of each segment a -> b (rows, µm) inside |x| < hx, |y| < hy (hy may be inf).

    The dipole of a link that is only partly activated material is that share of the full
    one, as the nodal forces of a linear finite element whose active stress covers a part
    of it (the seed assigns dipoles to links; ours follow the material of the region).
    """
    t0 = np.zeros(len(a))
    t1 = np.ones(len(a))
    for axis, h in ((0, hx), (1, hy)):
        if not np.isfinite(h):
            continue
        x, dx = a[:, axis], b[:, axis] - a[:, axis]
        flat = np.abs(dx) < 1e-12
        with np.errstate(divide="ignore", invalid="ignore"):
            lo, hi = (-h - x) / dx, (h - x) / dx
        enter = np.where(flat, np.where(np.abs(x) < h, 0.0, 1.0), np.minimum(lo, hi))
        leave = np.where(flat, np.where(np.abs(x) < h, 1.0, 0.0), np.maximum(lo, hi))
        t0, t1 = np.maximum(t0, enter), np.minimum(t1, leave)
    return np.clip(t1 - t0, 0.0, 1.0)


class LinkGeometry(NamedTuple):
    """The live links' slots, end positions, vectors a -> b and lengths (µm), read-only."""

    s: np.ndarray
    pa: np.ndarray
    pb: np.ndarray
    d: np.ndarray
    length: np.ndarray


class CableNetwork:
    """A triangulated network with stress fibres, fixed vertices and an activation region.

    Link data live in arrays indexed by a slot per edge (``slot[edge]``); removed links
    keep their slot, marked dead. ``fibre[s]`` is the fibre id of a link (-1: background),
    ``fibre_vertex[v]`` the fibre of a vertex (-1: none).
    """

    def __init__(
        self,
        mesh: TriMesh,
        params: NetworkParameters,
        fibres: list[list[int]] | None = None,
        fixed: np.ndarray | None = None,
        protocol: StressProtocol | None = None,
        activation: Activation | None = None,
        scale_factor: float = 2.0,
    ) -> None:
        self.mesh = mesh
        self.params = params
        self.protocol = protocol or StressProtocol(0.0, ())
        self.activation = activation or Activation()
        n = len(mesh.pos)
        self.fixed = np.zeros(n, dtype=bool) if fixed is None else np.asarray(fixed, bool).copy()
        self.fibre_vertex = np.full(n, -1, dtype=int)
        #: reference (t = 0) position of every vertex, for the material activation region
        self.ref = np.array(mesh.pos[:n], dtype=float)
        fibre_edges: dict[tuple[int, int], int] = {}
        for fid, chain in enumerate(fibres or []):
            for a, b in zip(chain, chain[1:], strict=False):
                e = edge_key(a, b)
                if e not in mesh.et:
                    msg = f"fibre {fid}: vertices {a} and {b} are not joined by an edge"
                    raise ValueError(msg)
                fibre_edges[e] = fid
            self.fibre_vertex[chain] = fid
        self.slot: dict[tuple[int, int], int] = {}
        cap = 2 * len(mesh.et) + 16
        self.a = np.zeros(cap, dtype=int)
        self.b = np.zeros(cap, dtype=int)
        self.k = np.zeros(cap)
        self.H = np.zeros(cap)
        self.l0 = np.zeros(cap)
        self.w = np.zeros(cap)
        self.wa = np.zeros(cap)
        self.fibre = np.full(cap, -1, dtype=int)
        self.live = np.zeros(cap, dtype=bool)
        self._n = 0
        self._links_changed()
        for e in sorted(mesh.edges()):
            fid = fibre_edges.get(e, -1)
            l0 = mesh.length(e)
            self.add_link(e, params.k(fid >= 0), params.H(fid >= 0, l0), l0, fid, float(fid >= 0))
        if self.activation.material:  # dipoles of the material in the region, carried by links
            s = self.live_slots()
            self.wa[s] = self.share(self.a[s], self.b[s])
        #: l̄0: the mean initial rest length; S: the seed's scale factor of the thresholds
        self.l0_mean = float(self.l0[: self._n].mean())
        self.S = float(scale_factor)
        self.stats = {"split": 0, "collapse": 0, "height_collapse": 0, "flip": 0, "refused": 0}
        #: why operations were refused (the seed's checks), by name
        self.refusals: dict[str, int] = {}
        #: remeshing passes so far, and the pass until which a refused operation is not
        #: tried again (a refusal mostly holds for a while; retrying every step costs)
        self.passes = 0
        self.cooldown: dict[tuple, int] = {}

    # --- links ----------------------------------------------------------------------------
    def share(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Share of the reference segments a -> b (vertex indices) in the activation region."""
        act = self.activation
        return rectangle_share(self.ref[a], self.ref[b], act.halfwidth_x_um, act.halfwidth_y_um)

    def add_link(
        self, e, k: float, H: float, l0: float, fibre: int = -1, w: float = 0.0, wa: float = 0.0
    ) -> int:
        e = edge_key(*e)
        if e in self.slot:
            msg = f"link {e} exists already"
            raise ValueError(msg)
        if self._n == self.a.size:
            for name in ("a", "b", "k", "H", "l0", "w", "wa", "fibre", "live"):
                arr = getattr(self, name)
                fill = -1 if name == "fibre" else 0
                setattr(self, name, np.concatenate([arr, np.full(arr.size, fill, arr.dtype)]))
        s = self._n
        self._n += 1
        self.a[s], self.b[s] = e
        self.k[s], self.H[s], self.l0[s], self.fibre[s], self.w[s] = k, H, l0, fibre, w
        self.wa[s] = wa
        self.live[s] = True
        self.slot[e] = s
        self._links_changed()
        return s

    def remove_link(self, e) -> int:
        s = self.slot.pop(edge_key(*e))
        self.live[s] = False
        self._links_changed()
        return s

    def _links_changed(self) -> None:
        self._geometry: LinkGeometry | None = None  # of the mesh state _geometry_state

    def live_slots(self) -> np.ndarray:
        return np.flatnonzero(self.live[: self._n])

    def grow_vertices(self) -> None:
        """Extend the per-vertex arrays after the mesh gained vertices."""
        n = len(self.mesh.pos)
        if self.fixed.size < n:
            self.fixed = np.concatenate([self.fixed, np.zeros(n - self.fixed.size, bool)])
            self.fibre_vertex = np.concatenate(
                [self.fibre_vertex, np.full(n - self.fibre_vertex.size, -1)]
            )
            self.ref = np.concatenate([self.ref, np.full((n - len(self.ref), 2), np.nan)])

    def snapshot(self):
        """A copy of the whole state, for :meth:`restore` (composite remeshing operations)."""
        keep = ("a", "b", "k", "H", "l0", "w", "wa", "fibre", "live")
        keep += ("fixed", "fibre_vertex", "ref")
        arrays = {name: getattr(self, name).copy() for name in keep}
        return self.mesh.copy(), arrays, dict(self.slot), self._n

    def restore(self, snap) -> None:
        """Take back a :meth:`snapshot`, which is consumed (its arrays become this network's)."""
        mesh, arrays, self.slot, self._n = snap
        self.mesh.restore(mesh)
        for name, arr in arrays.items():
            setattr(self, name, arr)
        self._links_changed()

    def elastic(self, k, length, l0):
        """F^e = k max(l - l0, 0) for cables, k (l - l0) for springs (pN)."""
        if self.params.links == "cable":
            return k * np.maximum(length - l0, 0.0)
        return k * (length - l0)

    # --- mechanics ------------------------------------------------------------------------
    def _segments(self, s: np.ndarray) -> LinkGeometry:
        p = self.mesh.pos
        pa, pb = p.take(self.a[s], axis=0), p.take(self.b[s], axis=0)
        d = pb - pa
        return LinkGeometry(s, pa, pb, d, np.hypot(d[:, 0], d[:, 1]))

    def link_geometry(self) -> LinkGeometry:
        """The live links' segments at the present positions (:class:`LinkGeometry`), formed
        once per state of the positions and links: a time step, the stability bound and
        the remeshing after the step ask for the same ones."""
        if self._geometry is None or self._geometry_state != self.mesh.state:
            # read-only: every user of this state shares it
            self._geometry = LinkGeometry(*read_only(*self._segments(self.live_slots())))
            self._geometry_state = self.mesh.state
        return self._geometry

    def active_force(self, t: float, s: np.ndarray | None = None) -> np.ndarray:
        """Dipole force (pN) on the links in slots s (default: all live) at time t."""
        g = self.link_geometry() if s is None else self._segments(s)
        s, d, length = g.s, g.d, g.length
        act = self.activation
        fib = self.fibre[s] >= 0
        w = self.w[s]
        if act.material:  # the dipoles the links carry (of the material of the region)
            who = self.wa[s]
            if not act.background:
                who = who * fib
        elif not act.background:  # the share of every fibre link's segment in the region
            who = np.zeros(s.size)  # (eq. 1.17, Eulerian); the background links carry none
            hx, hy = act.halfwidth_x_um, act.halfwidth_y_um
            who[fib] = w[fib] * rectangle_share(g.pa[fib], g.pb[fib], hx, hy)
        else:  # and of every link's
            inside = rectangle_share(g.pa, g.pb, act.halfwidth_x_um, act.halfwidth_y_um)
            who = np.where(fib, w, 1.0) * inside
        if act.background and act.along_x:
            who = who * (fib | (np.abs(d[:, 0]) > SQRT3_2 * length))
        sigma0 = float(self.protocol.sigma_0(np.array([t]))[0])
        sigma_out = self.protocol.sigma_out_Pa if t >= 0 else 0.0
        A_f = self.params.fibre_area(self.l0_mean)
        strength = np.where(fib, 1.0, self.params.background_E)
        # a dipole fades on a link shorter than the collapse length (our choice, see the
        # module docstring): a short link whose collapse is refused must not contract to a
        # point in finite time under a force that does not depend on its length
        fade = np.minimum(1.0, length * self.S / self.l0_mean)
        return A_f * fade * (strength * who * sigma0 + np.where(fib, w * sigma_out, 0.0))

    def link_forces(self, t: float):
        """(slots, unit vectors a->b, lengths, elastic forces, total forces)."""
        g = self.link_geometry()
        s, length = g.s, g.length
        e = g.d / length[:, None]
        Fe = self.elastic(self.k[s], length, self.l0[s])
        F = Fe + self.active_force(t)
        return s, e, length, Fe, F

    def vertex_forces(self, t: float) -> np.ndarray:
        """Net force (pN) on every vertex: sum of link tensions along the links (step 2)."""
        s, e, _, _, F = self.link_forces(t)
        return self._gather(s, F[:, None] * e)

    def _gather(self, s, fe) -> np.ndarray:
        n = len(self.mesh.pos)
        out = np.empty((n, 2))
        for j in range(2):
            out[:, j] = np.bincount(self.a[s], fe[:, j], n) - np.bincount(self.b[s], fe[:, j], n)
        return out

    def stable_dt(self, t: float = 0.0, safety: float = 0.5) -> float:
        r"""Largest explicit Euler step that the linearised dynamics allow, times ``safety``.

        Vertices: :math:`\dot x = -C^{-1}Kx` with :math:`C = \mathrm{diag}(\gamma_n A_i)`
        and :math:`K` the stiffness of the links (a link adds :math:`k` along itself and its
        tension over its length, :math:`F/l`, across). :math:`C^{-1}K` is similar to a
        symmetric positive semi-definite matrix, so its eigenvalues are real and
        non-negative; by Gershgorin, with each link adding at most :math:`k + F/l` to the
        diagonal and as much off it, :math:`\lambda_{max} \le \max_i 2\sum_{ν \ni i}
        (k_ν + F_ν/l_ν)/(\gamma_n A_i)`, and Euler is stable for :math:`\Delta t <
        2/\lambda_{max}`, i.e. for :math:`\Delta t < \min_i \gamma_n A_i / \sum_{ν\ni i}
        (k_ν + F_ν/l_ν)`. Dashpots: :math:`\dot l_0 = k l_0 (l - l_0)/H` relaxes at the
        rate :math:`k l_0/H = 1/\tau_ν`: stable for :math:`\Delta t < 2\tau_ν`.

        A cable compressed by more than ``SLACK_MARGIN`` of its rest length adds no
        :math:`k` (it is slack and stays so within a step; in a contracting region nearly
        all links are, and counting them would shrink the step for nothing).
        """
        s, _, length, _, F = self.link_forces(t)
        k = self.k[s]
        if self.params.links == "cable":
            k = np.where(length > (1.0 - SLACK_MARGIN) * self.l0[s], k, 0.0)
        stiff = k + np.abs(F) / length
        n = len(self.mesh.pos)
        row = np.bincount(self.a[s], stiff, n) + np.bincount(self.b[s], stiff, n)
        area = self.mesh.vertex_areas()
        moving = (~self.fixed[:n]) & self.mesh.alive & (row > 0)
        drag = self.params.drag_per_area * area[moving]
        dt_vertices = float(np.min(drag / row[moving])) if np.any(moving) else math.inf
        with np.errstate(divide="ignore"):
            tau = self.H[s] / (self.k[s] * self.l0[s])
        finite = np.isfinite(tau)
        dt_dashpots = 2.0 * float(np.min(tau[finite])) if np.any(finite) else math.inf
        return safety * min(dt_vertices, dt_dashpots)

    def step(
        self, t: float, dt: float, n: int = 0, max_travel: float | None = None
    ) -> tuple[np.ndarray, float]:
        """One Euler step (seed steps 1–4): move the vertices, let the dashpots flow.

        ``max_travel``: if given, the step is shortened so that no vertex travels more than
        this fraction of the smallest height of its triangles (a sliver's apex must not
        cross its base within one step; the stability bound does not see geometry).
        Returns the vertex velocities (µm/s) and the step taken (s).
        """
        s, e, _, Fe, F = self.link_forces(t)
        Fv = self._gather(s, F[:, None] * e)
        area = self.mesh.vertex_areas()
        mov = (~self.fixed[: len(area)]) & self.mesh.alive
        drag = self.params.drag_per_area * area[:, None]
        v = np.divide(Fv, drag, out=np.zeros_like(Fv), where=mov[:, None])
        if max_travel is not None:
            speed = np.hypot(v[:, 0], v[:, 1])
            fast = speed > 0
            if np.any(fast):
                room = self.mesh.vertex_min_heights()
                dt = min(dt, max_travel * float(np.min(room[fast] / speed[fast])))
        self.mesh.move(dt * v)
        H = self.H[s]
        finite = np.isfinite(H)
        ss = s[finite]
        self.l0[ss] += dt * self.l0[ss] * Fe[finite] / H[finite]  # cables: Fe >= 0, never decreases
        self._check_state(t + dt, n)
        return v, dt

    def _check_state(self, t: float, n: int) -> None:
        p = self.mesh.pos[self.mesh.alive]
        if not np.all(np.isfinite(p)):
            msg = f"network: non-finite vertex position at t = {t:g} s (step {n})"
            raise NetworkError(msg)
        g = self.mesh.geometry()  # of the new positions: the remeshing and next step reuse it
        tris, cross = g.T, g.doubled
        if np.any(cross <= 0):
            i = int(np.argmin(cross))
            msg = (
                f"network: triangle {tuple(int(v) for v in tris[i])} inverted at t = {t:g} s "
                f"(step {n}): the step was too large for the stiffest link, or the mesh "
                "was not adapted in time"
            )
            raise NetworkError(msg)
