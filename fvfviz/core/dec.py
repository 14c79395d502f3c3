"""Geometry and discrete exterior calculus on a :class:`~fvfviz.core.mesh.TriMesh`.

Discretization: functions are piecewise linear (values at vertices, hat basis
``γ_i``), tangent vector fields are piecewise constant (one world-space 3-vector per face), and
1-forms live on oriented edges (low → high vertex index) with Whitney interpolation.

Pointwise vs integrated
-----------------------
- ``vertex_areas``, ``face_areas``, ``hodge0`` (= diag of vertex areas), ``hodge1``, ``hodge2`` and
  every mass matrix are *integrated* quantities (areas, measures).
- ``gradient``, ``divergence``, ``whitney_sharp`` return *pointwise* values.
- ``cotan_laplacian`` is the integrated (weak, stiffness) form ``L = d0ᵀ ⋆1 d0``, positive
  semi-definite; the pointwise Laplace–Beltrami operator is ``-W⁻¹ L``.

Lumped mass: barycentric vertex areas ``w_i = Σ_{r ∋ i} A_r / 3`` throughout (always positive).
With this choice ``P = W⁻¹ (A/3)`` of paper Eq. 11 averages faces to vertices with weights that sum
to one, and Lemma 4.3 holds to round-off.

Boundary conditions: the cotan Laplacian with all vertices free is the Neumann Laplacian. The
1-form Hodge Laplacian built from all edges imposes the natural ("absolute") conditions: its kernel
is the space of harmonic fields tangent to the boundary, of dimension ``2g + b - 1`` per component.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from ._types import FloatArray
from .mesh import TriMesh

__all__ = [
    "angle_defects",
    "cotan_laplacian",
    "cotan_weights",
    "d0",
    "d1",
    "divergence",
    "face_areas",
    "face_normals",
    "face_stiffness",
    "flat",
    "gaussian_curvature",
    "gradient",
    "gradient_matrix",
    "hat_gradients",
    "hodge0",
    "hodge1",
    "hodge2",
    "hodge_laplacian_1form",
    "rotate_field",
    "rotated_stiffness",
    "tangent_part",
    "vertex_areas",
    "whitney_mass",
    "whitney_sharp",
    "whitney_sharp_matrix",
]


def _corners(mesh: TriMesh) -> tuple[FloatArray, FloatArray, FloatArray]:
    v, f = mesh.vertices, mesh.faces
    return v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]


def _face_cross(mesh: TriMesh) -> FloatArray:
    x0, x1, x2 = _corners(mesh)
    return np.cross(x1 - x0, x2 - x0)


def face_areas(mesh: TriMesh) -> FloatArray:
    """Triangle areas ``A_r``, shape ``(m,)``, integrated.

    Parameters
    ----------
    mesh : TriMesh
    """
    return 0.5 * np.linalg.norm(_face_cross(mesh), axis=1)


def face_normals(mesh: TriMesh) -> FloatArray:
    """Unit outward normals ``N_r`` (right-hand rule on the face order), shape ``(m, 3)``.

    Parameters
    ----------
    mesh : TriMesh
    """
    c = _face_cross(mesh)
    return c / np.linalg.norm(c, axis=1, keepdims=True)


def vertex_areas(mesh: TriMesh) -> FloatArray:
    """Barycentric vertex areas ``w_i = Σ_{r∋i} A_r/3``, shape ``(n,)``, integrated.

    Parameters
    ----------
    mesh : TriMesh
    """
    a = np.repeat(face_areas(mesh) / 3.0, 3)
    return np.bincount(mesh.faces.ravel(), weights=a, minlength=mesh.n_vertices).astype(np.float64)


def hat_gradients(mesh: TriMesh, faces: slice | NDArray | None = None) -> FloatArray:
    """Gradients of the hat functions on each face, shape ``(m, 3, 3)``, pointwise.

    ``G[r, j]`` is ``∇γ_{faces[r, j]}`` on face ``r``: ``N_r × E_j / (2 A_r)`` with ``E_j`` the
    counter-clockwise edge opposite local vertex ``j``. The three gradients of a face sum to zero.
    ``faces`` restricts the computation to a slice or an index array of faces (for chunked
    assembly).

    Parameters
    ----------
    mesh : TriMesh
    faces : slice or array of int, optional
        Only these faces (default all).
    """
    return _hat_frame(mesh, faces)[0]


def _hat_frame(mesh: TriMesh, faces: slice | NDArray | None
               ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(hat gradients (m, 3, 3), unit normals (m, 3), areas (m,))`` of the selected faces."""
    v, f = mesh.vertices, mesh.faces if faces is None else mesh.faces[faces]
    x0, x1, x2 = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    c = np.cross(x1 - x0, x2 - x0)
    a2 = np.linalg.norm(c, axis=1, keepdims=True)  # 2 A_r
    n = c / a2
    e = np.stack([x2 - x1, x0 - x2, x1 - x0], axis=1)  # (m, 3 local edges, 3)
    return np.cross(n[:, None, :], e) / a2[:, :, None], n, a2[:, 0] / 2.0


