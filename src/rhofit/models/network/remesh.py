r"""Adaptive remeshing of the cable network (seed, "Mesh Alterations", Suppl. Note Fig. 7–8).

Thresholds from the mean initial rest length :math:`\bar l_0` and the scale factor S: an
edge longer than :math:`\bar l_0 S` is split, one shorter than :math:`\bar l_0 / S`
collapsed, a triangle with a height below :math:`\bar l_0/(2S)` removed by a height
collapse, and an edge whose two opposite angles both exceed 110° flipped. Lengths are the
current ones (the seed writes "resting lengths" once and "length" in each operation; a
mesh's quality is its geometry).

Transfers (seed, "Triangle refinement" and "Cable properties during triangle removal"):

* **split** of e0 into f1, f2 at fraction s: :math:`k_{f_1} = k_{e_0}/s`, :math:`k_{f_2} =
  k_{e_0}/(1-s)` (two springs in series; s = 1/2 gives the seed's :math:`2k_{e_0}`),
  rest lengths :math:`s\,l_0` and :math:`(1-s)\,l_0`, dashpot coefficient and dipoles
  kept: every vertex force is unchanged. The new edges to the opposite vertices get the
  background stiffness and viscosity at zero strain.
* **collapse** of edge (p, q) to a point m: the background links that move keep k and H
  and get the rest length that keeps their elastic force (:math:`F(e_i) = F(f_i)`; a slack
  link keeps its slack :math:`l - l_0`); the two pairs of links to the opposite vertices
  merge, with k and H summed over the links in extension (over both if neither is), the
  rest length that carries the summed force (or, with no force, the mean slack) and the
  dipoles summed.
* **fibre rest length** (ours; the seed asks that remeshing "describe the same material
  with a different discretization"): no operation changes a fibre's total rest length
  :math:`\sum_ν l_{0,ν}`. A fibre link that moves keeps its rest length. A collapsed fibre
  link (p, q) is cut at m, and the piece from p to m (fraction f of it) joins p's fibre
  neighbour link in series, the piece from m to q joins q's: with a piece of rest length
  :math:`f l_{0,c}`, stiffness :math:`k_c/f` and dashpot :math:`H_c` (the split's rule),
  the joined link has

  .. math::

      l_0 = l_{0,1} + f l_{0,c}, \quad \frac1k = \frac1{k_1} + \frac{f}{k_c}, \quad
      \frac{l_0}{H} = \frac{l_{0,1}}{H_1} + \frac{f l_{0,c}}{H_c}, \quad
      \frac{w}{k} = \frac{w_1}{k_1} + \frac{f w_c}{k_c}

  (springs and dashpots in series: the pieces' extensions and flows add; the dipole is the
  one of the series pair). So the collapsed link's slack and stored length pass to its
  neighbours instead of vanishing: without this a collapse in a contracting region deletes
  0.5–0.8 µm of slack each time and the fibre across the region becomes taut. One
  exception, for cables: a slack collapsed link with a slack fibre neighbour gives its
  whole rest length (less what a taut neighbour takes) to the slack neighbours, and a taut
  neighbour keeps its force by the seed's rule; slack cables in a row share their slack
  without any force, and joining a slack piece to a taut link would make it slack and drop
  the fibre's tension (a jolt in the flow at every collapse at the region's border).
* **height collapse**: the long edge is split at the foot of the height and the short
  edge from the apex to the foot collapsed: one triangle is removed and one split, the
  seed's operation built from the two above.
* **flip**: the new edge gets the background stiffness at zero strain; fibre and boundary
  edges are never flipped.

Refusals (the seed's checks): a collapse is refused if a surviving triangle would invert
(the dashed lines crossing an outer edge, check 1), if p and q share a neighbour other
than the two opposite vertices (an internal structure, check 2; this is the link
condition that keeps the mesh a manifold), if a new edge would exceed the split threshold
(a refinement loop, check 3), and if it would join two boundaries, two fibres, or two fixed
vertices. A height collapse is refused if the collapse is, or if the smallest height around
the new vertex would not exceed the removed triangle's (the seed's check 2 asks that the
neighbours not meet the criterion too, lest an endless chain follow; asking for progress
instead ends every chain and does not leave a sliver that stalls the run). Structures keep
their place in the seed's order: fixed vertices, then boundary vertices (corners, where the
boundary turns by more than 30°, before the rest), then fibre vertices; a collapse between
two vertices of one rank on one straight boundary or one fibre goes to the midpoint, which
stays on the line. ``net.refusals`` counts the refusals by reason.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from rhofit.models.network.mechanics import CableNetwork
from rhofit.models.network.mesh import area2, edge_key, row_norms, triangle_heights

__all__ = ["split_edge", "collapse_edge", "height_collapse", "flip_edge", "remesh"]

FLIP_ANGLE_DEG = 110.0


#: remeshing passes for which a refused operation is not tried again
COOLDOWN_PASSES = 10


def _refuse(net: CableNetwork, why: str, what: tuple | None = None) -> None:
    net.stats["refused"] += 1
    net.refusals[why] = net.refusals.get(why, 0) + 1
    if what is not None:
        net.cooldown[what] = net.passes + COOLDOWN_PASSES


def _cooling(net: CableNetwork, what: tuple) -> bool:
    until = net.cooldown.get(what)
    if until is None:
        return False
    if until < net.passes:
        del net.cooldown[what]
        return False
    return True


def _oriented(tri: tuple[int, int, int], p: int, q: int) -> tuple[int, int, int]:
    """The triangle rotated to (x, y, r) with {x, y} = {p, q} in its own direction."""
    a, b, c = tri
    for x, y, r in ((a, b, c), (b, c, a), (c, a, b)):
        if {x, y} == {p, q}:
            return x, y, r
    msg = f"edge {(p, q)} not in triangle {tri}"
    raise ValueError(msg)


#: a boundary vertex where the boundary turns by more than this is a corner (kept in place)
CORNER_DEG = 30.0


def _is_corner(net: CableNetwork, v: int, nb: list[int]) -> bool:
    """Boundary vertex v, with boundary neighbours nb, is a corner."""
    if len(nb) != 2:
        return True
    p = net.mesh.pos
    u, w = p[nb[0]] - p[v], p[nb[1]] - p[v]
    return 180.0 - _angle(np.zeros(2), u, w) > CORNER_DEG


def _rank(net: CableNetwork, v: int) -> tuple[int, int]:
    """Whose place is kept in a collapse: (fixed 3 / corner 2 / boundary 1 / inside 0, fibre)."""
    fibre = int(net.fibre_vertex[v] >= 0)
    if net.fixed[v]:
        return 3, fibre
    nb = net.mesh.boundary_neighbours(v)
    if nb:
        return (2 if _is_corner(net, v, nb) else 1), fibre
    return 0, fibre


def _new_background_link(net: CableNetwork, e) -> None:
    """A new background link at rest; its dipole (material activation) is the share of its
    reference segment in the region: the material it now spans."""
    length = net.mesh.length(e)
    wa = float(net.share(np.array([e[0]]), np.array([e[1]]))[0]) if net.activation.material else 0.0
    net.add_link(e, net.params.k(False), net.params.H(False, length), length, wa=wa)


# --- split ------------------------------------------------------------------------------------
def split_edge(net: CableNetwork, e, frac: float = 0.5) -> int | None:
    """Split edge e at ``frac`` of the way from its first vertex; the new vertex, or None.

    A new edge shorter than the collapse threshold (from the long edge of a sliver to its
    apex) is collapsed by the next pass: the two steps make the seed's height collapse.
    """
    m = net.mesh
    p, q = e
    key = edge_key(p, q)
    if key not in net.slot:
        return None
    point = m.pos[p] + frac * (m.pos[q] - m.pos[p])
    s = net.remove_link(key)
    k, H, l0, fib, w, wa = net.k[s], net.H[s], net.l0[s], int(net.fibre[s]), net.w[s], net.wa[s]
    new = m.add_vertex(point)
    net.grow_vertices()
    net.ref[new] = net.ref[p] + frac * (net.ref[q] - net.ref[p])
    net.fibre_vertex[new] = fib
    # in series, both halves carry the link's force: its dipole too
    net.add_link((p, new), k / frac, H, l0 * frac, fib, w, wa)
    net.add_link((new, q), k / (1.0 - frac), H, l0 * (1.0 - frac), fib, w, wa)
    for t in list(m.et[key]):
        x, y, r = _oriented(m.tris[t], p, q)
        m.remove_triangle(t)
        m.add_triangle(x, new, r)
        m.add_triangle(new, y, r)
        _new_background_link(net, (new, r))
    net.stats["split"] += 1
    return new


# --- collapse ---------------------------------------------------------------------------------
def _collapse_plan(net: CableNetwork, p: int, q: int):
    """(keep, gone, target, reference position of the merged vertex) or None when the seed's
    priorities forbid the collapse."""
    m = net.mesh
    rp, rq = _rank(net, p), _rank(net, q)
    key = edge_key(p, q)
    if rp[0] >= 1 and rq[0] >= 1 and len(m.et[key]) != 1:
        return None  # would pinch two boundaries (or fixed vertices) together
    if rp[1] and rq[1] and net.fibre[net.slot[key]] < 0:
        return None  # two fibre vertices not joined along a fibre
    if rp == rq:
        if rp[0] >= 2:
            return None  # two corners or two fixed vertices
        return p, q, 0.5 * (m.pos[p] + m.pos[q]), 0.5 * (net.ref[p] + net.ref[q])
    keep, gone = (p, q) if rp > rq else (q, p)
    return keep, gone, m.pos[keep].copy(), net.ref[keep].copy()


def _fibre_pieces(net: CableNetwork, p: int, q: int, target):
    """Where a collapsed fibre link (p, q) goes: None (not a fibre link), False (a fibre of
    one, refused) or ((k, H, l0, w, wa) of the link, {(v, x): fraction}, its length) with
    the fibre neighbour links (v, x) of p and q and the fraction of the link each receives:
    p's side the piece from p to the collapse point, q's side the rest."""
    m = net.mesh
    s = net.slot[edge_key(p, q)]
    fid = int(net.fibre[s])
    if fid < 0:
        return None
    side = {}
    for v in (p, q):
        nb = [x for x in m.neighbours(v) - {p, q} if net.fibre[net.slot[edge_key(v, x)]] == fid]
        side[v] = [(v, x) for x in nb]
    if not side[p] and not side[q]:
        return False
    span = float(np.linalg.norm(m.pos[q] - m.pos[p]))
    fp = float(np.linalg.norm(target - m.pos[p])) / span if span > 0 else 0.5
    fp = min(max(fp, 0.0), 1.0)
    if not side[p]:
        fp = 0.0
    elif not side[q]:
        fp = 1.0
    shares = {}
    for v, f in ((p, fp), (q, 1.0 - fp)):
        for link in side[v]:  # one per side on a fibre (a chain)
            shares[link] = f / len(side[v])
    link = (net.k[s], net.H[s], net.l0[s], net.w[s], net.wa[s])
    return link, shares, span


def _slack_reservoir(net: CableNetwork, gift, old, keep):
    """For a slack collapsed fibre cable with a slack fibre neighbour: (the taut neighbour
    links, the rest length left for the slack ones), else None (pieces in series).

    Slack cables in a row carry no elastic force, however their slack is shared: the
    collapsed link's rest length goes to the slack neighbours, and a taut neighbour keeps
    its force by the seed's rule (:math:`F(e_i) = F(f_i)`, its rest length growing by what
    its length grows). The pieces in series would instead make a taut neighbour slack and
    drop the fibre's tension for a while (a jolt in the flow at every collapse)."""
    if gift is None:
        return None
    link, shares, l_c = gift
    if net.elastic(link[0], l_c, link[2]) > 0:
        return None  # the collapsed link is taut: its pieces in series
    taut = {vx for vx in shares if old[vx][2] > 0}
    if len(taut) == len(shares):
        return None  # no slack neighbour
    take = 0.0
    for vx in taut:
        s, _, fe = old[vx]
        take += (net.mesh.length((keep, vx[1])) - fe / net.k[s]) - net.l0[s]
    return taut, link[2] - take


