"""Exact flow lines of piecewise-constant tangent fields, triangle to triangle (numpy only).

Inside a face the field is constant, so a flow line is a straight segment until it meets an
edge; it then continues in the neighbouring face with that face's vector. No step size, no
interpolation: the only approximation is the field itself. A line stops when its time is used
up, at a boundary edge, at a face where the field vanishes, or where the two faces of an edge
push against each other (a sink or source along the edge).

Seeds are spread evenly over the surface by farthest-point sampling of face centroids
(deterministic), or given as points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from . import dec
from ._types import FloatArray
from .mesh import TriMesh

__all__ = ["Advected", "FlowLines", "advect_vertices", "barycentric", "crossing_time", "even_faces",
           "locate", "seed_points", "trace"]

#: Barycentric velocities below this fraction of the mesh's largest count as zero (relative, so
#: tracing does not depend on the mesh's scale or the field's magnitude).
_EPS = 1e-12
#: Barycentric weights below this count as zero (the line passes through a vertex).
_VERTEX_TOL = 1e-9


@dataclass(frozen=True)
class FlowLines:
    """Polylines on the surface.

    Attributes
    ----------
    points : ndarray, shape (p, 3)
    offsets : ndarray, shape (n_lines + 1,)
        Line ``k`` is ``points[offsets[k]:offsets[k + 1]]``.
    seed_ids : ndarray, shape (n_lines,)
        The seed each line started from (two lines per seed with ``direction="both"``).
    faces : ndarray, shape (p,)
        The face each point lies in (for a point on an edge: the face it was reached in).
    times : ndarray, shape (p,)
        Signed flow time at each point (negative backwards).
    speeds : ndarray, shape (p,)
        ``|V|`` of the face each point lies in (pointwise).
    truncated : int
        Lines stopped by ``max_segments`` before their time was used up.
    """

    points: FloatArray
    offsets: NDArray[np.int64]
    seed_ids: NDArray[np.int64]
    faces: NDArray[np.int64]
    times: FloatArray
    speeds: FloatArray
    truncated: int = 0

    @property
    def n_lines(self) -> int:
        return int(self.offsets.size - 1)

    def line(self, k: int) -> FloatArray:
        """The points of line ``k`` in order, shape (p, 3).

        Parameters
        ----------
        k : int
            Line index, ``0..n_lines-1``.
        """
        return self.points[self.offsets[k]:self.offsets[k + 1]]


def even_faces(mesh: TriMesh, n: int, *, among: ArrayLike | None = None) -> NDArray[np.int64]:
    """``n`` faces spread evenly over the surface (or over the faces ``among``): farthest-point
    sampling of the centroids, starting from the face nearest to the area-weighted centroid
    (deterministic).

    Parameters
    ----------
    mesh : TriMesh
    n : int
        How many faces.
    among : array_like of int, optional
        Choose among these faces only.
    """
    pool = np.arange(mesh.n_faces) if among is None else np.asarray(among, dtype=np.int64)
    c = mesh.vertices[mesh.faces[pool]].mean(axis=1)
    n = int(min(max(n, 1), pool.size))
    a = dec.face_areas(mesh)[pool]
    center = (a[:, None] * c).sum(0) / a.sum()
    first = int(np.argmin(np.linalg.norm(c - center, axis=1)))
    chosen = [first]
    d = np.linalg.norm(c - c[first], axis=1)
    for _ in range(n - 1):
        nxt = int(np.argmax(d))
        chosen.append(nxt)
        d = np.minimum(d, np.linalg.norm(c - c[nxt], axis=1))
    return pool[np.asarray(chosen, dtype=np.int64)]


def seed_points(mesh: TriMesh, points: ArrayLike) -> tuple[NDArray[np.int64], FloatArray]:
    """Snap 3-D points to the surface: the nearest face (by centroid) and the point's projection
    into it (clamped inside). Returns ``(faces (k,), barycentric (k, 3))``.

    Parameters
    ----------
    mesh : TriMesh
    points : array_like, shape (k, 3)
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or not np.isfinite(p).all():
        raise ValueError(f"seed points must be a finite (k, 3) array, got shape {p.shape}.")
    c = mesh.vertices[mesh.faces].mean(axis=1)
    _, faces = cKDTree(c).query(p)
    faces = np.asarray(faces, dtype=np.int64)
    return faces, barycentric(mesh.vertices[mesh.faces[faces]], p)


