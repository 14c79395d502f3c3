"""Operator algebra on functional vector fields (paper Sections 2 and 5).

Everything here works in a :class:`FVFSpace`: the first ``N_f`` Laplace–Beltrami eigenfunctions
(functions), ``N_D`` basis fields ``ψ_i`` and their spectral operators ``D_i = D^LB_{ψ_i}``
(``N_f × N_f``). A vector field is a coefficient vector ``a`` (shape ``(N_D,)``), its field is
``Σ a_i ψ_i`` (per face, pointwise) and its operator ``Σ a_i D_i``.

Sign conventions: ``D_V f = ⟨∇f, V⟩`` and ``[V, W] ↔ D_V D_W - D_W D_V`` (paper Eq. 5), so that
``[V, W] f = V(W f) - W(V f)``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from . import dec, lanczos
from .eigen import (
    DEGENERATE_RTOL,
    LBBasis,
    VectorFieldBasis,
    canonical_signs,
    laplacian_eigenbasis,
    shift,
    smallest_eigenpairs,
    vector_field_basis,
)
from .fvf import as_face_field, face_to_vertex_operator, fvf_operator_mesh, operator_basis
from .maps import (
    TransportResult,
    differential_transport,
    fmap_from_p2p,
    map_quality,
    transport,
)
from .mesh import TriMesh, readonly
from .singularities import singularity_directions
from .trace import advect_vertices, crossing_time

__all__ = [
    "FVFSpace",
    "IndefiniteEnergyWarning",
    "SelfMap",
    "TransportResult",
    "akvf",
    "commutator_residual",
    "covariant_derivative",
    "design",
    "differential_transport",
    "flow",
    "flow_hat",
    "flow_trace",
    "fmap_from_p2p",
    "joint_design",
    "killing_baseline",
    "lie_bracket",
    "map_quality",
    "self_map",
    "symmetrize",
    "transport",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class FVFSpace:
    """Bases and basis operators of one mesh: the setting of every design problem.

    Attributes
    ----------
    mesh : TriMesh
    lb : LBBasis
        ``N_f`` eigenfunctions.
    basis : VectorFieldBasis
        ``N_D`` fields ``ψ_i``.
    ops : ndarray, shape (N_D, N_f, N_f)
        ``D^LB_{ψ_i}`` (Eq. 12), read-only.
    gram : ndarray, shape (N_D, N_D)
        ``Σ_r A_r ⟨ψ_i, ψ_j⟩`` (the identity for the gradient basis on closed meshes).
    """

    mesh: TriMesh
    lb: LBBasis
    basis: VectorFieldBasis
    ops: FloatArray
    gram: FloatArray
    _cache: dict[str, NDArray] = field(default_factory=dict, repr=False)

    @classmethod
    def build(cls, mesh: TriMesh, *, n_functions: int = 100, n_fields: int = 100,
              kind: str = "gradient", dtype: type = np.float64) -> FVFSpace:
        """Compute the bases and the operator tensor.

        Parameters
        ----------
        n_functions : int
            ``N_f``, number of LB eigenfunctions.
        n_fields : int
            ``N_D``, number of basis fields.
        kind : {"gradient", "hodge"}
            See :func:`~fvfviz.core.eigen.vector_field_basis`.
        dtype : numpy float type
            Precision of the operator-tensor products (see
            :func:`~fvfviz.core.fvf.operator_basis`); the tensor is stored in float64.
        """
        n_functions = int(min(n_functions, mesh.n_vertices))
        lb = laplacian_eigenbasis(mesh, n_functions, keep_factor=True)
        vb = vector_field_basis(mesh, n_fields, kind=kind, lb=lb)
        return cls.from_bases(mesh, lb.without_factor(), vb, dtype=dtype)

    @classmethod
    def from_bases(cls, mesh: TriMesh, lb: LBBasis, basis: VectorFieldBasis, *,
                   dtype: type = np.float64,
                   progress: Callable[[int, int], None] | None = None) -> FVFSpace:
        """Assemble the operator tensor for given bases (``progress`` as in
        :func:`~fvfviz.core.fvf.operator_basis`)."""
        if lb.mesh_key != mesh.key or basis.mesh_key != mesh.key:
            raise ValueError("the bases were computed on a different mesh.")
        ops = operator_basis(mesh, lb, basis, dtype=dtype, progress=progress)
        gram = basis.gram(dec.face_areas(mesh))
        return cls(mesh, lb, basis, readonly(ops), readonly(gram))

    @property
    def n_functions(self) -> int:
        return self.lb.size

    @property
    def n_fields(self) -> int:
        return self.basis.size

    def operator(self, coeffs: ArrayLike) -> FloatArray:
        """``Σ a_i D_i``, shape (N_f, N_f)."""
        return np.tensordot(self._coeffs(coeffs), self.ops, axes=1)

    def field(self, coeffs: ArrayLike) -> FloatArray:
        """``Σ a_i ψ_i``, shape (m, 3), pointwise."""
        return self.basis.combine(self._coeffs(coeffs))

    def coefficients(self, field: ArrayLike) -> FloatArray:
        """L2 projection of a per-face field on the basis: ``G⁻¹ Σ_r A_r ⟨ψ_i, V⟩``."""
        V = as_face_field(self.mesh, field)
        rhs = self.basis.inner(V, dec.face_areas(self.mesh))
        return sla.solve(self.gram, rhs, assume_a="pos")

    def project_operator(self, D: ArrayLike, *, block: int | None = None,
                         n_fields: int | None = None) -> tuple[FloatArray, float]:
        """Coefficients of the basis combination closest to ``D`` (Frobenius), and the
        relative residual ``‖Σ a_i D_i - D‖ / ‖D‖``. Several operators: shape (k, N_f, N_f).

        ``block`` compares only the leading ``block × block`` sub-matrices (low frequencies);
        products of truncated operators are accurate only there (see :func:`lie_bracket`).
        ``n_fields`` solves for the leading basis fields only (the others get 0): in a small
        block the high fields are nearly invisible, and the least-squares problem would be
        underdetermined and decided by round-off.
        """
        Dm = np.asarray(D, dtype=np.float64)
        k = self.n_functions if block is None else int(block)
        if not 1 <= k <= self.n_functions:
            raise ValueError(f"block must be in 1..{self.n_functions}, got {block}.")
        n = self.n_fields if n_fields is None else int(n_fields)
        A = self._design_matrix(k, n)
        b = Dm[..., :k, :k].reshape(-1, k * k).T
        coeffs = np.zeros((self.n_fields, b.shape[1]))
        coeffs[:n] = np.linalg.lstsq(A, b, rcond=None)[0]
        nb = np.linalg.norm(b, axis=0)
        res = np.linalg.norm(A @ coeffs[:n] - b, axis=0) / np.where(nb > 0, nb, 1.0)
        if Dm.ndim == 2:
            return coeffs[:, 0], float(res[0])
        return coeffs.T, float(res.max())

    def _design_matrix(self, k: int, n: int) -> FloatArray:
        key = f"A{k},{n}"
        if key not in self._cache:
            self._cache[key] = readonly(self.ops[:n, :k, :k].reshape(n, -1).T.copy())
        return self._cache[key]

    def killing_energy(self) -> FloatArray:
        """``CᵀC`` with ``C a = vec(D_a Λ - Λ D_a)`` and ``Λ = diag(λ) / λ_max``: the AKVF
        energy of :func:`akvf`, shape (N_D, N_D), computed once per space (from the operator
        tensor directly: ``Σ_kl T_ikl T_jkl (λ_l - λ_k)²``)."""
        if "killing" not in self._cache:
            lam = _normalized_evals(self.lb)
            self._cache["killing"] = readonly(self._weighted_gram((lam[None, :] - lam[:, None]) ** 2))
        return self._cache["killing"]

    def operator_scale(self) -> FloatArray:
        """``EᵀE`` with ``E a = vec(D_a Λ)``, shape (N_D, N_D): the squared size against which
        :func:`akvf` measures the commutator (``Σ_kl T_ikl T_jkl λ_l²``)."""
        if "scale" not in self._cache:
            lam = _normalized_evals(self.lb)
            self._cache["scale"] = readonly(self._weighted_gram(np.broadcast_to(
                lam[None, :] ** 2, (self.n_functions, self.n_functions))))
        return self._cache["scale"]

    def _weighted_gram(self, w: FloatArray) -> FloatArray:
        """``Σ_kl T_ikl T_jkl w_kl`` over the operator tensor, by blocks of rows ``k``."""
        nd, nf = self.n_fields, self.n_functions
        out = np.zeros((nd, nd))
        step = max(1, (1 << 24) // max(1, nd * nf))
        for k0 in range(0, nf, step):
            blk = self.ops[:, k0:k0 + step, :].reshape(nd, -1)
            out += (blk * w[k0:k0 + step].ravel()) @ blk.T
        return 0.5 * (out + out.T)

    def product_block(self) -> int:
        """Default size ``k`` of the leading block in which products of operators are compared.

        The ``k`` in ``[N_f/4, N_f/3]`` with the largest relative eigenvalue gap
        ``(λ_k - λ_{k-1}) / λ_k``, so the block never splits an eigenspace (on a sphere with
        ``N_f = 100`` it is 25: the complete ℓ ≤ 4 harmonics). When that range lies inside one
        eigenspace (no gap above :data:`~fvfviz.core.eigen.DEGENERATE_RTOL`), the nearest ``k``
        outside it that ends an eigenspace (the smaller one on a tie), so the choice does not
        depend on round-off.
        """
        nf = self.n_functions
        lo, hi = max(1, nf // 4), max(1, nf // 3)
        if hi <= lo or nf < 2:
            return hi
        lam = self.lb.evals
        ks = np.arange(1, nf)
        gaps = (lam[ks] - lam[ks - 1]) / np.maximum(np.abs(lam[ks]), np.finfo(float).tiny)
        inside = (ks >= lo) & (ks <= hi)
        if gaps[inside].max() > DEGENERATE_RTOL:
            return int(ks[inside][int(np.argmax(gaps[inside]))])
        real = np.flatnonzero(gaps > DEGENERATE_RTOL)
        if real.size == 0:
            return hi
        dist = np.where(ks[real] < lo, lo - ks[real], ks[real] - hi)
        return int(ks[real][int(np.lexsort((ks[real], dist))[0])])

    def n_low_fields(self, block: int | None = None) -> int:
        """How many leading basis fields a ``block × block`` comparison resolves: those whose
        eigenvalue is at most ``λ_block`` (default block :meth:`product_block`)."""
        k = self.product_block() if block is None else int(block)
        lam = self.lb.evals[k - 1] * (1 + 1e-9)
        return max(1, int(np.sum(self.basis.evals <= lam)))

    def _coeffs(self, coeffs: ArrayLike) -> FloatArray:
        a = np.asarray(coeffs, dtype=np.float64)
        if a.shape != (self.n_fields,):
            raise ValueError(f"expected {self.n_fields} coefficients, got shape {a.shape}.")
        return a


# --------------------------------------------------------------------------------------------
# Killing fields, brackets, flows


def _commutator_stack(space: FVFSpace, M: FloatArray | None, sign: float) -> FloatArray:
    """Matrix whose column i is vec(D_i M - sign·M D_i).

    ``M = None`` means ``Λ/λ_max`` (diagonal, exact: all ``N_f²`` entries are used). For a
    functional map ``M`` the products of truncated matrices are compared on the leading
    :meth:`FVFSpace.product_block` only, as in :func:`lie_bracket`.
    """
    T = space.ops
    if M is None:
        lam = _normalized_evals(space.lb)
        C = T * (lam[None, None, :] - sign * lam[None, :, None])
    else:
        k = space.product_block()
        C = (T @ M - sign * np.einsum("kl,ilj->ikj", M, T))[:, :k, :k]
    return C.reshape(space.n_fields, -1).T


def _smallest_generalized(Q: FloatArray, G: FloatArray, n: int) -> tuple[FloatArray, FloatArray]:
    """The n smallest eigenpairs of ``Q a = μ G a`` (G positive definite), canonical signs."""
    mu, vecs = sla.eigh(0.5 * (Q + Q.T), 0.5 * (G + G.T))
    vecs = canonical_signs(vecs[:, :n])
    return np.maximum(mu[:n], 0.0), vecs


def _normalized_evals(lb: LBBasis) -> FloatArray:
    """``Λ``: the LB eigenvalues over the largest (dimensionless AKVF residuals)."""
    return lb.evals / max(float(lb.evals[-1]), np.finfo(float).tiny)


def commutator_residual(lb: LBBasis, D: ArrayLike) -> float:
    """``‖D Λ - Λ D‖_F / ‖D Λ‖_F`` for a spectral operator ``D`` (N_f × N_f), ``Λ`` the LB
    eigenvalues over the largest: how far the field is from Killing (the residual of
    :func:`akvf`; 0 for an exact Killing field resolved by the basis)."""
    Dm = np.asarray(D, dtype=np.float64)
    lam = _normalized_evals(lb)
    den = float(np.linalg.norm(Dm * lam[None, :]))
    return float(np.linalg.norm(Dm * (lam[None, :] - lam[:, None])) / den) if den > 0 else 0.0


def min_functions_for(n_fields: int) -> int:
    """The smallest ``N_f`` for which the AKVF commutator ``[D_V, Λ]`` determines ``N_D`` fields:
    its ``N_f (N_f - 1)`` off-diagonal entries must be at least ``2 N_D`` (with fewer, some
    non-zero field has residual 0 whatever the shape), and at least 6."""
    return max(6, math.ceil(0.5 + math.sqrt(0.25 + 2 * n_fields)))


def akvf(space: FVFSpace, n_fields: int = 1) -> tuple[FloatArray, FloatArray]:
    """Approximate Killing vector fields: the fields whose operator commutes best with ``Λ``.

    ``Λ`` is the diagonal of LB eigenvalues normalized by the largest one. The objective is the
    relative commutator residual ``r(V) = ‖D_V Λ - Λ D_V‖_F / ‖D_V Λ‖_F``: the generalized
    eigenproblem ``(CᵀC) a = r² (EᵀE) a`` (:meth:`FVFSpace.killing_energy`,
    :meth:`FVFSpace.operator_scale`), so the order of the fields, the reported residuals and any
    threshold on them agree. (The unit-L2 energy ``‖C a‖`` alone favours fields the truncated
    LB basis barely sees — their operators are small, not Killing.)

    Returns
    -------
    coeffs : ndarray, shape (n_fields, N_D)
        Ordered by residual, each with ``aᵀ G a = 1`` (unit L2 field) and canonical sign.
    residuals : ndarray, shape (n_fields,)
        ``r(V)`` for each field, ascending.

    Raises
    ------
    ValueError
        ``n_fields`` outside ``1..N_D``, or ``N_f`` below :func:`min_functions_for` ``(N_D)``.
    """
    if not 1 <= n_fields <= space.n_fields:
        raise ValueError(f"n_fields must be in 1..{space.n_fields} (the basis size), got {n_fields}.")
    need = min_functions_for(space.n_fields)
    if space.n_functions < need:
        raise ValueError(
            f"n_functions={space.n_functions} is too small for {space.n_fields} basis fields: the "
            f"commutator with the Laplacian has only N_f(N_f-1) = "
            f"{space.n_functions * (space.n_functions - 1)} entries, so some field has residual 0 "
            f"on any shape. Use n_functions >= {need} or fewer basis fields.")
    Q, B = space.killing_energy(), space.operator_scale()
    eps = 1e-10 * max(float(np.trace(B)), np.finfo(float).tiny) / space.n_fields
    scale = float(np.trace(B)) / max(float(np.trace(space.gram)), np.finfo(float).tiny)
    _, vecs = sla.eigh(Q, B + eps * scale * space.gram)
    res = np.array([commutator_residual(space.lb, space.operator(vecs[:, j]))
                    for j in range(vecs.shape[1])])
    order = np.argsort(res, kind="stable")[:n_fields]
    vecs = vecs[:, order]
    vecs = vecs / np.sqrt(np.einsum("ij,ik,kj->j", vecs, space.gram, vecs))[None, :]
    return canonical_signs(vecs).T, res[order]


def lie_bracket(space: FVFSpace, a: ArrayLike, b: ArrayLike, *, block: int | None = None
                ) -> tuple[FloatArray, float]:
    """``[V_a, V_b]`` from ``D_a D_b - D_b D_a`` projected on the basis operators (Eq. 5).

    The product of two truncated operators is wrong in its high-frequency rows and columns
    (``D`` maps the top eigenfunctions partly outside the basis), so the commutator is formed in
    the full ``N_f`` basis and matched on its leading ``block × block`` sub-matrix only, by the
    fields resolvable there (:meth:`FVFSpace.n_low_fields`).

    Parameters
    ----------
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
    return space.project_operator(Da @ Db - Db @ Da, block=k, n_fields=n_low)


