"""The discrete cable-Maxwell network: mesh validity after every remeshing operation, the
seed's transfer rules, force balance, and stable time stepping in stiff cases."""

import math

import numpy as np
import pytest

from rhofit.models.network import (
    Activation,
    CableNetwork,
    MeshError,
    NetworkError,
    NetworkParameters,
    TriMesh,
    triangular_lattice,
)
from rhofit.models.network.mechanics import rectangle_share
from rhofit.models.network.mesh import edge_key
from rhofit.models.network.remesh import (
    COOLDOWN_PASSES,
    collapse_edge,
    flip_edge,
    height_collapse,
    remesh,
    split_edge,
)
from rhofit.models.protocol import Pulse, StressProtocol
from rhofit.solvers.network import build_cell, run_network

PROT = StressProtocol(0.0, (Pulse(20.0, 200.0, 5000.0, 30.0, 30.0),))


def _cell(links="cable", fix="none", Lx=8.0, Ly=4.0, spacing=1.0, prot=PROT, material=False,
          **kw):  # fmt: skip
    params = NetworkParameters(links=links, **kw)
    act = Activation(2.0, material=material)
    return build_cell(params, Lx, Ly, spacing, (0.0,), prot, act, fix=fix)


def _stretch(net, rng, amount=0.08):
    """Random interior displacements (boundary kept straight) so that links carry force."""
    m = net.mesh
    bnd = m.boundary_vertices()
    inner = np.array([v for v in m.vertices() if v not in bnd])
    d = rng.uniform(-amount, amount, (inner.size, 2))
    d[net.fibre_vertex[inner] >= 0, 1] = 0.0  # fibres stay straight
    m.set_position(inner, m.pos[inner] + d)
    m.check()


def _fibre_straight(net, y=0.0):
    v = np.flatnonzero((net.fibre_vertex[: len(net.mesh.pos)] >= 0) & net.mesh.alive)
    assert np.allclose(net.mesh.pos[v, 1], y, atol=1e-12)


def test_lattice_is_a_valid_mesh_with_the_rectangle_area():
    pts, tris = triangular_lattice(10.0, 4.0, 1.0)
    m = TriMesh(pts, tris)
    m.check()
    assert m.vertex_areas().sum() == pytest.approx(20.0 * 8.0)
    assert np.isclose(pts[:, 1], 0.0).sum() > 0  # a row for the fibre


def test_check_finds_an_inverted_triangle_and_a_hanging_node():
    pts, tris = triangular_lattice(3.0, 2.0, 1.0)
    m = TriMesh(pts, tris)
    inner = [v for v in m.vertices() if v not in m.boundary_vertices()][0]
    nb = sorted(m.neighbours(inner))
    m.set_position(inner, 2 * m.pos[nb[0]] - m.pos[inner])  # through a neighbour
    with pytest.raises(MeshError, match="inverted|twice"):
        m.check()
    m2 = TriMesh(pts, tris)
    (t,) = [t for t in m2.tris if any(len(m2.et[edge_key(*e)]) == 1 for e in [m2.tris[t][:2]])][:1]
    m2.remove_triangle(t)
    m2.check()  # removing a boundary triangle leaves a valid mesh
    a, b, _ = m2.tris[next(iter(m2.tris))]
    m2.tris[-1] = (a, b, a)
    with pytest.raises(MeshError):
        m2.check()


def test_internal_forces_sum_to_zero(rng):
    net = _cell(links="cable")
    _stretch(net, rng)
    for t in (0.0, 50.0, 300.0):
        F = net.vertex_forces(t)
        assert np.abs(F.sum(axis=0)).max() < 1e-9 * np.abs(F).max()