def cotan_weights(mesh: TriMesh) -> FloatArray:
    """Per-edge cotan weights ``(cot α + cot β)/2`` (one term on boundary edges), shape ``(e,)``.

    Negative where the opposite angles sum to more than π (non-Delaunay edges).

    Parameters
    ----------
    mesh : TriMesh
    """
    x0, x1, x2 = _corners(mesh)
    corners = (x0, x1, x2)
    c = np.cross(x1 - x0, x2 - x0)
    a2 = np.linalg.norm(c, axis=1)
    cots = np.empty((mesh.n_faces, 3))
    for k in range(3):
        p = corners[k]
        u, w = corners[(k + 1) % 3] - p, corners[(k + 2) % 3] - p
        cots[:, k] = np.einsum("ij,ij->i", u, w) / a2  # cot of the angle at corner k
    tot = np.bincount(mesh.face_edges.ravel(), weights=cots.ravel(), minlength=mesh.n_edges)
    return 0.5 * tot.astype(np.float64)


def d0(mesh: TriMesh) -> sp.csr_matrix:
    """Exterior derivative on 0-forms, ``(e, n)``: ``(d0 f)_{ij} = f_j - f_i`` for edge ``i < j``.

    Parameters
    ----------
    mesh : TriMesh
    """
    e = mesh.edges
    ne = mesh.n_edges
    rows = np.repeat(np.arange(ne), 2)
    vals = np.tile([-1.0, 1.0], ne)
    return sp.csr_matrix((vals, (rows, e.ravel())), shape=(ne, mesh.n_vertices))


def d1(mesh: TriMesh) -> sp.csr_matrix:
    """Exterior derivative on 1-forms, ``(m, e)``: circulation around each face (CCW).

    ``d1 @ d0`` is exactly the zero matrix (integer entries, no round-off).

    Parameters
    ----------
    mesh : TriMesh
    """
    m = mesh.n_faces
    return sp.csr_matrix((mesh.face_edge_signs.ravel().astype(np.float64),
                          (np.repeat(np.arange(m), 3), mesh.face_edges.ravel())),
                         shape=(m, mesh.n_edges))


def hodge0(mesh: TriMesh) -> sp.dia_matrix:
    """``⋆0`` = the lumped (barycentric) mass matrix ``W``: diagonal of vertex areas, ``(n, n)``,
    integrated.

    Parameters
    ----------
    mesh : TriMesh
    """
    return sp.diags(vertex_areas(mesh))


def hodge1(mesh: TriMesh) -> sp.dia_matrix:
    """Diagonal ``⋆1`` = cotan weights, ``(e, e)``. Indefinite on meshes with non-Delaunay edges.

    Parameters
    ----------
    mesh : TriMesh
    """
    return sp.diags(cotan_weights(mesh))


def hodge2(mesh: TriMesh) -> sp.dia_matrix:
    """``⋆2`` = diagonal of inverse face areas ``1/A_r``, ``(m, m)``.

    Parameters
    ----------
    mesh : TriMesh
    """
    return sp.diags(1.0 / face_areas(mesh))


