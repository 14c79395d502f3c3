"""The discrete Helmholtz–Hodge decomposition of a per-face field (Polthier & Preuss 2003):
``V = ∇u + N × ∇v + h``.

- ``u`` is piecewise linear (conforming, values at the vertices): ``∇u`` is the L2 projection
  of ``V`` on the gradients;
- ``v`` is piecewise linear non-conforming (Crouzeix–Raviart: values at the edge midpoints,
  continuous there only): ``N × ∇v`` is the L2 projection of ``V`` on the rotated gradients;
- ``h`` is the rest.

On a closed mesh the three parts are L2-orthogonal for *any* ``u`` and ``v`` of these spaces
(summed over faces, ``∫⟨∇u, N × ∇v⟩`` telescopes into edge terms that cancel: ``u`` is
continuous along an edge and ``v`` at its midpoint), and the per-face fields of a closed
genus-g surface have dimension ``(n - 1) + (|E| - 1) + 2g``, so ``h`` lies in a space of
dimension exactly 2g: the discrete harmonic fields (zero on a sphere, two on a torus).

Boundary conditions (meshes with boundary): ``u`` is free (natural, Neumann) and ``v`` is 0 at
the boundary edges' midpoints (Dirichlet), which keeps the parts orthogonal; ``h`` is then
divergence- and curl-free with no flux through the boundary (``V - ∇u`` is orthogonal to every
gradient), in a space of dimension ``2g + b - 1`` per component with ``b`` boundary loops (a
disk: 0, an annulus: 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray

from . import dec, lanczos
from ._types import FloatArray, IntArray
from .fvf import as_face_field
from .mesh import TriMesh

__all__ = ["HodgeDecomposition", "cr_gradient_matrix", "hodge_decomposition"]


@dataclass(frozen=True)
class HodgeDecomposition:
    """``V = gradient + cogradient + harmonic``, all per face, pointwise, shape (m, 3).

    Attributes
    ----------
    u : ndarray, shape (n,)
        The potential at the vertices (piecewise linear), mean 0 on each component.
    v : ndarray, shape (e,)
        The co-potential at the edge midpoints (Crouzeix–Raviart), mean 0 on each closed
        component, 0 at boundary edges.
    gradient, cogradient, harmonic : ndarray, shape (m, 3)
        ``∇u``, ``N × ∇v`` and the rest.
    """

    u: FloatArray
    v: FloatArray
    gradient: FloatArray
    cogradient: FloatArray
    harmonic: FloatArray

    def v_at_vertices(self, mesh: TriMesh) -> FloatArray:
        """``v`` at the vertices, shape (n,): the mean of its values at the midpoints of the
        vertex's edges (for display: ``v`` itself lives on the edges).

        Parameters
        ----------
        mesh : TriMesh
            The mesh the decomposition was computed on.
        """
        e = mesh.edges
        total = np.bincount(e.ravel(), weights=np.repeat(self.v, 2), minlength=mesh.n_vertices)
        count = np.bincount(e.ravel(), minlength=mesh.n_vertices)
        return total / np.maximum(count, 1)


def cr_gradient_matrix(mesh: TriMesh, *, rotate: bool = False) -> sp.csr_matrix:
    """Per-face gradient of Crouzeix–Raviart functions, ``(3m, e)``; row ``3r + c`` is component
    ``c`` on face ``r``. With ``rotate``, ``N × ∇`` instead.

    The basis function of edge ``k`` of a face (opposite its vertex ``k``) is ``1 - 2 λ_k``
    there, so its gradient is ``-2 ∇λ_k``.

    Parameters
    ----------
    mesh : TriMesh
    rotate : bool, default: False
    """
    g, normals, _ = dec._hat_frame(mesh, None)  # (m, 3 local, 3 comp)
    g = -2.0 * g
    if rotate:
        g = np.cross(normals[:, None, :], g)
    m = mesh.n_faces
    rows = (3 * np.arange(m)[:, None, None] + np.arange(3)[None, None, :]).repeat(3, axis=1)
    cols = np.broadcast_to(mesh.face_edges[:, :, None], (m, 3, 3))
    return sp.csr_matrix((g.ravel(), (rows.ravel(), cols.ravel())), shape=(3 * m, mesh.n_edges))


def _solve_fixed(K: sp.spmatrix, rhs: FloatArray, fixed: IntArray) -> FloatArray:
    """``K x = rhs`` with ``x = 0`` at ``fixed`` (K symmetric positive definite on the rest)."""
    n = K.shape[0]
    keep = np.ones(n, dtype=bool)
    keep[fixed] = False
    x = np.zeros(n)
    if keep.any():
        Kk = sp.csc_matrix(K)[keep][:, keep]
        b = np.ascontiguousarray(rhs[keep])
        try:
            x[keep] = lanczos.factorize_spd(Kk)[0](b)
        except ValueError:  # not positive definite to the factorization's eyes: LU
            x[keep] = spla.splu(sp.csc_matrix(Kk)).solve(b)
    return x


def _demean(x: FloatArray, labels: IntArray, free: NDArray[np.bool_] | None = None) -> FloatArray:
    """``x`` minus its mean on each label (over ``free`` entries only)."""
    free = np.ones(x.size, dtype=bool) if free is None else free
    k = int(labels.max()) + 1
    s = np.bincount(labels[free], weights=x[free], minlength=k)
    c = np.bincount(labels[free], minlength=k)
    out = x.copy()
    out[free] -= (s / np.maximum(c, 1))[labels[free]]
    return out


def hodge_decomposition(mesh: TriMesh, field: ArrayLike) -> HodgeDecomposition:
    """The Helmholtz–Hodge decomposition of a per-face field (see the module docstring).

    Two sparse symmetric solves: the cotan Laplacian for ``u`` (held at one vertex per
    component) and the Crouzeix–Raviart stiffness matrix for ``v`` (held at the boundary edges
    and at one edge per closed component).

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
        Per-face field (pointwise; projected on the faces).

    Returns
    -------
    HodgeDecomposition
    """
    V = as_face_field(mesh, field)
    area3 = np.repeat(dec.face_areas(mesh), 3)
    AV = area3 * V.ravel()
    G = dec.gradient_matrix(mesh)
    comp_v = mesh.vertex_components
    _, ground_v = np.unique(comp_v, return_index=True)
    u = _solve_fixed((G.T @ sp.diags(area3) @ G).tocsr(), G.T @ AV, ground_v)
    u = _demean(u, comp_v)
    C = cr_gradient_matrix(mesh, rotate=True)
    ef = mesh.edge_faces
    comp_e = mesh.face_components[ef.max(axis=1)]
    boundary = mesh.boundary_edges
    closed = np.setdiff1d(np.arange(mesh.n_components), comp_e[boundary])
    ground_e = np.array([np.flatnonzero(comp_e == c)[0] for c in closed], dtype=np.int64)
    fixed = np.union1d(boundary, ground_e).astype(np.int64)
    v = _solve_fixed((C.T @ sp.diags(area3) @ C).tocsr(), C.T @ AV, fixed)
    free = np.ones(mesh.n_edges, dtype=bool)
    free[boundary] = False
    on_closed = np.isin(comp_e, closed)
    v = np.where(on_closed, _demean(v, comp_e, free & on_closed), v)
    grad = (G @ u).reshape(-1, 3)
    cograd = (C @ v).reshape(-1, 3)
    return HodgeDecomposition(u, v, grad, cograd, V - grad - cograd)
