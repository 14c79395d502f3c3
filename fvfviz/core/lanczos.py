"""Thick-restart block Lanczos for the smallest eigenpairs of ``A x = λ D x`` with diagonal ``D``.

This is the fast eigen path of :func:`fvfviz.core.eigsolve.smallest_eigenpairs`. It
runs Lanczos on the symmetric operator ``C = D^½ (A - σD)⁻¹ D^½``, whose largest eigenvalues
``θ = 1 / (λ - σ)`` belong to the smallest ``λ``:

* one sparse Cholesky factorization of ``A - σD`` (CHOLMOD through ``cholespy`` when it is
  installed, else SuperLU), then only **block** solves of ``b`` right-hand sides at a time, which
  cost a fraction of ``b`` single solves;
* full re-orthogonalization by two passes of block classical Gram–Schmidt (matrix products, so
  BLAS 3 and all threads), instead of ARPACK's vector-at-a-time work;
* thick restarts: at a full basis of ``m`` vectors keep the best ``k + (m - k)/3`` Ritz vectors
  and the residual block, so the projected matrix stays a small dense "arrowhead".

A Ritz pair counts as converged when its Lanczos residual ``‖C y - θ y‖`` is at most
``tol · θ``. Everything is deterministic: a fixed random start block and fixed block sizes.

Only numpy and scipy are required; ``cholespy`` (a dependency of the full package) is optional.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from ._types import FloatArray

__all__ = ["BACKENDS", "FactoredSolve", "LanczosNoConvergence", "NotPositiveDefinite",
           "basis_size", "factorization_backend", "factorize_spd", "n_negative_pivots",
           "shift_below_spectrum", "smallest_eigenpairs_diagonal_mass"]

log = logging.getLogger(__name__)
Solve = Callable[[FloatArray], FloatArray]
#: ``progress(done, total)``: called as work advances (here: converged eigenpairs)
Progress = Callable[[int, int], None]

#: Right-hand sides per block solve (CHOLMOD: 1.65 ms per vector at 40k vertices in blocks of
#: 16 against 3.8 ms one at a time; wider blocks gain little and cost orthogonalization).
BLOCK = 16
#: Relative Lanczos residual ``‖C y - θ y‖ / θ`` at which a Ritz pair is converged.
TOL = 1e-12
#: The same for pairs computed only as a buffer (their eigenvalues, to see eigenspace cuts).
BUFFER_TOL = 1e-6
#: Rows per block when Ritz vectors replace the basis in place (see _rotate_basis).
ROTATE_ROWS = 8192


class LanczosNoConvergence(RuntimeError):
    """The block Lanczos iteration did not converge within its restart budget."""


class NotPositiveDefinite(ValueError):
    """A matrix factorized as symmetric positive definite is not."""


#: The sparse factorizations :func:`factorize_spd` uses: CHOLMOD (through ``cholespy``), the
#: fast one, and SuperLU, scipy's fallback when ``cholespy`` cannot be imported.
BACKENDS = ("cholmod", "superlu")


class FactoredSolve:
    """``B ↦ K⁻¹ B`` for a factorized symmetric positive definite ``K`` (a :data:`Solve`), which
    names the factorization that made it.

    Parameters
    ----------
    solve : callable
        ``solve(B)`` for ``B`` of shape (n,) or (n, b).
    backend : {"cholmod", "superlu"}
        The factorization behind it.
    """

    __slots__ = ("_solve", "backend")

    def __init__(self, solve: Solve, backend: str) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}.")
        self._solve = solve
        self.backend = backend

    def __call__(self, B: FloatArray) -> FloatArray:
        """``K⁻¹ B``, the shape of ``B``.

        Parameters
        ----------
        B : ndarray, shape (n,) or (n, b)
        """
        return self._solve(B)

    def __repr__(self) -> str:
        return f"FactoredSolve(backend={self.backend!r})"


def factorization_backend(solve: Solve | None) -> str:
    """The factorization behind a solver: ``"cholmod"`` or ``"superlu"`` for one made by
    :func:`factorize_spd`, ``"dense"`` for None (a problem small enough for a dense solve, which
    factorizes nothing sparse), ``"given"`` for any other callable.

    Parameters
    ----------
    solve : callable or None
    """
    if solve is None:
        return "dense"
    return solve.backend if isinstance(solve, FactoredSolve) else "given"


def _cholespy_solver(K: sp.spmatrix) -> Solve | None:
    try:
        import cholespy
    except ImportError:
        return None
    Kc = sp.coo_matrix(K)
    n = Kc.shape[0]
    try:
        fac = cholespy.CholeskySolverD(n, Kc.row.astype(np.int32), Kc.col.astype(np.int32),
                                       Kc.data.astype(np.float64), cholespy.MatrixType.COO)
    except ValueError as exc:  # "Matrix is not positive definite!"
        raise NotPositiveDefinite(f"the matrix is not positive definite ({exc})") from exc

    def solve(B: FloatArray) -> FloatArray:
        B = np.ascontiguousarray(B, dtype=np.float64)
        X = np.empty_like(B)
        fac.solve(B, X)
        return X

    return solve


def factorize_spd(K: sp.spmatrix) -> tuple[Solve, str]:
    """A solver for the symmetric positive definite ``K`` (shape (n, n)).

    Parameters
    ----------
    K : sparse, shape (n, n)
        Symmetric positive definite.

    Returns
    -------
    solve : FactoredSolve
        ``solve(B)`` for ``B`` of shape (n,) or (n, b) returns ``K⁻¹ B`` (same shape);
        ``solve.backend`` names the factorization.
    backend : str
        ``"cholmod"`` (through ``cholespy``) or ``"superlu"`` (when ``cholespy`` cannot be
        imported).

    Raises
    ------
    NotPositiveDefinite
        When ``K`` is not (numerically) positive definite.
    """
    solve = _cholespy_solver(K)
    if solve is not None:
        return FactoredSolve(solve, "cholmod"), "cholmod"
    log.info("cholespy is not importable: factorizing with SuperLU (slower; pip install "
             "cholespy for CHOLMOD)")
    lu = _symmetric_lu(K)
    if n_negative_pivots(lu):
        raise NotPositiveDefinite("the matrix is not positive definite (a pivot <= 0)")
    return FactoredSolve(lambda B: lu.solve(np.asarray(B, dtype=np.float64)), "superlu"), "superlu"


def _symmetric_lu(K: sp.spmatrix) -> spla.SuperLU:
    """SuperLU with a symmetric ordering and no pivoting: ``K = Pᵀ L D Lᵀ P`` in effect."""
    return spla.splu(sp.csc_matrix(K), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                     options={"SymmetricMode": True})


def n_negative_pivots(lu: spla.SuperLU) -> int:
    """Pivots ``<= 0`` of a :func:`_symmetric_lu` factorization: by Sylvester's law of inertia,
    the number of eigenvalues of the symmetric ``K`` at or below 0 (when no pivot broke down).

    Parameters
    ----------
    lu : scipy.sparse.linalg.SuperLU
        An LU factor of a symmetric matrix.
    """
    return int(np.count_nonzero(lu.U.diagonal() <= 0))


def shift_below_spectrum(A: sp.spmatrix, M: sp.spmatrix, sigma: float, *, factor: float = 4.0,
                         max_tries: int = 40) -> float:
    """A shift below every eigenvalue of the symmetric pencil ``(A, M)`` (``M`` positive
    definite), starting from ``sigma < 0``: ``sigma`` itself when ``A - σM`` is positive definite,
    otherwise ``sigma`` multiplied by ``factor`` until it is (counted by the inertia of a sparse
    ``LDLᵀ`` factorization, so no eigenvalue is computed and nothing is printed by CHOLMOD).

    Parameters
    ----------
    A, M : sparse, shape (n, n)
        The symmetric pencil (``M`` positive definite).
    sigma : float
        The first shift tried (negative).
    factor : float, default: 4.0
        Each retry multiplies the shift by this.
    max_tries : int, default: 40

    Raises
    ------
    ValueError
        When no such shift is found within ``max_tries`` steps (``|σ|`` grew ``factor**max_tries``).
    """
    if not sigma < 0:
        raise ValueError(f"sigma must be negative, got {sigma}.")
    A, M = sp.csc_matrix(A), sp.csc_matrix(M)
    s = sigma
    for _ in range(max_tries):
        if n_negative_pivots(_symmetric_lu(A - s * M)) == 0:
            return s
        s *= factor
    raise ValueError(f"no shift below the spectrum found down to {s:.3g}: the pencil is not "
                     f"bounded below (is M positive definite?).")


def _times(A: FloatArray, X: FloatArray) -> FloatArray:
    """``A @ X`` for a tall column-major ``A`` (n, p) and a small ``X`` (p, b), as a column-major
    (n, b) array: computed as ``(Xᵀ Aᵀ)ᵀ``, about 3× faster here than numpy's default layout."""
    return (X.T @ A.T).T