def cotan_laplacian(mesh: TriMesh) -> sp.csr_matrix:
    """Cotan stiffness matrix ``L = d0ᵀ ⋆1 d0``, ``(n, n)``, symmetric PSD up to obtuse weights.

    ``L_ij = -(cot α + cot β)/2`` for an edge ``ij``, rows sum to zero. Integrated; the pointwise
    Laplace–Beltrami is ``-W⁻¹ L``. It equals ``Σ_r A_r ∇γ_i·∇γ_j`` exactly (P1 Galerkin).

    Parameters
    ----------
    mesh : TriMesh
    """
    D = d0(mesh)
    return (D.T @ hodge1(mesh) @ D).tocsr()


def face_stiffness(mesh: TriMesh, faces: slice | NDArray | None = None, *,
                   rotate: bool = False) -> FloatArray:
    """Per-face corner forms ``S[r, a, b] = A_r ⟨∇γ_a, ∇γ_b⟩`` (the face's P1 stiffness, the
    cotan weights), shape ``(m, 3, 3)``, integrated over the face; with ``rotate``,
    ``A_r ⟨∇γ_a, N × ∇γ_b⟩ = ∫_r dγ_a ∧ dγ_b``, which is metric-free: ``-1/2`` for consecutive
    counter-clockwise corners ``(a, a+1)``, ``+1/2`` for ``(a+1, a)``, 0 on the diagonal (so it
    is exact, and sums cancel exactly).

    For piecewise-linear ``f, g`` the integral ``∫_r ⟨∇f, ∇g⟩`` (resp. ``⟨∇f, N × ∇g⟩``) is
    ``f_rᵀ S_r g_r`` with ``f_r`` the corner values. ``faces`` as in :func:`hat_gradients`.

    Parameters
    ----------
    mesh : TriMesh
    faces : slice or array of int, optional
        Only these faces (default all).
    rotate : bool, default: False
        The rotated form ``⟨∇γ_i, N × ∇γ_j⟩`` instead.
    """
    if rotate:
        m = mesh.n_faces if faces is None else mesh.faces[faces].shape[0]
        J = -0.5 * np.array([[0.0, 1.0, -1.0], [-1.0, 0.0, 1.0], [1.0, -1.0, 0.0]])
        return np.broadcast_to(J, (m, 3, 3)).copy()
    g, _, areas = _hat_frame(mesh, faces)  # g: (m, 3 corners, 3 components)
    return areas[:, None, None] * np.matmul(g, g.transpose(0, 2, 1))


def rotated_stiffness(mesh: TriMesh) -> sp.csr_matrix:
    """``K_ij = Σ_r A_r ⟨∇γ_i, N × ∇γ_j⟩ = ∫ dγ_i ∧ dγ_j``, ``(n, n)``, antisymmetric, integrated.

    ``fᵀ K g = ∫ ⟨∇f, N × ∇g⟩``. The two faces of an interior edge cancel exactly (Stokes; the
    face forms are ``±1/2``), so only boundary edges are stored: on a closed mesh ``K = 0``.

    Parameters
    ----------
    mesh : TriMesh
    """
    S = face_stiffness(mesh, rotate=True)
    f = mesh.faces
    rows = np.broadcast_to(f[:, :, None], S.shape)
    cols = np.broadcast_to(f[:, None, :], S.shape)
    n = mesh.n_vertices
    K = sp.csr_matrix((S.ravel(), (rows.ravel(), cols.ravel())), shape=(n, n))
    K.eliminate_zeros()
    return K