def test_split_preserves_every_vertex_force_and_the_mesh(rng):
    net = _cell(links="cable")
    _stretch(net, rng)
    before = net.vertex_forces(50.0)
    n_tris = len(net.mesh.tris)
    fibre_edge = next(e for e, s in net.slot.items() if net.fibre[s] >= 0)
    boundary_edge = net.mesh.boundary_edges()[0]
    inner_edge = next(
        e for e, s in net.slot.items() if net.fibre[s] < 0 and len(net.mesh.et[e]) == 2
    )
    for e in (fibre_edge, boundary_edge, inner_edge):
        new = split_edge(net, e)
        assert new is not None
        net.mesh.check()
    after = net.vertex_forces(50.0)
    n = len(before)
    assert np.allclose(after[:n], before, atol=1e-9 * np.abs(before).max())
    assert np.allclose(after[n:], 0.0, atol=1e-9 * np.abs(before).max())
    assert len(net.mesh.tris) == n_tris + 5  # two per interior edge, one per boundary edge
    _fibre_straight(net)


def test_collapse_keeps_moved_forces_merges_parallel_links_and_the_mesh(rng):
    net = _cell(links="cable")
    _stretch(net, rng)
    m = net.mesh
    e = next(
        e
        for e, s in net.slot.items()
        if net.fibre[s] < 0
        and not (set(e) & m.boundary_vertices())
        and net.fibre_vertex[e[0]] < 0
        and net.fibre_vertex[e[1]] < 0
    )
    p, q = e
    opp = [m.opposite(e, t) for t in m.et[e]]
    movers = {x: net.elastic(net.k[net.slot[edge_key(p, x)]], m.length((p, x)),
                             net.l0[net.slot[edge_key(p, x)]])
              for x in m.neighbours(p) - {q} - set(opp)}  # fmt: skip
    merged = {
        r: sum(
            float(net.elastic(net.k[net.slot[edge_key(v, r)]], m.length((v, r)),
                              net.l0[net.slot[edge_key(v, r)]]))
            for v in (p, q)
        )
        for r in opp
    }  # fmt: skip
    n_tris = len(m.tris)
    assert collapse_edge(net, e)
    net.mesh.check()
    assert len(net.mesh.tris) == n_tris - 2
    keep = p if net.mesh.alive[p] else q
    for x, fe in movers.items():
        s = net.slot[edge_key(keep, x)]
        got = net.elastic(net.k[s], net.mesh.length((keep, x)), net.l0[s])
        assert got == pytest.approx(fe, abs=1e-9 * max(1.0, fe))
    for r, fe in merged.items():
        s = net.slot[edge_key(keep, r)]
        got = net.elastic(net.k[s], net.mesh.length((keep, r)), net.l0[s])
        assert got == pytest.approx(fe, rel=1e-9, abs=1e-9)


def test_collapse_is_refused_by_the_seeds_checks():
    net = _cell(fix="boundary")
    m = net.mesh
    refused = net.stats["refused"]
    fixed_edge = next(e for e in m.boundary_edges())
    assert not collapse_edge(net, fixed_edge)  # two fixed vertices
    bnd = m.boundary_vertices()
    across = next(e for e in m.edges() if set(e) <= bnd and len(m.et[e]) == 2)
    assert not collapse_edge(net, across)  # would pinch the boundary
    # check 2 (link condition): a vertex inside a triangle makes its corners share it
    v = next(v for v in m.vertices() if v not in bnd and net.fibre_vertex[v] < 0)
    t = next(iter(m.vt[v]))
    centre = m.add_vertex(np.mean(m.pos[list(m.tris[t])], axis=0))
    net.grow_vertices()
    a, b, c = m.remove_triangle(t)
    for tri in ((a, b, centre), (b, c, centre), (c, a, centre)):
        m.add_triangle(*tri)
    for x in (a, b, c):
        net.add_link((x, centre), 1.0, 1.0, m.length((x, centre)))
    m.check()
    assert not collapse_edge(net, (a, b))
    assert net.stats["refused"] == refused + 3
    m.check()


