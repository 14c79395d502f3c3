"""Singularities of per-face tangent fields: discrete indices and prescribed singularities.

Index of a vertex (the standard discrete index of a piecewise-constant field): walk once around
the vertex's one-ring, face to face across the edges through it. In each face the field's angle is
measured from the face's edge that leaves the vertex; crossing an edge keeps the angle to that
edge (the discrete Levi-Civita transport, by unfolding), so the turn of the field across the edge
is ``δ = wrap(θ_next - θ + α)`` with ``α`` the face's corner angle and ``wrap`` to ``(-π, π]``.
The index is ``(Σ δ + K_v) / 2π`` with the angle defect ``K_v = 2π - Σ α``: an integer, +1 at a
source, sink or vortex, -1 at a saddle. Every interior edge's turn enters its two end vertices
with opposite signs, so the indices of a closed mesh sum to ``Σ K_v / 2π``, the Euler
characteristic (Poincaré–Hopf, exactly).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import csgraph

from . import dec
from ._types import FloatArray
from .fvf import as_face_field
from .mesh import TriMesh

__all__ = ["SINGULARITY_KINDS", "ZERO_RTOL", "Singularities", "VanishingFieldWarning",
           "geodesic_distances", "singularities",
           "singularity_directions", "singularity_ring"]


#: Faces where the field's norm is at most this fraction of its largest norm have no direction.
ZERO_RTOL = 1e-12


class VanishingFieldWarning(UserWarning):
    """The field vanishes on some faces: the index is undefined at their vertices."""


#: Model fields of a prescribed singularity, with their index.
SINGULARITY_KINDS: dict[str, int] = {"source": 1, "sink": 1, "vortex": 1, "clockwise vortex": 1,
                                     "saddle": -1}


@dataclass(frozen=True)
class Singularities:
    """Discrete indices of a field at every vertex.

    Attributes
    ----------
    index : ndarray of int, shape (n,)
        Index at each vertex (0 at regular vertices and on the boundary, where it is undefined).
    interior : ndarray of bool, shape (n,)
        Vertices with a complete one-ring (the index is defined there).
    defined : ndarray of bool, shape (n,), optional
        Vertices where the field has a direction on every face around (no vanishing face, see
        :data:`ZERO_RTOL`); the index is reported as 0 elsewhere. All True if not given.
    vanishing_total : int, default: 0
        The index of the regions where the field vanishes, as a whole (included in
        :attr:`total`).
    vertices : ndarray of int, shape (k,)
        The singular vertices (non-zero index).
    """

    index: NDArray[np.int64]
    interior: NDArray[np.bool_]
    defined: NDArray[np.bool_] | None = None
    vanishing_total: int = 0

    @property
    def vertices(self) -> NDArray[np.int64]:
        return np.flatnonzero(self.index).astype(np.int64)

    @property
    def total(self) -> int:
        """Sum of the indices, with the vanishing regions' (the Euler characteristic on a closed
        mesh)."""
        return int(self.index.sum()) + self.vanishing_total


def _corner_angles(mesh: TriMesh, V: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Per corner ``3 r + k``: the field's angle from the edge ``k → k+1`` (counter-clockwise
    about the face normal) and the corner angle."""
    x, f = mesh.vertices, mesh.faces
    n = dec.face_normals(mesh)
    theta = np.empty(f.shape)
    alpha = np.empty(f.shape)
    for k in range(3):
        e1 = x[f[:, (k + 1) % 3]] - x[f[:, k]]
        e2 = x[f[:, (k + 2) % 3]] - x[f[:, k]]
        theta[:, k] = np.arctan2(np.einsum("ij,ij->i", np.cross(e1, V), n),
                                 np.einsum("ij,ij->i", e1, V))
        alpha[:, k] = np.arctan2(np.linalg.norm(np.cross(e1, e2), axis=1),
                                 np.einsum("ij,ij->i", e1, e2))
    return theta.ravel(), alpha.ravel()