def gradient_matrix(mesh: TriMesh, *, rotate: bool = False) -> sp.csr_matrix:
    """Per-face gradient operator, ``(3m, n)``; row ``3r + c`` is component ``c`` on face ``r``.
    With ``rotate``, the rotated gradient ``N × ∇f`` instead.

    Parameters
    ----------
    mesh : TriMesh
    rotate : bool, default: False
        ``N × ∇`` instead of ``∇``.
    """
    g, normals, _ = _hat_frame(mesh, None)  # g: (m, 3 local, 3 comp)
    if rotate:
        g = np.cross(normals[:, None, :], g)
    m = mesh.n_faces
    rows = (3 * np.arange(m)[:, None, None] + np.arange(3)[None, None, :]).repeat(3, axis=1)
    cols = np.broadcast_to(mesh.faces[:, :, None], (m, 3, 3))
    return sp.csr_matrix((g.ravel(), (rows.ravel(), cols.ravel())), shape=(3 * m, mesh.n_vertices))


def gradient(mesh: TriMesh, f: ArrayLike) -> FloatArray:
    """Gradient of a piecewise-linear function, per face.

    Parameters
    ----------
    mesh : TriMesh
    f : array_like, shape (n,) or (n, k)
        Vertex values.

    Returns
    -------
    ndarray, shape (m, 3) or (m, 3, k)
        Pointwise gradient on each face, tangent to it.
    """
    fa = np.asarray(f, dtype=np.float64)
    g = hat_gradients(mesh)
    vals = fa[mesh.faces]  # (m, 3) or (m, 3, k)
    if fa.ndim == 1:
        return np.einsum("rjc,rj->rc", g, vals)
    return np.matmul(g.transpose(0, 2, 1), vals)  # (m, 3, k); matmul: ~10x einsum here


def divergence(mesh: TriMesh, field: ArrayLike) -> FloatArray:
    """Vertex divergence of a per-face field ``(m, 3)``, shape ``(n,)``, pointwise.

    ``div(V)_j = -(1/w_j) Σ_{r∋j} A_r ⟨∇γ_j, V_r⟩``: the negative adjoint of :func:`gradient` in
    the lumped inner products, so a field pointing outwards from a vertex has positive divergence.
    Summation by parts then holds exactly on every mesh (with or without boundary)::

        Σ_r A_r ⟨∇f, V⟩_r = -Σ_j w_j f_j div(V)_j.

    With this sign Lemma 4.3 reads ``Σ w (D_V f) = -Σ w f div(V)``. A stack of fields
    ``(k, m, 3)`` gives ``(k, n)``.

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
        Per-face vectors (pointwise).
    """
    V = np.asarray(field, dtype=np.float64)
    g = hat_gradients(mesh)
    a = face_areas(mesh)
    w = vertex_areas(mesh)
    out = np.empty((*V.shape[:-2], mesh.n_vertices))
    for idx in np.ndindex(V.shape[:-2]):
        contrib = a[:, None] * np.einsum("rjc,rc->rj", g, V[idx])
        out[idx] = -np.bincount(mesh.faces.ravel(), weights=contrib.ravel(),
                                minlength=mesh.n_vertices) / w
    return out


def rotate_field(mesh: TriMesh, field: ArrayLike) -> FloatArray:
    """Rotate a per-face field by +90° in each face: ``N_r × V_r``, shape ``(m, 3)``.

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
        Per-face vectors (pointwise).
    """
    return np.cross(face_normals(mesh), np.asarray(field, dtype=np.float64))


def tangent_part(mesh: TriMesh, field: ArrayLike) -> tuple[FloatArray, float]:
    """Project a per-face field onto the face planes.

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
        Per-face vectors.

    Returns
    -------
    projected : ndarray, shape (m, 3)
    relative_normal : float
        ``max_r |⟨V_r, N_r⟩| / max_r |V_r|`` before projection (0 for a tangent field).
    """
    V = np.asarray(field, dtype=np.float64)
    n = face_normals(mesh)
    dn = np.einsum("ij,ij->i", V, n)
    scale = float(np.abs(V).max()) if V.size else 0.0
    rel = float(np.abs(dn).max() / scale) if scale > 0 else 0.0
    return V - dn[:, None] * n, rel


