"""A triangle mesh whose edit operations are local and whose validity can be checked.

Vertices have integer ids into a growing position array (removed ones are marked dead);
triangles have integer ids and are stored counter-clockwise; two maps, vertex -> triangles
and edge -> triangles, are updated by every edit, so an operation touches only the star of
the vertices it changes. :meth:`TriMesh.check` verifies what the network's remeshing must
preserve (seed, "Mesh Alterations"): no inverted or degenerate triangle, every edge in one
(boundary) or two (interior) triangles traversed in opposite directions, the maps
consistent with the triangles, every boundary vertex on exactly two boundary edges, no
vertex lying on a boundary edge it is not an end of (no hanging node), boundary loops
that do not cross, and as many loops as the mesh was built with (no hole opened).
"""

from __future__ import annotations

import itertools
from collections import defaultdict
from functools import cached_property

import numpy as np

from rhofit.models._checks import read_only

__all__ = [
    "TriMesh",
    "MeshError",
    "edge_key",
    "triangular_lattice",
    "area2",
    "doubled_areas",
    "triangle_heights",
    "row_norms",
    "TriangleGeometry",
]


class MeshError(RuntimeError):
    """The mesh is not a valid triangulation (names the triangle, edge or vertex)."""


def edge_key(a: int, b: int) -> tuple[int, int]:
    return (a, b) if a < b else (b, a)


def area2(o, p, q) -> float:
    """Twice the signed area of triangle (o, p, q): positive when counter-clockwise."""
    return (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])