def flow(lb: LBBasis, D: FloatArray, f: ArrayLike, t: float | ArrayLike) -> FloatArray:
    """``f ∘ Φ^t = exp(t D_V) f`` (Lemma 2.5) in the LB basis.

    Parameters
    ----------
    lb : LBBasis
    D : ndarray, shape (N_f, N_f)
        Spectral operator of the field (e.g. :func:`~fvfviz.core.fvf.spectral_fvf`).
    f : array_like, shape (n,)
        Vertex values; only its projection on the ``N_f`` eigenfunctions is flowed.
    t : float or sequence of float

    Returns
    -------
    ndarray, shape (n,) for a scalar ``t``, else (len(t), n)
    """
    c = lb.project(np.asarray(f, dtype=np.float64))
    ts = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if not np.isfinite(ts).all():
        raise ValueError("flow times must be finite.")
    out = np.stack([lb.reconstruct(sla.expm(tk * D) @ c) for tk in ts])
    return out[0] if np.ndim(t) == 0 else out


#: ``t ‖D_V‖₁`` above which :func:`flow_hat` refuses (``expm_multiply``'s cost grows with it).
HAT_FLOW_MAX_NORM = 1e5


def flow_hat(mesh: TriMesh, field: ArrayLike, f: ArrayLike, t: float | ArrayLike) -> FloatArray:
    """``exp(t D_V) f`` with the sparse hat-basis operator (``expm_multiply``), no truncation.

    Not a usable flow on real meshes: ``D_V`` has eigenvalues with large positive real parts
    where vertex areas are tiny (cat-00: ~3e3), so ``exp(t D_V)`` grows without bound; compare
    with :func:`flow_trace`. Raises ``ValueError`` when ``|t| ‖D_V‖₁`` exceeds
    :data:`HAT_FLOW_MAX_NORM` (the cost of ``expm_multiply`` grows with it).
    """
    D = fvf_operator_mesh(mesh, field).tocsc()
    fa = np.asarray(f, dtype=np.float64)
    ts = np.atleast_1d(np.asarray(t, dtype=np.float64))
    norm = float(abs(D).sum(axis=0).max()) * float(np.abs(ts).max())
    if norm > HAT_FLOW_MAX_NORM:
        raise ValueError(f"|t| * ||D_V||_1 = {norm:.3g} is too large for the hat-basis exponential "
                         f"(> {HAT_FLOW_MAX_NORM:g}); use method='trace'.")
    out = np.stack([spla.expm_multiply(tk * D, fa) for tk in ts])
    return out[0] if np.ndim(t) == 0 else out