def test_collapse_that_would_invert_a_triangle_is_refused():
    # p inside, q on the boundary: p would move onto q, beyond the outer edge r-a
    P = np.array([[0, 0], [1, 0], [0.1, 0.5], [-0.05, 0.9], [-0.8, -0.3], [0.5, -1.0]])
    p, q, r, a, b, s = range(6)
    mesh = TriMesh(P, np.array([(p, q, r), (p, r, a), (p, a, b), (p, b, s), (p, s, q)]))
    mesh.check()
    net = CableNetwork(mesh, NetworkParameters())
    tris = dict(mesh.tris)
    assert not collapse_edge(net, (p, q))
    assert mesh.tris == tris and net.stats["refused"] == 1
    net.mesh.set_position(a, (-0.5, 0.6))  # now the collapse is fine,
    assert not collapse_edge(net, (p, q))  # but a refused one waits some passes
    assert net.stats["refused"] == 1
    net.passes += COOLDOWN_PASSES + 1
    assert collapse_edge(net, (p, q))
    net.mesh.check()
    assert not net.mesh.alive[p] and np.array_equal(net.mesh.pos[q], (1.0, 0.0))


def test_height_collapse_keeps_the_number_of_triangles_and_the_mesh():
    net = _cell()
    m = net.mesh
    bnd = m.boundary_vertices()
    v = next(v for v in m.vertices() if v not in bnd and net.fibre_vertex[v] < 0
             and abs(m.pos[v, 1]) > 1.0 and abs(m.pos[v, 0]) < 4)  # fmt: skip
    # push v towards the far edge of one of its triangles: a sliver there
    t = next(iter(m.vt[v]))
    a, b = (x for x in m.tris[t] if x != v)
    mid = 0.5 * (m.pos[a] + m.pos[b])
    m.set_position(v, mid + 0.15 * (m.pos[v] - mid))
    m.check()
    n = len(m.tris)
    assert height_collapse(net, t)
    net.mesh.check()
    assert len(net.mesh.tris) == n


def test_flip_replaces_an_edge_with_two_obtuse_opposite_angles():
    net = _cell()
    m = net.mesh
    bnd = m.boundary_vertices()
    e = next(
        e
        for e, s in net.slot.items()
        if net.fibre[s] < 0 and len(m.et[e]) == 2 and not (set(e) & bnd)
        and abs(m.pos[e[0], 1]) > 1 and abs(m.pos[e[1], 1]) > 1
    )  # fmt: skip
    r, s = (m.opposite(e, t) for t in m.et[e])
    mid = 0.5 * (m.pos[r] + m.pos[s])
    for v in (r, s):  # squeeze the two opposite vertices towards the edge
        m.set_position(v, mid + 0.3 * (m.pos[v] - mid))
    mp = 0.5 * (m.pos[e[0]] + m.pos[e[1]])
    m.set_position(r, mp + (m.pos[r] - mid))
    m.set_position(s, mp + (m.pos[s] - mid))
    m.check()
    assert flip_edge(net, e)
    net.mesh.check()
    assert edge_key(r, s) in net.slot and e not in net.slot
    sl = net.slot[edge_key(r, s)]
    assert net.l0[sl] == pytest.approx(m.length((r, s)))  # zero strain


def test_random_remeshing_keeps_mesh_boundary_fibres_and_fixed_vertices(rng):
    for trial in range(6):
        net = _cell(fix="fibre_ends")
        m = net.mesh
        fixed = np.flatnonzero(net.fixed)
        fixed_pos = m.pos[fixed].copy()
        bnd = m.boundary_vertices()
        inner = np.array([v for v in m.vertices() if v not in bnd])
        a = 0.8 * (trial % 2 * 2 - 1)  # stretch (splits) or squeeze (collapses) the middle
        m.set_position(
            (slice(None), 0), m.pos[:, 0] + a * 8.0 / np.pi * np.sin(np.pi * m.pos[:, 0] / 8.0)
        )
        noise = rng.uniform(-0.1, 0.1, (inner.size, 2))
        m.set_position(inner, m.pos[inner] + noise * (net.fibre_vertex[inner, None] < 0))
        m.check()
        for _ in range(4):
            remesh(net)
            net.mesh.check()
        m = net.mesh
        assert np.array_equal(m.pos[fixed], fixed_pos) and m.alive[fixed].all()
        _fibre_straight(net)
        b = np.array(sorted(m.boundary_vertices()))
        P = m.pos[b]
        on_side = np.isclose(np.abs(P[:, 0]), 8.0) | np.isclose(np.abs(P[:, 1]), 4.0)
        assert on_side.all()
        ops = sum(v for k, v in net.stats.items() if k != "refused")
        assert ops > 0


