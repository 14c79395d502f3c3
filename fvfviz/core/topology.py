"""Topology of per-face tangent fields: critical points by kind and the separatrices of saddles.

Critical points. A piecewise-constant field's zeros are its singular vertices (non-zero discrete
index, :func:`fvfviz.core.singularities.singularities`): the index is exact and the indices of a
closed mesh sum to its Euler characteristic (Poincaré–Hopf). Each is placed at the sub-face point
where the field's linear model vanishes inside a face of the vertex's one-ring (the model: the
linear interpolation of vertex vectors, the area-weighted means of the faces' vectors around each
vertex, in the face's plane), or at the vertex itself where no face holds such a zero. Faces
where the field vanishes get a tiny fixed direction first (their region's index then lands on
one of their vertices, so an extremum at a face centre is found). Boundary vertices have no
index: a critical point on the boundary is not reported.

Classification. The 2×2 Jacobian ``J`` of the field in the tangent plane at the point is the
least-squares fit ``v(x) ≈ a + J x`` (area-weighted) of the face vectors on the vertex's two-ring
(centroids and vectors projected on the vertex's tangent plane). With ``λ = re ± i im`` its
eigenvalues and ``|λ| = sqrt|det J|``: a negative index is a saddle; otherwise
``|re| ≤ tol |λ|`` a center, ``im ≤ tol |λ|`` a source (``re > 0``) or a sink, else a spiral
source or sink by the sign of ``re`` (``tol``: ``center_tolerance``).

Separatrices. From each saddle whose fitted Jacobian agrees (``det J < 0``) four lines start a
small step along ± the unstable eigenvector (traced forward) and ± the stable one (traced
backward). They are exact flow lines of the piecewise-constant field, face to face as in
:mod:`fvfviz.core.trace` (straight in each face; where two faces' fields meet head on, or no face
takes the line out of a vertex, it slides along the edge: the Filippov solution, which is what
the smooth field's flow line becomes in the limit), all lines advancing together (vectorized).
A line ends in a critical point's neighbourhood (``end_radius``; its own saddle only after it
has left it), at the boundary, at the length bound, or where the field stops it (a zero face or
a discrete sink away from any critical point: ``stalled``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from . import dec
from ._types import FloatArray, IntArray
from .mesh import TriMesh
from .singularities import ZERO_RTOL, singularities
from .trace import _EPS, _VERTEX_TOL, _edge_slide, seed_points

__all__ = ["END_KINDS", "KINDS", "CriticalPoints", "Separatrices", "Topology", "critical_points",
           "separatrices", "topology"]


#: Critical-point kinds, by code (``CriticalPoints.kind``).
KINDS: tuple[str, ...] = ("source", "sink", "saddle", "center", "spiral source", "spiral sink")
#: How a separatrix ends, by code (``Separatrices.end_kind``): at a critical point of a kind
#: (codes of :data:`KINDS`), at the boundary, at the length bound, or stopped by the field.
END_KINDS: tuple[str, ...] = (*KINDS, "boundary", "length", "stalled")
_BOUNDARY, _LENGTH, _STALLED = 6, 7, 8


@dataclass(frozen=True)
class CriticalPoints:
    """Critical points of a per-face field.

    Attributes
    ----------
    points : ndarray, shape (k, 3)
        Positions (on the surface: in a face, or at the vertex).
    vertices : ndarray of int, shape (k,)
        The singular vertex of each.
    index : ndarray of int, shape (k,)
        The discrete index (+1 sources, sinks, centers, spirals; -1 saddles).
    kind : ndarray of int, shape (k,)
        Codes of :data:`KINDS`.
    jacobian : ndarray, shape (k, 2, 2)
        The fitted Jacobian in the tangent frame ``frames[:, 1:]`` (``J[i, j] = ∂v_i/∂x_j``).
    eigenvalues : ndarray of complex, shape (k, 2)
        Of ``jacobian`` (the larger real part first).
    frames : ndarray, shape (k, 3, 3)
        Rows: the unit normal and two tangent axes at each point.
    """

    points: FloatArray
    vertices: IntArray
    index: IntArray
    kind: IntArray
    jacobian: FloatArray
    eigenvalues: NDArray[np.complex128]
    frames: FloatArray

    @property
    def n(self) -> int:
        return int(self.points.shape[0])

    def kind_names(self) -> list[str]:
        """The kinds as words."""
        return [KINDS[int(k)] for k in self.kind]


@dataclass(frozen=True)
class Separatrices:
    """Polylines from the saddles.

    Attributes
    ----------
    points : ndarray, shape (p, 3)
    offsets : ndarray of int, shape (n_lines + 1,)
        Line ``k`` is ``points[offsets[k]:offsets[k + 1]]``.
    saddle : ndarray of int, shape (n_lines,)
        The critical point (row of :class:`CriticalPoints`) each line starts from.
    direction : ndarray of int, shape (n_lines,)
        +1: unstable, traced forward; -1: stable, traced backward.
    end_kind : ndarray of int, shape (n_lines,)
        Codes of :data:`END_KINDS`.
    end_point : ndarray of int, shape (n_lines,)
        The critical point it ends at (-1 for the boundary, the length bound or a stall).
    length : ndarray, shape (n_lines,)
        Arc length (world units).
    """

    points: FloatArray
    offsets: IntArray
    saddle: IntArray
    direction: IntArray
    end_kind: IntArray
    end_point: IntArray
    length: FloatArray

    @property
    def n_lines(self) -> int:
        return int(self.offsets.size - 1)

    def line(self, k: int) -> FloatArray:
        """The points of line ``k``, shape (p_k, 3).

        Parameters
        ----------
        k : int
            Line index, ``0..n_lines-1``.
        """
        return self.points[self.offsets[k]:self.offsets[k + 1]]


@dataclass(frozen=True)
class Topology:
    """A field's critical points and the separatrices of its saddles."""

    critical: CriticalPoints
    separatrices: Separatrices