def whitney_mass(mesh: TriMesh) -> sp.csr_matrix:
    """Galerkin mass matrix of Whitney 1-forms, ``(e, e)``, symmetric positive definite.

    ``(M1)_{ab} = ∫ W_a · W_b`` with ``W_{ij} = λ_i ∇λ_j - λ_j ∇λ_i``. Unlike the diagonal cotan
    ``⋆1`` it stays positive definite on meshes with obtuse angles; ``d0ᵀ M1 d0`` equals the
    cotan Laplacian exactly. Integrated.

    Parameters
    ----------
    mesh : TriMesh
    """
    g = hat_gradients(mesh)  # (m, 3, 3): grad lambda_k
    a = face_areas(mesh)
    gg = np.einsum("rac,rbc->rab", g, g)  # grad la . grad lb
    # ∫ λ_a λ_b = A (1 + δ_ab) / 12
    lam = (np.ones((3, 3)) + np.eye(3)) / 12.0
    # local edge k = (k+1, k+2)
    ends = [((k + 1) % 3, (k + 2) % 3) for k in range(3)]
    loc = np.empty((mesh.n_faces, 3, 3))
    for p, (i, j) in enumerate(ends):
        for q, (k, l) in enumerate(ends):
            loc[:, p, q] = (lam[i, k] * gg[:, j, l] - lam[i, l] * gg[:, j, k]
                            - lam[j, k] * gg[:, i, l] + lam[j, l] * gg[:, i, k])
    s = mesh.face_edge_signs.astype(np.float64)
    loc *= a[:, None, None] * s[:, :, None] * s[:, None, :]
    fe = mesh.face_edges
    rows = np.repeat(fe, 3, axis=1).ravel()
    cols = np.tile(fe, (1, 3)).ravel()
    return sp.csr_matrix((loc.ravel(), (rows, cols)), shape=(mesh.n_edges, mesh.n_edges))