def _in_series(one, other, f: float):
    """Link ``one`` joined in series with the piece ``f`` of link ``other`` (each (k, H, l0,
    w, wa)): rest lengths and flows add, compliances add, the dipole of the pair."""
    k1, H1, l01, w1, wa1 = one
    kc, Hc, l0c, wc, wac = other
    if f <= 0.0:
        return one
    k2, l02 = kc / f, f * l0c
    l0 = l01 + l02
    k = 1.0 / (1.0 / k1 + 1.0 / k2)
    rate = (l01 / H1 if math.isfinite(H1) else 0.0) + (l02 / Hc if math.isfinite(Hc) else 0.0)
    H = l0 / rate if rate > 0 else math.inf
    return k, H, l0, k * (w1 / k1 + wc / k2), k * (wa1 / k1 + wac / k2)


def collapse_edge(net: CableNetwork, e) -> bool:
    """Collapse edge e (seed Fig. 8A) if the seed's checks allow it; True when done."""
    m = net.mesh
    key = edge_key(*e)
    if key not in net.slot:
        return False
    if _cooling(net, ("collapse", key)):
        return False
    p, q = key
    plan = _collapse_plan(net, p, q)
    if plan is None:
        _refuse(net, "structure", ("collapse", key))
        return False
    keep, gone, target, ref = plan
    doomed = set(m.et[key])
    opp = {m.opposite(key, t) for t in doomed}
    if (m.neighbours(p) & m.neighbours(q)) != opp:
        _refuse(net, "link_condition", ("collapse", key))
        return False  # check 2: internal structure / link condition
    pos = m.pos
    high = net.l0_mean * net.S
    for t in (m.vt[p] | m.vt[q]) - doomed:
        pts = [target if v in (p, q) else pos[v] for v in m.tris[t]]
        if area2(*pts) <= 1e-9 * high * high:
            _refuse(net, "inversion", ("collapse", key))
            return False  # check 1: a surviving triangle would invert
    others = (m.neighbours(p) | m.neighbours(q)) - {p, q}
    if any(np.linalg.norm(target - pos[x]) > high for x in others):
        _refuse(net, "refinement_loop", ("collapse", key))
        return False  # check 3: a refinement loop
    # the collapsed fibre link's pieces, to its fibre neighbours (rest length conserved)
    gift = _fibre_pieces(net, p, q, target)
    if gift is False:
        _refuse(net, "structure", ("collapse", key))
        return False  # a fibre of one link would vanish
    # forces of the links that move, before anything changes
    old = {}
    for v in (p, q):
        for x in m.neighbours(v) - {p, q}:
            s = net.slot[edge_key(v, x)]
            length = m.length((v, x))
            fe = float(net.elastic(net.k[s], length, net.l0[s]))
            old[(v, x)] = (s, length, fe)
    for t in doomed:
        m.remove_triangle(t)
    net.remove_link(key)
    for t in list(m.vt.get(gone, ())):
        tri = tuple(keep if v == gone else v for v in m.tris[t])
        m.remove_triangle(t)
        m.add_triangle(*tri)
    m.set_position(keep, target)
    net.ref[keep] = ref
    cable = net.params.links == "cable"
    reservoir = _slack_reservoir(net, gift, old, keep) if cable else None
    for x in {x for (_, x) in old}:
        parts = [old[(v, x)] for v in (p, q) if (v, x) in old]
        for v in (p, q):
            if (v, x) in old:
                net.remove_link((v, x))
        length = m.length((keep, x))
        slots = [s for s, _, _ in parts]
        fibre_parts = [(v, old[(v, x)][0]) for v in (p, q) if (v, x) in old
                       and net.fibre[old[(v, x)][0]] >= 0]  # fmt: skip
        if fibre_parts:  # a fibre link keeps its rest length, plus its piece of a collapsed one
            s = fibre_parts[0][1]
            link = (net.k[s], net.H[s], net.l0[s], net.w[s], net.wa[s])
            for v, _ in fibre_parts:
                if gift is None or (v, x) not in gift[1]:
                    continue
                if reservoir is None:
                    link = _in_series(link, gift[0], gift[1][(v, x)])
                elif (v, x) in reservoir[0]:  # taut: keeps its force (the seed's rule)
                    link = (link[0], link[1], length - old[(v, x)][2] / link[0], *link[3:])
                else:  # slack: the collapsed link's compliance and the rest of its length
                    n_slack = len(gift[1]) - len(reservoir[0])
                    joined = _in_series(link, gift[0], 1.0 / n_slack)
                    link = (joined[0], joined[1], link[2] + reservoir[1] / n_slack, *joined[3:])
            net.add_link((keep, x), link[0], link[1], link[2], int(net.fibre[s]), *link[3:])
            continue
        if len(parts) == 1:
            s, l_old, fe = parts[0]
            k, H = net.k[s], net.H[s]
            l0 = length - fe / k if fe > 0 or not cable else net.l0[s] + (length - l_old)
            fib, w, wa = int(net.fibre[s]), net.w[s], net.wa[s]
        else:
            ext = [s for s, _, fe in parts if fe > 0 or not cable] or slots
            k = float(np.sum(net.k[ext]))
            H = float(np.sum(net.H[ext]))
            force = sum(fe for _, _, fe in parts)
            if force > 0 or not cable:
                l0 = length - force / k
            else:
                l0 = length - float(np.mean([lo - net.l0[s] for s, lo, _ in parts]))
            fib = int(max(net.fibre[slots]))
            w = float(np.sum(net.w[slots]))
            wa = float(np.sum(net.wa[slots]))  # "the new edge will carry the summed force"
        net.add_link((keep, x), k, H, max(l0, 1e-3 * length), fib, w, wa)
    net.fibre_vertex[keep] = max(net.fibre_vertex[p], net.fibre_vertex[q])
    net.fixed[keep] = net.fixed[p] or net.fixed[q]
    net.fixed[gone] = False
    net.fibre_vertex[gone] = -1
    m.kill_vertex(gone)
    net.stats["collapse"] += 1
    return True