def test_cable_rest_lengths_never_decrease_and_flow_goes_in_then_back():
    # 1 kPa: an active strain sigma/E of 0.43 (at 5 kPa, 2.2, the activated links contract to
    # the collapse length and are merged away, and what flows back depends on which)
    weak = StressProtocol(0.0, (Pulse(20.0, 200.0, 1000.0, 30.0, 30.0),))
    net = _cell(links="spring", background_E=0.01, background_eta=0.001, prot=weak)
    X = np.array([-5.0, -3.0, 3.0, 5.0])
    run = run_network(net, 400.0, 10.0, tracers_X_um=X, record_vertices=False)
    tr = run.tracers.pivot(index="t_s", columns="X_um", values="x_um")
    d = tr - tr.iloc[0]
    at_off = d.loc[200.0]
    assert (at_off[[-5.0, -3.0]] > 0.05).all() and (at_off[[3.0, 5.0]] < -0.05).all()
    # symmetric up to the lattice (odd rows are shifted by half a spacing)
    assert np.allclose(at_off.values, -at_off.values[::-1], rtol=0.01)
    assert (d.loc[400.0].abs() < 0.8 * at_off.abs()).all()  # flows back after release
    cable = _cell(links="cable")
    _stretch(cable, np.random.default_rng(1))
    s = cable.live_slots()
    dt = cable.stable_dt()
    for n in range(50):  # Euler steps without remeshing: cable rest lengths only grow
        l0 = cable.l0[s].copy()
        cable.step(n * dt, dt, n)
        assert np.all(cable.l0[s] >= l0)
    assert np.any(cable.l0[s] > l0)
    pure = _cell(links="cable", fibre_dashpot=False)
    _stretch(pure, np.random.default_rng(1))
    fib = pure.live_slots()[pure.fibre[pure.live_slots()] >= 0]
    l0 = pure.l0[fib].copy()
    pure.step(50.0, pure.stable_dt())
    assert np.array_equal(pure.l0[fib], l0)  # pure cable fibre links are not adjusted


@pytest.mark.parametrize(
    "over",
    [
        dict(E_c_Pa=2.3e7),  # links 10^4 x stiffer
        dict(gamma_c_Pa_s_per_um2=3.0),  # drag 10^4 x smaller
        dict(),
    ],
)
@pytest.mark.parametrize("links", ["cable", "spring"])
def test_stiff_cases_stay_bounded_with_the_automatic_step(over, links):
    """Very stiff links, tiny drag and ramps far shorter than a step: the automatic step
    stays below the bound, and the result is the one a 4 x smaller step gives (for springs:
    collapsing cables remesh at other moments with another step, so their paths differ)."""
    T = 300 * _cell(links=links, Lx=4.0, Ly=2.0, **over).stable_dt()
    prot = StressProtocol(0.0, (Pulse(0.1 * T, 0.5 * T, 5000.0, 1e-4 * T, 1e-4 * T),))
    ends = []
    for refine in (None, 4):
        net = _cell(links=links, prot=prot, Lx=4.0, Ly=2.0, fix="boundary", **over)
        x0 = net.mesh.pos.copy()
        dt = net.stable_dt()
        step = None if refine is None else dt / refine
        run = run_network(net, 0.4 * T, 0.1 * T, dt_s=step, record_vertices=False)
        assert run.dt_max_s <= dt * 1.0001
        net.mesh.check()
        moved = np.abs(net.mesh.pos[: len(x0)] - x0).max()
        # bounded: the activated links (|x| < 2) contract towards the middle, no vertex
        # leaves the fixed 8 x 4 um box
        assert np.all(np.isfinite(net.mesh.pos)) and 1e-4 < moved < 4.0
        ends.append(net.mesh.pos[: len(x0)].copy())
    if links == "spring":
        assert np.abs(ends[0] - ends[1]).max() < 0.05 * moved


def test_a_step_beyond_the_bound_raises_a_clear_error():
    net = _cell(links="spring", E_c_Pa=2.3e6)
    dt = net.stable_dt(safety=1.0)
    with pytest.raises(NetworkError, match="inverted|non-finite"):
        run_network(net, 9000 * dt, 30 * dt, dt_s=30 * dt, record_vertices=False, max_travel=None)
    with pytest.raises(NetworkError, match="max_steps"):
        run_network(_cell(gamma_c_Pa_s_per_um2=1e-6), 1000.0, max_steps=1000)


