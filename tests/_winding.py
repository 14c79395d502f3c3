"""Truths for field design that share nothing with fvfviz's singularity code (numpy, scipy and
``fvfviz.core`` only, so core-only runs use them too):

* an independent winding number: the field's turning along a ring of graph distance k around a
  vertex, every face's vector rotated into the vertex's tangent plane by the minimal rotation of
  its normal onto the vertex normal (no edge-by-edge transport, no corner angles);
* a peer to measure against: the smoothest per-face field (the face-based connection Laplacian
  of Directional / libigl, written here from scratch), with the same constraints as the basis
  design (the model's unit directions on the same geodesic circle and a zero mean at the vertex);
* the scores of the issue (index at the vertex, sense, singular-point count) and the random
  vertices they are measured at.
"""

from __future__ import annotations

import math

import numpy as np

from fvfviz.core import TriMesh, dec
from fvfviz.core.singularities import singularities, singularity_directions


def graph_rings(mesh: TriMesh, vertex: int, k: int) -> np.ndarray:
    """Graph (edge-count) distance from ``vertex``, inf beyond ``k``."""
    nbrs: list[set[int]] = [set() for _ in range(mesh.n_vertices)]
    for a, b in mesh.edges:
        nbrs[int(a)].add(int(b))
        nbrs[int(b)].add(int(a))
    d = np.full(mesh.n_vertices, np.inf)
    d[vertex] = 0
    front = {vertex}
    for i in range(1, k + 1):
        front = {q for p in front for q in nbrs[p] if not np.isfinite(d[q])}
        d[list(front)] = i
    return d