def barycentric(corners: ArrayLike, points: ArrayLike) -> FloatArray:
    """Barycentric coordinates of the projections of ``points`` into their triangles, clamped
    inside (negative weights set to 0, then normalized).

    Parameters
    ----------
    corners : array_like, shape (k, 3, 3)
        The three corners of each point's triangle.
    points : array_like, shape (k, 3)

    Returns
    -------
    ndarray, shape (k, 3)
        Non-negative, summing to one.
    """
    b = np.clip(_raw_barycentric(np.asarray(corners, dtype=np.float64),
                                 np.asarray(points, dtype=np.float64)), 0.0, None)
    return b / b.sum(axis=1, keepdims=True)


def _raw_barycentric(x: FloatArray, q: FloatArray) -> FloatArray:
    """Barycentric coordinates (k, 3) of the projections of ``q`` (k, 3) on the planes of the
    triangles ``x`` (k, 3, 3), not clamped (negative outside)."""
    e1, e2, d = x[:, 1] - x[:, 0], x[:, 2] - x[:, 0], q - x[:, 0]
    g11, g12, g22 = (np.einsum("ij,ij->i", a, b) for a, b in ((e1, e1), (e1, e2), (e2, e2)))
    r1, r2 = np.einsum("ij,ij->i", d, e1), np.einsum("ij,ij->i", d, e2)
    det = g11 * g22 - g12 * g12
    det = np.where(det != 0, det, 1.0)
    u, v = (g22 * r1 - g12 * r2) / det, (g11 * r2 - g12 * r1) / det
    return np.stack([1 - u - v, u, v], axis=1)


def _leave_vertex(mesh: TriMesh, V: FloatArray, G: FloatArray, vertex: int, came_from: int,
                  vf: tuple[NDArray[np.int64], ...], eps: float) -> tuple[int, FloatArray] | None:
    """The face around ``vertex`` that the field carries a line into, from the vertex."""
    for g in vf[vertex]:
        if g == came_from:
            continue
        k = int(np.flatnonzero(mesh.faces[g] == vertex)[0])
        db = G[g] @ V[g]
        others = [j for j in range(3) if j != k]
        if db[k] < -eps and all(db[j] >= -eps for j in others):
            b = np.zeros(3)
            b[k] = 1.0
            return int(g), b
    return None


