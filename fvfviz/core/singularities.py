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
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import dec
from .fvf import as_face_field
from .mesh import TriMesh

__all__ = ["SINGULARITY_KINDS", "Singularities", "singularities", "singularity_directions"]

FloatArray = NDArray[np.float64]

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
    vertices : ndarray of int, shape (k,)
        The singular vertices (non-zero index).
    """

    index: NDArray[np.int64]
    interior: NDArray[np.bool_]

    @property
    def vertices(self) -> NDArray[np.int64]:
        return np.flatnonzero(self.index).astype(np.int64)

    @property
    def total(self) -> int:
        """Sum of the indices (the Euler characteristic on a closed mesh)."""
        return int(self.index.sum())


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
        Per-face field (pointwise; projected on the faces). Faces where it vanishes (below 1e-12
        of its largest norm) count with the direction of their first edge.

    Returns
    -------
    Singularities
    """
    V = as_face_field(mesh, field).copy()
    f = mesh.faces
    m = mesh.n_faces
    # a vanishing face needs one direction for its three corners (any fixed one keeps the
    # cancellation across edges, so Poincaré–Hopf stays exact): its first edge
    norm = np.linalg.norm(V, axis=1)
    zero = norm <= 1e-12 * max(float(norm.max()), np.finfo(float).tiny)
    if zero.any():
        V[zero] = mesh.vertices[f[zero, 1]] - mesh.vertices[f[zero, 0]]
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
    return Singularities(idx, interior)


def singularity_directions(mesh: TriMesh, vertex: int, kind: str, *, radius: float,
                           n_faces: int = 12) -> list[tuple[int, FloatArray]]:
    """Direction constraints that make a field wind like ``kind`` around ``vertex``.

    The model field in the tangent plane at the vertex, with ``r`` the unit direction from the
    vertex: ``r`` (source), ``-r`` (sink), ``n × r`` (vortex, counter-clockwise about the
    outward normal), ``-n × r`` (clockwise vortex), ``r`` reflected across a tangent axis
    (saddle, index -1). It is imposed on ``n_faces`` faces spread around the vertex at about
    ``radius`` (world units): a smooth field that follows it there has the singularity's index
    inside the circle. Choose ``radius`` at the scale the basis resolves (a few mean edge lengths
    times ``√(|F| / N_D)``).

    Parameters
    ----------
    mesh : TriMesh
    vertex : int
    kind : str
        One of :data:`SINGULARITY_KINDS`.
    radius : float
        Geodesic-ish radius of the ring of faces.
    n_faces : int, default: 12
        Faces on the ring.

    Returns
    -------
    list of (face, unit vector)
    """
    if kind not in SINGULARITY_KINDS:
        raise ValueError(f"singularity kind must be one of {sorted(SINGULARITY_KINDS)}, got {kind!r}.")
    x = mesh.vertices
    p = x[vertex]
    fn = dec.face_normals(mesh)
    nrm = dec.face_areas(mesh)[mesh.vertex_faces[vertex]] @ fn[mesh.vertex_faces[vertex]]
    nrm /= np.linalg.norm(nrm)
    e1 = np.cross(nrm, [1.0, 0.0, 0.0])
    if np.linalg.norm(e1) < 0.3:
        e1 = np.cross(nrm, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(nrm, e1)
    c = x[mesh.faces].mean(axis=1)
    d = c - p
    dist = np.linalg.norm(d, axis=1)
    band = np.flatnonzero(np.abs(dist - radius) < 0.25 * radius)
    band = band[np.einsum("ij,j->i", d[band], nrm) > -0.5 * dist[band]]  # not across the shape
    if band.size < 4:
        raise ValueError(f"no faces at distance {radius:g} around vertex {vertex}; give a radius "
                         "between a few edge lengths and a fraction of the shape's size.")
    ang = np.arctan2(d[band] @ e2, d[band] @ e1)
    out: list[tuple[int, FloatArray]] = []
    for a in np.linspace(-math.pi, math.pi, n_faces, endpoint=False):
        gap = np.abs((ang - a + math.pi) % (2 * math.pi) - math.pi)
        r_face = int(band[int(np.argmin(gap))])
        if any(r_face == q for q, _ in out):
            continue
        r = d[r_face] - (d[r_face] @ fn[r_face]) * fn[r_face]
        r /= np.linalg.norm(r)
        nr = np.cross(fn[r_face], r)
        if kind == "source":
            v = r
        elif kind == "sink":
            v = -r
        elif kind == "vortex":
            v = nr
        elif kind == "clockwise vortex":
            v = -nr
        else:  # saddle: the radial direction reflected across e1: angle φ -> -φ
            phi = math.atan2(float(d[r_face] @ e2), float(d[r_face] @ e1))
            t1 = e1 - (e1 @ fn[r_face]) * fn[r_face]
            t1 /= np.linalg.norm(t1)
            t2 = np.cross(fn[r_face], t1)
            v = math.cos(phi) * t1 - math.sin(phi) * t2
        out.append((r_face, v))
    return out
