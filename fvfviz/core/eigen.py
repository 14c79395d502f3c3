"""Eigenbases: Laplace–Beltrami eigenfunctions and bases of tangent vector fields.

Two vector-field bases are available (DESIGN.md §2):

``"hodge"``
    The paper's basis: the smallest eigen-1-forms of the Hodge Laplacian
    (:func:`~fvfviz.core.dec.hodge_laplacian_1form`, Whitney mass), turned into per-face vectors
    by the Whitney sharp. Needs an eigenproblem of the size of the edge count.
``"gradient"``
    ``{∇φ_i/√λ_i, N×∇φ_i/√λ_i}`` from the Laplace–Beltrami eigenfunctions plus the harmonic fields
    (tree–cotree cohomology generators made co-closed). On a closed surface these are, in the
    smooth limit, exactly the Hodge eigenfields, with the same eigenvalues; the eigenproblem is of
    vertex size, so it is several times faster. On a closed mesh the basis is orthonormal in the
    face-area inner product ``Σ_r A_r ⟨u_r, v_r⟩`` exactly (up to round-off).

Both bases are ordered by eigenvalue, the harmonic fields (eigenvalue 0) first.

Results are frozen dataclasses holding read-only arrays plus the mesh's :attr:`TriMesh.key` and the
parameters, so they can be cached and compared; ``save``/``load`` round-trip them through ``.npz``.
"""

from __future__ import annotations

import hashlib
import logging
import math
import warnings
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray
from scipy.sparse.csgraph import minimum_spanning_tree

from . import dec, lanczos
from .mesh import TriMesh, readonly

__all__ = [
    "EigenSolverError",
    "GradientRecipe",
    "LBBasis",
    "SplitEigenspaceWarning",
    "VectorFieldBasis",
    "canonical_signs",
    "harmonic_forms",
    "laplacian_eigenbasis",
    "max_basis_fields",
    "smallest_eigenpairs",
    "vector_field_basis",
]

log = logging.getLogger(__name__)
FloatArray = NDArray[np.float64]

#: Below this many unknowns the dense generalized eigensolver is used.
DENSE_LIMIT = 600
#: Relative residual above which an eigenpair is rejected.
RESIDUAL_TOL = 1e-6


class EigenSolverError(RuntimeError):
    """The sparse eigensolver did not converge or returned inaccurate eigenpairs."""


class SplitEigenspaceWarning(UserWarning):
    """A basis was truncated inside a (nearly) degenerate eigenspace."""


#: Relative gap below which λ_k and λ_{k+1} count as one eigenspace.
DEGENERATE_RTOL = 1e-4


def canonical_signs(vecs: FloatArray) -> FloatArray:
    """Flip each column so that its entry of largest magnitude is positive (first on ties)."""
    idx = np.argmax(np.abs(vecs), axis=0)
    s = np.sign(vecs[idx, np.arange(vecs.shape[1])])
    s[s == 0] = 1.0
    return vecs * s


def _orthonormalize(X: FloatArray, G: FloatArray) -> FloatArray:
    """Rows of ``X`` (shape (k, d)) made orthonormal, given their Gram matrix ``G`` (k, k) in the
    wanted inner product; Cholesky, so the order is kept as in Gram–Schmidt."""
    R = np.linalg.cholesky(0.5 * (G + G.T)).T
    return sla.solve_triangular(R, X, trans="T")


def _start_vector(n: int) -> FloatArray:
    """Fixed starting vector for Krylov solvers (deterministic, not a constant)."""
    return np.random.default_rng(20130701).standard_normal(n)


def _is_diagonal(M: sp.spmatrix) -> bool:
    Mc = sp.coo_matrix(M)
    return bool(np.all(Mc.row == Mc.col))


def smallest_eigenpairs(A: sp.spmatrix, M: sp.spmatrix, k: int, *, sigma: float,
                        what: str = "eigenpairs", end_at_gap: bool = False,
                        progress: lanczos.Progress | None = None
                        ) -> tuple[FloatArray, FloatArray]:
    """The ``k`` smallest eigenpairs of the symmetric pencil ``A x = λ M x``.

    The method depends on the problem: dense ``eigh`` up to :data:`DENSE_LIMIT` unknowns;
    shift-invert block Lanczos on one sparse Cholesky factor (:mod:`fvfviz.core.lanczos`) when
    ``M`` is diagonal (the LB problems, lumped mass); otherwise ARPACK (``eigsh``) with the same
    factor as its inverse operator (the Hodge problems, Whitney mass).

    Parameters
    ----------
    A, M : sparse, shape (n, n)
        Symmetric; ``A`` positive semi-definite, ``M`` positive definite.
    k : int
        Number of eigenpairs, ``1 <= k <= n``.
    sigma : float
        Negative shift for shift-invert (``A - σM`` must be positive definite).
    what : str
        Name used in error messages.
    end_at_gap : bool
        Return fewer than ``k`` pairs (down to ``k/2``) rather than cut a degenerate eigenspace.
        Otherwise such a cut raises a :class:`SplitEigenspaceWarning`.
    progress : callable, optional
        ``progress(converged, wanted)`` as the pairs converge (block Lanczos: after each
        restart; dense and ARPACK solves: once, at the end).

    Returns
    -------
    evals : ndarray, shape (k,) (or fewer with ``end_at_gap``), ascending
    evecs : ndarray, shape (n, k), ``M``-orthonormal, canonical signs.

    Raises
    ------
    EigenSolverError
        On non-convergence or when a residual ``‖Ax - λMx‖ / ‖(A - σM)x‖`` exceeds
        :data:`RESIDUAL_TOL`. There is no silent fallback to another method.
    """
    evals, evecs, _ = _eigenpairs_and_factor(A, M, k, sigma=sigma, what=what,
                                             end_at_gap=end_at_gap, progress=progress)
    return evals, evecs