def _trace_one(mesh: TriMesh, V: FloatArray, G: FloatArray, face: int, bary: FloatArray,
               t_total: float, max_segments: int, vf: tuple[NDArray[np.int64], ...], eps: float
               ) -> tuple[list[FloatArray], list[int], list[float], bool]:
    f = mesh.faces
    ef, fe = mesh.edge_faces, mesh.face_edges
    x = mesh.vertices
    b = bary.copy()
    pts = [b @ x[f[face]]]
    faces = [face]
    times = [0.0]
    t = 0.0
    for _ in range(max_segments):
        v = V[face]
        if not np.any(v):
            break
        db = G[face] @ v  # d(barycentric)/dt, sums to zero
        with np.errstate(divide="ignore", invalid="ignore"):
            te = np.where(db < -eps, b / -db, np.inf)
        k = int(np.argmin(te))
        dt = float(te[k])
        if not np.isfinite(dt):
            break
        if t + dt >= t_total:
            b = b + (t_total - t) * db
            pts.append(b @ x[f[face]])
            faces.append(face)
            times.append(t_total)
            break
        b = np.clip(b + dt * db, 0.0, None)
        b[k] = 0.0
        b[b < _VERTEX_TOL] = 0.0
        b /= b.sum()
        t += dt
        pts.append(b @ x[f[face]])
        faces.append(face)
        times.append(t)
        if np.count_nonzero(b) == 1:  # exactly through a vertex
            nxt_b = _leave_vertex(mesh, V, G, int(f[face][int(np.argmax(b))]), face, vf, eps)
            if nxt_b is None:
                break
            face, b = nxt_b
            continue
        e = fe[face, k]
        pair = ef[e]
        nxt = int(pair[1] if pair[0] == face else pair[0])
        if nxt < 0:
            break  # boundary
        # barycentric coordinates in the neighbour: same weights on the two shared vertices
        nb = np.zeros(3)
        for j in range(3):
            w = np.flatnonzero(f[face] == f[nxt, j])
            if w.size:
                nb[j] = b[w[0]]
        opp = int(np.argmin(nb))  # the vertex of nxt off the shared edge has weight 0
        if (G[nxt] @ V[nxt])[opp] <= eps:
            break  # the neighbour's field does not carry the line into it: sink/source edge
        face, b = nxt, nb
    else:
        return pts, faces, times, True  # the bound on crossings, not the time, ended it
    return pts, faces, times, False


def trace(mesh: TriMesh, field: ArrayLike, seed_faces: ArrayLike, seed_bary: ArrayLike | None = None,
          *, time: float, direction: str = "both", max_segments: int = 10000) -> FlowLines:
    """Trace flow lines of a per-face field for a fixed time.

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
        Per-face vectors (projected on the faces).
    seed_faces : array_like of int, shape (k,)
    seed_bary : array_like, shape (k, 3), optional
        Barycentric coordinates of the seeds in their faces (default: centroids).
    time : float
        Flow time per direction (> 0).
    direction : {"both", "forward", "backward"}
    max_segments : int
        Safety bound on face crossings per line.

    Returns
    -------
    FlowLines
    """
    if direction not in ("both", "forward", "backward"):
        raise ValueError(f"direction must be 'both', 'forward' or 'backward', got {direction!r}.")
    if not (np.isfinite(time) and time > 0):
        raise ValueError(f"time must be a positive number, got {time!r}.")
    V, _ = dec.tangent_part(mesh, field)
    G = dec.hat_gradients(mesh)
    sf = np.asarray(seed_faces, dtype=np.int64)
    if sf.ndim != 1 or (sf.size and (sf.min() < 0 or sf.max() >= mesh.n_faces)):
        raise ValueError(f"seed faces must be indices in 0..{mesh.n_faces - 1}.")
    sb = (np.full((sf.size, 3), 1.0 / 3.0) if seed_bary is None
          else np.asarray(seed_bary, dtype=np.float64))
    signs = {"both": (1.0, -1.0), "forward": (1.0,), "backward": (-1.0,)}[direction]
    speed = np.linalg.norm(V, axis=1)
    vf = mesh.vertex_faces
    eps = _EPS * max(float(np.abs(np.einsum("rjc,rc->rj", G, V)).max()), np.finfo(float).tiny)
    all_pts: list[FloatArray] = []
    all_faces: list[int] = []
    all_times: list[float] = []
    offsets = [0]
    seeds: list[int] = []
    truncated = 0
    for s, (face, bary) in enumerate(zip(sf, sb, strict=True)):
        for sign in signs:
            pts, fcs, ts, cut = _trace_one(mesh, sign * V, G, int(face), bary, float(time),
                                            max_segments, vf, eps)
            truncated += cut
            if len(pts) < 2:
                continue
            all_pts.extend(pts)
            all_faces.extend(fcs)
            all_times.extend(sign * np.asarray(ts))
            offsets.append(offsets[-1] + len(pts))
            seeds.append(s)
    faces_arr = np.asarray(all_faces, dtype=np.int64)
    return FlowLines(
        points=np.asarray(all_pts, dtype=np.float64).reshape(-1, 3),
        offsets=np.asarray(offsets, dtype=np.int64),
        seed_ids=np.asarray(seeds, dtype=np.int64),
        faces=faces_arr,
        times=np.asarray(all_times, dtype=np.float64),
        speeds=speed[faces_arr] if faces_arr.size else np.zeros(0),
        truncated=truncated,
    )


