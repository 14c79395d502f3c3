"""The symmetric generalized eigenproblem ``A x = λ M x``: its smallest eigenpairs, for every
basis of the package (Laplace–Beltrami, Dirichlet, Hodge 1-forms, the Killing energy).

Dense ``eigh`` for small problems; shift-invert block Lanczos (:mod:`.lanczos`) when ``M`` is
diagonal; ARPACK with the same sparse Cholesky factor otherwise. Every result is checked by its
residual, has canonical signs and, optionally, ends at a spectral gap.
"""

from __future__ import annotations

import logging
import math
import warnings

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import dec, lanczos
from ._types import FloatArray
from .mesh import TriMesh

__all__ = [
    "DEGENERATE_RTOL",
    "EigenSolverError",
    "SplitEigenspaceWarning",
    "canonical_signs",
    "eigenpairs_and_factor",
    "orthonormalize",
    "shift",
    "smallest_eigenpairs",
]

log = logging.getLogger(__name__)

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
    """Flip each column so that its entry of largest magnitude is positive (first on ties).

    Parameters
    ----------
    vecs : ndarray, shape (n, k)
        Vectors as columns.
    """
    idx = np.argmax(np.abs(vecs), axis=0)
    s = np.sign(vecs[idx, np.arange(vecs.shape[1])])
    s[s == 0] = 1.0
    return vecs * s


def orthonormalize(X: FloatArray, G: FloatArray) -> FloatArray:
    """Rows of ``X`` (shape (k, d)) made orthonormal, given their Gram matrix ``G`` (k, k) in the
    wanted inner product; Cholesky, so the order is kept as in Gram–Schmidt.

    Parameters
    ----------
    X : ndarray, shape (k, d)
        Vectors as rows.
    G : ndarray, shape (k, k)
        Their Gram matrix in the wanted inner product.
    """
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
    evals, evecs, _ = eigenpairs_and_factor(A, M, k, sigma=sigma, what=what,
                                             end_at_gap=end_at_gap, progress=progress)
    return evals, evecs


def eigenpairs_and_factor(A: sp.spmatrix, M: sp.spmatrix, k: int, *, sigma: float, what: str,
                           end_at_gap: bool, progress: lanczos.Progress | None = None
                           ) -> tuple[FloatArray, FloatArray, lanczos.Solve | None]:
    """:func:`smallest_eigenpairs`, and the solver of ``A - σM`` it factorized: a
    :class:`~fvfviz.core.lanczos.FactoredSolve`, whose ``backend`` says which sparse
    factorization ran (``"cholmod"`` or ``"superlu"``; also logged at INFO), or None when the
    problem was small enough for dense ``eigh`` (see
    :func:`~fvfviz.core.lanczos.factorization_backend`).

    Parameters
    ----------
    A, M, k, sigma, what, end_at_gap, progress
        As in :func:`smallest_eigenpairs`.
    """
    n = A.shape[0]
    if not 1 <= k <= n:
        raise ValueError(f"cannot compute {k} {what} of a problem of size {n}; ask for 1..{n}.")
    if not sigma < 0:
        raise ValueError(f"sigma must be negative (A - σM is factorized as positive definite), "
                         f"got {sigma}; use eigsolve.shift(mesh).")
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
        log.info("%s: %d pairs by block Lanczos on a %s factor, %d solves", what, kk, backend,
                 info["solves"])
    else:
        solve, backend = lanczos.factorize_spd(sp.csc_matrix(A) - sigma * sp.csc_matrix(M))
        log.info("%s: %d pairs by ARPACK on a %s factor", what, kk, backend)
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
    convergence of the higher eigenvalues barely depends on it.

    Parameters
    ----------
    mesh : TriMesh
    """
    return -4.0 * math.pi / float(dec.face_areas(mesh).sum())
