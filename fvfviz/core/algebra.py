"""The algebra of functional vector fields (paper Sections 2 and 5): approximately Killing fields
(commuting with the Laplacian), Lie brackets (commutators), the covariant derivative (Koszul
formula) and the symmetrization of functions (the kernel of an operator).

Sign conventions: ``D_V f = ⟨∇f, V⟩`` and ``[V, W] ↔ D_V D_W - D_W D_V`` (paper Eq. 5), so that
``[V, W] f = V(W f) - W(V f)``.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike

from . import dec
from ._types import FloatArray
from .eigsolve import canonical_signs
from .fvf import face_to_vertex_operator
from .lb_basis import LBBasis
from .space import FVFSpace

__all__ = [
    "akvf",
    "commutator_residual",
    "covariant_derivative",
    "lie_bracket",
    "min_functions_for",
    "symmetrize",
]


def commutator_residual(lb: LBBasis, D: ArrayLike) -> float:
    """``‖D Λ - Λ D‖_F / ‖D Λ‖_F`` for a spectral operator ``D`` (N_f × N_f), ``Λ`` the LB
    eigenvalues over the largest: how far the field is from Killing (the residual of
    :func:`akvf`; 0 for an exact Killing field resolved by the basis).

    Parameters
    ----------
    lb : LBBasis
        The eigenbasis ``D`` is written in.
    D : array_like, shape (N_f, N_f)
        A spectral operator.
    """
    Dm = np.asarray(D, dtype=np.float64)
    lam = lb.normalized_evals
    den = float(np.linalg.norm(Dm * lam[None, :]))
    return float(np.linalg.norm(Dm * (lam[None, :] - lam[:, None])) / den) if den > 0 else 0.0


def min_functions_for(n_basis_fields: int) -> int:
    """The smallest ``N_f`` for which the AKVF commutator ``[D_V, Λ]`` determines ``N_D`` fields:
    its ``N_f (N_f - 1)`` off-diagonal entries must be at least ``2 N_D`` (with fewer, some
    non-zero field has residual 0 whatever the shape), and at least 6.

    Parameters
    ----------
    n_basis_fields : int
        ``N_D``.
    """
    return max(6, math.ceil(0.5 + math.sqrt(0.25 + 2 * n_basis_fields)))


def akvf(space: FVFSpace, n_fields: int = 1) -> tuple[FloatArray, FloatArray]:
    """Approximate Killing vector fields: the fields whose operator commutes best with ``Λ``.

    ``Λ`` is the diagonal of LB eigenvalues normalized by the largest one. The objective is the
    relative commutator residual ``r(V) = ‖D_V Λ - Λ D_V‖_F / ‖D_V Λ‖_F``: the generalized
    eigenproblem ``(CᵀC) a = r² (EᵀE) a`` (:meth:`FVFSpace.killing_energy`,
    :meth:`FVFSpace.operator_scale`), so the order of the fields, the reported residuals and any
    threshold on them agree. (The unit-L2 energy ``‖C a‖`` alone favours fields the truncated
    LB basis barely sees — their operators are small, not Killing.)

    Fields whose residuals agree to :data:`AKVF_DEGENERATE_RTOL` (a degenerate Killing space, such
    as the sphere's rotations) come in a canonical basis of their span, the same on every
    platform (the span's basis an eigensolver returns depends on round-off).

    Parameters
    ----------
    space : FVFSpace
    n_fields : int, default: 1
        How many fields, ``1..N_D``.

    Returns
    -------
    coeffs : ndarray, shape (n_fields, N_D)
        Ordered by residual, each with ``aᵀ G a = 1`` (unit L2 field) and canonical sign.
    residuals : ndarray, shape (n_fields,)
        ``r(V)`` for each field, ascending (tied fields, within :data:`AKVF_DEGENERATE_RTOL`, in
        their canonical order).

    Raises
    ------
    ValueError
        ``n_fields`` outside ``1..N_D``, or ``N_f`` below :func:`min_functions_for` ``(N_D)``.
    """
    if not 1 <= n_fields <= space.n_basis_fields:
        raise ValueError(f"n_fields must be in 1..{space.n_basis_fields} (the basis size), got {n_fields}.")
    need = min_functions_for(space.n_basis_fields)
    if space.n_functions < need:
        raise ValueError(
            f"n_functions={space.n_functions} is too small for {space.n_basis_fields} basis fields: the "
            f"commutator with the Laplacian has only N_f(N_f-1) = "
            f"{space.n_functions * (space.n_functions - 1)} entries, so some field has residual 0 "
            f"on any shape. Use n_functions >= {need} or fewer basis fields.")
    Q, B = space.killing_energy(), space.operator_scale()
    eps = 1e-10 * max(float(np.trace(B)), np.finfo(float).tiny) / space.n_basis_fields
    scale = float(np.trace(B)) / max(float(np.trace(space.gram)), np.finfo(float).tiny)
    _, vecs = sla.eigh(Q, B + eps * scale * space.gram)
    res = _residuals(Q, B, vecs)
    order = np.argsort(res, kind="stable")
    vecs, res = vecs[:, order], res[order]
    vecs = canonical_signs(vecs / np.sqrt(np.einsum("ij,ik,kj->j", vecs, space.gram, vecs)))
    # a (numerically) degenerate Killing space is returned in a canonical basis of its span
    tied = set(np.flatnonzero(np.diff(res) <= AKVF_DEGENERATE_RTOL * np.maximum(res[1:], 1e-300)))
    start = 0
    while start < n_fields:
        end = start + 1
        while end - 1 in tied:
            end += 1
        if end - start > 1:
            vecs[:, start:end] = _canonical_span(space, vecs[:, start:end])
            res[start:end] = _residuals(Q, B, vecs[:, start:end])
        start = end
    return vecs[:, :n_fields].T, res[:n_fields]


def _residuals(Q: FloatArray, B: FloatArray, vecs: FloatArray) -> FloatArray:
    """:func:`commutator_residual` of the fields ``vecs`` (N_D, k) from the quadratic forms
    ``Q`` = :meth:`FVFSpace.killing_energy` and ``B`` = :meth:`FVFSpace.operator_scale`:
    ``r² = aᵀQa / aᵀBa`` (the same sums, in O(N_D² k) instead of forming each operator)."""
    num = np.einsum("ij,ij->j", vecs, Q @ vecs)
    den = np.einsum("ij,ij->j", vecs, B @ vecs)
    return np.sqrt(np.maximum(num, 0.0) / np.where(den > 0, den, np.inf))


#: AKVFs whose residuals agree to this relative tolerance span one (numerically) degenerate
#: Killing space, such as the sphere's three rotations: which basis of it an eigensolver returns
#: depends on round-off (BLAS, platform), so :func:`akvf` returns a canonical one.
AKVF_DEGENERATE_RTOL = 1e-3


def _canonical_span(space: FVFSpace, vecs: FloatArray) -> FloatArray:
    """A G-orthonormal basis of the span of the fields ``vecs`` (N_D, k) that depends only on the
    span and the mesh's placement: ordered by the singular values of their inner products with six fixed
    probe fields (rotations about the x, y, z axes through the area centroid, then the constant
    x, y, z directions, weighted 1, 1/2, ..., 1/32 so the values differ), each signed so that its
    largest inner product is positive."""
    mesh = space.mesh
    A = dec.face_areas(mesh)
    c = mesh.vertices[mesh.faces].mean(axis=1)
    c0 = (A[:, None] * c).sum(axis=0) / A.sum()
    axes = np.eye(3)
    probes = np.concatenate([np.cross(axes[:, None, :], (c - c0)[None]),
                             np.broadcast_to(axes[:, None, :], (3, *c.shape))])
    probes *= (0.5 ** np.arange(6))[:, None, None]
    inner = np.stack([space.basis.inner(T, A) for T in probes], axis=1)  # (N_D, 6)
    Ginv = np.linalg.cholesky(vecs.T @ space.gram @ vecs)  # orthonormalize the span first
    basis = sla.solve_triangular(Ginv, vecs.T, lower=True).T  # (N_D, k), G-orthonormal
    M = basis.T @ inner  # (k, 6): ⟨V_a, T_j⟩
    U, _, _ = np.linalg.svd(M, full_matrices=False)
    out = basis @ U  # the same span, G-orthonormal, ordered by singular value
    proj = U.T @ M
    idx = np.argmax(np.abs(proj), axis=1)
    sign = np.sign(proj[np.arange(proj.shape[0]), idx])
    return out * np.where(sign == 0, 1.0, sign)[None, :]


def lie_bracket(space: FVFSpace, a: ArrayLike, b: ArrayLike, *, block: int | None = None
                ) -> tuple[FloatArray, float]:
    """``[V_a, V_b]`` from ``D_a D_b - D_b D_a`` projected on the basis operators (Eq. 5).

    The product of two truncated operators is wrong in its high-frequency rows and columns
    (``D`` maps the top eigenfunctions partly outside the basis), so the commutator is formed in
    the full ``N_f`` basis and matched on its leading ``block × block`` sub-matrix only, by the
    fields resolvable there (:meth:`FVFSpace.n_low_fields`).

    Parameters
    ----------
    space : FVFSpace
    a, b : array_like, shape (N_D,)
        Coefficients of the two fields in the basis fields.
    block : int, optional
        Default :meth:`FVFSpace.product_block` (``N_f // 3``). ``N_f`` uses the whole matrix
        (the plain projection of Section 3.2; much less accurate: see the tests).

    Returns
    -------
    coeffs : ndarray, shape (N_D,)
    relative_residual : float
        How far the commutator block is from the span of the basis operators' blocks.
    """
    Da, Db = space.operator(a), space.operator(b)
    k = space.product_block() if block is None else int(block)
    n_low = space.n_low_fields(k) if 1 <= k <= space.n_functions else None  # else: the error
    return space.project_operator(Da @ Db - Db @ Da, block=k, n_leading=n_low)


def covariant_derivative(space: FVFSpace, a: ArrayLike, b: ArrayLike) -> FloatArray:
    """``∇_X Y`` for ``X = Σ a_i ψ_i``, ``Y = Σ b_i ψ_i`` through the Koszul formula (Eq. 7).

    For every basis field ``Z = ψ_k``::

        2∫⟨∇_X Y, Z⟩ = ∫X⟨Y,Z⟩ + ∫Y⟨Z,X⟩ - ∫Z⟨X,Y⟩ + ∫⟨[X,Y],Z⟩ - ∫⟨[Y,Z],X⟩ + ∫⟨[Z,X],Y⟩

    Directional derivatives of the pointwise products ``⟨·,·⟩`` (per face, averaged to vertices
    by ``P``) use ``∫ X(g) = Σ_r A_r ⟨∇g, X⟩_r`` (no integration by parts, so meshes with
    boundary are fine); brackets use :func:`lie_bracket`'s block projection. Brackets
    ``[Y, ψ_k]`` with high-frequency ``ψ_k`` leave the basis, so the formula is tested only
    against the fields whose eigenvalue is at most ``λ`` at the end of the product block
    (:meth:`FVFSpace.product_block`): the result lives in their span.

    Parameters
    ----------
    space : FVFSpace
    a, b : array_like, shape (N_D,)
        Coefficients of ``X`` and ``Y`` in the basis fields.

    Returns
    -------
    ndarray, shape (N_D,)
        Coefficients of ``∇_X Y`` (zero beyond the low-frequency fields).
    """
    mesh = space.mesh
    A = dec.face_areas(mesh)
    psi = space.basis.fields  # (N_D, m, 3)
    X, Y = space.field(a), space.field(b)
    G = dec.gradient_matrix(mesh)
    P = face_to_vertex_operator(mesh)

    def grad_of_face_scalar(g: FloatArray) -> FloatArray:
        """Gradient (m, 3, k) of the vertex averages of per-face scalars g (m, k)."""
        return (G @ (P @ g)).reshape(mesh.n_faces, 3, -1)

    def integral_of_derivative(V: FloatArray, g: FloatArray) -> FloatArray:
        """∫ V(g_k) for per-face scalars g (m, k): shape (k,)."""
        return np.einsum("r,rc,rck->k", A, V, grad_of_face_scalar(g))

    yz = np.einsum("rc,krc->rk", Y, psi)
    zx = np.einsum("rc,krc->rk", X, psi)
    xy = np.einsum("rc,rc->r", X, Y)[:, None]
    t1 = integral_of_derivative(X, yz)
    t2 = integral_of_derivative(Y, zx)
    gxy = grad_of_face_scalar(xy)[:, :, 0]
    t3 = -np.einsum("r,krc,rc->k", A, psi, gxy)
    Dx, Dy = space.operator(a), space.operator(b)
    k = space.product_block()
    c_xy, _ = space.project_operator(Dx @ Dy - Dy @ Dx, block=k)
    T = space.ops
    c_yz, _ = space.project_operator(Dy[None] @ T - T @ Dy[None], block=k)  # [Y, ψ_k]
    c_zx, _ = space.project_operator(T @ Dx[None] - Dx[None] @ T, block=k)  # [ψ_k, X]
    Ga, Gb = space.gram @ space._coeffs(a), space.gram @ space._coeffs(b)
    t4 = space.gram @ c_xy
    t5 = -(c_yz @ Ga)
    t6 = c_zx @ Gb
    rhs = 0.5 * (t1 + t2 + t3 + t4 + t5 + t6)
    n_low = space.n_low_fields(k)
    out = np.zeros(space.n_basis_fields)
    out[:n_low] = sla.solve(space.gram[:n_low, :n_low], rhs[:n_low], assume_a="pos")
    return out


def symmetrize(lb: LBBasis, D: FloatArray, f: ArrayLike, *, tol: float = 0.02
               ) -> tuple[FloatArray, int]:
    """Project ``f`` on the numerical kernel of ``D_V`` (paper Section 5.2, Fig. 10).

    The kernel is spanned by the right singular vectors of ``D`` whose singular values are below
    ``tol`` times the largest one (always including the constants).

    Parameters
    ----------
    lb : LBBasis
    D : ndarray, shape (N_f, N_f)
        Spectral operator of the field (:func:`~fvfviz.core.fvf.spectral_operator`).
    f : array_like, shape (n,)
        Vertex values (only their projection on the eigenbasis is kept).
    tol : float, default: 0.02
        Relative threshold on the singular values of ``D``.

    Returns
    -------
    f_sym : ndarray, shape (n,)
        Vertex values.
    kernel_dim : int
    """
    _, s, vt = np.linalg.svd(D)
    ker = vt if s[0] <= np.finfo(float).tiny else vt[s < tol * s[0]]  # V = 0: everything
    c = lb.project(np.asarray(f, dtype=np.float64))
    return lb.reconstruct(ker.T @ (ker @ c)), int(ker.shape[0])