@dataclass(frozen=True)
class _Exits:
    """How a flow line leaves each vertex: into a face (``face``, ``local`` ≥ 0), else sliding
    along an edge (``slide_face`` holds the edge, ``slide_db`` its barycentric velocity there);
    -1 in both where the field leaves the vertex in no direction (a discrete sink)."""

    face: NDArray[np.int64]
    local: NDArray[np.int64]
    slide_face: NDArray[np.int64]
    slide_db: FloatArray


def _vertex_exits(mesh: TriMesh, V: FloatArray, DB: FloatArray, eps: float) -> _Exits:
    """Exit of every vertex (see :class:`_Exits`).

    A line leaves vertex ``k`` of face ``r`` into ``r`` when the barycentric velocity ``DB[r]``
    lowers the weight of ``k`` and raises (or keeps) the two others; among such corners the most
    interior direction wins (the lowest face on ties). Where no face takes the line, it slides
    along the edge out of the vertex with the largest component of the mean of its two faces'
    fields (the Filippov sliding motion), if that component is positive.
    """
    m, n = mesh.n_faces, mesh.n_vertices
    f = mesh.faces
    k = np.tile(np.arange(3), m)
    r = np.repeat(np.arange(m), 3)
    idx = np.arange(3 * m)
    db = DB[r]
    others = np.stack([db[idx, (k + 1) % 3], db[idx, (k + 2) % 3]], 1).min(axis=1)
    ok = (db[idx, k] < -eps) & (others >= -eps)
    vert = f.ravel()
    order = np.lexsort((r, -np.where(ok, others, -np.inf), vert))
    best = order[np.r_[True, vert[order][1:] != vert[order][:-1]]]
    best = best[ok[best]]
    face = np.full(n, -1, dtype=np.int64)
    local = np.full(n, -1, dtype=np.int64)
    face[vert[best]], local[vert[best]] = r[best], k[best]
    # sliding exits: directed edges (corner k -> corner k+1 and k -> k+2 of each face)
    x = mesh.vertices
    ef = mesh.edge_faces
    fe = mesh.face_edges
    slide_face = np.full(n, -1, dtype=np.int64)
    slide_db = np.zeros((n, 3))
    rows, kk, jj = [], [], []
    for step in (1, 2):
        rows.append(r)
        kk.append(k)
        jj.append((k + step) % 3)
    R, K, J = np.concatenate(rows), np.concatenate(kk), np.concatenate(jj)
    opp = 3 - K - J  # the local edge opposite the third vertex is the edge (K, J)
    e = fe[R, opp]
    pair = ef[e]
    vmean = np.where((pair[:, 1] >= 0)[:, None], 0.5 * (V[pair[:, 0]] + V[np.maximum(pair[:, 1], 0)]),
                     V[pair[:, 0]])
    d = x[f[R, J]] - x[f[R, K]]
    length = np.linalg.norm(d, axis=1)
    speed = np.einsum("ij,ij->i", vmean, d) / length  # along the edge, away from vertex K
    src = f[R, K]
    need = face[src] < 0
    cand = np.flatnonzero(need & (speed / length > eps))
    if cand.size:
        order = np.lexsort((R[cand], -speed[cand], src[cand]))
        c = cand[order][np.r_[True, src[cand][order][1:] != src[cand][order][:-1]]]
        slide_face[src[c]] = R[c]
        rate = speed[c] / length[c]
        slide_db[src[c], K[c]] = -rate
        slide_db[src[c], J[c]] = rate
    return _Exits(face, local, slide_face, slide_db)