#: Face crossings per step of :func:`flow_trace` beyond which a long flow is composed of steps.
FLOW_STEP_CROSSINGS = 128


def flow_trace(mesh: TriMesh, field: ArrayLike, f: ArrayLike, t: float | ArrayLike, *,
               step_crossings: int = FLOW_STEP_CROSSINGS) -> tuple[FloatArray, int]:
    """``f ∘ Φ^t`` by characteristics: each vertex follows its exact flow line of the
    piecewise-constant field for time ``t`` (:func:`~fvfviz.core.trace.advect_vertices`) and
    takes the barycentric interpolation of ``f`` there (semi-Lagrangian).

    Stable for any field and time: every value is a convex combination of values of ``f``, so the
    result stays in ``[min f, max f]``. Second order in the mesh size on spheres. A time longer
    than ``step_crossings`` typical face crossings (:func:`~fvfviz.core.trace.crossing_time`) is
    composed of equal steps ``Δt``: ``f ∘ Φ^t = P^S (f ∘ Φ^r)`` with ``P`` the sparse
    interpolation matrix of one step, ``t = S Δt + r``, so the cost no longer grows with ``t``
    (each step interpolates once more, which smooths ``f`` slightly).

    Parameters
    ----------
    field : array_like, shape (m, 3)
        Per-face field (pointwise).
    f : array_like, shape (n,)
        Vertex values.
    t : float or sequence of float
        Any signs (negative times flow along ``-V``).
    step_crossings : int
        Crossings per step (see above).

    Returns
    -------
    values : ndarray, shape (n,) for a scalar ``t``, else (len(t), n)
    unfinished : int
        Lines stopped by the crossing bound before their time was used up (0 normally).
    """
    fa = np.asarray(f, dtype=np.float64)
    ts = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if not np.isfinite(ts).all():
        raise ValueError("flow times must be finite.")
    V = as_face_field(mesh, field)
    dt = step_crossings * crossing_time(mesh, V)
    out = np.empty((ts.size, mesh.n_vertices))
    unfinished = 0
    for sign in (1.0, -1.0):
        idx = np.flatnonzero(ts >= 0 if sign > 0 else ts < 0)
        if not idx.size:
            continue
        mag = np.abs(ts[idx])
        steps = np.floor(mag / dt).astype(np.int64) if math.isfinite(dt) else np.zeros(idx.size, int)
        rest = mag - steps * dt
        advs = advect_vertices(mesh, sign * V, rest)
        P = None
        if steps.max() > 0:
            one = advect_vertices(mesh, sign * V, [dt])[0]
            unfinished = max(unfinished, one.unfinished)
            P = one.matrix(mesh)
        for i, k, adv in zip(idx, steps, advs, strict=True):
            g = adv.interpolate(mesh, fa)
            for _ in range(int(k)):
                g = P @ g  # type: ignore[operator]
            out[i] = g
            unfinished = max(unfinished, adv.unfinished)
    return (out[0] if np.ndim(t) == 0 else out), unfinished