def _orthogonalize(Q: FloatArray, W: FloatArray, lo: int = 0) -> FloatArray:
    """Make the columns of ``W`` (n, b) orthogonal to the orthonormal columns of ``Q`` (n, p), in
    place; returns the coefficients ``Qᵀ W_in`` (p, b). ``Q`` is column-major.

    Two passes of block classical Gram–Schmidt: the first only against ``Q[:, lo:]`` (for a
    Lanczos block, the two latest blocks hold all of ``Qᵀ W`` but round-off), the second against
    all of ``Q``. Each pass reads ``Q`` twice, which is what the iteration's time is spent on."""
    h = np.zeros((Q.shape[1], W.shape[1]))
    h[lo:] = Q[:, lo:].T @ W
    W -= _times(Q[:, lo:], h[lo:])
    h2 = Q.T @ W
    W -= _times(Q, h2)
    return h + h2


def _rotate_basis(Q: FloatArray, p: int, S: FloatArray) -> None:
    """``Q[:, :j] = Q[:, :p] @ S`` in place for ``S`` of shape (p, j), ``j <= p``, by blocks of
    rows: each row's new values depend only on its old ones, so no ``n × j`` temporary is
    needed (a fresh one costs as much in page faults as the product itself)."""
    j = S.shape[1]
    for r0 in range(0, Q.shape[0], ROTATE_ROWS):
        rows = slice(r0, r0 + ROTATE_ROWS)
        Q[rows, :j] = _times(Q[rows, :p], S)