def _edge_slide(mesh: TriMesh, V: FloatArray, face: NDArray[np.int64], k: NDArray[np.int64],
                nxt: NDArray[np.int64]) -> FloatArray:
    """Barycentric velocity (in ``face``) of the sliding motion along its edge ``k`` shared with
    ``nxt``, where the two faces' fields meet head on: the mean of the two fields along the edge
    (0 where it vanishes)."""
    f, x = mesh.faces, mesh.vertices
    a, b = (k + 1) % 3, (k + 2) % 3
    rows = np.arange(face.size)
    d = x[f[face, b]] - x[f[face, a]]
    length2 = np.einsum("ij,ij->i", d, d)
    rate = np.einsum("ij,ij->i", 0.5 * (V[face] + V[nxt]), d) / length2
    out = np.zeros((face.size, 3))
    out[rows, a] = -rate
    out[rows, b] = rate
    return out


@dataclass(frozen=True)
class Advected:
    """Where flow lines are after a time: a face and barycentric coordinates per line.

    Attributes
    ----------
    faces : ndarray, shape (k,)
    bary : ndarray, shape (k, 3)
    unfinished : int
        Lines stopped by the step bound before their time was used up.
    crossings : int
        Face crossings (and vertex or edge exits) of all lines together up to this time: the
        tracer's work, counted (it grows linearly with the time).
    """

    faces: NDArray[np.int64]
    bary: FloatArray
    unfinished: int
    crossings: int = 0

    def points(self, mesh: TriMesh) -> FloatArray:
        """The points in 3-D, shape (k, 3).

        Parameters
        ----------
        mesh : TriMesh
        """
        return np.einsum("kj,kjc->kc", self.bary, mesh.vertices[mesh.faces[self.faces]])

    def interpolate(self, mesh: TriMesh, f: ArrayLike) -> FloatArray:
        """Values of the piecewise-linear vertex function ``f`` (n,) at the points, shape (k,).

        Parameters
        ----------
        mesh : TriMesh
        f : array_like, shape (n,)
            Vertex values.
        """
        fv = np.asarray(f, dtype=np.float64)
        return np.einsum("kj,kj->k", self.bary, fv[mesh.faces[self.faces]])

    def matrix(self, mesh: TriMesh) -> sp.csr_matrix:
        """The interpolation as a sparse ``(k, n)`` matrix (three barycentric weights a row):
        ``matrix @ f == interpolate(f)``. Rows are convex weights, so powers stay in range.

        Parameters
        ----------
        mesh : TriMesh
        """
        k = self.faces.size
        return sp.csr_matrix((self.bary.ravel(), (np.repeat(np.arange(k), 3),
                                                  mesh.faces[self.faces].ravel())),
                             shape=(k, mesh.n_vertices))