# --- height collapse --------------------------------------------------------------------------
def height_collapse(net: CableNetwork, t: int) -> bool:
    """Remove triangle t whose height is small (seed Fig. 8B); True when done."""
    m = net.mesh
    if t not in m.tris:
        return False
    tri = m.tris[t]
    if _cooling(net, ("height", tri)):
        return False
    h, longest = triangle_heights(m.pos, np.array([tri]))
    i = int(longest[0])
    x, y, z = tri[i], tri[(i + 1) % 3], tri[(i + 2) % 3]
    d = m.pos[y] - m.pos[x]
    frac = float(np.clip((m.pos[z] - m.pos[x]) @ d / (d @ d), 0.1, 0.9))
    snap = net.snapshot()
    stats = dict(net.stats)
    new = split_edge(net, (x, y), frac)
    ok = new is not None and collapse_edge(net, (z, new))
    if ok:
        keep = new if net.mesh.alive[new] else z
        T = np.array([net.mesh.tris[s] for s in net.mesh.vt[keep]])
        hk, _ = triangle_heights(net.mesh.pos, T)
        # the seed's check 2 (no endless chain): the smallest height around the new vertex
        # must exceed the removed one's, so every height collapse makes progress
        ok = bool(np.min(hk) > h[0])
    if not ok:
        net.restore(snap)
        net.stats = stats
        _refuse(net, "height_collapse", ("height", tri))
        return False
    net.stats = stats
    net.stats["height_collapse"] += 1
    return True