def _new_block(Q: FloatArray, W: FloatArray, rng: np.random.Generator, scale: float
               ) -> tuple[FloatArray, FloatArray]:
    """Orthonormal basis ``q`` (n, b) of ``W`` (already orthogonal to ``Q``) and ``R`` with
    ``W = q R``. Directions lost to (near) breakdown are replaced by random ones orthogonal to
    ``Q``, with zero rows in ``R``, so the Krylov space keeps growing.

    Cholesky QR twice (Gram matrices and ``b × b`` triangular inverses: matrix products only);
    Householder QR when the block is (nearly) rank deficient."""
    try:
        R1 = np.linalg.cholesky(W.T @ W).T
        q = _times(W, np.linalg.inv(R1))  # b × b: a triangular inverse is cheap and the
        R2 = np.linalg.cholesky(q.T @ q).T  # second pass restores orthonormality to round-off
        q = _times(q, np.linalg.inv(R2))
        R = R2 @ R1
        if np.abs(np.diag(R)).min() > 1e-8 * scale:
            return q, R
    except np.linalg.LinAlgError:
        pass
    q, R = np.linalg.qr(W)
    bad = np.abs(np.diag(R)) <= 1e-12 * scale
    if bad.any():
        Z = rng.standard_normal((W.shape[0], int(bad.sum())))
        _orthogonalize(np.hstack([Q, q[:, ~bad]]), Z)
        q[:, bad] = np.linalg.qr(Z)[0]
        R[bad] = 0.0
    return q, R


def basis_size(k: int, block: int = BLOCK) -> int:
    """Lanczos basis size at a restart for ``k`` wanted pairs (plus one more block is stored).

    Parameters
    ----------
    k : int
        Wanted eigenpairs.
    block : int, default: 16
        Block size.
    """
    return block * math.ceil(max(2 * k + 2 * block, k + 4 * block) / block)


def _largest_cluster(theta: FloatArray, rtol: float = 1e-8) -> int:
    """Size of the largest run of (relatively) equal values in the descending ``theta``."""
    if theta.size < 2:
        return int(theta.size)
    close = np.abs(np.diff(theta)) <= rtol * np.abs(theta[1:])
    best = run = 1
    for c in close:
        run = run + 1 if c else 1
        best = max(best, run)
    return best