def advect_vertices(mesh: TriMesh, field: ArrayLike, times: ArrayLike, *,
                    max_crossings: int | None = None) -> list[Advected]:
    """Follow the exact flow line of every vertex for each of the given times.

    All lines advance together (vectorized over the lines), triangle to triangle as in
    :func:`trace`. Where the fields of two faces meet head on at an edge, or no face around a
    vertex takes the line, it slides along the edge with the mean of the two fields (the Filippov
    solution of a piecewise-constant field, which is what a smooth field's flow line becomes in
    the limit). A line stops for good at a boundary edge, where the field vanishes, and at
    discrete sinks (no way out of a vertex or along an edge).

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
        Per-face vectors (projected on the faces).
    times : array_like, shape (T,)
        Flow times, all ≥ 0 or all ≤ 0 (negative: backwards, along ``-V``).
    max_crossings : int, optional
        Bound on the face crossings of one line over the largest time (default ``50 √m + 1000``).

    Returns
    -------
    list of Advected
        One per time, in the order given.
    """
    ts = np.asarray(times, dtype=np.float64).ravel()
    if ts.size == 0 or not np.isfinite(ts).all():
        raise ValueError("times must be a non-empty array of finite numbers.")
    if (ts > 0).any() and (ts < 0).any():
        raise ValueError("times must be all >= 0 or all <= 0 (trace the two directions apart).")
    V, _ = dec.tangent_part(mesh, field)
    if (ts < 0).any():
        V = -V
    DB = np.einsum("rjc,rc->rj", dec.hat_gradients(mesh), V)  # barycentric velocity per face
    eps = _EPS * max(float(np.abs(DB).max()), np.finfo(float).tiny)
    ex = _vertex_exits(mesh, V, DB, eps)
    f, fe, ef = mesh.faces, mesh.face_edges, mesh.edge_faces
    n = mesh.n_vertices
    cap = int(max_crossings if max_crossings is not None else 50 * np.sqrt(mesh.n_faces) + 1000)
    face = np.zeros(n, dtype=np.int64)
    bary = np.zeros((n, 3))
    slide = np.zeros(n, dtype=bool)
    slide_db = np.zeros((n, 3))
    alive = np.ones(n, dtype=bool)
    any_face = np.zeros(n, dtype=np.int64)
    any_face[f.ravel()] = np.repeat(np.arange(mesh.n_faces), 3)

    def leave_vertex(lines: NDArray[np.int64], vtx: NDArray[np.int64]) -> None:
        into = ex.face[vtx] >= 0
        sl = ~into & (ex.slide_face[vtx] >= 0)
        stuck = ~into & ~sl
        fc = np.where(into, ex.face[vtx], np.where(sl, ex.slide_face[vtx], any_face[vtx]))
        face[lines] = fc
        bary[lines] = 0.0
        bary[lines, np.argmax(f[fc] == vtx[:, None], axis=1)] = 1.0
        slide[lines] = sl
        slide_db[lines] = np.where(sl[:, None], ex.slide_db[vtx], 0.0)
        alive[lines[stuck]] = False

    leave_vertex(np.arange(n), np.arange(n))
    crossings = np.zeros(n, dtype=np.int64)
    rem = np.zeros(n)
    elapsed = 0.0
    out: list[Advected | None] = [None] * ts.size
    for ti in np.argsort(np.abs(ts), kind="stable"):
        target = abs(float(ts[ti]))
        rem[:] = target - elapsed
        moving = np.flatnonzero(alive & (rem > 0))
        while moving.size:
            fc, b, r = face[moving], bary[moving], rem[moving]
            db = np.where(slide[moving, None], slide_db[moving], DB[fc])
            with np.errstate(divide="ignore", invalid="ignore"):
                te = np.where(db < -eps, b / -db, np.inf)
            k = np.argmin(te, axis=1)
            dt = te[np.arange(moving.size), k]
            stop = ~np.isfinite(dt)  # no way out: the field vanishes here
            done = ~stop & (dt >= r)
            if done.any():
                d = moving[done]
                bary[d] = np.clip(b[done] + r[done, None] * db[done], 0.0, None)
                bary[d] /= bary[d].sum(axis=1, keepdims=True)
                rem[d] = 0.0
            alive[moving[stop]] = False
            go = ~stop & ~done
            g, fg, kg = moving[go], fc[go], k[go]
            nb = np.clip(b[go] + dt[go, None] * db[go], 0.0, None)
            nb[np.arange(g.size), kg] = 0.0
            nb[nb < _VERTEX_TOL] = 0.0
            nb /= nb.sum(axis=1, keepdims=True)
            rem[g] -= dt[go]
            crossings[g] += 1
            bary[g] = nb
            at_vertex = (np.count_nonzero(nb, axis=1) == 1) | slide[g]
            if at_vertex.any():
                gv = g[at_vertex]
                leave_vertex(gv, f[fg[at_vertex], np.argmax(nb[at_vertex], axis=1)])
            e = ~at_vertex
            if e.any():
                ge, fe_, ke, be = g[e], fg[e], kg[e], nb[e]
                pair = ef[fe[fe_, ke]]
                nxt = np.where(pair[:, 0] == fe_, pair[:, 1], pair[:, 0])
                boundary = nxt < 0
                alive[ge[boundary]] = False
                inner = ~boundary
                gi, fi, bi, ni, ki = ge[inner], fe_[inner], be[inner], nxt[inner], ke[inner]
                match = f[ni][:, :, None] == f[fi][:, None, :]  # (c, 3 in nxt, 3 in face)
                opp = np.argmin(match.any(axis=2), axis=1)  # the vertex of nxt off the edge
                enters = DB[ni, opp] > eps
                face[gi[enters]] = ni[enters]
                bary[gi[enters]] = np.einsum("cij,cj->ci", match[enters], bi[enters])
                # the fields meet head on: slide along the edge
                h = ~enters
                sdb = _edge_slide(mesh, V, fi[h], ki[h], ni[h])
                slide[gi[h]] = True
                slide_db[gi[h]] = sdb
            alive &= crossings < cap
            moving = np.flatnonzero(alive & (rem > 0))
        elapsed = target
        out[ti] = Advected(face.copy(), bary.copy(), int(((crossings >= cap) & (rem > 0)).sum()),
                           int(crossings.sum()))
    return [o for o in out if o is not None]