# --------------------------------------------------------------------------------------------
# Covariant derivative (Koszul formula, Eq. 7)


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
    out = np.zeros(space.n_fields)
    out[:n_low] = sla.solve(space.gram[:n_low, :n_low], rhs[:n_low], assume_a="pos")
    return out


# --------------------------------------------------------------------------------------------
# Maps between shapes


@dataclass(frozen=True)
class SelfMap:
    """A symmetry of a mesh as a vertex map, its functional map and its quality.

    Attributes
    ----------
    p2p : ndarray, shape (n,)
        ``p2p[i]``: the vertex nearest to the image of vertex ``i``.
    fmap : ndarray, shape (N_f, N_f)
        Functional map (pull-back) on spectral coefficients.
    mean_distance : float
        Mean distance from each image point to its matched vertex, in mean edge lengths
        (0 for an exact symmetry of the mesh, ≲ 0.5 for a good one).
    orthogonality_error : float
        ``‖CᵀC - I‖_F / √N_f`` (0 for an isometry represented exactly in the basis).
    """

    p2p: NDArray[np.int64]
    fmap: FloatArray
    mean_distance: float
    orthogonality_error: float


def _unit_or_point(value: ArrayLike, name: str, *, unit: bool = True) -> FloatArray:
    """A finite 3-vector (normalized when ``unit``), else a clear error."""
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a 3-vector of numbers, got {value!r}.") from None
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ValueError(f"{name} must be a finite 3-vector, got {value!r}.")
    if unit:
        n = float(np.linalg.norm(v))
        if n == 0:
            raise ValueError(f"{name} is the zero vector; give a direction, e.g. [0, 0, 1].")
        v = v / n
    return v