def _block_lanczos(apply: Solve, n: int, k: int, *, k_accurate: int, block: int, tol: float,
                   max_restarts: int, seed: int, floor: float | None = None,
                   progress: Progress | None = None) -> tuple[FloatArray, FloatArray, int]:
    """The ``k`` largest eigenpairs of the symmetric operator ``apply`` (on (n, b) blocks).

    The first ``k_accurate`` converge to ``tol``, the others (a buffer whose eigenvalues are only
    looked at) to ``BUFFER_TOL``. Returns ``θ`` (k,) descending, orthonormal ``Y`` (n, k) and the
    number of operator applications (vectors).

    With a ``floor``, only the leading pairs above it are wanted (at most ``k``): the iteration
    stops once those have converged to ``tol`` and the next Ritz pair, below the floor, to
    ``BUFFER_TOL``, and returns just the pairs above the floor (possibly none). Lanczos
    converges the largest eigenvalues first, so a converged pair below the floor means none
    lies above it beyond those found (ARPACK's criterion too).

    ``progress(converged, k)`` is called after each restart cycle and at the end.
    """
    b = block
    m = basis_size(k, block)
    if m + b > n:
        raise ValueError(f"block Lanczos needs more than {m + b} unknowns for k={k}; got {n}.")
    keep = min(k + (m - k) // 3, m - 2 * b)
    rng = np.random.default_rng(seed)
    Q = np.empty((n, m + b), order="F")  # F order: blocks of columns are contiguous
    H = np.zeros((m + b, m + b))
    Q[:, :b] = np.linalg.qr(rng.standard_normal((n, b)))[0]
    want = np.where(np.arange(k) < k_accurate, tol, max(tol, BUFFER_TOL))

    def ritz(p: int, s: int, R: FloatArray) -> tuple[FloatArray, FloatArray, int]:
        """Ritz values (descending), vectors in the basis, and how many lead converged."""
        T = np.triu(H[:p, :p])
        T = T + np.triu(T, 1).T
        theta, S = np.linalg.eigh(T)
        theta, S = theta[::-1], S[:, ::-1]
        resid = np.linalg.norm(R @ S[s:p], axis=0)
        ok = resid[:k] <= want * np.abs(theta[:k])
        if floor is not None:
            above = int(np.argmin(np.append(theta[:k] > floor, False)))
            nxt = above == k or resid[above] <= BUFFER_TOL * abs(theta[above])
            if ok[:above].all() and nxt:
                return theta[:above], S[:, :above], k  # done: k marks it converged
        return theta, S, int(np.argmin(np.append(ok, False)))

    s, p, lo, applied, scale, n_conv = 0, b, 0, 0, 0.0, 0
    for cycle in range(max_restarts + 1):
        while True:  # expand: the last block Q[:, s:p] gives the next one at Q[:, p:p+b]
            W = np.asfortranarray(apply(Q[:, s:p]))
            applied += b
            H[:p, s:p] = _orthogonalize(Q[:, :p], W, lo)
            scale = max(scale, float(np.abs(np.diag(H)[s:p]).max()))
            Q[:, p:p + b], R = _new_block(Q[:, :p], W, rng, scale)
            full = p + b > m
            # at a full basis; and after every block once only a few pairs are left (a dense
            # eigen-solve of the small projected matrix costs much less than a block step)
            if full or (p >= k and k - n_conv <= 2 * b):
                theta, S, n_conv = ritz(p, s, R)
                if full or n_conv >= k:
                    break
            H[p:p + b, s:p] = R
            lo, s, p = s, p, p + b
        log.debug("block Lanczos cycle %d: basis %d, %d of %d converged, %d applications",
                  cycle, p, n_conv, k, applied)
        if progress is not None:
            progress(min(n_conv, k), k)
        if n_conv >= k:
            j = min(k, theta.size)
            _rotate_basis(Q, p, S[:, :j])
            return theta[:j], Q[:, :j], applied
        # thick restart: best Ritz vectors, then the residual block; arrowhead coupling R S
        _rotate_basis(Q, p, S[:, :keep])
        Q[:, keep:keep + b] = Q[:, p:p + b]
        H[:] = 0.0
        H[np.arange(keep), np.arange(keep)] = theta[:keep]
        H[:keep, keep:keep + b] = (R @ S[s:p, :keep]).T
        lo, s, p = 0, keep, keep + b
    raise LanczosNoConvergence(
        f"block Lanczos: {n_conv} of {k} eigenpairs converged after {max_restarts} restarts.")


def smallest_eigenpairs_diagonal_mass(A: sp.spmatrix, d: NDArray, k: int, *, sigma: float,
                                      k_accurate: int | None = None,
                                      block: int = BLOCK, tol: float = TOL,
                                      max_restarts: int = 200, seed: int = 20130701,
                                      solve: Solve | None = None,
                                      progress: Progress | None = None
                                      ) -> tuple[FloatArray, FloatArray, dict[str, object]]:
    """The ``k`` smallest eigenpairs of ``A x = λ diag(d) x`` by shift-invert block Lanczos.

    Parameters
    ----------
    block : int
        Block size of the Lanczos iteration.
    tol : float
        Relative residual the first ``k_accurate`` pairs converge to.
    max_restarts : int
        Bound on the restart cycles.
    seed : int
        Seed of the starting block.
    A : sparse, shape (n, n)
        Symmetric positive semi-definite.
    d : ndarray, shape (n,)
        Positive diagonal of the mass matrix (integrated vertex areas for the LB problem).
    k : int
        Number of eigenpairs; ``n`` must exceed the Lanczos basis (about ``2k + 3·block``).
    sigma : float
        Negative shift: ``A - σ diag(d)`` must be positive definite.
    k_accurate : int, optional
        Only the first ``k_accurate`` pairs (default all ``k``) converge to ``tol``; the rest are a
        buffer converged to a relative residual of :data:`BUFFER_TOL` (enough for eigenvalues).
    solve : callable, optional
        A solver of ``A - σ diag(d)`` (as from :func:`factorize_spd`) if one is at hand; else
        it is factorized here.
    progress : callable, optional
        ``progress(converged, k)`` after each restart cycle of the main iteration.

    Returns
    -------
    evals : ndarray, shape (k,), ascending
    evecs : ndarray, shape (n, k), ``diag(d)``-orthonormal (signs not normalized)
    info : dict
        ``backend`` (``"cholmod"``, ``"superlu"``, or ``"given"`` for a ``solve`` passed in that
        :func:`factorize_spd` did not make; see :func:`factorization_backend`) and
        ``solves`` (vectors solved for).

    Raises
    ------
    LanczosNoConvergence
        If fewer than ``k`` Ritz pairs converge within ``max_restarts`` restarts.
    """
    d = np.asarray(d, dtype=np.float64)
    if sigma >= 0:
        raise ValueError(f"sigma must be negative for a positive semi-definite A, got {sigma}.")
    if d.ndim != 1 or d.shape[0] != A.shape[0] or not np.all(d > 0):
        raise ValueError("the mass diagonal must be positive with one entry per unknown.")
    if solve is None:
        solve, backend = factorize_spd(sp.csc_matrix(A) - sigma * sp.diags(d))
    else:
        backend = factorization_backend(solve)
    sq = np.sqrt(d)[:, None]

    def apply(X: FloatArray) -> FloatArray:
        # the scalings also convert the layout: row-major for the solver, column-major back
        return np.multiply(sq, solve(np.multiply(sq, X, order="C")), order="F")

    k_acc = k if k_accurate is None else k_accurate
    theta, Y, applied = _block_lanczos(apply, A.shape[0], k, block=block, tol=tol,
                                       k_accurate=k_acc, max_restarts=max_restarts, seed=seed,
                                       progress=progress)
    # A block Krylov space holds at most `block` vectors of one eigenspace (more only through
    # round-off). When a cluster that large shows up, search the orthogonal complement of what
    # was found for further copies until none lies in the wanted range.
    rounds = 0
    while _largest_cluster(theta) >= block and Y.shape[0] > Y.shape[1] + basis_size(block, block):
        Yc = Y

        def deflated(X: FloatArray, Yc: FloatArray = Yc) -> FloatArray:
            X = X - _times(Yc, Yc.T @ X)
            W = apply(X)
            return W - _times(Yc, Yc.T @ W)

        rounds += 1
        # only copies inside the wanted range matter: pairs of the deflated operator above θ_k
        t2, Y2, extra = _block_lanczos(deflated, A.shape[0], block, block=block, tol=tol,
                                       k_accurate=block, max_restarts=max_restarts,
                                       seed=seed + rounds, floor=float(theta[-1]))
        applied += extra
        new = t2 > theta[-1]
        if not new.any():
            break
        theta = np.concatenate([theta, t2[new]])
        Y = np.asfortranarray(np.hstack([Y, Y2[:, new]]))
        order = np.argsort(-theta, kind="stable")[:k]
        theta, Y = theta[order], Y[:, order]
    Y = np.divide(Y, sq, order="C")  # row-major, as the eigenbasis is used (rows gathered)
    return sigma + 1.0 / theta, Y, {"backend": backend, "solves": applied}