def hodge_laplacian_1form(mesh: TriMesh, *, mass1: str = "whitney"
                          ) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Weak (symmetric) 1-form Hodge Laplacian and its mass: ``K x = λ M1 x``.

    ``K = M1 d0 ⋆0⁻¹ d0ᵀ M1 + d1ᵀ ⋆2 d1`` (δd + dδ), with natural boundary conditions.

    Parameters
    ----------
    mesh : TriMesh
    mass1 : {"whitney", "diagonal"}
        ``"whitney"`` (default) uses the Galerkin Whitney mass, positive definite on any mesh;
        ``"diagonal"`` uses the cotan ``⋆1`` of Fisher et al. 2007 (the paper's choice), which is
        indefinite on meshes with non-Delaunay edges: a ``ValueError`` is raised there.

    Returns
    -------
    K : csr_matrix, shape (e, e)
        Symmetric positive semi-definite, integrated.
    M1 : csr_matrix, shape (e, e)
        The 1-form mass, symmetric positive definite.

    Notes
    -----
    Every eigenvalue ``λ`` of the cotan Laplacian (``L φ = λ W φ``) is an eigenvalue of this
    pencil with eigenvector ``d0 φ``, exactly, for both choices of ``M1``.
    """
    if mass1 == "whitney":
        M1 = whitney_mass(mesh)
    elif mass1 == "diagonal":
        w = cotan_weights(mesh)
        if (w <= 0).any():
            raise ValueError(
                f"mass1='diagonal' needs positive cotan weights, but {(w <= 0).sum()} edges have "
                "non-positive ones (obtuse opposite angles); use mass1='whitney' (the default) or "
                "remesh to an (intrinsic) Delaunay triangulation.")
        M1 = sp.diags(w).tocsr()
    else:
        raise ValueError(f"mass1 must be 'whitney' or 'diagonal', got {mass1!r}.")
    D0, D1 = d0(mesh), d1(mesh)
    B = M1 @ D0
    K = B @ sp.diags(1.0 / vertex_areas(mesh)) @ B.T + D1.T @ hodge2(mesh) @ D1
    K = (0.5 * (K + K.T)).tocsr()
    return K, M1.tocsr()


def whitney_sharp_matrix(mesh: TriMesh) -> sp.csr_matrix:
    """Sparse ``(3m, e)`` map from a 1-form to its Whitney field at face barycenters.

    ``V_r = (1/3) Σ_{edges ij of r} ω_ij (∇λ_j - ∇λ_i)``; row ``3r + c`` holds component ``c``.

    Parameters
    ----------
    mesh : TriMesh
    """
    g = hat_gradients(mesh)  # (m, 3, 3)
    m = mesh.n_faces
    # local edge k runs CCW from local vertex k+1 to k+2; global orientation via sign
    vec = np.stack([g[:, (k + 2) % 3] - g[:, (k + 1) % 3] for k in range(3)], axis=1) / 3.0
    vec *= mesh.face_edge_signs[:, :, None]
    rows = 3 * np.arange(m)[:, None, None] + np.arange(3)[None, None, :]
    rows = np.broadcast_to(rows, (m, 3, 3))
    cols = np.broadcast_to(mesh.face_edges[:, :, None], (m, 3, 3))
    return sp.csr_matrix((vec.ravel(), (rows.ravel(), cols.ravel())), shape=(3 * m, mesh.n_edges))


def whitney_sharp(mesh: TriMesh, omega: ArrayLike) -> FloatArray:
    """Per-face field of a 1-form (Whitney, at the barycenter).

    Parameters
    ----------
    mesh : TriMesh
    omega : array_like, shape (e,) or (e, k)

    Returns
    -------
    ndarray, shape (m, 3) or (m, 3, k), pointwise, tangent to the faces.
    """
    w = np.asarray(omega, dtype=np.float64)
    out = whitney_sharp_matrix(mesh) @ w
    return out.reshape((mesh.n_faces, 3, *w.shape[1:]))


def flat(mesh: TriMesh, field: ArrayLike) -> FloatArray:
    """1-form of a per-face field: ``ω_ij = ⟨V, x_j - x_i⟩`` averaged over the edge's faces.

    Returns shape ``(e,)``; integrated along edges. ``whitney_sharp(flat(V)) == V`` exactly for a
    field that is the restriction of one constant vector in the plane of a flat mesh, and face by
    face for a single-face mesh.

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
        Per-face vectors (pointwise).
    """
    V = np.asarray(field, dtype=np.float64)
    e = mesh.edges
    vec = mesh.vertices[e[:, 1]] - mesh.vertices[e[:, 0]]
    ef = mesh.edge_faces
    acc = np.zeros(mesh.n_edges)
    cnt = np.zeros(mesh.n_edges)
    for col in range(2):
        ok = ef[:, col] >= 0
        acc[ok] += np.einsum("ij,ij->i", V[ef[ok, col]], vec[ok])
        cnt[ok] += 1
    return acc / cnt


def angle_defects(mesh: TriMesh) -> FloatArray:
    """Integrated Gaussian curvature per vertex, shape (n,): ``2π - Σ angles`` (``π - Σ angles``
    at boundary vertices). On a closed mesh they sum to ``2π χ`` (Gauss–Bonnet, exactly).

    Parameters
    ----------
    mesh : TriMesh
    """
    v, f = mesh.vertices, mesh.faces
    ang = np.empty(f.shape)
    for k in range(3):
        u = v[f[:, (k + 1) % 3]] - v[f[:, k]]
        w = v[f[:, (k + 2) % 3]] - v[f[:, k]]
        cosv = np.einsum("ij,ij->i", u, w) / (np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1))
        ang[:, k] = np.arccos(np.clip(cosv, -1, 1))
    total = np.bincount(f.ravel(), weights=ang.ravel(), minlength=mesh.n_vertices)
    full = np.full(mesh.n_vertices, 2 * math.pi)
    if mesh.boundary_edges.size:
        full[np.unique(mesh.edges[mesh.boundary_edges])] = math.pi
    return full - total


def gaussian_curvature(mesh: TriMesh) -> FloatArray:
    """Pointwise Gaussian curvature per vertex, shape (n,): :func:`angle_defects` over the
    barycentric vertex areas.

    Parameters
    ----------
    mesh : TriMesh
    """
    return angle_defects(mesh) / vertex_areas(mesh)
