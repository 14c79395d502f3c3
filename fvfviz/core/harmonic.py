"""Harmonic 1-forms: ``d1 h = 0`` and ``d0ᵀ M1 h = 0`` (closed and co-closed), the part of a
vector field that is neither a gradient nor a rotated gradient (``2g`` of them on a closed surface
of genus g).
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray
from scipy.sparse.csgraph import breadth_first_order, connected_components

from . import dec, lanczos
from ._types import FloatArray
from .eigsolve import canonical_signs, orthonormalize
from .lb_basis import LBBasis
from .mesh import TriMesh

__all__ = ["harmonic_forms", "spanning_forest"]

log = logging.getLogger(__name__)


def _solve_grounded(mesh: TriMesh, A: sp.spmatrix, rhs: FloatArray) -> FloatArray:
    """Solve ``A x = rhs`` for a Laplacian-like ``A`` whose kernel is the constants per component.

    One vertex per component is held at 0; ``rhs`` must sum to zero on each component. Sparse
    Cholesky (:func:`~fvfviz.core.lanczos.factorize_spd`), LU if that fails.
    """
    comp = mesh.vertex_components
    _, ground = np.unique(comp, return_index=True)
    keep = np.ones(mesh.n_vertices, dtype=bool)
    keep[ground] = False
    Ak = A.tocsr()[keep][:, keep].tocsc()
    x = np.zeros((mesh.n_vertices, *rhs.shape[1:]))
    if keep.any():
        b = np.ascontiguousarray(rhs[keep])
        try:  # a P1 stiffness matrix held at one vertex per component is positive definite
            x[keep] = lanczos.factorize_spd(Ak)[0](b)
        except ValueError:
            x[keep] = spla.splu(Ak).solve(b)
    return x


#: Relative residual ``‖b - L x‖ / ‖b‖`` at which the preconditioned CG of
#: :func:`_solve_poisson_reusing` stops (a direct solve reaches ~1e-15), and its iteration cap.
POISSON_RTOL = 1e-13
POISSON_MAXITER = 60


def _solve_poisson_reusing(L: sp.spmatrix, rhs: FloatArray, lb: LBBasis) -> FloatArray | None:
    """Solve ``L x = rhs`` (``rhs`` (n, q) summing to zero on each component) with what the
    LB eigen-solve left: ``x`` is unique up to constants per component.

    Conjugate gradients preconditioned by ``(L - σW)⁻¹`` (:attr:`LBBasis.shifted_solve`), which
    shares its eigenvectors with ``L``: the preconditioned operator has the eigenvalues
    ``λ / (λ - σ)``. The start ``Σ φ_j φ_jᵀ rhs / λ_j`` over the nonzero eigenpairs of ``lb``
    leaves a residual in the eigenspaces beyond ``lb`` (up to the eigenpairs' accuracy), where
    ``λ ≫ |σ|``: a few iterations reach :data:`POISSON_RTOL`. Returns None if they do not
    (the caller then factorizes)."""
    solve = lb.shifted_solve
    if solve is None:
        return None
    j0 = int(np.searchsorted(lb.evals, 0.0, side="right"))  # the zero eigenvalues come first
    Phi = lb.evecs[:, j0:]
    x = Phi @ ((Phi.T @ rhs) / lb.evals[j0:, None])
    r = rhs - L @ x
    target = POISSON_RTOL * np.linalg.norm(rhs, axis=0)
    z = solve(r)
    p = z.copy()
    rz = np.einsum("ij,ij->j", r, z)
    for it in range(POISSON_MAXITER + 1):  # the residual is tested after the last step too
        if np.all(np.linalg.norm(r, axis=0) <= target):
            log.debug("harmonic forms: Poisson solve by PCG in %d iterations", it)
            return x
        if it == POISSON_MAXITER:
            break
        Lp = L @ p
        pLp = np.einsum("ij,ij->j", p, Lp)
        alpha = np.divide(rz, pLp, out=np.zeros_like(rz), where=pLp > 0)
        x += alpha * p
        r -= alpha * Lp
        z = solve(r)
        rz_new = np.einsum("ij,ij->j", r, z)
        beta = np.divide(rz_new, rz, out=np.zeros_like(rz), where=rz > 0)
        p = z + beta * p
        rz = rz_new
    return None


def spanning_forest(n_nodes: int, a: NDArray, b: NDArray) -> NDArray[np.bool_]:
    """Mask of the edges ``(a[k], b[k])`` that form a breadth-first spanning forest (one tree per
    connected component, rooted at its smallest node; deterministic).

    Repeated pairs and loops ``a[k] == b[k]`` are allowed (the dual graph of a mesh links a face
    with two boundary edges twice to the outside); at most one edge of a repeated pair is in the
    forest, the first.

    Parameters
    ----------
    n_nodes : int
    a, b : array of int, shape (k,)
        The ends of each edge.
    """
    k = a.size
    mask = np.zeros(k, dtype=bool)
    if k == 0:
        return mask
    lo, hi = np.minimum(a, b).astype(np.int64), np.maximum(a, b).astype(np.int64)
    _, first = np.unique(lo * n_nodes + hi, return_index=True)
    first = first[lo[first] != hi[first]]
    # edge index + 1 as the entry (exact in float64), each pair once, both directions
    g = sp.csr_matrix((first + 1.0, (lo[first], hi[first])), shape=(n_nodes, n_nodes))
    g = (g + g.T).tocsr()
    _, labels = connected_components(g, directed=False)
    _, roots = np.unique(labels, return_index=True)
    sizes = np.bincount(labels)
    for root in roots[sizes[labels[roots]] > 1]:
        order, pred = breadth_first_order(g, int(root), directed=False, return_predecessors=True)
        child = order[1:]
        ids = np.asarray(g[pred[child], child]).ravel().astype(np.int64) - 1
        mask[ids] = True
    return mask


def harmonic_forms(mesh: TriMesh, *, lb: LBBasis | None = None) -> FloatArray:
    """A basis of the harmonic 1-forms: ``d1 h = 0`` and ``d0ᵀ M1 h = 0`` (Whitney mass).

    Built from tree–cotree cohomology generators (Erickson–Whittlesey), made co-closed by one
    Poisson solve, then ``M1``-orthonormalized. On a closed component of genus g there are 2g of
    them; a component with b > 0 boundary loops has 2g + b - 1 (fields tangent to the boundary).

    Parameters
    ----------
    mesh : TriMesh
    lb : LBBasis, optional
        Eigenpairs of this mesh with a :attr:`~LBBasis.shifted_solve`: the Poisson solve then
        reuses that factor (preconditioned CG) instead of factorizing the Laplacian again.

    Returns
    -------
    ndarray, shape (e, betti1)
        Edge values (integrated along edges), ``hᵀ M1 h = I``.
    """
    nb = mesh.betti1
    ne = mesh.n_edges
    if nb == 0:
        return np.zeros((ne, 0))
    e = mesh.edges
    tree = spanning_forest(mesh.n_vertices, e[:, 0], e[:, 1])
    # dual graph over non-tree edges; boundary edges link their face to a virtual node m
    m = mesh.n_faces
    ef = mesh.edge_faces
    other = ~tree
    fa = np.where(ef[:, 0] >= 0, ef[:, 0], ef[:, 1])
    fb = np.where((ef >= 0).all(axis=1), ef[:, 1], m)
    cand = np.flatnonzero(other)
    cot_mask = spanning_forest(m + 1, fa[cand], fb[cand])
    cotree = cand[cot_mask]
    gens = cand[~cot_mask]
    if gens.size != nb:
        raise RuntimeError(f"tree-cotree found {gens.size} generators, expected betti1 = {nb}.")
    D1 = dec.d1(mesh).tocsc()
    # drop one face equation per closed component (its equations are dependent)
    closed = np.flatnonzero(mesh.boundary_counts == 0)
    _, first_face = np.unique(mesh.face_components, return_index=True)
    rows = np.ones(m, dtype=bool)
    rows[first_face[closed]] = False
    A = D1[:, cotree].tocsr()[rows].tocsc()
    rhs = -D1[:, gens].toarray()[rows]
    x = spla.splu(A).solve(rhs) if cotree.size else np.zeros((0, nb))
    c = np.zeros((ne, nb))
    c[gens, np.arange(nb)] = 1.0
    c[cotree] = x
    M1 = dec.whitney_mass(mesh)
    D0 = dec.d0(mesh)
    L = dec.cotan_laplacian(mesh)
    rhs = D0.T @ (M1 @ c)
    alpha = (_solve_poisson_reusing(L, rhs, lb) if lb is not None and lb.mesh_key == mesh.key
             else None)
    if alpha is None:
        alpha = _solve_grounded(mesh, L, rhs)
    h = c - D0 @ alpha
    # M1-orthonormalize (Cholesky of the Gram matrix keeps the generator order)
    return canonical_signs(orthonormalize(h.T, h.T @ (M1 @ h)).T)