def singularities(mesh: TriMesh, field: ArrayLike) -> Singularities:
    """Discrete index of a per-face field at every vertex (see the module docstring).

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
        Per-face field (pointwise; projected on the faces). Faces where it vanishes (norm at
        most :data:`ZERO_RTOL` times its largest norm, a threshold relative to the field so a
        rescaled field has the same indices) have no direction: their vertices get index 0,
        are marked in :attr:`Singularities.defined`, and a :class:`VanishingFieldWarning` says
        how many.

    Returns
    -------
    Singularities

    Raises
    ------
    ValueError
        If the field is zero on every face (or has NaN or inf values).
    """
    V = as_face_field(mesh, field).copy()
    f = mesh.faces
    m = mesh.n_faces
    norm = np.linalg.norm(V, axis=1)
    top = float(norm.max()) if m else 0.0
    if top == 0.0:
        raise ValueError("the field is zero on every face: a zero field has no direction, so "
                         "no index; pass a non-zero field.")
    # a face whose vector is below ZERO_RTOL of the largest has no direction: the index of its
    # corners is undefined. It gets its first edge's direction (a fixed one keeps the
    # cancellation across edges, so Poincare-Hopf stays exact) and its vertices get index 0.
    zero = norm <= ZERO_RTOL * top
    if zero.any():
        V[zero] = mesh.vertices[f[zero, 1]] - mesh.vertices[f[zero, 0]]
        warnings.warn(f"the field vanishes (below {ZERO_RTOL:g} of its largest norm) on "
                      f"{int(zero.sum())} of {m} faces: the index is undefined at their "
                      f"{np.unique(f[zero]).size} vertices, reported as 0 there (see "
                      "Singularities.defined).", VanishingFieldWarning, stacklevel=2)
    theta, alpha = _corner_angles(mesh, V)
    corner_v = f.ravel()
    face = np.repeat(np.arange(m), 3)
    k = np.tile(np.arange(3), m)
    # the next face counter-clockwise about the vertex: across the edge (k, k+2), opposite k+1
    edge = mesh.face_edges[face, (k + 1) % 3]
    pair = mesh.edge_faces[edge]
    nxt = np.where(pair[:, 0] == face, pair[:, 1], pair[:, 0])
    open_corner = nxt < 0
    nxt_safe = np.where(open_corner, face, nxt)
    k_next = np.argmax(f[nxt_safe] == corner_v[:, None], axis=1)
    d = theta[3 * nxt_safe + k_next] - theta + alpha
    delta = (d + math.pi) % (2 * math.pi) - math.pi  # wrap to [-π, π)
    # the edge's other end vertex sees the opposite turn; where the field flips across the edge
    # (a turn of ±π) the two wraps could agree in sign, so take the lower vertex's and negate it
    ends = mesh.edges[edge]
    primary = corner_v == ends.min(axis=1)
    turn_of_edge = np.zeros(mesh.n_edges)
    turn_of_edge[edge[primary & ~open_corner]] = delta[primary & ~open_corner]
    secondary = ~primary & ~open_corner
    delta[secondary] = -turn_of_edge[edge[secondary]]
    nv = mesh.n_vertices
    turn = np.bincount(corner_v, weights=delta, minlength=nv)
    angle_sum = np.bincount(corner_v, weights=alpha, minlength=nv)
    interior = np.bincount(corner_v, weights=open_corner, minlength=nv) == 0
    idx = np.rint((turn + 2 * math.pi - angle_sum) / (2 * math.pi)).astype(np.int64)
    idx[~interior] = 0
    undefined = np.zeros(nv, dtype=bool)
    undefined[f[zero].ravel()] = True
    # the vanishing regions' indices (by the fixed-direction convention) are not a vertex's,
    # but their sum is the regions' index: kept in the total, so Poincaré–Hopf still holds
    region_total = int(idx[undefined].sum())
    idx[undefined] = 0
    return Singularities(idx, interior, ~undefined, region_total)