def self_map(mesh: TriMesh, lb: LBBasis, *, reflection_normal: ArrayLike | None = None,
             rotation_axis: ArrayLike | None = None, angle: float = math.pi,
             center: ArrayLike | None = None) -> SelfMap:
    """Functional map of a user-given reflection (plane) or rotation (axis, angle).

    Exactly one of ``reflection_normal`` (the plane's normal) or ``rotation_axis`` must be given;
    both pass through ``center`` (default: the area-weighted centroid). Vertices are matched to
    their mapped positions by nearest neighbour.
    """
    if (reflection_normal is None) == (rotation_axis is None):
        raise ValueError("give exactly one of reflection_normal or rotation_axis.")
    x = mesh.vertices
    w = dec.vertex_areas(mesh)
    c = (w[:, None] * x).sum(0) / w.sum()
    if center is not None:
        c = _unit_or_point(center, "center", unit=False)
    if reflection_normal is not None:
        n = _unit_or_point(reflection_normal, "reflection_normal")
        y = x - 2.0 * ((x - c) @ n)[:, None] * n
    else:
        assert rotation_axis is not None  # exactly one of the two is given (checked above)
        k = _unit_or_point(rotation_axis, "rotation_axis")
        if isinstance(angle, bool) or not (isinstance(angle, (int, float, np.number))
                                           and math.isfinite(float(angle))):
            raise ValueError(f"angle must be a finite number of radians, got {angle!r}.")
        R = sla.expm(angle * np.cross(np.eye(3), k))
        y = (x - c) @ R.T + c
    dist, p2p = cKDTree(x).query(y)
    e = mesh.edges
    h = float(np.linalg.norm(x[e[:, 0]] - x[e[:, 1]], axis=1).mean())
    C = fmap_from_p2p(lb, lb, p2p)
    ortho = float(np.linalg.norm(C.T @ C - np.eye(lb.size)) / math.sqrt(lb.size))
    return SelfMap(readonly(p2p.astype(np.int64)), readonly(C), float(dist.mean() / h), ortho)