def _eigenpairs_and_factor(A: sp.spmatrix, M: sp.spmatrix, k: int, *, sigma: float, what: str,
                           end_at_gap: bool, progress: lanczos.Progress | None = None
                           ) -> tuple[FloatArray, FloatArray, lanczos.Solve | None]:
    """:func:`smallest_eigenpairs`, and the solver of ``A - σM`` it factorized (None when the
    problem was small enough for dense ``eigh``)."""
    n = A.shape[0]
    if not 1 <= k <= n:
        raise ValueError(f"cannot compute {k} {what} of a problem of size {n}; ask for 1..{n}.")
    if not sigma < 0:
        raise ValueError(f"sigma must be negative (A - σM is factorized as positive definite), "
                         f"got {sigma}; use eigen.shift(mesh).")
    # Single-vector Lanczos can miss copies of a multiple eigenvalue near the end of the wanted
    # range (seen on icospheres: one of five at ℓ = 6); a buffer of extra pairs prevents that and
    # tells us λ_{k+1}, so a cut inside an eigenspace can be reported.
    kk = min(n, k + max(16, k // 10))
    diagonal = _is_diagonal(M)
    solve: lanczos.Solve | None = None
    if n <= DENSE_LIMIT or kk >= n - 1:
        evals, evecs = sla.eigh(A.toarray(), M.toarray())
        evals, evecs = evals[:kk], evecs[:, :kk]
    elif diagonal and lanczos.basis_size(kk) + lanczos.BLOCK < n:
        solve, backend = lanczos.factorize_spd(sp.csc_matrix(A) - sigma * sp.diags(M.diagonal()))
        try:
            evals, evecs, info = lanczos.smallest_eigenpairs_diagonal_mass(
                A, M.diagonal(), kk, sigma=sigma, k_accurate=k, solve=solve, progress=progress)
        except lanczos.LanczosNoConvergence as exc:
            raise EigenSolverError(f"the eigensolver did not converge for {k} {what} (size {n}): "
                                   f"{exc}. Try fewer {what} or repair the mesh.") from exc
        log.debug("%s: %d pairs by block Lanczos (%s), %d solves", what, kk, backend,
                  info["solves"])
    else:
        solve, _ = lanczos.factorize_spd(sp.csc_matrix(A) - sigma * sp.csc_matrix(M))
        op_inv = spla.LinearOperator((n, n), matvec=solve, dtype=np.float64)
        try:
            evals, evecs = spla.eigsh(A.tocsc(), k=kk, M=M.tocsc(), sigma=sigma, which="LM",
                                      OPinv=op_inv, v0=_start_vector(n), tol=0.0,
                                      maxiter=max(1000, 20 * kk))
        except spla.ArpackNoConvergence as exc:
            raise EigenSolverError(
                f"the eigensolver did not converge for {k} {what} (size {n}); "
                f"{len(exc.eigenvalues)} converged. Try fewer {what} or repair the mesh.") from exc
        order = np.argsort(evals)
        evals, evecs = evals[order], evecs[:, order]
    if progress is not None and not (diagonal and solve is not None):
        progress(kk, kk)  # dense and ARPACK solves report once; block Lanczos along the way

    def split(j: int) -> bool:
        lo, hi = evals[j - 1], evals[j]
        return bool(hi - lo <= DEGENERATE_RTOL * max(abs(hi), abs(lo), 1e-300))

    if kk > k and split(k):
        j = k
        while end_at_gap and j > max(1, k // 2) and split(j):
            j -= 1
        if end_at_gap and not split(j):
            k = j
        else:
            warnings.warn(
                f"{what}: the basis of {k} is cut inside a (nearly) degenerate eigenspace "
                f"(λ_{k} = {evals[k - 1]:.6g}, λ_{k + 1} = {evals[k]:.6g}): which vectors of that "
                "eigenspace are kept is the solver's choice, and products of truncated operators "
                "lose accuracy. Choose a size that ends at a gap.", SplitEigenspaceWarning,
                stacklevel=3)
    evals, evecs = evals[:k], evecs[:, :k]
    # M-orthonormalize (eigsh returns M-orthonormal vectors up to round-off; dense eigh exactly)
    evecs = canonical_signs(evecs)
    rel = _relative_residuals(A, M.diagonal() if diagonal else M, evals, evecs, sigma)
    if not np.all(np.isfinite(rel)) or rel.max() > RESIDUAL_TOL:
        raise EigenSolverError(
            f"inaccurate {what}: max relative residual {np.nanmax(rel):.2e} > {RESIDUAL_TOL:.0e} "
            f"(size {n}, k {k}); the mesh may be badly conditioned: try mesh.fvf_repair().")
    return evals, evecs, solve


def _relative_residuals(A: sp.spmatrix, M: sp.spmatrix | FloatArray, evals: FloatArray,
                        evecs: FloatArray, sigma: float, *, rows: int = 8192) -> FloatArray:
    """``‖A x - λ M x‖ / ‖(A - σM) x‖`` per eigenpair, shape (k,); ``M`` sparse or its diagonal
    (``dia @ dense`` is slow). Computed by blocks of rows of the (row-major) ``evecs``:
    temporaries of the full ``n × k`` size cost more in page faults than the products do."""
    A = sp.csr_matrix(A)
    diag = isinstance(M, np.ndarray)
    Mc = M if diag else sp.csr_matrix(M)
    num = np.zeros(evals.shape[0])
    den = np.zeros(evals.shape[0])
    for r0 in range(0, evecs.shape[0], rows):
        sl = slice(r0, r0 + rows)
        AX = A[sl] @ evecs
        MX = Mc[sl, None] * evecs[sl] if diag else Mc[sl] @ evecs
        R = AX - MX * evals
        num += np.einsum("ij,ij->j", R, R)
        R = AX - sigma * MX
        den += np.einsum("ij,ij->j", R, R)
    return np.sqrt(num / den)


def shift(mesh: TriMesh) -> float:
    """The shift-invert shift for the mesh's eigenproblems: ``-4π / area``, minus the ``λ_1 / 2``
    of a sphere of the same area.

    Of the order of the first eigenvalues, so the null space (``θ = 1 / (0 - σ)``) does not
    dominate the shifted-inverted spectrum and Ritz residuals can reach ~1e-14 relative; the
    convergence of the higher eigenvalues barely depends on it."""
    return -4.0 * math.pi / float(dec.face_areas(mesh).sum())


@dataclass(frozen=True, eq=False)
class LBBasis:
    """Laplace–Beltrami eigenpairs ``L φ = λ W φ`` (cotan stiffness, barycentric mass).

    Attributes
    ----------
    evals : ndarray, shape (k,)
        Ascending eigenvalues (of the pointwise operator ``-Δ``; ≥ 0).
    evecs : ndarray, shape (n, k)
        Eigenfunctions as vertex values, ``W``-orthonormal: ``evecsᵀ W evecs = I``.
    mass : ndarray, shape (n,)
        Barycentric vertex areas ``w`` (integrated).
    mesh_key : str
        :attr:`TriMesh.key` of the mesh they were computed on.
    shifted_solve : callable or None
        ``B ↦ (L - σW)⁻¹ B`` (``B`` of shape (n,) or (n, b), ``σ =`` :func:`shift`): the sparse
        Cholesky factor of the eigen-solve, kept only when asked for
        (``laplacian_eigenbasis(..., keep_factor=True)``) so that :func:`harmonic_forms` can
        reuse it; it can take about 100 MB at 200k vertices. Not saved;
        :meth:`without_factor` drops it.
    """

    evals: FloatArray
    evecs: FloatArray
    mass: FloatArray
    mesh_key: str
    shifted_solve: lanczos.Solve | None = field(default=None, repr=False)

    @property
    def size(self) -> int:
        return int(self.evals.shape[0])

    def project(self, f: NDArray) -> FloatArray:
        """Spectral coefficients ``Bᵀ W f`` of vertex values ``f`` (shape (n,) or (n, j))."""
        f = np.asarray(f, dtype=np.float64)
        w = self.mass if f.ndim == 1 else self.mass[:, None]
        return self.evecs.T @ (w * f)

    def reconstruct(self, c: NDArray) -> FloatArray:
        """Vertex values ``B c`` of spectral coefficients ``c`` (shape (k,) or (k, j))."""
        return self.evecs @ np.asarray(c, dtype=np.float64)

    def truncate(self, k: int) -> LBBasis:
        """The first ``k`` eigenpairs."""
        if not 1 <= k <= self.size:
            raise ValueError(f"cannot truncate a basis of {self.size} functions to {k}.")
        return LBBasis(readonly(self.evals[:k]), readonly(self.evecs[:, :k]), self.mass, self.mesh_key,
                       self.shifted_solve)

    def without_factor(self) -> LBBasis:
        """The same eigenpairs without :attr:`shifted_solve` (so its memory can be freed)."""
        return self if self.shifted_solve is None else replace(self, shifted_solve=None)

    def save(self, path: str | Path | BinaryIO) -> None:
        """Write to a ``.npz`` file or an open binary file (arrays ``evals``, ``evecs``,
        ``mass``, ``mesh_key``)."""
        np.savez(path, evals=self.evals, evecs=self.evecs, mass=self.mass,
                 mesh_key=np.asarray(self.mesh_key))

    @classmethod
    def load(cls, path: str | Path) -> LBBasis:
        with np.load(path) as z:
            return cls(readonly(z["evals"]), readonly(z["evecs"]), readonly(z["mass"]), str(z["mesh_key"]))


def laplacian_eigenbasis(mesh: TriMesh, n_functions: int, *, end_at_gap: bool = False,
                         keep_factor: bool = False,
                         progress: lanczos.Progress | None = None) -> LBBasis:
    """The first ``n_functions`` Laplace–Beltrami eigenpairs (Neumann on boundaries).

    Deterministic: a fixed starting vector and canonical signs (the entry of largest magnitude of
    each eigenvector is positive). Inside a degenerate eigenspace (e.g. the 2ℓ+1 spherical
    harmonics) the particular basis is whatever the solver returns; truncate at complete
    eigenspaces when that matters.

    Parameters
    ----------
    mesh : TriMesh
    n_functions : int
        ``N_f``, between 1 and the number of vertices.
    end_at_gap : bool
        Return fewer functions (down to half) rather than cut an eigenspace; see
        :func:`smallest_eigenpairs`.
    keep_factor : bool
        Keep the solver of the shifted problem in :attr:`LBBasis.shifted_solve` (for
        :func:`vector_field_basis` / :func:`harmonic_forms` right after; drop it with
        :meth:`LBBasis.without_factor` once done). Small problems solved densely have none.
    progress : callable, optional
        ``progress(converged, wanted)``, see :func:`smallest_eigenpairs`.

    Returns
    -------
    LBBasis

    Raises
    ------
    EigenSolverError
        If the solver does not converge or an eigenpair fails the residual check.
    """
    if not isinstance(n_functions, (int, np.integer)) or isinstance(n_functions, bool):
        raise TypeError(f"n_functions must be an int, got {type(n_functions).__name__}.")
    L = dec.cotan_laplacian(mesh)
    W = dec.hodge0(mesh)
    evals, evecs, solve = _eigenpairs_and_factor(L, W, int(n_functions), sigma=shift(mesh),
                                                 what="Laplace-Beltrami eigenpairs",
                                                 end_at_gap=end_at_gap, progress=progress)
    evals = np.where(np.abs(evals) < 1e-10 * abs(evals[-1]), 0.0, evals)  # scale-invariant
    return LBBasis(readonly(evals), readonly(evecs), readonly(np.asarray(W.diagonal())), mesh.key,
                   solve if keep_factor else None)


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


def _spanning_edges(n_nodes: int, a: NDArray, b: NDArray) -> NDArray[np.bool_]:
    """Mask of the edges ``(a[k], b[k])`` that form a deterministic spanning forest."""
    k = a.size
    if k == 0:
        return np.zeros(0, dtype=bool)
    wts = 1.0 + np.arange(k) / k  # distinct weights: deterministic forest
    g = sp.coo_matrix((wts, (a, b)), shape=(n_nodes, n_nodes)).tocsr()
    t = minimum_spanning_tree(g).tocoo()
    ids = np.rint((t.data - 1.0) * k).astype(np.int64)
    mask = np.zeros(k, dtype=bool)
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
    tree = _spanning_edges(mesh.n_vertices, e[:, 0], e[:, 1])
    # dual graph over non-tree edges; boundary edges link their face to a virtual node m
    m = mesh.n_faces
    ef = mesh.edge_faces
    other = ~tree
    fa = np.where(ef[:, 0] >= 0, ef[:, 0], ef[:, 1])
    fb = np.where((ef >= 0).all(axis=1), ef[:, 1], m)
    cand = np.flatnonzero(other)
    cot_mask = _spanning_edges(m + 1, fa[cand], fb[cand])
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
    return canonical_signs(_orthonormalize(h.T, h.T @ (M1 @ h)).T)


@dataclass(frozen=True, eq=False)
class GradientRecipe:
    """The fields of a gradient basis kept as the functions they are gradients of.

    ``ψ[g_slots[j]] = ∇φ_j/√λ_j``, ``ψ[r_slots[j]] = N × ∇ψ_j/√μ_j`` (slot -1: not in the
    basis) and ``ψ[:n_h] = harmonic``. Combinations, Gram matrices and inner products are computed
    from the functions with sparse gradient matrices, so the ``N_D × m × 3`` array of fields is
    only built when asked for (:attr:`VectorFieldBasis.fields`).
    """

    mesh: TriMesh
    harmonic: FloatArray  # (n_h, m, 3), pointwise
    phi: FloatArray  # (n, kφ) vertex values
    lam: FloatArray
    g_slots: NDArray[np.int64]
    psi: FloatArray  # (n, kψ); the same array as phi on closed meshes
    mu: FloatArray
    r_slots: NDArray[np.int64]
    n_fields: int

    @cached_property
    def _gradient_matrices(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """``(G, R)``: sparse per-face gradient and rotated gradient (built once for
        :meth:`inner`, which a design calls repeatedly)."""
        return dec.gradient_matrix(self.mesh), dec.gradient_matrix(self.mesh, rotate=True)

    def _scaled(self, funcs: FloatArray, vals: FloatArray, slots: NDArray
                ) -> tuple[FloatArray, NDArray]:
        j = np.flatnonzero(slots >= 0)
        return funcs[:, j] / np.sqrt(vals[j]), slots[j]

    def build(self, idx: NDArray | None = None, *, faces: NDArray | None = None
              ) -> FloatArray:
        """The fields ``idx`` (default all) on the faces ``faces`` (default all), shape
        (len(idx), len(faces), 3), pointwise."""
        idx = np.arange(self.n_fields) if idx is None else np.asarray(idx, dtype=np.int64)
        pos = np.full(self.n_fields + 1, -1, dtype=np.int64)  # pos[-1] = -1 for unused slots
        pos[idx] = np.arange(idx.size)
        fs = None if faces is None else np.asarray(faces, dtype=np.int64)
        out = np.empty((idx.size, self.mesh.n_faces if fs is None else fs.size, 3))
        n_h = self.harmonic.shape[0]
        h = idx[idx < n_h]
        out[pos[h]] = self.harmonic[h] if fs is None else self.harmonic[h[:, None], fs]
        gs, rs = pos[self.g_slots], pos[self.r_slots]
        if self.psi is self.phi:
            _fill_unit_gradients(self.mesh, out, self.phi, self.lam, gs, rs, faces=fs)
        else:
            _fill_unit_gradients(self.mesh, out, self.phi, self.lam, gs, np.full_like(gs, -1),
                                 faces=fs)
            _fill_unit_gradients(self.mesh, out, self.psi, self.mu, np.full_like(rs, -1), rs,
                                 faces=fs)
        return out

    def combine(self, a: FloatArray) -> FloatArray:
        """``Σ_i a_i ψ_i``, shape (m, 3): the gradient of one function plus a rotated one."""
        Pg, sg = self._scaled(self.phi, self.lam, self.g_slots)
        Pr, sr = self._scaled(self.psi, self.mu, self.r_slots)
        V = dec.gradient(self.mesh, Pg @ a[sg])
        V += dec.rotate_field(self.mesh, dec.gradient(self.mesh, Pr @ a[sr]))
        n_h = self.harmonic.shape[0]
        if n_h:
            V += np.tensordot(a[:n_h], self.harmonic, axes=1)
        return V

    def inner(self, W: FloatArray) -> FloatArray:
        """``Σ_r ⟨ψ_i, W_r⟩`` for an integrated per-face field ``W`` (m, 3): shape (N_D,)."""
        w = np.asarray(W, dtype=np.float64).ravel()
        out = np.zeros(self.n_fields)
        for funcs, vals, slots, M in zip((self.phi, self.psi), (self.lam, self.mu),
                                         (self.g_slots, self.r_slots), self._gradient_matrices,
                                         strict=True):
            P, s = self._scaled(funcs, vals, slots)
            out[s] = P.T @ (M.T @ w)
        n_h = self.harmonic.shape[0]
        if n_h:
            out[:n_h] = self.harmonic.reshape(n_h, -1) @ w
        return out

    def gram(self, face_areas: NDArray) -> FloatArray:
        """``Σ_r A_r ⟨ψ_i, ψ_j⟩``, shape (N_D, N_D), from the stiffness matrices (exact for P1):
        ``Σ_r A_r ⟨∇f, ∇g⟩ = fᵀ L g`` (the rotation keeps inner products) and
        ``Σ_r A_r ⟨∇f, N × ∇g⟩ = fᵀ K g`` (:func:`~fvfviz.core.dec.rotated_stiffness`)."""
        L, K = dec.cotan_laplacian(self.mesh), dec.rotated_stiffness(self.mesh)
        same = (self.psi is self.phi and self.mu is self.lam
                and np.array_equal(np.flatnonzero(self.g_slots >= 0),
                                   np.flatnonzero(self.r_slots >= 0)))
        Pg, sg = self._scaled(self.phi, self.lam, self.g_slots)
        Pr, sr = (Pg, self.r_slots[self.r_slots >= 0]) if same else self._scaled(
            self.psi, self.mu, self.r_slots)
        out = np.zeros((self.n_fields, self.n_fields))
        out[np.ix_(sg, sg)] = Pg.T @ (L @ Pg)
        out[np.ix_(sr, sr)] = out[np.ix_(sg, sg)] if same else Pr.T @ (L @ Pr)
        if K.nnz:  # K = 0 on closed meshes
            out[np.ix_(sg, sr)] = Pg.T @ (K @ Pr)
        out[np.ix_(sr, sg)] = out[np.ix_(sg, sr)].T
        n_h = self.harmonic.shape[0]
        if n_h:
            H = self.harmonic.reshape(n_h, -1)
            out[:n_h, :n_h] = (H * np.repeat(np.asarray(face_areas, dtype=np.float64), 3)) @ H.T
            # Σ_r A_r ⟨h, ∇f⟩ = -Σ_j w_j f_j div(h)_j and ⟨h, N × ∇f⟩ = -⟨N × h, ∇f⟩
            wdiv = dec.vertex_areas(self.mesh) * dec.divergence(
                self.mesh, np.concatenate([self.harmonic, dec.rotate_field(self.mesh, self.harmonic)]))
            out[:n_h, sg] = -wdiv[:n_h] @ Pg
            out[:n_h, sr] = wdiv[n_h:] @ Pr
            out[n_h:, :n_h] = out[:n_h, n_h:].T
        return out

    def truncate(self, k: int) -> GradientRecipe:
        gs, rs = (np.where(s < k, s, -1) for s in (self.g_slots, self.r_slots))
        return GradientRecipe(self.mesh, self.harmonic[:k], self.phi, self.lam, gs, self.psi,
                              self.mu, rs, k)


@dataclass(frozen=True, eq=False)
class VectorFieldBasis:
    """An ordered basis of per-face tangent vector fields ``ψ_1 … ψ_{N_D}``.

    Attributes
    ----------
    fields : ndarray, shape (N_D, m, 3)
        Pointwise per-face vectors in world coordinates, tangent to their faces. For the
        gradient basis built on first use (see :class:`GradientRecipe`).
    evals : ndarray, shape (N_D,)
        Hodge eigenvalue of each field (0 for harmonic fields), ascending.
    kind : {"hodge", "gradient"}
    n_harmonic : int
        How many leading fields are harmonic.
    mesh_key : str
    sources : ndarray of int, shape (N_D,), optional
        For gradient-basis fields made from the columns of a Laplace–Beltrami basis: field ``i``
        is ``∇φ_m/√λ_m`` (or ``N × ∇φ_m/√λ_m`` where ``rotated[i]``) with ``m = sources[i]``;
        -1 for other fields. Lets :func:`~fvfviz.core.fvf.operator_basis` use the symmetry of
        ``⟨∇φ_m, ∇φ_l⟩`` and the antisymmetry of ``⟨N × ∇φ_m, ∇φ_l⟩``.
    rotated : ndarray of bool, shape (N_D,), optional
    sources_key : str
        :func:`columns_key` of that basis's eigenvectors (to check it is the same basis).
    recipe : GradientRecipe, optional
        The functions behind a gradient basis; then ``stored`` is None.
    """

    stored: FloatArray | None
    evals: FloatArray
    kind: str
    n_harmonic: int
    mesh_key: str
    sources: NDArray[np.int64] | None = None
    rotated: NDArray[np.bool_] | None = None
    sources_key: str = ""
    recipe: GradientRecipe | None = None

    @cached_property
    def fields(self) -> FloatArray:
        if self.stored is not None:
            return self.stored
        assert self.recipe is not None
        return readonly(self.recipe.build())

    @property
    def size(self) -> int:
        return int(self.evals.shape[0])

    def at_faces(self, faces: NDArray) -> FloatArray:
        """Every field on the given faces only, shape (N_D, len(faces), 3), pointwise (without
        building the ``N_D × m × 3`` array of a lazy basis)."""
        faces = np.asarray(faces, dtype=np.int64)
        if self.recipe is not None and "fields" not in self.__dict__:
            return self.recipe.build(faces=faces)
        return self.fields[:, faces]

    def fields_at(self, idx: NDArray) -> FloatArray:
        """The fields ``idx`` only, shape (len(idx), m, 3) (without building the others)."""
        if self.recipe is not None and "fields" not in self.__dict__:
            return self.recipe.build(idx)
        return self.fields[np.asarray(idx, dtype=np.int64)]

    def combine(self, coeffs: NDArray) -> FloatArray:
        """The field ``Σ_i a_i ψ_i`` for coefficients ``a`` of shape (N_D,): shape (m, 3)."""
        a = np.asarray(coeffs, dtype=np.float64)
        if a.shape != (self.size,):
            raise ValueError(f"expected {self.size} coefficients, got shape {a.shape}.")
        if self.recipe is not None:
            return self.recipe.combine(a)
        return np.tensordot(a, self.fields, axes=1)

    def inner(self, field: NDArray, face_areas: NDArray) -> FloatArray:
        """``Σ_r A_r ⟨ψ_i, V_r⟩`` for a pointwise per-face field ``V`` (m, 3): shape (N_D,)."""
        W = np.asarray(face_areas, dtype=np.float64)[:, None] * np.asarray(field, dtype=np.float64)
        if self.recipe is not None:
            return self.recipe.inner(W)
        return np.einsum("kri,ri->k", self.fields, W)

    def gram(self, face_areas: NDArray, *, chunk_faces: int = 8192) -> FloatArray:
        """Gram matrix ``Σ_r A_r ⟨ψ_i, ψ_j⟩``, shape (N_D, N_D) (accumulated over face chunks,
        so no temporary of the size of the fields is made)."""
        if self.recipe is not None:
            return self.recipe.gram(face_areas)
        a = np.asarray(face_areas, dtype=np.float64)
        G = np.zeros((self.size, self.size))
        for s in range(0, a.size, chunk_faces):
            f = self.fields[:, s:s + chunk_faces].reshape(self.size, -1)
            G += (f * np.repeat(a[s:s + chunk_faces], 3)) @ f.T
        return G

    def truncate(self, k: int) -> VectorFieldBasis:
        if not 1 <= k <= self.size:
            raise ValueError(f"cannot truncate a basis of {self.size} fields to {k}.")
        src = None if self.sources is None else readonly(self.sources[:k])
        rot = None if self.rotated is None else readonly(self.rotated[:k])
        if self.recipe is not None:
            return VectorFieldBasis(None, readonly(self.evals[:k]), self.kind, min(self.n_harmonic, k),
                                    self.mesh_key, src, rot, self.sources_key,
                                    self.recipe.truncate(k))
        return VectorFieldBasis(readonly(self.fields[:k]), readonly(self.evals[:k]), self.kind,
                                min(self.n_harmonic, k), self.mesh_key, src, rot,
                                self.sources_key)

    def save(self, path: str | Path) -> None:
        arrays: dict[str, Any] = {
            "fields": self.fields, "evals": self.evals, "kind": np.asarray(self.kind),
            "n_harmonic": np.asarray(self.n_harmonic), "mesh_key": np.asarray(self.mesh_key)}
        if self.sources is not None and self.rotated is not None:
            arrays |= {"sources": self.sources, "rotated": self.rotated,
                       "sources_key": np.asarray(self.sources_key)}
        np.savez(path, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> VectorFieldBasis:
        with np.load(path) as z:
            src = readonly(z["sources"]) if "sources" in z else None
            rot = readonly(z["rotated"]) if "rotated" in z else None
            key = str(z["sources_key"]) if "sources_key" in z else ""
            return cls(readonly(z["fields"]), readonly(z["evals"]), str(z["kind"]), int(z["n_harmonic"]),
                       str(z["mesh_key"]), src, rot, key)


def columns_key(evecs: NDArray, columns: NDArray) -> str:
    """Fingerprint of some columns of an eigenvector matrix (a strided sample of their rows)."""
    sample = np.ascontiguousarray(np.asarray(evecs)[::97][:, columns])
    h = hashlib.blake2b(sample.tobytes(), digest_size=16)
    h.update(np.asarray([evecs.shape[0], *np.asarray(columns).tolist()]).tobytes())
    return h.hexdigest()


def _fields_from_forms(mesh: TriMesh, forms: FloatArray) -> FloatArray:
    return np.moveaxis(dec.whitney_sharp(mesh, forms), -1, 0)


def max_basis_fields(mesh: TriMesh, kind: str = "gradient") -> int:
    """How many basis fields ``kind`` can have on this mesh.

    ``"hodge"``: the number of edges. ``"gradient"``: ``betti1`` harmonic fields, one gradient per
    non-constant Neumann eigenfunction and one rotated gradient per Dirichlet eigenfunction
    (interior vertices; the Neumann ones on closed components).
    """
    if kind == "hodge":
        return mesh.n_edges
    if kind != "gradient":
        raise ValueError(f"kind must be 'gradient' or 'hodge', got {kind!r}.")
    c = mesh.n_components
    n_closed = int((mesh.boundary_counts == 0).sum())
    n_dir = mesh.n_vertices - mesh.boundary_vertex_count - n_closed
    return mesh.betti1 + (mesh.n_vertices - c) + n_dir


def _nonzero_eigenpairs(mesh: TriMesh, A: sp.spmatrix, M: sp.spmatrix, k: int, n_zero: int,
                        what: str) -> tuple[FloatArray, FloatArray]:
    """The k smallest eigenpairs after the n_zero zero ones."""
    k_all = min(A.shape[0], k + n_zero)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SplitEigenspaceWarning)
        evals, evecs = smallest_eigenpairs(A, M, k_all, sigma=shift(mesh), what=what)
    return evals[n_zero:], evecs[:, n_zero:]


def _gradient_pairs(mesh: TriMesh, n: int, lb: LBBasis | None
                    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray | None]:
    """Eigenfunctions for the gradient basis: Neumann ``(φ, λ)`` for the gradients and
    ``(ψ, μ)`` for the rotated gradients (Dirichlet on components with boundary, ψ = φ on closed
    ones), enough of each to pick the n smallest eigenvalues; and the LB eigenvectors ``φ`` are
    the columns ``c, c+1, …`` of (``c`` components), or None if computed apart."""
    c = mesh.n_components
    if mesh.is_closed:
        k = (n + 1) // 2
        if lb is None or lb.size < c + k or lb.mesh_key != mesh.key:
            lb = laplacian_eigenbasis(mesh, c + k)
        phi, lam = lb.evecs[:, c:c + k], lb.evals[c:c + k]
        return phi, lam, phi, lam, lb.evecs
    L, W = dec.cotan_laplacian(mesh), dec.hodge0(mesh)
    interior = np.ones(mesh.n_vertices, dtype=bool)
    interior[mesh.edges[mesh.boundary_edges].ravel()] = False
    n_closed = int((mesh.boundary_counts == 0).sum())
    LI = L.tocsr()[interior][:, interior]
    WI = W.tocsr()[interior][:, interior]
    n_neu = mesh.n_vertices - c
    n_dir = int(interior.sum()) - n_closed
    k = min(n, max(n_neu, n_dir), (n + 1) // 2 + 16)
    while True:
        kn, kd = min(k, n_neu), min(k, n_dir)
        origin = None
        if lb is not None and lb.mesh_key == mesh.key and lb.size >= c + kn:
            ln, phi = lb.evals[c:c + kn], lb.evecs[:, c:c + kn]  # the Neumann problem is LB's
            origin = lb.evecs
        else:
            ln, phi = _nonzero_eigenpairs(mesh, L, W, kn, c, "Neumann eigenpairs")
        ld, psi_i = (_nonzero_eigenpairs(mesh, LI, WI, kd, n_closed, "Dirichlet eigenpairs")
                     if kd else (np.zeros(0), np.zeros((int(interior.sum()), 0))))
        merged = np.sort(np.concatenate([ln, ld]))[:n]
        # enough when neither list was used up (or it holds all there is)
        if ((kn == n_neu or np.sum(ln <= merged[-1]) < kn)
                and (kd == n_dir or np.sum(ld <= merged[-1]) < kd)):
            break
        k *= 2
    psi = np.zeros((mesh.n_vertices, psi_i.shape[1]))
    psi[interior] = psi_i
    return phi, ln, psi, ld, origin


def _fill_unit_gradients(mesh: TriMesh, out: FloatArray, funcs: FloatArray, lam: FloatArray,
                         slots: NDArray, rot_slots: NDArray, *, faces: NDArray | None = None,
                         batch: int = 16) -> None:
    """Write ``∇f_j/√λ_j`` into ``out[slots[j]]`` and ``N × ∇f_j/√λ_j`` into ``out[rot_slots[j]]``
    (a slot of -1 skips that field), a batch at a time; each gradient is computed once. With
    ``faces``, only on those faces (``out`` then has ``len(faces)`` rows per field)."""
    use = np.flatnonzero((slots >= 0) | (rot_slots >= 0))
    n = dec.face_normals(mesh) if faces is None else dec.face_normals(mesh)[faces]
    hat = dec.hat_gradients(mesh, faces)
    corners = mesh.faces if faces is None else mesh.faces[faces]
    for s in range(0, use.size, batch):
        idx = use[s:s + batch]
        g = np.matmul(hat.transpose(0, 2, 1), funcs[:, idx][corners]).transpose(2, 0, 1)
        g = g / np.sqrt(lam[idx])[:, None, None]  # (b, m, 3)
        keep = slots[idx] >= 0
        out[slots[idx][keep]] = g[keep]
        keep = rot_slots[idx] >= 0
        if keep.any():
            gk = g[keep]
            rot = np.empty_like(gk)
            for c, (a, b) in enumerate(((1, 2), (2, 0), (0, 1))):  # N × g, componentwise
                np.subtract(n[:, a] * gk[..., b], n[:, b] * gk[..., a], out=rot[..., c])
            out[rot_slots[idx][keep]] = rot


def vector_field_basis(mesh: TriMesh, n_fields: int, *, kind: str = "gradient",
                       lb: LBBasis | None = None) -> VectorFieldBasis:
    """The first ``n_fields`` basis fields ``ψ_i`` (``N_D``), ordered by Hodge eigenvalue.

    Parameters
    ----------
    mesh : TriMesh
    n_fields : int
        ``N_D``. Fields are taken in order of eigenvalue; on a closed mesh an odd
        ``N_D - betti1`` keeps only the gradient of the last eigenfunction (its rotated twin, with
        the same eigenvalue, is cut).
    kind : {"gradient", "hodge"}
        See the module docstring.
    lb : LBBasis, optional
        For ``kind="gradient"``: reuse these eigenfunctions if there are enough of them, and
        their :attr:`~LBBasis.shifted_solve` (if kept) for the harmonic fields.

    Returns
    -------
    VectorFieldBasis
    """
    if not isinstance(n_fields, (int, np.integer)) or isinstance(n_fields, bool):
        raise TypeError(f"n_fields must be an int, got {type(n_fields).__name__}.")
    n_fields = int(n_fields)
    if n_fields < 1:
        raise ValueError(f"n_fields must be at least 1, got {n_fields}.")
    nb = mesh.betti1
    if kind == "hodge":
        if n_fields > mesh.n_edges:
            raise ValueError(f"n_fields={n_fields} exceeds the number of edges ({mesh.n_edges}).")
        K, M1 = dec.hodge_laplacian_1form(mesh)
        evals, forms = smallest_eigenpairs(K, M1, n_fields, sigma=shift(mesh),
                                           what="Hodge 1-form eigenpairs")
        tol = 1e-8 * abs(evals[-1])  # relative: eigenvalues scale as 1/length²
        n_harm = int(np.sum(np.abs(evals) < tol))
        evals = np.where(np.abs(evals) < tol, 0.0, evals)
        fields = _fields_from_forms(mesh, forms)
        return VectorFieldBasis(readonly(fields), readonly(evals), "hodge", n_harm, mesh.key)
    if kind != "gradient":
        raise ValueError(f"kind must be 'gradient' or 'hodge', got {kind!r}.")
    n_h = min(nb, n_fields)
    n_rest = n_fields - n_h
    n_max = max_basis_fields(mesh, "gradient")
    if n_fields > n_max:
        raise ValueError(f"n_fields={n_fields} exceeds the {n_max} gradient-basis fields this "
                         "mesh has; ask for fewer.")
    evals = np.zeros(n_fields)
    harmonic = np.zeros((0, mesh.n_faces, 3))
    if n_h:
        H = _fields_from_forms(mesh, harmonic_forms(mesh, lb=lb)[:, :n_h])
        # orthonormalize the harmonic fields in the face-area inner product
        flat_h = H.reshape(n_h, -1)
        G = (flat_h * np.repeat(dec.face_areas(mesh), 3)) @ flat_h.T
        harmonic = _orthonormalize(flat_h, G).reshape(n_h, -1, 3)
    sources = np.full(n_fields, -1, dtype=np.int64)
    rotated = np.zeros(n_fields, dtype=bool)
    sources_key = ""
    none = np.zeros(0, dtype=np.int64)
    phi = psi = np.zeros((mesh.n_vertices, 0))
    lam = mu = np.zeros(0)
    gs = rs = none
    if n_rest:
        phi, lam, psi, mu, origin = _gradient_pairs(mesh, n_rest, lb)
        # merge by eigenvalue, gradients first on ties; exactly n_rest fields
        order = np.argsort(np.concatenate([lam, mu]), kind="stable")[:n_rest]
        slot = np.full(lam.size + mu.size, -1)
        slot[order] = n_h + np.arange(order.size)
        gs, rs = slot[:lam.size], slot[lam.size:]
        for vals, sl in ((lam, gs), (mu, rs)):
            evals[sl[sl >= 0]] = vals[sl >= 0]
        if (lam[gs >= 0] <= 0).any() or (mu[rs >= 0] <= 0).any():
            raise EigenSolverError("found more zero Laplace-Beltrami eigenvalues than components.")
        if origin is not None:  # record which LB columns the fields are gradients of
            c = mesh.n_components
            j = np.flatnonzero(gs >= 0)
            sources[gs[j]] = c + j
            if psi is phi:
                j = np.flatnonzero(rs >= 0)
                sources[rs[j]] = c + j
                rotated[rs[j]] = True
            sources_key = columns_key(origin, np.unique(sources[sources >= 0]))
    recipe = GradientRecipe(mesh, readonly(harmonic), phi, lam, gs, psi, mu, rs, n_fields)
    return VectorFieldBasis(None, readonly(evals), "gradient", n_h, mesh.key, readonly(sources),
                            readonly(rotated), sources_key, recipe)
