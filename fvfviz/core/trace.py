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

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from . import dec
from .mesh import TriMesh

__all__ = ["FlowLines", "even_faces", "seed_points", "trace"]

FloatArray = NDArray[np.float64]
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
    """

    points: FloatArray
    offsets: NDArray[np.int64]
    seed_ids: NDArray[np.int64]
    faces: NDArray[np.int64]
    times: FloatArray
    speeds: FloatArray

    @property
    def n_lines(self) -> int:
        return int(self.offsets.size - 1)

    def line(self, k: int) -> FloatArray:
        return self.points[self.offsets[k]:self.offsets[k + 1]]


def even_faces(mesh: TriMesh, n: int) -> NDArray[np.int64]:
    """``n`` faces spread evenly over the surface: farthest-point sampling of the centroids,
    starting from the face nearest to the area-weighted centroid (deterministic)."""
    c = mesh.vertices[mesh.faces].mean(axis=1)
    n = int(min(max(n, 1), mesh.n_faces))
    a = dec.face_areas(mesh)
    center = (a[:, None] * c).sum(0) / a.sum()
    first = int(np.argmin(np.linalg.norm(c - center, axis=1)))
    chosen = [first]
    d = np.linalg.norm(c - c[first], axis=1)
    for _ in range(n - 1):
        nxt = int(np.argmax(d))
        chosen.append(nxt)
        d = np.minimum(d, np.linalg.norm(c - c[nxt], axis=1))
    return np.asarray(chosen, dtype=np.int64)


def seed_points(mesh: TriMesh, points: ArrayLike) -> tuple[NDArray[np.int64], FloatArray]:
    """Snap 3-D points to the surface: the nearest face (by centroid) and the point's projection
    into it (clamped inside). Returns ``(faces (k,), barycentric (k, 3))``."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or not np.isfinite(p).all():
        raise ValueError(f"seed points must be a finite (k, 3) array, got shape {p.shape}.")
    c = mesh.vertices[mesh.faces].mean(axis=1)
    _, faces = cKDTree(c).query(p)
    faces = np.asarray(faces, dtype=np.int64)
    bary = np.stack([_barycentric(mesh, int(f), q) for f, q in zip(faces, p, strict=True)])
    return faces, bary


def _barycentric(mesh: TriMesh, face: int, q: FloatArray) -> FloatArray:
    x = mesh.vertices[mesh.faces[face]]
    e1, e2, d = x[1] - x[0], x[2] - x[0], q - x[0]
    G = np.array([[e1 @ e1, e1 @ e2], [e1 @ e2, e2 @ e2]])
    u, v = np.linalg.solve(G, [d @ e1, d @ e2])
    b = np.clip(np.array([1 - u - v, u, v]), 0.0, None)
    return b / b.sum()


def _leave_vertex(mesh: TriMesh, V: FloatArray, G: FloatArray, vertex: int, came_from: int,
                  vf: tuple[NDArray[np.int64], ...]) -> tuple[int, FloatArray] | None:
    """The face around ``vertex`` that the field carries a line into, from the vertex."""
    for g in vf[vertex]:
        if g == came_from:
            continue
        k = int(np.flatnonzero(mesh.faces[g] == vertex)[0])
        db = G[g] @ V[g]
        others = [j for j in range(3) if j != k]
        if db[k] < -_EPS and all(db[j] >= -_EPS for j in others):
            b = np.zeros(3)
            b[k] = 1.0
            return int(g), b
    return None


def _trace_one(mesh: TriMesh, V: FloatArray, G: FloatArray, face: int, bary: FloatArray,
               t_total: float, max_segments: int, vf: tuple[NDArray[np.int64], ...]
               ) -> tuple[list[FloatArray], list[int], list[float]]:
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
            te = np.where(db < -_EPS, b / -db, np.inf)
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
            nxt_b = _leave_vertex(mesh, V, G, int(f[face][int(np.argmax(b))]), face, vf)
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
        if (G[nxt] @ V[nxt])[opp] <= _EPS:
            break  # the neighbour's field does not carry the line into it: sink/source edge
        face, b = nxt, nb
    return pts, faces, times


def trace(mesh: TriMesh, field: ArrayLike, seed_faces: ArrayLike, seed_bary: ArrayLike | None = None,
          *, time: float, direction: str = "both", max_segments: int = 10000) -> FlowLines:
    """Trace flow lines of a per-face field for a fixed time.

    Parameters
    ----------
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
    all_pts: list[FloatArray] = []
    all_faces: list[int] = []
    all_times: list[float] = []
    offsets = [0]
    seeds: list[int] = []
    for s, (face, bary) in enumerate(zip(sf, sb, strict=True)):
        for sign in signs:
            pts, fcs, ts = _trace_one(mesh, sign * V, G, int(face), bary, float(time),
                                       max_segments, vf)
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
    )