# --------------------------------------------------------------------------------------------
# Design: one stacked least-squares problem


def default_singularity_radius(space: FVFSpace) -> float:
    """Radius at which :func:`design` imposes a prescribed singularity's winding: a quarter of
    the shortest wavelength ``2π / √λ`` among the basis fields (smaller circles are not resolved by
    the basis), at least three mean edge lengths."""
    lam = float(space.basis.evals.max())
    e = space.mesh.edges
    h = float(np.linalg.norm(space.mesh.vertices[e[:, 0]] - space.mesh.vertices[e[:, 1]], axis=1).mean())
    wavelength = 2 * math.pi / math.sqrt(lam) if lam > 0 else space.mesh.bbox_diagonal
    return max(0.25 * wavelength, 3 * h)


def _check_weight(value: float, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}.")
    w = float(value)
    if not (math.isfinite(w) and w >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}.")
    return w


def _constraint_rows(space: FVFSpace, *, directions: Sequence[tuple[int, ArrayLike]] = (),
                     zeros: Sequence[int] = (), killing: float = 0.0,
                     symmetries: Sequence[tuple[FloatArray, float]] = (),
                     antisymmetries: Sequence[tuple[FloatArray, float]] = (),
                     singularities: Sequence[tuple[int, str]] = (),
                     direction_weight: float = 1.0, zero_weight: float = 1.0,
                     singularity_weight: float = 1.0, singularity_radius: float | None = None
                     ) -> tuple[list[FloatArray], list[FloatArray], bool]:
    mesh = space.mesh
    killing = _check_weight(killing, "killing")
    direction_weight = _check_weight(direction_weight, "direction_weight")
    zero_weight = _check_weight(zero_weight, "zero_weight")
    singularity_weight = _check_weight(singularity_weight, "singularity_weight")
    if singularities:
        radius = (default_singularity_radius(space) if singularity_radius is None
                  else _check_weight(singularity_radius, "singularity_radius"))
        sing_dirs: list[tuple[int, FloatArray]] = []
        for vtx, kind in singularities:
            vtx = int(vtx)
            if not 0 <= vtx < mesh.n_vertices:
                raise ValueError(f"singularity at vertex {vtx}: vertices are 0..{mesh.n_vertices - 1}.")
            sing_dirs += singularity_directions(mesh, vtx, kind, radius=radius)
        zeros = [*zeros, *(int(v) for v, _ in singularities)]
    rows: list[FloatArray] = []
    rhs: list[FloatArray] = []
    inhom = False
    area = float(dec.face_areas(mesh).sum())
    # field values are per unit L2 norm ~ 1/sqrt(area); scale rows to be O(1)
    s = math.sqrt(area)
    normals = dec.face_normals(mesh)
    pointwise: list[tuple[int, float, FloatArray]] = []  # (face, weight, wanted vector)
    for face, vec in directions:
        face = int(face)
        if not 0 <= face < mesh.n_faces:
            raise ValueError(f"direction constraint at face {face}: faces are 0..{mesh.n_faces - 1}.")
        v = np.asarray(vec, dtype=np.float64)
        if v.shape != (3,) or not np.isfinite(v).all():
            raise ValueError(f"direction at face {face} must be a finite 3-vector, got {v!r}.")
        n = normals[face]
        t = v - np.dot(v, n) * n  # the tangential part
        if np.linalg.norm(t) <= 1e-6 * np.linalg.norm(v):
            raise ValueError(f"the direction at face {face} is along the face's normal "
                             f"{np.round(n, 4).tolist()}: it has no tangential part to prescribe.")
        pointwise.append((face, direction_weight, t))
        inhom = inhom or bool(np.any(t != 0))
    if singularities:
        pointwise += [(int(face), singularity_weight, v) for face, v in sing_dirs]
        inhom = True
    if zeros:
        vf = mesh.vertex_faces
        for vtx in zeros:
            vtx = int(vtx)
            if not 0 <= vtx < mesh.n_vertices:
                raise ValueError(f"zero constraint at vertex {vtx}: vertices are 0..{mesh.n_vertices - 1}.")
            pointwise += [(int(face), zero_weight, np.zeros(3)) for face in vf[vtx]]
    if pointwise:
        # the basis fields on the constrained faces only (a lazy basis never builds N_D x m x 3)
        psi = space.basis.at_faces(np.array([face for face, _, _ in pointwise]))
        for k, (_, wgt, want) in enumerate(pointwise):
            rows.append(wgt * s * psi[:, k, :].T)
            rhs.append(wgt * want)
    if killing:
        rows.append(killing * _commutator_stack(space, None, 1.0))
    for S, wgt in symmetries:
        rows.append(_check_weight(wgt, "a symmetry's weight")
                    * _commutator_stack(space, _check_fmap(space, S), 1.0))
    for S, wgt in antisymmetries:
        rows.append(_check_weight(wgt, "an antisymmetry's weight")
                    * _commutator_stack(space, _check_fmap(space, S), -1.0))
    rhs.extend(np.zeros(r.shape[0]) for r in rows[len(rhs):])
    return rows, rhs, inhom