def vertex_frame(mesh: TriMesh, vertex: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x, f = mesh.vertices, mesh.faces
    around = np.flatnonzero((f == vertex).any(axis=1))
    n = np.cross(x[f[around, 1]] - x[f[around, 0]], x[f[around, 2]] - x[f[around, 0]]).sum(0)
    n /= np.linalg.norm(n)
    e1 = np.cross(n, [1.0, 0, 0]) if abs(n[0]) < 0.9 else np.cross(n, [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    return n, e1, np.cross(n, e1)


def to_plane(vecs: np.ndarray, normals: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Rotate each vector by the minimal rotation taking its face normal onto ``n``."""
    c = normals @ n
    ax = np.cross(normals, n)
    return (c[:, None] * vecs + np.cross(ax, vecs)
            + (np.einsum("ij,ij->i", ax, vecs) / (1 + c))[:, None] * ax)


def winding(mesh: TriMesh, V: np.ndarray, vertex: int, k: int) -> tuple[float, float, float]:
    """(winding number, mean radial cosine, mean tangential sine) of ``V`` on the band of faces
    between graph rings k-1 and k around ``vertex``, ordered by polar angle."""
    d = graph_rings(mesh, vertex, k)[mesh.faces]
    band = np.flatnonzero(np.isfinite(d).all(axis=1) & (d.max(axis=1) == k)
                          & (d.min(axis=1) == k - 1))
    n, e1, e2 = vertex_frame(mesh, vertex)
    c = mesh.vertices[mesh.faces[band]].mean(axis=1) - mesh.vertices[vertex]
    c -= np.outer(c @ n, n)
    order = np.argsort(np.arctan2(c @ e2, c @ e1))
    band, c = band[order], c[order]
    normals = np.cross(*(mesh.vertices[mesh.faces[band, i]] - mesh.vertices[mesh.faces[band, 0]]
                         for i in (1, 2)))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    t = to_plane(V[band], normals, n)
    theta = np.arctan2(t @ e2, t @ e1)
    turn = (np.diff(np.r_[theta, theta[0]]) + math.pi) % (2 * math.pi) - math.pi
    rhat = c / np.linalg.norm(c, axis=1)[:, None]
    that = t / np.linalg.norm(t, axis=1)[:, None]
    return (float(turn.sum() / (2 * math.pi)), float(np.einsum("ij,ij->i", rhat, that).mean()),
            float((np.cross(rhat, that) @ n).mean()))


def _nearest(mesh: TriMesh, p: tuple[float, float, float]) -> int:
    return int(np.argmin(np.linalg.norm(mesh.vertices - np.asarray(p, float), axis=1)))


def _check_kind(mesh: TriMesh, V: np.ndarray, vertex: int, kind: str) -> None:
    """Index at the vertex (core) and, independently, the winding on rings 1-3 and the sense."""
    want = -1 if kind == "saddle" else 1
    assert singularities(mesh, V).index[vertex] == want, kind
    for k in (1, 2, 3):
        w, rad, tan = winding(mesh, V, vertex, k)
        assert round(w) == want, (kind, k, w)
        if kind == "source":
            assert rad > 0.9, (kind, k, rad)
        elif kind == "sink":
            assert rad < -0.9, (kind, k, rad)
        elif kind == "vortex":
            assert tan > 0.9 and abs(rad) < 0.2, (kind, k, rad, tan)
        elif kind == "clockwise vortex":
            assert tan < -0.9 and abs(rad) < 0.2, (kind, k, rad, tan)


AXES = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)]


def _face_frames(mesh: TriMesh) -> tuple[np.ndarray, np.ndarray]:
    x, f = mesh.vertices, mesh.faces
    n = dec.face_normals(mesh)
    e1 = x[f[:, 1]] - x[f[:, 0]]
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    return e1, np.cross(n, e1)


def smoothest_field(mesh: TriMesh, sings: list[tuple[int, str]], radius: float) -> np.ndarray:
    """Minimize ``Σ_e w_e |z_r - ρ_e z_s|²`` (``z`` the field in each face's frame, ``ρ_e`` the
    rotation that unfolds face s onto face r about their edge, ``w_e`` the dual-edge weight)
    plus the constraints' squared residuals; one sparse complex solve."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    e1, e2 = _face_frames(mesh)
    ef = mesh.edge_faces
    inner = np.flatnonzero((ef >= 0).all(axis=1))
    r, s = ef[inner, 0], ef[inner, 1]
    x = mesh.vertices
    d = x[mesh.edges[inner, 1]] - x[mesh.edges[inner, 0]]
    length2 = np.einsum("ij,ij->i", d, d)

    def angle(faces: np.ndarray) -> np.ndarray:
        return np.arctan2(np.einsum("ij,ij->i", d, e2[faces]), np.einsum("ij,ij->i", d, e1[faces]))

    rho = np.exp(1j * (angle(r) - angle(s)))
    area = dec.face_areas(mesh)
    w = 3 * length2 / (area[r] + area[s])
    m = mesh.n_faces
    L = sp.csr_matrix((np.r_[w, w, -w * rho, -w * np.conj(rho)],
                       (np.r_[r, s, r, s], np.r_[r, s, s, r])), shape=(m, m))
    ri: list[int] = []
    ci: list[int] = []
    vals: list[complex] = []
    rhs: list[complex] = []
    for v, kind in sings:
        for face, vec in singularity_directions(mesh, v, kind, radius=radius):
            ri.append(len(rhs))
            ci.append(face)
            vals.append(1.0)
            rhs.append(complex(vec @ e1[face], vec @ e2[face]))
        faces = np.asarray(mesh.vertex_faces[v])
        f0 = faces[0]  # the one-ring's vectors in the frame of its first face (by projection)
        turn = np.exp(1j * np.arctan2(e1[faces] @ e2[f0], e1[faces] @ e1[f0]))
        for face, wgt, t in zip(faces, area[faces] / area[faces].sum(), turn, strict=True):
            ri.append(len(rhs))
            ci.append(int(face))
            vals.append(10.0 * wgt * t)
        rhs.append(0.0)
    C = sp.csr_matrix((np.array(vals, complex), (ri, ci)), shape=(len(rhs), m))
    H = (L / L.diagonal().mean() + C.conj().T @ C).tocsc()
    z = spla.spsolve(H, C.conj().T @ np.array(rhs, complex))
    return z.real[:, None] * e1 + z.imag[:, None] * e2


KINDS8 = ["source", "sink", "vortex", "saddle", "source", "sink", "clockwise vortex", "saddle"]


def _spread_vertices(mesh: TriMesh, n: int, seed: int = 0) -> list[int]:
    """``n`` random interior vertices at least 0.15 × the diagonal apart."""
    rng = np.random.default_rng(seed)
    interior = np.ones(mesh.n_vertices, dtype=bool)
    if mesh.boundary_edges.size:
        interior[np.unique(mesh.edges[mesh.boundary_edges])] = False
    x, out = mesh.vertices, []
    for v in rng.permutation(mesh.n_vertices):
        far = all(np.linalg.norm(x[v] - x[u]) > 0.15 * mesh.bbox_diagonal for u in out)
        if interior[v] and far:
            out.append(int(v))
        if len(out) == n:
            break
    return out


def _flat_ring(mesh: TriMesh, vertex: int, k: int) -> bool:
    """Whether every face of the band of ring ``k`` is within 60° of the vertex's normal."""
    d = graph_rings(mesh, vertex, k)[mesh.faces]
    band = np.isfinite(d).all(axis=1) & (d.max(axis=1) == k) & (d.min(axis=1) == k - 1)
    n, _, _ = vertex_frame(mesh, vertex)
    return bool((dec.face_normals(mesh)[band] @ n).min() > 0.5)


def _score(mesh: TriMesh, V: np.ndarray, sings: list[tuple[int, str]]) -> dict[str, int]:
    """How many prescribed singularities have their index at the vertex (core and the
    independent winding on rings 1-3), how many their sense (ring 2), and the singular count."""
    res = singularities(mesh, V)
    at = sense = 0
    for v, kind in sings:
        want = -1 if kind == "saddle" else 1
        w = [winding(mesh, V, v, k) for k in (1, 2, 3)]
        # a ring whose faces turn away from the vertex's tangent plane (a coarse, curved
        # mesh) folds in the projection: its winding means nothing, it is not counted
        flat = [k == 1 or _flat_ring(mesh, v, k) for k in (1, 2, 3)]
        at += int(res.index[v] == want
                  and all(round(x[0]) == want for x, ok in zip(w, flat, strict=True) if ok))
        _, rad, tan = w[1]
        sense += int({"source": rad > 0.5, "sink": rad < -0.5, "vortex": tan > 0.5,
                      "clockwise vortex": tan < -0.5, "saddle": round(w[1][0]) == -1}[kind])
    return {"at_vertex": at, "sense": sense, "n_singular": int(res.vertices.size)}


def _far_from_boundary(mesh: TriMesh, n: int) -> list[int]:
    """Like :func:`_spread_vertices` (random vertices 0.15 × the diagonal apart), among the
    vertices at least 4 rings from the boundary and 7 from each other: the independent
    winding needs closed rings 1-3 that hold one singularity each. Fewer than ``n`` on a
    mesh too small for them."""
    from scipy.sparse import csgraph, csr_matrix

    e = mesh.edges
    G = csr_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(mesh.n_vertices,) * 2)

    def hops(src: list[int]) -> np.ndarray:
        return csgraph.dijkstra(G, directed=False, indices=src, unweighted=True, min_only=True)

    ok = np.ones(mesh.n_vertices, dtype=bool)
    if mesh.boundary_edges.size:
        ok &= hops(np.unique(e[mesh.boundary_edges]).tolist()) >= 4
    rng = np.random.default_rng(0)
    x, out = mesh.vertices, []
    for v in rng.permutation(mesh.n_vertices):
        if not ok[v] or any(np.linalg.norm(x[v] - x[u]) <= 0.15 * mesh.bbox_diagonal
                            for u in out):
            continue
        out.append(int(v))
        ok &= hops([int(v)]) >= 7
        if len(out) == n:
            break
    return out