def test_parameters_follow_the_seed_mapping():
    p = NetworkParameters(E_c_Pa=2300.0, eta_c_Pa_s=6.8e6, gamma_c_Pa_s_per_um2=3e4)
    assert p.k(True) == pytest.approx(math.sqrt(3) / 2 * 2300.0)
    assert p.H(True, 1.0) / p.k(True) == pytest.approx(6.8e6 / 2300.0)  # Maxwell time
    assert p.H(True, 2.0) == pytest.approx(2 * p.H(True, 1.0))
    assert NetworkParameters(fibre_dashpot=False).H(True, 1.0) == math.inf
    with pytest.raises(ValueError, match="links"):
        NetworkParameters(links="rope")
    with pytest.raises(ValueError, match="E_c_Pa"):
        NetworkParameters(E_c_Pa=-1.0)


def test_only_fibre_links_in_the_region_are_active_unless_the_background_is():
    net = _cell()
    s = net.live_slots()
    F = net.active_force(100.0, s)
    mid = 0.5 * (net.mesh.pos[net.a[s], 0] + net.mesh.pos[net.b[s], 0])
    assert np.all(F[(net.fibre[s] < 0) | (np.abs(mid) >= 2.0)] == 0.0)
    assert np.all(F[(net.fibre[s] >= 0) & (np.abs(mid) < 2.0)] > 0.0)
    both = build_cell(NetworkParameters(), 8.0, 4.0, 1.0, (0.0,), PROT,
                      Activation(2.0, 1.0, background=True))  # fmt: skip
    s = both.live_slots()
    F = both.active_force(100.0, s)
    p = both.mesh.pos
    share = rectangle_share(p[both.a[s]], p[both.b[s]], 2.0, 1.0)  # at t = 0: the material
    assert np.all(F[share > 0] > 0) and np.all(F[share == 0] == 0)
    # background links wholly inside carry the full dipole, the others their share of it
    bg, part = both.fibre[s] < 0, (share > 0) & (share < 1)
    assert np.any(bg & part)
    np.testing.assert_allclose(F[bg & part] / share[bg & part], F[bg & (share == 1)].max(),
                               rtol=1e-12)  # fmt: skip
    assert isinstance(both, CableNetwork)


@pytest.mark.parametrize("material", [True, False])
def test_the_activation_region_holds_its_material_through_remeshing(material):
    """Material activation (the continuum's sigma_act(X)): the dipoles sit on the links of
    the material that is in |X| < l0 at t = 0 and are carried by the seed's transfer rules
    through the splits and collapses of a strong contraction, so no fibre material from
    outside is activated. A region fixed in space keeps activating the fibre that flows
    in: 60 s into the pulse it has reeled in 2 um of it."""
    region = 2.0
    net = build_cell(
        NetworkParameters(links="cable"), 8.0, 4.0, 1.0, (0.0,), PROT,
        Activation(region, material=material),
    )  # fmt: skip
    s = net.live_slots()
    if material:  # at the start: the share of each link's segment in the region
        ref = net.ref
        share = rectangle_share(ref[net.a[s]], ref[net.b[s]], region, np.inf)
        np.testing.assert_array_equal(net.wa[s], share)
    run_network(net, 60.0, 10.0, record_vertices=False)
    net.mesh.check()
    assert np.all(np.isfinite(net.ref[net.mesh.alive]))
    assert net.stats["split"] + net.stats["collapse"] > 0
    s = net.live_slots()
    on = s[(net.active_force(150.0, s) > 0) & (net.fibre[s] >= 0)]
    xa, xb = net.ref[net.a[on], 0], net.ref[net.b[on], 0]
    span = np.abs(xb - xa).sum()  # reference length of the contracting fibre material
    if material:  # the activated material: each link's share of its reference length
        # (a collapsed link's piece joins its fibre neighbour in series, with its share)
        activated = (net.wa[on] * np.abs(xb - xa)).sum()
        assert on.size > 0 and activated <= 2 * region * 1.001, activated
        assert np.all(np.minimum(np.abs(xa), np.abs(xb)) <= region)
    else:
        assert span >= 2 * region + 1.0, span