#: Nearest face centroids tried by :func:`locate` for points its walk did not place.
LOCATE_CANDIDATES = 8
#: Face steps of :func:`locate`'s walk before it falls back to the nearest centroids.
_WALK_STEPS = 8


def locate(mesh: TriMesh, points: ArrayLike, *, start: ArrayLike | None = None,
           tree: cKDTree | None = None) -> tuple[NDArray[np.int64], FloatArray, FloatArray]:
    """The nearest point of the surface to each 3-D point near it.

    With ``start`` faces, a walk: from each start face, across the edge opposite the most
    negative barycentric coordinate of the point's projection, until the projection falls inside
    (at most 8 steps; the projection is then the point found, however far off the surface the
    point is). Points the walk does not place (out of steps, or a boundary edge in the way), and
    every point without ``start``, take the nearest clamped projection among the faces of the
    :data:`LOCATE_CANDIDATES` nearest centroids (and the walk's last face).

    Parameters
    ----------
    mesh : TriMesh
    points : array_like, shape (k, 3)
        Points near the surface (e.g. barycentric combinations of surface points).
    start : array_like of int, shape (k,), optional
        A face near each point, where its walk starts.
    tree : scipy.spatial.cKDTree, optional
        A tree of the face centroids (built when needed and not given; pass it to reuse it).

    Returns
    -------
    faces : ndarray, shape (k,)
    bary : ndarray, shape (k, 3)
        Barycentric coordinates of the point found (clamped projection, so inside its face).
    distance : ndarray, shape (k,)
        From each point to the point found.
    """
    q = np.asarray(points, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != 3:
        raise ValueError(f"points must have shape (k, 3), got {q.shape}.")
    k = q.shape[0]
    if start is None:
        faces, todo = np.zeros(k, dtype=np.int64), np.arange(k)
        bary, dist = np.zeros((k, 3)), np.full(k, np.inf)
    else:
        faces = np.array(start, dtype=np.int64).reshape(k)
        if k and (faces.min() < 0 or faces.max() >= mesh.n_faces):
            raise ValueError(f"start faces must be indices in 0..{mesh.n_faces - 1}.")
        placed = _walk(mesh, q, faces)
        corners = mesh.vertices[mesh.faces[faces]]
        bary = barycentric(corners, q)
        dist = np.linalg.norm(np.einsum("kj,kjc->kc", bary, corners) - q, axis=1)
        todo = np.flatnonzero(~placed)
    if todo.size:
        if tree is None:
            tree = cKDTree(mesh.vertices[mesh.faces].mean(axis=1))
        kk = min(LOCATE_CANDIDATES, mesh.n_faces)
        _, near = tree.query(q[todo], k=kk)
        cand = np.asarray(near, dtype=np.int64).reshape(todo.size, kk)
        if start is not None:
            cand = np.hstack([faces[todo, None], cand])
        faces[todo], bary[todo], dist[todo] = _nearest_of(mesh, q[todo], cand)
    return faces, bary, dist


def _walk(mesh: TriMesh, q: FloatArray, face: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Walk each ``face`` (k,) in place towards the face whose projection of ``q`` (k, 3) has no
    negative barycentric coordinate; True where one was reached (False: out of steps, or a
    boundary edge in the way)."""
    f, x, fe, ef = mesh.faces, mesh.vertices, mesh.face_edges, mesh.edge_faces
    placed = np.zeros(q.shape[0], dtype=bool)
    active = np.arange(q.shape[0])
    for _ in range(_WALK_STEPS):
        if not active.size:
            break
        fa = face[active]
        raw = _raw_barycentric(x[f[fa]], q[active])
        j = np.argmin(raw, axis=1)
        inside = raw[np.arange(active.size), j] >= -1e-12
        placed[active[inside]] = True
        out, fo, jo = active[~inside], fa[~inside], j[~inside]
        pair = ef[fe[fo, jo]]
        nxt = np.where(pair[:, 0] == fo, pair[:, 1], pair[:, 0])
        go = nxt >= 0  # a boundary edge in the way: stay (clamped later)
        face[out[go]] = nxt[go]
        active = out[go]
    return placed


def _nearest_of(mesh: TriMesh, q: FloatArray, cand: NDArray[np.int64]
                ) -> tuple[NDArray[np.int64], FloatArray, FloatArray]:
    """Of the candidate faces ``cand`` (k, h) of each point ``q`` (k, 3), the one whose clamped
    projection is nearest (the lowest face on ties): faces (k,), bary (k, 3), distances (k,)."""
    k, h = cand.shape
    flat = cand.ravel()
    qq = np.repeat(q, h, axis=0)
    corners = mesh.vertices[mesh.faces[flat]]
    b = barycentric(corners, qq)
    dist = np.linalg.norm(np.einsum("kj,kjc->kc", b, corners) - qq, axis=1).reshape(k, h)
    d_min = dist.min(axis=1, keepdims=True)
    tie = dist <= d_min * (1 + 1e-12) + 1e-300
    pick = np.argmin(np.where(tie, cand, np.iinfo(np.int64).max), axis=1)
    rows = np.arange(k)
    return cand[rows, pick], b.reshape(k, h, 3)[rows, pick], dist[rows, pick]


def crossing_time(mesh: TriMesh, field: ArrayLike, *, quantile: float = 0.5) -> float:
    """Typical time a flow line takes to cross one face: the median (or another quantile) of
    ``√(2 A_r) / |V_r|`` over the faces where the field does not vanish (``inf`` for a zero
    field).

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
    quantile : float
        In ``[0, 1]``; low quantiles give the crossing time of the fast faces.
    """
    if not 0.0 <= quantile <= 1.0:
        raise ValueError(f"quantile must be in [0, 1], got {quantile!r}.")
    V, _ = dec.tangent_part(mesh, field)
    speed = np.linalg.norm(V, axis=1)
    moving = speed > 1e-12 * max(float(speed.max()), np.finfo(float).tiny)
    if not moving.any():
        return math.inf
    return float(np.quantile(np.sqrt(2 * dec.face_areas(mesh)[moving]) / speed[moving], quantile))