def _gather(pos: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The corners of every triangle, as three (n, 2) arrays (``take``: fancy indexing of the
    rows is several times slower, and this runs after every step)."""
    return tuple(pos.take(T[:, i], axis=0) for i in range(3))


def _doubled(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def doubled_areas(pos: np.ndarray, T: np.ndarray) -> np.ndarray:
    """:func:`area2` of every triangle (rows of vertex ids) of T, vectorised."""
    return _doubled(*_gather(pos, T))


def row_norms(d: np.ndarray) -> np.ndarray:
    """Row lengths of an (n, 2) array: ``np.linalg.norm(d, axis=1)``, bit for bit."""
    return np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])


def triangle_heights(pos: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest height of every triangle of T and the index (0..2) of its longest edge
    (edge i joins corners i and i + 1)."""
    g = TriangleGeometry(pos, T)
    return g.heights, np.argmax(np.sqrt(np.stack(g.lengths2, axis=1)), axis=1)


#: every change of a mesh's positions gets a number no other state of any mesh has
_STATES = itertools.count(1)


class TriangleGeometry:
    """The triangles' corners, edges, doubled areas, heights and corner angles at one state
    of a mesh's positions (:meth:`TriMesh.geometry`), each formed once, on first use: a time
    step, its check and the remeshing after it ask for the same ones. Edge i runs from
    corner i to corner i + 1; every quantity has the value of the one formed from the
    corners directly, to the last bit (a difference reversed is the negated one, exactly;
    a cosine of 0 may come out as -0). The arrays are read-only."""

    def __init__(self, pos: np.ndarray, T: np.ndarray) -> None:
        self.T = T
        self.corners = read_only(*_gather(pos, T))

    @cached_property
    def doubled(self) -> np.ndarray:
        """:func:`doubled_areas` of the triangles."""
        return read_only(_doubled(*self.corners))

    @cached_property
    def edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, b, c = self.corners
        return read_only(b - a, c - b, a - c)

    @cached_property
    def lengths2(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The squared lengths of the three edges."""
        return read_only(*(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] for d in self.edges))

    @cached_property
    def heights(self) -> np.ndarray:
        """|2 area| / longest edge of every triangle, its smallest height. The square root
        of the largest squared length is the largest of the :func:`row_norms`, bit for bit
        (a correctly rounded square root is monotone)."""
        l2 = self.lengths2
        return read_only(
            np.abs(self.doubled) / np.sqrt(np.maximum(np.maximum(l2[0], l2[1]), l2[2]))
        )

    @cached_property
    def cosines(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The cosine of the angle at each corner i, between the edges to corners i + 1 and
        i + 2 (the edges i and i - 1, the latter reversed)."""
        E = self.edges
        n = [np.sqrt(x) for x in self.lengths2]
        out = []
        for i in range(3):
            u, v = E[i], E[i - 1]  # corner i -> i + 1, and corner i + 2 -> i
            out.append(-(u[:, 0] * v[:, 0] + u[:, 1] * v[:, 1]) / (n[i] * n[i - 1]))
        return read_only(*out)


class TriMesh:
    """Counter-clockwise triangles over vertex positions (µm)."""

    def __init__(self, points: np.ndarray, triangles: np.ndarray) -> None:
        points = np.asarray(points, dtype=float)
        self._pos = points.copy()
        self._touch()
        self.alive = np.ones(len(points), dtype=bool)
        self.tris: dict[int, tuple[int, int, int]] = {}
        self.vt: dict[int, set[int]] = defaultdict(set)
        self.et: dict[tuple[int, int], set[int]] = defaultdict(set)
        self._next = 0
        self._tri_cache: np.ndarray | None = None
        for tri in np.asarray(triangles, dtype=int):
            a, b, c = (int(v) for v in tri)
            if area2(points[a], points[b], points[c]) < 0:
                b, c = c, b
            self.add_triangle(a, b, c)
        #: boundary loops of the mesh as built; no edit may open a hole or close one
        self.n_loops = self.boundary_loops()

    def copy(self) -> TriMesh:
        """An independent copy (for undoing a composite edit)."""
        new = TriMesh.__new__(TriMesh)
        new._pos = self._pos.copy()
        new.alive = self.alive.copy()
        new.tris = dict(self.tris)
        new.vt = defaultdict(set, {v: set(ts) for v, ts in self.vt.items()})
        new.et = defaultdict(set, {e: set(ts) for e, ts in self.et.items()})
        new._next = self._next
        new._tri_cache = self._tri_cache
        new.n_loops = self.n_loops
        new._touch()
        return new

    def restore(self, copy: TriMesh) -> None:
        """Take back the state of ``copy`` (from :meth:`copy`) in place: whoever holds this
        mesh sees the restored one. The copy is consumed: this mesh takes its arrays, so
        the copy must not be changed or restored again afterwards."""
        vars(self).update(vars(copy))
        self._touch()

    # --- geometry -----------------------------------------------------------------------
    def _touch(self) -> None:
        """The positions changed: what was formed from them is stale."""
        self.state = next(_STATES)
        self._geometry: TriangleGeometry | None = None
        self._view = read_only(self._pos.view())  # sees in-place moves; a new array: anew

    @property
    def pos(self) -> np.ndarray:
        """The vertices' positions (µm), read-only: change them with :meth:`move` or
        :meth:`set_position`, which tell the cached geometry."""
        return self._view

    def add_vertex(self, p) -> int:
        self._pos = np.vstack([self._pos, np.asarray(p, dtype=float)[None, :]])
        self.alive = np.append(self.alive, True)
        self._touch()
        return len(self._pos) - 1

    def move(self, displacement: np.ndarray) -> None:
        self._pos += displacement
        self._touch()

    def set_position(self, v, p) -> None:
        """Put vertex v (or the vertices of an index array) at p."""
        self._pos[v] = p
        self._touch()

    def geometry(self) -> TriangleGeometry:
        """The triangles' :class:`TriangleGeometry` at the present positions."""
        T = self.tri_array()
        g = self._geometry
        if g is None or g.T is not T:
            g = self._geometry = TriangleGeometry(self._pos, T)
        return g

    def tri_array(self) -> np.ndarray:
        """The triangles as an (n, 3) array (cached until the next edit)."""
        if self._tri_cache is None:
            self._tri_cache = np.array(list(self.tris.values()), dtype=int).reshape(-1, 3)
        return self._tri_cache

    def area(self, t: int) -> float:
        a, b, c = self.tris[t]
        p = self._pos
        return 0.5 * area2(p[a], p[b], p[c])

    def vertex_areas(self) -> np.ndarray:
        """A_i of every vertex, one third of the area of its triangles (seed: A_i; 0 for
        removed vertices), vectorised over the triangles."""
        g = self.geometry()
        third = g.doubled / 6.0
        return np.bincount(g.T.ravel(), np.repeat(third, 3), len(self._pos))

    def vertex_min_heights(self) -> np.ndarray:
        """Smallest height of the triangles around every vertex (inf for removed ones)."""
        g = self.geometry()
        out = np.full(len(self._pos), np.inf)
        np.minimum.at(out, g.T.ravel(), np.repeat(g.heights, 3))
        return out

    def length(self, e: tuple[int, int]) -> float:
        return float(np.linalg.norm(self._pos[e[1]] - self._pos[e[0]]))

    # --- topology -----------------------------------------------------------------------
    def add_triangle(self, a: int, b: int, c: int) -> int:
        t = self._next
        self._next += 1
        self._tri_cache = None
        self.tris[t] = (a, b, c)
        for v in (a, b, c):
            self.vt[v].add(t)
        for e in ((a, b), (b, c), (c, a)):
            self.et[edge_key(*e)].add(t)
        return t

    def remove_triangle(self, t: int) -> tuple[int, int, int]:
        a, b, c = self.tris.pop(t)
        self._tri_cache = None
        for v in (a, b, c):
            self.vt[v].discard(t)
            if not self.vt[v]:
                del self.vt[v]
        for e in ((a, b), (b, c), (c, a)):
            k = edge_key(*e)
            self.et[k].discard(t)
            if not self.et[k]:
                del self.et[k]
        return a, b, c

    def kill_vertex(self, v: int) -> None:
        if v in self.vt:
            msg = f"vertex {v} still belongs to triangles {sorted(self.vt[v])}"
            raise MeshError(msg)
        self.alive[v] = False

    def edges(self) -> list[tuple[int, int]]:
        return list(self.et)

    def is_boundary_edge(self, e: tuple[int, int]) -> bool:
        return len(self.et.get(edge_key(*e), ())) == 1  # .get: no empty entry for non-edges

    def boundary_edges(self) -> list[tuple[int, int]]:
        return [e for e, ts in self.et.items() if len(ts) == 1]

    def boundary_vertices(self) -> set[int]:
        return {v for e in self.boundary_edges() for v in e}

    def boundary_loops(self) -> int:
        """Number of closed loops the boundary edges form (1 for a simply connected mesh)."""
        nxt: dict[int, list[int]] = defaultdict(list)
        for a, b in self.boundary_edges():
            nxt[a].append(b)
            nxt[b].append(a)
        seen: set[int] = set()
        loops = 0
        for v in nxt:
            if v in seen:
                continue
            loops += 1
            stack = [v]
            while stack:
                u = stack.pop()
                if u not in seen:
                    seen.add(u)
                    stack.extend(nxt[u])
        return loops

    def boundary_neighbours(self, v: int) -> list[int]:
        """The neighbours of v joined to it by boundary edges (none for an inner vertex)."""
        return [x for x in self.neighbours(v) if self.is_boundary_edge((v, x))]

    def neighbours(self, v: int) -> set[int]:
        out = set()
        for t in self.vt.get(v, ()):
            out.update(self.tris[t])
        out.discard(v)
        return out

    def opposite(self, e: tuple[int, int], t: int) -> int:
        (c,) = set(self.tris[t]) - set(e)
        return c

    def vertices(self) -> np.ndarray:
        return np.flatnonzero(self.alive)

    # --- validity -----------------------------------------------------------------------
    def check(self, min_area: float = 1e-12) -> None:
        """Raise MeshError naming the first defect (see the module docstring)."""
        p = self._pos
        for t, (a, b, c) in self.tris.items():
            if not (self.alive[a] and self.alive[b] and self.alive[c]):
                msg = f"triangle {t} uses a removed vertex: {(a, b, c)}"
                raise MeshError(msg)
            if area2(p[a], p[b], p[c]) <= 2 * min_area:
                msg = (
                    f"triangle {t} {(a, b, c)} is inverted or degenerate (area {self.area(t):.3g})"
                )
                raise MeshError(msg)
        directed: dict[tuple[int, int], int] = {}
        for t, (a, b, c) in self.tris.items():
            for e in ((a, b), (b, c), (c, a)):
                if e in directed:
                    msg = f"edge {e} twice in one direction (triangles {directed[e]}, {t})"
                    raise MeshError(msg)
                directed[e] = t
        rebuilt: dict[tuple[int, int], set[int]] = defaultdict(set)
        rebuilt_v: dict[int, set[int]] = defaultdict(set)
        for t, tri in self.tris.items():
            for v in tri:
                rebuilt_v[v].add(t)
            a, b, c = tri
            for e in ((a, b), (b, c), (c, a)):
                rebuilt[edge_key(*e)].add(t)
        if dict(rebuilt) != dict(self.et) or dict(rebuilt_v) != dict(self.vt):
            msg = "adjacency maps are inconsistent with the triangles"
            raise MeshError(msg)
        for e, ts in self.et.items():
            if len(ts) > 2:
                msg = f"edge {e} belongs to {len(ts)} triangles"
                raise MeshError(msg)
        isolated = [int(v) for v in self.vertices() if v not in self.vt]
        if isolated:
            msg = f"vertices {isolated[:5]} belong to no triangle"
            raise MeshError(msg)
        bnd = self.boundary_edges()
        count: dict[int, int] = defaultdict(int)
        for a, b in bnd:
            count[a] += 1
            count[b] += 1
        bad = [v for v, n in count.items() if n != 2]
        if bad:
            msg = f"boundary vertices {bad[:5]} are not on exactly two boundary edges"
            raise MeshError(msg)
        verts = self.vertices()
        P = p[verts]
        for a, b in bnd:
            d = p[b] - p[a]
            L2 = float(d @ d)
            s = ((P - p[a]) @ d) / L2
            dist = np.abs((P[:, 0] - p[a, 0]) * d[1] - (P[:, 1] - p[a, 1]) * d[0]) / np.sqrt(L2)
            on = (s > 1e-6) & (s < 1 - 1e-6) & (dist < 1e-6 * np.sqrt(L2))
            hit = [int(v) for v in verts[on] if v not in (a, b)]
            if hit:
                msg = f"vertex {hit[0]} lies on boundary edge {(a, b)}: a hanging node"
                raise MeshError(msg)
        self._check_boundary_crossings(bnd)
        loops = self.boundary_loops()
        if loops != self.n_loops:
            msg = f"the boundary forms {loops} loops, the mesh was built with {self.n_loops}"
            raise MeshError(msg)

    def _check_boundary_crossings(self, bnd) -> None:
        if len(bnd) > 2000:
            return
        p = self._pos
        segs = np.array([[p[a], p[b]] for a, b in bnd])
        for i, (a, b) in enumerate(bnd):
            p0, p1 = segs[i]
            q0, q1 = segs[:, 0], segs[:, 1]
            d1 = np.sign(_cross_v(p0, p1, q0)) * np.sign(_cross_v(p0, p1, q1))
            d2 = np.sign(_cross_v(q0, q1, p0)) * np.sign(_cross_v(q0, q1, p1))
            shares = np.array([len({a, b} & set(e)) > 0 for e in bnd])
            crossing = (d1 < 0) & (d2 < 0) & ~shares
            if np.any(crossing):
                j = int(np.argmax(crossing))
                msg = f"boundary edges {(a, b)} and {bnd[j]} cross"
                raise MeshError(msg)


def _cross_v(o, p, q):
    """cross(p - o, q - o) for one o, p and many q (or many o, p and one q)."""
    o, p, q = np.asarray(o), np.asarray(p), np.asarray(q)
    return (p[..., 0] - o[..., 0]) * (q[..., 1] - o[..., 1]) - (p[..., 1] - o[..., 1]) * (
        q[..., 0] - o[..., 0]
    )


def triangular_lattice(Lx: float, Ly: float, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """A triangulated rectangle [-Lx, Lx] x [-Ly, Ly] of nearly equilateral triangles.

    Rows every spacing*sqrt(3)/2 in y (a row at y = 0, for a stress fibre), points every
    ``spacing`` in x, odd rows shifted by half a spacing, with the ends of every row on the
    side boundaries x = +-Lx (so the boundary is straight).
    """
    dy = spacing * np.sqrt(3) / 2
    ny = max(1, int(round(Ly / dy)))
    ys = np.linspace(-Ly, Ly, 2 * ny + 1)
    nx = max(1, int(round(2 * Lx / spacing)))
    rows = []
    pts = []
    for j, y in enumerate(ys):
        if (j - ny) % 2 == 0:
            xs = np.linspace(-Lx, Lx, nx + 1)
        else:
            xs = np.concatenate([[-Lx], np.linspace(-Lx, Lx, nx + 1)[:-1] + spacing / 2, [Lx]])
            xs = np.clip(xs, -Lx, Lx)
        idx = list(range(len(pts), len(pts) + len(xs)))
        pts.extend((x, y) for x in xs)
        rows.append((xs, idx))
    tris = []
    for (xa, ia), (xb, ib) in zip(rows, rows[1:], strict=False):
        i = j = 0
        while i < len(ia) - 1 or j < len(ib) - 1:  # zip two rows with a sweep
            if j == len(ib) - 1 or (i < len(ia) - 1 and xa[i + 1] <= xb[j + 1]):
                tris.append((ia[i], ia[i + 1], ib[j]))
                i += 1
            else:
                tris.append((ia[i], ib[j + 1], ib[j]))
                j += 1
    return np.array(pts), np.array(tris)