def test_dipoles_follow_the_transfer_rules():
    """Split: both halves carry the dipole (series); a new link: the share of its reference
    segment in the region; the share is the clipped length of a segment in the rectangle."""
    a = np.array([[-1.0, 0.0], [1.0, 0.0], [3.0, 0.0], [0.0, -2.0], [-3.0, 0.5]])
    b = np.array([[1.0, 0.0], [3.0, 0.0], [5.0, 0.0], [0.0, 2.0], [3.0, 0.5]])
    np.testing.assert_allclose(rectangle_share(a, b, 2.0, 1.0), [1.0, 0.5, 0.0, 0.5, 4 / 6])
    np.testing.assert_allclose(rectangle_share(a[:1], a[:1], 2.0, np.inf), [1.0])  # a point
    net = _cell(material=True)
    s = net.live_slots()
    k = s[(net.fibre[s] >= 0) & (net.wa[s] > 0)][0]
    e = (int(net.a[k]), int(net.b[k]))
    new = split_edge(net, e)
    halves = [net.slot[edge_key(e[0], new)], net.slot[edge_key(new, e[1])]]
    assert np.all(net.wa[halves] == net.wa[k]) and net.wa[k] > 0
    np.testing.assert_allclose(net.ref[new], 0.5 * (net.ref[e[0]] + net.ref[e[1]]))
    for x in net.mesh.neighbours(new) - set(e):  # new background links: their own share
        slot = net.slot[edge_key(new, x)]
        want = rectangle_share(net.ref[[new]], net.ref[[x]], 2.0, np.inf)[0]
        assert net.wa[slot] == pytest.approx(want)


def _fibre_sums(net, fid=0):
    """(rest length, slack l - l0, compliance sum 1/k, flow sum l0/H) of fibre fid."""
    s = net.live_slots()
    f = s[net.fibre[s] == fid]
    length = np.linalg.norm(net.mesh.pos[net.b[f]] - net.mesh.pos[net.a[f]], axis=1)
    return (float(net.l0[f].sum()), float((length - net.l0[f]).sum()),
            float((1.0 / net.k[f]).sum()), float((net.l0[f] / net.H[f]).sum()))  # fmt: skip


def _fibre_links(net, fid=0):
    """The fibre's links in order along x: [(slot, a, b)]."""
    s = net.live_slots()
    f = s[net.fibre[s] == fid]
    mid = 0.5 * (net.mesh.pos[net.a[f], 0] + net.mesh.pos[net.b[f], 0])
    return [(int(k), int(net.a[k]), int(net.b[k])) for k in f[np.argsort(mid)]]