def _check_fmap(space: FVFSpace, S: ArrayLike) -> FloatArray:
    Sm = np.asarray(S, dtype=np.float64)
    k = space.n_functions
    if Sm.shape != (k, k):
        raise ValueError(f"a self-map's functional map must be ({k}, {k}) (N_f × N_f), got {Sm.shape}.")
    return Sm


def _solve_stacked(rows: list[FloatArray], rhs: list[FloatArray], gram: FloatArray, inhom: bool,
                   ) -> tuple[FloatArray, float]:
    if not rows:
        raise ValueError("no constraints given: pass directions, zeros, killing or symmetries.")
    A = np.concatenate(rows, axis=0)
    b = np.concatenate(rhs)
    if inhom:
        x, *_ = np.linalg.lstsq(A, b, rcond=None)
    else:
        # homogeneous: the unit-L2 field with the smallest residual
        _, vecs = _smallest_generalized(A.T @ A, gram, 1)
        x = vecs[:, 0]
    nb = float(np.linalg.norm(b)) or float(np.linalg.norm(A @ x)) or 1.0
    return np.asarray(x, dtype=np.float64), float(np.linalg.norm(A @ x - b) / nb)


def design(space: FVFSpace, *, directions: Sequence[tuple[int, ArrayLike]] = (),
           zeros: Sequence[int] = (), killing: float = 0.0,
           symmetries: Sequence[tuple[ArrayLike, float]] = (),
           antisymmetries: Sequence[tuple[ArrayLike, float]] = (),
           singularities: Sequence[tuple[int, str]] = (),
           direction_weight: float = 1.0, zero_weight: float = 1.0,
           singularity_weight: float = 1.0, singularity_radius: float | None = None
           ) -> tuple[FloatArray, float]:
    """Design a field by one stacked least-squares solve ``W a = c`` (paper Section 5.1).

    Parameters
    ----------
    directions : sequence of (face, vector)
        ``V(face) = vector`` (world coordinates; projected on the face).
    zeros : sequence of int
        Vertices where the field vanishes (singularities): ``V = 0`` on every face around them.
    killing : float
        Weight of ``‖D_V Λ - Λ D_V‖`` (Λ normalized by its largest eigenvalue).
    symmetries, antisymmetries : sequence of (fmap, weight)
        ``‖D_V S ∓ S D_V‖`` for functional maps ``S`` of self-maps (``N_f × N_f``).
    singularities : sequence of (vertex, kind)
        A singularity of index +1 (``"source"``, ``"sink"``, ``"vortex"``,
        ``"clockwise vortex"``) or -1 (``"saddle"``) at a vertex: a zero there plus the model
        field's directions on faces around it at ``singularity_radius`` (default
        :func:`default_singularity_radius`); see
        :func:`~fvfviz.core.singularities.singularity_directions`.
    direction_weight, zero_weight, singularity_weight : float

    Returns
    -------
    coeffs : ndarray, shape (N_D,)
        If every constraint is homogeneous the unit-L2 field with the smallest residual.
    relative_residual : float
    """
    rows, rhs, inhom = _constraint_rows(
        space, directions=directions, zeros=zeros, killing=killing,
        symmetries=[(np.asarray(S, float), w) for S, w in symmetries],
        antisymmetries=[(np.asarray(S, float), w) for S, w in antisymmetries],
        singularities=singularities, direction_weight=direction_weight, zero_weight=zero_weight,
        singularity_weight=singularity_weight, singularity_radius=singularity_radius)
    return _solve_stacked(rows, rhs, space.gram, inhom)


def joint_design(spaces: Sequence[FVFSpace], constraints: Sequence[dict],
                 couplings: Sequence[tuple[int, int, ArrayLike, float]]
                 ) -> tuple[list[FloatArray], float]:
    """Design fields on several shapes at once (paper Section 5.3, Fig. 12).

    Parameters
    ----------
    spaces : sequence of FVFSpace
    constraints : sequence of dict
        Keyword arguments of :func:`design` for each space (may be empty dicts).
    couplings : sequence of (i, j, fmap_ij, weight)
        ``‖D_j C - C D_i‖`` with ``C = fmap_ij`` mapping coefficients on shape i to shape j
        (``N_f(j) × N_f(i)``, e.g. ``fmap_from_p2p(lb_j, lb_i, p2p_ji)``).

    Returns
    -------
    coeffs : list of ndarray
        One coefficient vector per space.
    relative_residual : float
    """
    if len(constraints) != len(spaces):
        raise ValueError("give one constraints dict per space.")
    sizes = [s.n_fields for s in spaces]
    offs = np.concatenate([[0], np.cumsum(sizes)])
    total = int(offs[-1])
    rows: list[FloatArray] = []
    rhs: list[FloatArray] = []
    inhom = False
    for k, (sp_k, cons) in enumerate(zip(spaces, constraints, strict=True)):
        r, b, ih = _constraint_rows(sp_k, **cons)
        inhom = inhom or ih
        for rr, bb in zip(r, b, strict=True):
            full = np.zeros((rr.shape[0], total))
            full[:, offs[k]:offs[k + 1]] = rr
            rows.append(full)
            rhs.append(bb)
    for i, j, C, wgt in couplings:
        Cm = np.asarray(C, dtype=np.float64)
        si, sj = spaces[i], spaces[j]
        if Cm.shape != (sj.n_functions, si.n_functions):
            raise ValueError(f"coupling ({i}, {j}) needs a ({sj.n_functions}, {si.n_functions}) "
                             f"functional map, got {Cm.shape}.")
        Aj = np.einsum("dkl,lm->dkm", sj.ops, Cm).reshape(sj.n_fields, -1).T
        Ai = np.einsum("kl,dlm->dkm", Cm, si.ops).reshape(si.n_fields, -1).T
        full = np.zeros((Aj.shape[0], total))
        full[:, offs[j]:offs[j + 1]] = wgt * Aj
        full[:, offs[i]:offs[i + 1]] = -wgt * Ai
        rows.append(full)
        rhs.append(np.zeros(Aj.shape[0]))
    gram = sla.block_diag(*[s.gram for s in spaces])
    x, res = _solve_stacked(rows, rhs, gram, inhom)
    return [x[offs[k]:offs[k + 1]] for k in range(len(spaces))], res