# --- flip -------------------------------------------------------------------------------------
def _angle(at, p, q) -> float:
    u, v = p - at, q - at
    c = float(u @ v) / (np.linalg.norm(u) * np.linalg.norm(v))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def flip_edge(net: CableNetwork, e, threshold_deg: float = FLIP_ANGLE_DEG) -> bool:
    """Flip interior background edge e if both opposite angles exceed the threshold."""
    m = net.mesh
    key = edge_key(*e)
    if key not in net.slot or len(m.et[key]) != 2 or net.fibre[net.slot[key]] >= 0:
        return False
    t1, t2 = m.et[key]
    x, y, r = _oriented(m.tris[t1], *key)
    _, _, s = _oriented(m.tris[t2], *key)
    P = m.pos
    if min(_angle(P[r], P[x], P[y]), _angle(P[s], P[x], P[y])) <= threshold_deg:
        return False
    if edge_key(r, s) in m.et:
        return False
    if area2(P[x], P[s], P[r]) <= 0 or area2(P[s], P[y], P[r]) <= 0:
        _refuse(net, "flip_inversion")
        return False
    m.remove_triangle(t1)
    m.remove_triangle(t2)
    m.add_triangle(x, s, r)
    m.add_triangle(s, y, r)
    net.remove_link(key)
    _new_background_link(net, (r, s))
    net.stats["flip"] += 1
    return True