def test_every_remeshing_operation_conserves_the_fibres_rest_length(rng):
    """A fibre's rest length sum l0 is the amount of fibre material: no split, collapse
    (along the fibre, at its end, next to it), height collapse or flip changes it. The
    fibre is straight and contracted (slack, as in an activated region), so a collapse of
    a fibre link must hand its slack to its neighbours: the fibre's slack sum(l - l0)
    stays too (the seed's rule for moving links, F(e_i) = F(f_i), deleted it)."""
    net = _cell()
    _stretch(net, rng)
    links = _fibre_links(net)
    idx = np.array([k for k, _, _ in links])
    net.l0[idx] *= rng.uniform(1.1, 1.7, idx.size)  # slack cables, unequal rest lengths
    want = _fibre_sums(net)
    m = net.mesh

    def same():
        got = _fibre_sums(net)
        np.testing.assert_allclose(got[:2], want[:2], rtol=1e-12, atol=1e-12)
        net.mesh.check()
        _fibre_straight(net)

    _, a, b = links[len(links) // 2]
    new = split_edge(net, (a, b), 0.3)  # a fibre link split
    same()
    assert collapse_edge(net, (a, new))  # a fibre link between two inner fibre vertices
    assert not m.alive[a] or not m.alive[new]
    same()
    _, end, nxt = links[0]  # the fibre's end on the boundary: the end stays, its link goes
    if m.pos[end, 0] > m.pos[nxt, 0]:
        end, nxt = nxt, end
    x = m.pos[:, 0]  # squeeze [-8, -4] into [-8, -6] (monotonic: no triangle inverts)
    m.set_position(
        (slice(None), 0), np.where(x < -4.0, -8.0 + 0.5 * (x + 8.0), -6.0 + (x + 4.0) * 14.0 / 12.0)
    )
    m.check()
    assert collapse_edge(net, (end, nxt)) and m.alive[end]
    same()
    bnd = m.boundary_vertices()
    fv = next(v for v in m.vertices() if net.fibre_vertex[v] >= 0 and v not in bnd)
    x = next(x for x in m.neighbours(fv) if net.fibre_vertex[x] < 0 and x not in bnd)
    assert collapse_edge(net, (fv, x)) and m.alive[fv]  # a background link at the fibre
    same()
    k, a, b = _fibre_links(net)[len(_fibre_links(net)) // 2 + 1]
    t = next(iter(m.et[edge_key(a, b)]))  # a sliver on a fibre link: its apex to the link
    z = m.opposite(edge_key(a, b), t)
    foot = m.pos[a] + 0.4 * (m.pos[b] - m.pos[a])
    m.set_position(z, foot + 0.08 * (m.pos[z] - foot) / np.linalg.norm(m.pos[z] - foot))
    m.check()
    assert height_collapse(net, t)
    same()
    for _ in range(3):  # whole passes after squeezing the middle
        m.set_position(
            (slice(None), 0),
            m.pos[:, 0] - 0.3 * np.sin(np.pi * m.pos[:, 0] / 8.0) * (np.abs(m.pos[:, 0]) < 8),
        )
        m.check()
        remesh(net)
        same()
    assert net.stats["collapse"] >= 3 and net.stats["height_collapse"] >= 1


def test_a_collapsed_fibre_link_joins_its_neighbours_in_series(rng):
    """Fibre links of unequal length and stiffness carrying one tension T are springs in
    series: after one of them is collapsed, every fibre link carries T still, and the
    fibre's compliance sum(1/k) and flow sum(l0/H) are those it had."""
    net = _cell()
    _stretch(net, rng)
    _, a, b = _fibre_links(net)[3]
    split_edge(net, (a, b), 0.35)  # unequal stiffness: k / 0.35, k / 0.65
    T = 800.0  # pN
    idx = np.array([k for k, _, _ in _fibre_links(net)])
    length = np.linalg.norm(net.mesh.pos[net.b[idx]] - net.mesh.pos[net.a[idx]], axis=1)
    net.l0[idx] = length - T / net.k[idx]
    want = _fibre_sums(net)
    k, p, q = min(_fibre_links(net), key=lambda x: net.l0[x[0]])
    assert collapse_edge(net, (p, q))
    idx = np.array([k for k, _, _ in _fibre_links(net)])
    length = np.linalg.norm(net.mesh.pos[net.b[idx]] - net.mesh.pos[net.a[idx]], axis=1)
    np.testing.assert_allclose(net.elastic(net.k[idx], length, net.l0[idx]), T, rtol=1e-10)
    np.testing.assert_allclose(_fibre_sums(net), want, rtol=1e-12)


def test_a_slack_collapsed_fibre_cable_gives_its_slack_to_the_slack_side(rng):
    """At the border of a contracting region a slack fibre cable lies between a slack one
    (inside) and a taut one (outside): collapsed, its rest length goes to the slack side,
    the taut side keeps its tension, and the fibre keeps its rest length."""
    net = _cell()
    _stretch(net, rng)
    links = _fibre_links(net)
    T = 500.0
    for i, (k, a, b) in enumerate(links):
        length = net.mesh.length((a, b))
        net.l0[k] = length - T / net.k[k] if i > len(links) // 2 else 1.3 * length
    _, p, q = links[len(links) // 2]  # slack, its right neighbour taut, its left one slack
    want = _fibre_sums(net)[0]
    assert collapse_edge(net, (p, q))
    after = _fibre_links(net)
    idx = np.array([k for k, _, _ in after])
    length = np.linalg.norm(net.mesh.pos[net.b[idx]] - net.mesh.pos[net.a[idx]], axis=1)
    fe = net.elastic(net.k[idx], length, net.l0[idx])
    np.testing.assert_allclose(fe[fe > 0], T, rtol=1e-10)  # every taut link keeps T
    assert np.sum(fe > 0) == len(links) - len(links) // 2 - 1  # none went slack
    assert _fibre_sums(net)[0] == pytest.approx(want, rel=1e-12)


def test_positions_are_read_only_and_every_change_refreshes_the_cached_geometry(rng):
    """The geometry a step, its check and the remeshing share is formed once per state of
    the positions and links: every way of changing them must make it new."""
    net = _cell()
    m = net.mesh
    with pytest.raises(ValueError, match="read-only"):
        m.pos[0] = (0.0, 0.0)

    def fresh():
        from rhofit.models.network.mesh import doubled_areas

        s = net.live_slots()
        d = m.pos[net.b[s]] - m.pos[net.a[s]]
        return doubled_areas(m.pos, m.tri_array()), np.hypot(d[:, 0], d[:, 1])

    def cached():
        return m.geometry().doubled, net.link_geometry().length

    def same():
        for a, b in zip(cached(), fresh(), strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(net.link_geometry().s, net.live_slots())
        np.testing.assert_array_equal(m.geometry().T, m.tri_array())

    same()
    with pytest.raises(ValueError, match="read-only"):
        net.link_geometry().length[0] = 1.0  # the shared arrays cannot be changed in place
    m.move(rng.uniform(-0.05, 0.05, m.pos.shape) * ~net.fixed[:, None])
    same()
    m.set_position(5, m.pos[5] + 0.03)
    same()
    s = net.live_slots()
    net.remove_link((int(net.a[s[3]]), int(net.b[s[3]])))  # the links alone change
    same()
    snap = net.snapshot()
    s = net.live_slots()
    assert split_edge(net, (int(net.a[s[0]]), int(net.b[s[0]])))  # new vertex, links, triangles
    same()
    net.restore(snap)
    same()
    assert len(m.pos) == len(snap[0].pos)
    # a flip changes links and triangles and moves no vertex
    net = _cell()
    m = net.mesh
    x, y = net.fibre_vertex.size // 3, 0
    for e in m.edges():
        if len(m.et[e]) == 2 and net.fibre[net.slot[e]] < 0:
            x, y = e
            break
    t1, t2 = m.et[(x, y)]
    r, q = m.opposite((x, y), t1), m.opposite((x, y), t2)
    mid = 0.5 * (m.pos[x] + m.pos[y])
    for v in (r, q):  # squeeze the opposite vertices towards the edge: obtuse opposite angles
        m.set_position(v, mid + 0.3 * (m.pos[v] - mid))
    same()
    assert flip_edge(net, (x, y))
    same()


def test_the_cached_triangle_geometry_is_the_direct_one_bit_for_bit(rng):
    """Heights from the largest squared edge and the corner cosines from the shared edges
    equal the formulas from the corners (norms of every difference), to the last bit."""
    from rhofit.models.network.mesh import row_norms, triangle_heights

    net = _cell()
    _stretch(net, rng, 0.2)
    m = net.mesh
    T = m.tri_array()
    g = m.geometry()
    a, b, c = (m.pos[T[:, i]] for i in range(3))
    L = np.stack([row_norms(b - a), row_norms(c - b), row_norms(a - c)], axis=1)
    area2 = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    np.testing.assert_array_equal(g.heights, np.abs(area2) / L.max(axis=1))
    np.testing.assert_array_equal(triangle_heights(m.pos, T)[1], np.argmax(L, axis=1))
    P = (a, b, c)
    for i in range(3):
        at, u, v = (P[(i + k) % 3] for k in range(3))
        du, dv = u - at, v - at
        cos = (du[:, 0] * dv[:, 0] + du[:, 1] * dv[:, 1]) / (row_norms(du) * row_norms(dv))
        np.testing.assert_array_equal(g.cosines[i], cos)