# --------------------------------------------------------------------------------------------
# Symmetrization and the Killing-energy baseline


def symmetrize(lb: LBBasis, D: FloatArray, f: ArrayLike, *, tol: float = 0.02
               ) -> tuple[FloatArray, int]:
    """Project ``f`` on the numerical kernel of ``D_V`` (paper Section 5.2, Fig. 10).

    The kernel is spanned by the right singular vectors of ``D`` whose singular values are below
    ``tol`` times the largest one (always including the constants).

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


def killing_baseline(mesh: TriMesh, n_fields: int = 1) -> tuple[FloatArray, FloatArray]:
    """AKVFs of Ben-Chen et al. 2010: smallest eigen-1-forms of the Killing energy.

    ``E = d1ᵀ ⋆2 d1 + 2 M1 d0 ⋆0⁻¹ d0ᵀ M1 - 2 K̄``, with ``K̄ = (diag(κ) M1 + M1 diag(κ))/2``
    and ``κ`` the Gaussian curvature on each edge, ``(K_i + K_j) / (A_i + A_j)`` from the
    integrated angle defects ``K`` and barycentric areas ``A`` of its two ends (the mean of the
    two pointwise curvatures ``K_i / A_i`` instead reaches 10⁶–10⁷ at the sliver vertices of
    real meshes and makes ``E`` strongly indefinite), against the Whitney mass ``M1`` (positive
    definite on any mesh, unlike the cotan ``⋆1``).

    The smooth energy is ≥ 0. Where the discrete one is not (badly shaped triangles), the
    shift-invert shift is moved below its spectrum and an :class:`IndefiniteEnergyWarning`
    says so: the negative-energy eigenforms are artifacts of the discretization.

    Returns
    -------
    fields : ndarray, shape (n_fields, m, 3)
        Per-face fields (Whitney sharp), unit L2 (face-area inner product).
    energies : ndarray, shape (n_fields,)
        Rayleigh quotients, clamped at 0.
    """
    M1 = dec.whitney_mass(mesh)
    D0, D1 = dec.d0(mesh), dec.d1(mesh)
    B = M1 @ D0
    area = dec.vertex_areas(mesh)
    defect = _gaussian_curvature(mesh) * area
    e = mesh.edges
    kappa = sp.diags((defect[e[:, 0]] + defect[e[:, 1]]) / (area[e[:, 0]] + area[e[:, 1]]))
    E = D1.T @ dec.hodge2(mesh) @ D1 + 2 * (B @ sp.diags(1 / area) @ B.T) \
        - (kappa @ M1 + M1 @ kappa)
    E = (0.5 * (E + E.T)).tocsr()
    s0 = shift(mesh)  # -4π/area: the scale of the first eigenvalues
    sigma = lanczos.shift_below_spectrum(E, M1, s0)
    evals, forms = smallest_eigenpairs(E, M1, n_fields, sigma=sigma,
                                       what="Killing-energy eigenpairs")
    # the discrete curvature term can dip below 0 by round-off-sized amounts (-8e-5 on an
    # ellipsoid); well below, the energy itself is indefinite on this mesh
    if evals[0] < 1e-3 * s0:
        warnings.warn(f"the discrete Killing energy is indefinite on this mesh (smallest "
                      f"eigenvalue {evals[0]:.3g}, while 4π/area = {-s0:.3g}), from "
                      "the curvature term at badly shaped triangles: the baseline's fields are "
                      "artifacts there. Remesh the surface or use method='fvf'.",
                      IndefiniteEnergyWarning, stacklevel=2)
    evals = np.maximum(evals, 0.0)
    fields = np.moveaxis(dec.whitney_sharp(mesh, forms), -1, 0)
    a = dec.face_areas(mesh)
    norms = np.sqrt(np.einsum("r,krc,krc->k", a, fields, fields))
    return fields / norms[:, None, None], evals


class IndefiniteEnergyWarning(UserWarning):
    """The discrete Killing energy of :func:`killing_baseline` has negative eigenvalues."""


def _gaussian_curvature(mesh: TriMesh) -> FloatArray:
    """Angle defect / barycentric area at each vertex (boundary vertices: π - Σ angles)."""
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
        bv = np.unique(mesh.edges[mesh.boundary_edges])
        full[bv] = math.pi
    return (full - total) / dec.vertex_areas(mesh)