# --- one pass ---------------------------------------------------------------------------------
def remesh(net: CableNetwork) -> int:
    """One pass of splits, collapses, height collapses and flips; the number done.

    Most passes change nothing, so each stage first finds its candidates with vectorised
    geometry and calls the (scalar) operation only on them, in the same order as before
    (splits longest first, collapses shortest first; ties in the order of the links). A
    flip needs both angles opposite the edge above the threshold, so a candidate (an angle
    above it) is tried only if its edge is flagged from both of its triangles, within a
    margin of 1e-9 in the cosine so that rounding never skips an edge the operation would
    flip; after a flip the geometry has changed, and every remaining candidate is tried.
    """
    before = sum(v for k, v in net.stats.items() if k != "refused")
    net.passes += 1
    m = net.mesh
    g = net.link_geometry()
    s, length = g.s, row_norms(g.d)  # not g.length (hypot): the lengths the checks always had
    high, low = net.l0_mean * net.S, net.l0_mean / net.S
    long_ = np.flatnonzero(length > high)
    for j in long_[np.argsort(-length[long_], kind="stable")]:
        e = (int(net.a[s[j]]), int(net.b[s[j]]))
        if e in net.slot and m.length(e) > high:
            split_edge(net, e)
    short = np.flatnonzero(length < low)
    for j in short[np.argsort(length[short], kind="stable")]:
        e = (int(net.a[s[j]]), int(net.b[s[j]]))
        if e in net.slot and m.length(e) < low:
            collapse_edge(net, e)
    T = m.tri_array()
    if T.size:
        thin = np.flatnonzero(m.geometry().heights < net.l0_mean / (2 * net.S))
        if thin.size:
            ids = np.fromiter(m.tris.keys(), dtype=int, count=len(m.tris))
            for j in thin:
                height_collapse(net, int(ids[j]))
    T = m.tri_array()
    if T.size:
        cmax = math.cos(math.radians(FLIP_ANGLE_DEG))
        cosines = m.geometry().cosines
        n = len(m.pos)
        big_p, big_q, near = [], [], []
        for i, cos in enumerate(cosines):  # the edge opposite corner i: corners i + 1, i + 2
            p, q = T[:, (i + 1) % 3], T[:, (i + 2) % 3]
            obtuse = cos < cmax
            big_p.append(p[obtuse])
            big_q.append(q[obtuse])
            close = cos < cmax + 1e-9
            near.append(np.minimum(p[close], q[close]) * n + np.maximum(p[close], q[close]))
        # a few candidates a pass: counted in Python, cheaper than numpy's set routines here
        twice = {k for k, c in Counter(np.concatenate(near).tolist()).items() if c == 2}
        big = list(zip(np.concatenate(big_p).tolist(), np.concatenate(big_q).tolist(), strict=True))
        for k, (u, v) in enumerate(big):  # until the first flip, edges flagged from both sides
            if min(u, v) * n + max(u, v) in twice and flip_edge(net, (u, v)):
                for e in big[k + 1 :]:  # then every candidate left
                    flip_edge(net, e)
                break
    return sum(v for k, v in net.stats.items() if k != "refused") - before