def geodesic_distances(mesh: TriMesh, vertex: int | Sequence[int], *,
                       limit: float = math.inf) -> FloatArray:
    """Graph-geodesic distance from ``vertex`` (or the nearest of several) along the mesh's
    edges (Dijkstra on edge lengths), shape (n,), ``inf`` beyond ``limit`` (world units). It
    follows the surface: on a thin part (a leg, an ear) it never jumps across to the other side
    as a Euclidean ball does.

    Parameters
    ----------
    mesh : TriMesh
    vertex : int or sequence of int
    limit : float, default: inf
    """
    x, e = mesh.vertices, mesh.edges
    length = np.linalg.norm(x[e[:, 0]] - x[e[:, 1]], axis=1)
    n = mesh.n_vertices
    graph = sp.coo_matrix((length, (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    sources = np.asarray(vertex, dtype=np.int64)
    return np.asarray(csgraph.dijkstra(graph, directed=False, indices=sources.ravel(),
                                       limit=limit, min_only=True), dtype=np.float64)


def _ring_band(mesh: TriMesh, dist: FloatArray, radius: float) -> NDArray[np.int64]:
    """Faces the geodesic circle ``dist = radius`` crosses (its strip of faces: edge-connected
    wherever the circle is one loop, however coarse the faces)."""
    fd = dist[mesh.faces]
    ok = np.isfinite(fd).all(axis=1)
    return np.flatnonzero(ok & (fd.min(axis=1) <= radius) & (fd.max(axis=1) > radius))


def _is_one_loop(mesh: TriMesh, band: NDArray[np.int64]) -> bool:
    """Whether the band's faces are edge-connected (one circle, not two arcs of a thin part)."""
    if band.size == 0:
        return False
    ef = mesh.edge_faces
    inside = np.zeros(mesh.n_faces, dtype=bool)
    inside[band] = True
    both = (ef[:, 1] >= 0) & inside[ef[:, 0]] & inside[np.maximum(ef[:, 1], 0)]
    pos = np.full(mesh.n_faces, -1)
    pos[band] = np.arange(band.size)
    a, b = pos[ef[both, 0]], pos[ef[both, 1]]
    adj = sp.coo_matrix((np.ones(a.size), (a, b)), shape=(band.size, band.size))
    return int(csgraph.connected_components(adj, directed=False)[0]) == 1


def singularity_ring(mesh: TriMesh, vertex: int, radius: float
                     ) -> tuple[NDArray[np.int64], FloatArray, float]:
    """The faces on the geodesic circle around ``vertex`` where a singularity is imposed.

    The faces crossed by the circle at geodesic distance ``radius``
    (:func:`geodesic_distances`). Where that circle is not one loop around the vertex (on a
    thin part the circle of a large radius splits into two loops), the radius is shrunk (by
    0.8 each step) down to 1.5 mean edge lengths, so a radius that suits the whole shape also
    works at its thin parts.

    Parameters
    ----------
    mesh : TriMesh
    vertex : int
    radius : float
        Wanted geodesic radius (world units).

    Returns
    -------
    faces : ndarray of int
        The band's faces.
    dist : ndarray, shape (n,)
        Geodesic distance of every vertex (``inf`` far away).
    radius : float
        The radius used.
    """
    floor = 1.5 * mesh.mean_edge_length
    rad = max(float(radius), floor)
    dist = geodesic_distances(mesh, vertex, limit=1.5 * rad)
    while True:
        band = _ring_band(mesh, dist, rad)
        if (band.size >= 3 and _is_one_loop(mesh, band)) or rad <= floor:
            break
        rad = max(0.8 * rad, floor)
    if band.size < 3:
        raise ValueError(f"no faces at geodesic distance {rad:g} around vertex {vertex} (the "
                         "surface there is smaller than a few edge lengths); choose another "
                         "vertex or refine the mesh.")
    return band, dist, rad


def _vertex_frame(mesh: TriMesh, vertex: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Area-weighted normal at a vertex and two tangent axes."""
    fn = dec.face_normals(mesh)
    vf = mesh.vertex_faces[vertex]
    nrm = dec.face_areas(mesh)[vf] @ fn[vf]
    nrm /= np.linalg.norm(nrm)
    e1 = np.cross(nrm, [1.0, 0.0, 0.0])
    if np.linalg.norm(e1) < 0.3:
        e1 = np.cross(nrm, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return nrm, e1, np.cross(nrm, e1)


def _model_vectors(mesh: TriMesh, vertex: int, kind: str, faces: NDArray[np.int64],
                   dist: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Unit model vectors of ``kind`` on ``faces`` (see :func:`singularity_directions`), and
    the faces' polar angles in the vertex's tangent plane."""
    _, e1, e2 = _vertex_frame(mesh, vertex)
    fn = dec.face_normals(mesh)[faces]
    d = mesh.vertices[mesh.faces[faces]].mean(axis=1) - mesh.vertices[vertex]
    ang = np.arctan2(d @ e2, d @ e1)
    grad = dec.gradient(mesh, np.where(np.isfinite(dist), dist, 0.0))[faces]
    offset = d - np.einsum("ij,ij->i", d, fn)[:, None] * fn
    flat = np.linalg.norm(grad, axis=1) < 1e-12 / mesh.mean_edge_length
    r = np.where(flat[:, None], offset, grad)  # a flat distance: the centroid's offset
    r /= np.linalg.norm(r, axis=1)[:, None]
    nr = np.cross(fn, r)
    if kind == "source":
        return r, ang
    if kind == "sink":
        return -r, ang
    if kind == "vortex":
        return nr, ang
    if kind == "clockwise vortex":
        return -nr, ang
    # saddle: the direction at polar angle -φ, i.e. r turned by -2φ
    return np.cos(2 * ang)[:, None] * r - np.sin(2 * ang)[:, None] * nr, ang


def singularity_directions(mesh: TriMesh, vertex: int, kind: str, *, radius: float,
                           n_faces: int = 12) -> list[tuple[int, FloatArray]]:
    """Vector constraints that make a field wind like ``kind`` around ``vertex``.

    The model field, with ``r`` the unit gradient of the geodesic distance from the vertex (the
    intrinsic radial direction, per face): ``r`` (source), ``-r`` (sink), ``n × r`` (vortex,
    counter-clockwise about the outward normal), ``-n × r`` (clockwise vortex), and for the
    saddle (index -1) ``cos 2φ r - sin 2φ n × r``, the direction at polar angle ``-φ`` (``φ``
    the face's polar angle in the vertex's tangent plane). It is imposed as unit vectors on up
    to ``n_faces`` faces spread around the geodesic circle of :func:`singularity_ring`
    (``radius`` shrunk where the shape is thinner): a smooth field that follows it there has
    the singularity's index inside the circle.

    Parameters
    ----------
    mesh : TriMesh
    vertex : int
    kind : str
        One of :data:`SINGULARITY_KINDS`.
    radius : float
        Geodesic radius of the ring of faces (world units).
    n_faces : int, default: 12
        Faces on the ring, spread by polar angle; 0 for every face the circle crosses.

    Returns
    -------
    list of (face, unit vector)
    """
    if kind not in SINGULARITY_KINDS:
        raise ValueError(f"singularity kind must be one of {sorted(SINGULARITY_KINDS)}, got {kind!r}.")
    band, dist, _ = singularity_ring(mesh, vertex, radius)
    model, ang = _model_vectors(mesh, vertex, kind, band, dist)
    if n_faces <= 0:  # every face the circle crosses
        return [(int(face), model[k]) for k, face in enumerate(band)]
    out: list[tuple[int, FloatArray]] = []
    for a in np.linspace(-math.pi, math.pi, n_faces, endpoint=False):
        k = int(np.argmin(np.abs((ang - a + math.pi) % (2 * math.pi) - math.pi)))
        if not any(int(band[k]) == q for q, _ in out):
            out.append((int(band[k]), model[k]))
    if len(out) < min(n_faces, band.size) // 2:
        # the circle's projection on the tangent plane is degenerate (it wraps a thin part):
        # spread the faces along the circle itself, farthest point first
        c = mesh.vertices[mesh.faces[band]].mean(axis=1)
        picked = [int(np.argmin(ang))]
        gap = np.linalg.norm(c - c[picked[0]], axis=1)
        while len(picked) < min(n_faces, band.size):
            picked.append(int(np.argmax(gap)))
            gap = np.minimum(gap, np.linalg.norm(c - c[picked[-1]], axis=1))
        out = [(int(band[k]), model[k]) for k in sorted(set(picked))]
    return out