def _vertex_sums(mesh: TriMesh, values: FloatArray) -> FloatArray:
    """Per vertex, the sum of ``values`` (m, 3) over the faces around it, shape (n, 3)."""
    idx = mesh.faces.ravel()
    rep = np.repeat(values, 3, axis=0)
    return np.stack([np.bincount(idx, weights=rep[:, c], minlength=mesh.n_vertices)
                     for c in range(3)], 1)


def _vertex_normals(mesh: TriMesh) -> FloatArray:
    """Area-weighted unit vertex normals, shape (n, 3)."""
    nrm = _vertex_sums(mesh, dec.face_areas(mesh)[:, None] * dec.face_normals(mesh))
    return nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), np.finfo(float).tiny)


def _tangent_axes(nrm: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two unit tangent axes per normal (rows), a right-handed frame with it."""
    a = np.where((np.abs(nrm[:, :1]) < 0.9), [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(nrm, a)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return e1, np.cross(nrm, e1)


def _vertex_vectors(mesh: TriMesh, V: FloatArray, nrm: FloatArray) -> FloatArray:
    """Area-weighted means of the face vectors around each vertex, in its tangent plane."""
    acc = _vertex_sums(mesh, dec.face_areas(mesh)[:, None] * V)
    acc -= np.einsum("ij,ij->i", acc, nrm)[:, None] * nrm
    return acc


def _face_zeros(mesh: TriMesh, Vv: FloatArray, faces: IntArray
                ) -> tuple[NDArray[np.bool_], FloatArray]:
    """Where the linear interpolation of the vertex vectors ``Vv`` vanishes in each of ``faces``:
    (inside, point (len(faces), 3))."""
    f, x = mesh.faces[faces], mesh.vertices
    n = dec.face_normals(mesh)[faces]
    e1 = x[f[:, 1]] - x[f[:, 0]]
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(n, e1)
    w = np.stack([np.stack([np.einsum("ij,ij->i", Vv[f[:, i]], e) for e in (e1, e2)], 1)
                  for i in range(3)], 1)  # (c, 3 corners, 2)
    M = np.stack([w[:, 1] - w[:, 0], w[:, 2] - w[:, 0]], axis=2)  # columns
    det = M[:, 0, 0] * M[:, 1, 1] - M[:, 0, 1] * M[:, 1, 0]
    scale = np.maximum(np.abs(M).max(axis=(1, 2)) ** 2, np.finfo(float).tiny)
    ok = np.abs(det) > 1e-12 * scale
    d = np.where(ok, det, 1.0)
    r = -w[:, 0]
    b1 = (M[:, 1, 1] * r[:, 0] - M[:, 0, 1] * r[:, 1]) / d
    b2 = (M[:, 0, 0] * r[:, 1] - M[:, 1, 0] * r[:, 0]) / d
    b = np.stack([1 - b1 - b2, b1, b2], 1)
    inside = ok & (b.min(axis=1) >= -1e-9)
    b = np.clip(b, 0.0, None)
    b /= np.maximum(b.sum(axis=1, keepdims=True), np.finfo(float).tiny)
    return inside, np.einsum("ci,cij->cj", b, x[f])


def _directed(mesh: TriMesh, V: FloatArray) -> FloatArray:
    """``V`` with a tiny fixed direction (the first edge's, 1e-9 of the largest norm) on faces
    where it vanishes (see :data:`~fvfviz.core.singularities.ZERO_RTOL`): a zero region's index
    then lands on its own vertices (the convention under which the singularities' total keeps
    Poincaré–Hopf), so a zero at a face, such as an extremum at a centroid, is found."""
    norm = np.linalg.norm(V, axis=1)
    top = float(norm.max()) if norm.size else 0.0
    zero = norm <= ZERO_RTOL * top
    if not zero.any() or top == 0.0:
        return V
    x, f = mesh.vertices, mesh.faces[zero]
    e = x[f[:, 1]] - x[f[:, 0]]
    out = V.copy()
    out[zero] = 1e-9 * top * e / np.linalg.norm(e, axis=1, keepdims=True)
    return out


def _two_ring(mesh: TriMesh, v: int) -> IntArray:
    vf = mesh.vertex_faces
    ring = np.unique(mesh.faces[vf[v]])
    return np.unique(np.concatenate([vf[u] for u in ring]))


def _classify(index: IntArray, J: FloatArray, tol: float
              ) -> tuple[IntArray, NDArray[np.complex128]]:
    """Kind codes and eigenvalues (larger real part first) from the index and Jacobians."""
    tr = J[:, 0, 0] + J[:, 1, 1]
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    disc = (0.25 * tr * tr - det).astype(np.complex128)
    root = np.sqrt(disc)
    lam: NDArray[np.complex128] = np.stack([0.5 * tr + root, 0.5 * tr - root], 1).astype(
        np.complex128)
    swap = lam[:, 1].real > lam[:, 0].real
    lam[swap] = lam[swap][:, ::-1]
    re, im = 0.5 * tr, np.abs(root.imag)
    mag = np.sqrt(np.abs(det))
    kind = np.where(re > 0, 0, 1)  # source / sink (real eigenvalues, or det <= 0 fits)
    node = det > 0
    kind = np.where(node & (im > tol * mag), np.where(re > 0, 4, 5), kind)
    kind = np.where(node & (np.abs(re) <= tol * mag), 3, kind)
    kind = np.where(index < 0, 2, kind)
    return kind.astype(np.int64), lam


def critical_points(mesh: TriMesh, field: ArrayLike, *, center_tolerance: float = 0.1
                    ) -> CriticalPoints:
    """Critical points of a per-face field: located, classified, with index and eigenvalues
    (see the module docstring).

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
        Per-face vectors (pointwise; projected on the faces).
    center_tolerance : float, default: 0.1
        ``|Re λ| ≤ tol |λ|``: a center; ``|Im λ| ≤ tol |λ|``: real eigenvalues (a node).

    Returns
    -------
    CriticalPoints
    """
    if not (np.isfinite(center_tolerance) and center_tolerance >= 0):
        raise ValueError(f"center_tolerance must be a number >= 0, got {center_tolerance!r}.")
    V, _ = dec.tangent_part(mesh, field)
    s = singularities(mesh, _directed(mesh, V))
    verts = s.vertices
    nrm = _vertex_normals(mesh)
    e1, e2 = _tangent_axes(nrm[verts])
    x = mesh.vertices
    points = x[verts].copy()
    if verts.size:
        Vv = _vertex_vectors(mesh, V, nrm)
        vf = mesh.vertex_faces
        owner = np.concatenate([np.full(vf[v].size, i) for i, v in enumerate(verts)])
        cand = np.concatenate([vf[v] for v in verts])
        inside, at = _face_zeros(mesh, Vv, cand)
        dist = np.linalg.norm(at - x[verts[owner]], axis=1)
        pick = np.flatnonzero(inside)[np.lexsort((dist[inside], owner[inside]))]
        first = pick[np.r_[True, owner[pick][1:] != owner[pick][:-1]]] if pick.size else pick
        points[owner[first]] = at[first]
    centroid = x[mesh.faces].mean(axis=1)
    area = dec.face_areas(mesh)
    J = np.zeros((verts.size, 2, 2))
    for i, v in enumerate(verts):
        ring = _two_ring(mesh, int(v))
        d = centroid[ring] - points[i]
        A = np.stack([np.ones(ring.size), d @ e1[i], d @ e2[i]], 1)
        b = np.stack([V[ring] @ e1[i], V[ring] @ e2[i]], 1)
        w = np.sqrt(area[ring])[:, None]
        coef = np.linalg.lstsq(w * A, w * b, rcond=None)[0]
        J[i] = coef[1:3].T
    kind, lam = _classify(s.index[verts], J, float(center_tolerance))
    return CriticalPoints(points, verts.astype(np.int64), s.index[verts].astype(np.int64), kind,
                          J, lam, np.stack([nrm[verts], e1, e2], 1))


class _Exits:
    """How a line leaves a vertex (the rule of :func:`fvfviz.core.trace.advect_vertices`), found
    only at the vertices lines reach: into the face whose barycentric velocity lowers the
    vertex's weight and keeps the others (the most interior, the lowest face on ties), else
    sliding along the edge with the largest component of its two faces' mean field (if
    positive), else nowhere (a discrete sink). Arrays as :class:`fvfviz.core.trace._Exits`."""

    def __init__(self, mesh: TriMesh, V: FloatArray, DB: FloatArray, eps: float) -> None:
        n = mesh.n_vertices
        self.mesh, self.V, self.DB, self.eps = mesh, V, DB, eps
        self.known = np.zeros(n, dtype=bool)
        self.face = np.full(n, -1, dtype=np.int64)
        self.local = np.full(n, -1, dtype=np.int64)
        self.slide_face = np.full(n, -1, dtype=np.int64)
        self.slide_db = np.zeros((n, 3))

    def ensure(self, vertices: IntArray) -> None:
        """Find the exits of the vertices not seen yet."""
        for v in np.unique(vertices[~self.known[vertices]]):
            self._find(int(v))
            self.known[v] = True

    def _find(self, v: int) -> None:
        mesh, f, eps = self.mesh, self.mesh.faces, self.eps
        faces = np.sort(mesh.vertex_faces[v])
        k = np.argmax(f[faces] == v, axis=1)
        db = self.DB[faces]
        rows = np.arange(faces.size)
        others = np.minimum(db[rows, (k + 1) % 3], db[rows, (k + 2) % 3])
        ok = (db[rows, k] < -eps) & (others >= -eps)
        if ok.any():
            best = int(np.flatnonzero(ok)[np.argmax(others[ok])])  # first max: lowest face
            self.face[v], self.local[v] = faces[best], k[best]
            return
        x, ef, fe = mesh.vertices, mesh.edge_faces, mesh.face_edges
        best_speed, choice = 0.0, None
        for r, kk in zip(faces, k, strict=True):
            for j in ((kk + 1) % 3, (kk + 2) % 3):
                pair = ef[fe[r, 3 - kk - j]]
                vm = self.V[pair[0]] if pair[1] < 0 else 0.5 * (self.V[pair[0]] + self.V[pair[1]])
                d = x[f[r, j]] - x[v]
                length = float(np.linalg.norm(d))
                speed = float(vm @ d) / length
                if speed / length > eps and speed > best_speed:
                    best_speed, choice = speed, (int(r), int(kk), int(j), speed / length)
        if choice is not None:
            r, kk, j, rate = choice
            self.slide_face[v] = r
            self.slide_db[v, kk], self.slide_db[v, j] = -rate, rate


@dataclass
class _Lines:
    """The state of lines advancing together (see :func:`_trace_batch`)."""

    face: IntArray
    bary: FloatArray
    slide: NDArray[np.bool_]
    slide_db: FloatArray


def _trace_batch(mesh: TriMesh, V: FloatArray, faces: IntArray, bary: FloatArray, own: IntArray,
                 stops: FloatArray, stop_kind: IntArray, *, radius: float, max_length: float,
                 max_steps: int) -> tuple[list[FloatArray], IntArray, IntArray, FloatArray]:
    """Exact flow lines of ``V`` from the seeds, all advancing together; each ends in the
    ``radius``-neighbourhood of a point of ``stops`` (its own, ``own``, only after it has been
    ``2 radius`` away), at the boundary, at ``max_length`` or ``max_steps``, or stalled.

    Returns the polylines, end codes (:data:`END_KINDS`), end points (-1: none) and lengths.
    """
    n = faces.size
    f, fe, ef, x = mesh.faces, mesh.face_edges, mesh.edge_faces, mesh.vertices
    DB = np.einsum("rjc,rc->rj", dec.hat_gradients(mesh), V)
    eps = _EPS * max(float(np.abs(DB).max()), np.finfo(float).tiny)
    ex = _Exits(mesh, V, DB, eps)
    any_face = np.zeros(mesh.n_vertices, dtype=np.int64)
    any_face[f.ravel()] = np.repeat(np.arange(mesh.n_faces), 3)
    st = _Lines(faces.copy(), bary.copy(), np.zeros(n, dtype=bool), np.zeros((n, 3)))
    alive = np.ones(n, dtype=bool)
    end = np.full(n, _LENGTH, dtype=np.int64)
    end_point = np.full(n, -1, dtype=np.int64)
    length = np.zeros(n)
    left = np.zeros(n, dtype=bool)  # been 2 radius away from the own saddle
    tree = cKDTree(stops) if stops.size else None
    prev = np.einsum("ci,cij->cj", bary, x[f[faces]])
    rec_line, rec_pts = [np.arange(n)], [prev.copy()]

    def halt(lines: IntArray, code: int) -> None:
        end[lines] = code
        alive[lines] = False

    def leave_vertex(lines: IntArray, vtx: IntArray) -> None:
        ex.ensure(vtx)
        into = ex.face[vtx] >= 0
        sl = ~into & (ex.slide_face[vtx] >= 0)
        fc = np.where(into, ex.face[vtx], np.where(sl, ex.slide_face[vtx], any_face[vtx]))
        st.face[lines] = fc
        st.bary[lines] = 0.0
        st.bary[lines, np.argmax(f[fc] == vtx[:, None], axis=1)] = 1.0
        st.slide[lines] = sl
        st.slide_db[lines] = np.where(sl[:, None], ex.slide_db[vtx], 0.0)
        halt(lines[~into & ~sl], _STALLED)

    for _ in range(max_steps):
        g = np.flatnonzero(alive)
        if not g.size:
            break
        fc, b = st.face[g], st.bary[g]
        db = np.where(st.slide[g, None], st.slide_db[g], DB[fc])
        with np.errstate(divide="ignore", invalid="ignore"):
            te = np.where(db < -eps, b / -db, np.inf)
        k = np.argmin(te, axis=1)
        dt = te[np.arange(g.size), k]
        stuck = ~np.isfinite(dt)
        halt(g[stuck], _STALLED)
        go = ~stuck
        g, fg, kg = g[go], fc[go], k[go]
        nb = np.clip(b[go] + dt[go, None] * db[go], 0.0, None)
        nb[np.arange(g.size), kg] = 0.0
        nb[nb < _VERTEX_TOL] = 0.0
        nb /= nb.sum(axis=1, keepdims=True)
        st.bary[g] = nb
        pt = np.einsum("ci,cij->cj", nb, x[f[fg]])
        length[g] += np.linalg.norm(pt - prev[g], axis=1)
        prev[g] = pt
        rec_line.append(g)
        rec_pts.append(pt)
        at_vertex = (np.count_nonzero(nb, axis=1) == 1) | st.slide[g]
        if at_vertex.any():
            leave_vertex(g[at_vertex], f[fg[at_vertex], np.argmax(nb[at_vertex], axis=1)])
        e = ~at_vertex
        if e.any():
            ge, fe_, ke, be = g[e], fg[e], kg[e], nb[e]
            pair = ef[fe[fe_, ke]]
            nxt = np.where(pair[:, 0] == fe_, pair[:, 1], pair[:, 0])
            halt(ge[nxt < 0], _BOUNDARY)
            inner = nxt >= 0
            gi, fi, bi, ni, ki = ge[inner], fe_[inner], be[inner], nxt[inner], ke[inner]
            match = f[ni][:, :, None] == f[fi][:, None, :]
            opp = np.argmin(match.any(axis=2), axis=1)
            enters = DB[ni, opp] > eps
            st.face[gi[enters]] = ni[enters]
            st.bary[gi[enters]] = np.einsum("cij,cj->ci", match[enters], bi[enters])
            h = ~enters
            st.slide[gi[h]] = True
            st.slide_db[gi[h]] = _edge_slide(mesh, V, fi[h], ki[h], ni[h])
        if tree is not None:
            d_own = np.linalg.norm(pt - stops[own[g]], axis=1)
            left[g] |= d_own > 2 * radius
            d, j = tree.query(pt)
            j = np.asarray(j, dtype=np.int64)
            hit = (np.asarray(d) < radius) & ((j != own[g]) | left[g])
            # a line stopped at this step by the field ends at the critical point it reached
            hit &= alive[g] | (end[g] == _STALLED)
            if hit.any():
                gh = g[hit]
                end[gh], end_point[gh] = stop_kind[j[hit]], j[hit]
                length[gh] += np.linalg.norm(stops[j[hit]] - pt[hit], axis=1)
                alive[gh] = False
                rec_line.append(gh)
                rec_pts.append(stops[j[hit]])  # close the line at the critical point
        long = alive[g] & (length[g] >= max_length)
        halt(g[long], _LENGTH)
    lines = np.concatenate(rec_line)
    pts = np.concatenate(rec_pts)
    order = np.argsort(lines, kind="stable")
    counts = np.bincount(lines, minlength=n)
    split = np.split(pts[order], np.cumsum(counts)[:-1])
    return split, end, end_point, length


def separatrices(mesh: TriMesh, field: ArrayLike, critical: CriticalPoints, *, step: float = 1.0,
                 end_radius: float = 2.0, max_length: float = 2.0) -> Separatrices:
    """The four separatrices of each saddle (``det J < 0``) of ``critical``.

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
        The per-face field ``critical`` was found in.
    critical : CriticalPoints
    step : float, default: 1.0
        Distance of the seeds from the saddle, in mean edge lengths.
    end_radius : float, default: 2.0
        A line ends within this distance of a critical point, in mean edge lengths.
    max_length : float, default: 2.0
        Length bound of a line, in bounding-box diagonals.

    Returns
    -------
    Separatrices
        Per saddle: unstable +, unstable -, stable +, stable - (in that order).
    """
    for what, value in (("step", step), ("end_radius", end_radius), ("max_length", max_length)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{what} must be a positive number, got {value!r}.")
    V, _ = dec.tangent_part(mesh, field)
    h = mesh.mean_edge_length
    J = critical.jacobian
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    saddles = np.flatnonzero((critical.kind == 2) & (det < 0))
    seeds, saddle, direction = [], [], []
    for s in saddles:
        w, U = np.linalg.eig(J[s])
        order = np.argsort(-w.real)  # unstable (λ > 0) first
        axes = critical.frames[s, 1:]
        for col, sign in ((order[0], 1), (order[1], -1)):
            d = U[:, col].real @ axes
            d /= np.linalg.norm(d)
            for side in (1.0, -1.0):
                seeds.append(critical.points[s] + side * step * h * d)
                saddle.append(s)
                direction.append(sign)
    saddle_a = np.asarray(saddle, dtype=np.int64)
    direction_a = np.asarray(direction, dtype=np.int64)
    n = saddle_a.size
    lines: list[FloatArray] = [np.zeros((0, 3))] * n
    end = np.zeros(n, dtype=np.int64)
    end_point = np.full(n, -1, dtype=np.int64)
    length = np.zeros(n)
    if n:
        faces, bary = seed_points(mesh, np.asarray(seeds))
        bound = max_length * mesh.bbox_diagonal
        max_steps = int(20 * bound / h) + 1000
        for sign in (1, -1):
            sel = np.flatnonzero(direction_a == sign)
            got = _trace_batch(mesh, sign * V, faces[sel], bary[sel], saddle_a[sel],
                               critical.points, critical.kind, radius=end_radius * h,
                               max_length=bound, max_steps=max_steps)
            for i, line in zip(sel, got[0], strict=True):
                lines[i] = np.vstack([critical.points[saddle_a[i]], line])
            end[sel], end_point[sel] = got[1], got[2]
            length[sel] = got[3] + step * h
    counts = np.array([len(p) for p in lines], dtype=np.int64)
    return Separatrices(
        points=np.vstack(lines) if n else np.zeros((0, 3)),
        offsets=np.r_[0, np.cumsum(counts)].astype(np.int64), saddle=saddle_a,
        direction=direction_a, end_kind=end, end_point=end_point, length=length)


def topology(mesh: TriMesh, field: ArrayLike, *, center_tolerance: float = 0.1,
             with_separatrices: bool = True, step: float = 1.0, end_radius: float = 2.0,
             max_length: float = 2.0) -> Topology:
    """Critical points and separatrices of a per-face field (see the module docstring;
    :func:`critical_points` and :func:`separatrices` give the options' meaning).

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
    center_tolerance : float, default: 0.1
    with_separatrices : bool, default: True
        False: no lines (critical points only).
    step, end_radius : float, default: 1.0, 2.0
        In mean edge lengths.
    max_length : float, default: 2.0
        In bounding-box diagonals.

    Returns
    -------
    Topology
    """
    V, _ = dec.tangent_part(mesh, field)
    if not np.abs(V).max() > 0:
        raise ValueError("the field is zero everywhere: every point is a zero, so it has no "
                         "topology. Compute a field first.")
    cp = critical_points(mesh, V, center_tolerance=center_tolerance)
    if with_separatrices:
        sx = separatrices(mesh, V, cp, step=step, end_radius=end_radius, max_length=max_length)
    else:
        e = np.zeros(0, dtype=np.int64)
        sx = Separatrices(np.zeros((0, 3)), np.zeros(1, dtype=np.int64), e, e, e, e, np.zeros(0))
    return Topology(cp, sx)
