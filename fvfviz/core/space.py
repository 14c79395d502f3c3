"""The setting of every design problem: an :class:`FVFSpace` holds one mesh's bases and the
spectral operators of its basis fields.

A vector field is a coefficient vector ``a`` (shape ``(N_D,)``), its field is ``Σ a_i ψ_i`` (per
face, pointwise) and its operator ``Σ a_i D_i`` with ``D_i = D^LB_{ψ_i}`` (``N_f × N_f``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from . import dec
from ._types import FloatArray
from .eigsolve import DEGENERATE_RTOL
from .field_basis import DirichletSolver, VectorFieldBasis, vector_field_basis
from .fvf import as_face_field, spectral_operators
from .lanczos import factorization_backend
from .lb_basis import LBBasis, laplacian_eigenbasis
from .mesh import TriMesh, readonly

__all__ = ["FACTORIZATIONS", "FVFSpace", "OperatorSource", "build_lb", "build_lb_reporting"]

#: What :attr:`FVFSpace.factorization` can say about the Laplace–Beltrami eigen-solve of a space:
#: the sparse factorization it ran on (``"cholmod"`` through ``cholespy``, the fast one, or
#: ``"superlu"``, scipy's fallback without ``cholespy``), ``"dense"`` (a mesh small enough for a
#: dense solve), ``"cache"`` (the eigenbasis was read from a cache directory: no solve ran) or
#: ``"unknown"`` (eigenpairs passed in without their factor).
FACTORIZATIONS = ("cholmod", "superlu", "dense", "cache", "unknown")

#: ``operators(lb, basis, assemble) -> ops``: where a space's operator tensor comes from, shape
#: ``(N_D, N_f, N_f)``; ``assemble()`` computes it (e.g. a disk cache returns a stored copy and
#: calls ``assemble`` only without one).
OperatorSource = Callable[[LBBasis, VectorFieldBasis, Callable[[], FloatArray]], FloatArray]


def build_lb(mesh: TriMesh, n_functions: int, *, end_at_gap: bool = True,
             keep_factor: bool = True, progress: Callable[[str], None] | None = None,
             eigen_progress: Callable[[int, int], None] | None = None) -> LBBasis:
    """The Laplace–Beltrami step of a space: the one place the eigenbasis of a space is solved
    for (:meth:`FVFSpace.build` and :class:`~fvfviz.core.cache.SpaceCache` both call it).

    Parameters
    ----------
    mesh : TriMesh
    n_functions : int
        ``N_f`` (at most the vertex count: lowered to it).
    end_at_gap : bool
        See :func:`~fvfviz.core.lb_basis.laplacian_eigenbasis`.
    keep_factor : bool
        Keep the shifted factorization (the harmonic fields' Poisson solve reuses it).
    progress : callable, optional
        ``progress(step)`` before the solve.
    eigen_progress : callable, optional
        ``eigen_progress(converged, wanted)`` during it.
    """
    return build_lb_reporting(mesh, n_functions, end_at_gap=end_at_gap, keep_factor=keep_factor,
                              progress=progress, eigen_progress=eigen_progress)[0]


def build_lb_reporting(mesh: TriMesh, n_functions: int, *, end_at_gap: bool = True,
                       keep_factor: bool = True, progress: Callable[[str], None] | None = None,
                       eigen_progress: Callable[[int, int], None] | None = None
                       ) -> tuple[LBBasis, str]:
    """:func:`build_lb`, and which factorization its eigen-solve ran on (``"cholmod"``,
    ``"superlu"`` or ``"dense"``, see :data:`FACTORIZATIONS`).

    Parameters
    ----------
    mesh : TriMesh
    n_functions : int
        ``N_f`` (at most the vertex count: lowered to it).
    end_at_gap, keep_factor, progress, eigen_progress
        As in :func:`build_lb` (the factor is kept until its backend is read, then dropped
        unless ``keep_factor``).
    """
    n_functions = int(min(n_functions, mesh.n_vertices))
    if progress is not None:
        progress(f"Laplace-Beltrami eigenpairs (N_f={n_functions})")
    lb = laplacian_eigenbasis(mesh, n_functions, end_at_gap=end_at_gap, keep_factor=True,
                              progress=eigen_progress)
    backend = factorization_backend(lb.shifted_solve)
    return (lb if keep_factor else lb.without_factor()), backend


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
    factorization : str
        Which factorization the Laplace–Beltrami eigen-solve of :attr:`lb` ran on, one of
        :data:`FACTORIZATIONS` (``"superlu"`` means the slow path: ``cholespy`` was not
        importable).
    """

    mesh: TriMesh
    lb: LBBasis
    basis: VectorFieldBasis
    ops: FloatArray
    gram: FloatArray
    _cache: dict[str, NDArray] = field(default_factory=dict, repr=False, init=False)
    factorization: str = "unknown"

    @classmethod
    def build(cls, mesh: TriMesh, *, n_functions: int = 100, n_basis_fields: int = 100,
              basis: str = "gradient", dtype: type = np.float32, end_at_gap: bool = True,
              lb: LBBasis | None = None, progress: Callable[[str], None] | None = None,
              eigen_progress: Callable[[int, int], None] | None = None,
              basis_progress: Callable[[int, int], None] | None = None,
              chunk_progress: Callable[[int, int], None] | None = None,
              dirichlet: DirichletSolver | None = None,
              operators: OperatorSource | None = None,
              factorization: str | None = None) -> FVFSpace:
        """Compute the bases and the operator tensor: the one construction path of a space
        (:class:`~fvfviz.core.cache.SpaceCache` and the filters build through it, so the same
        parameters give the same space).

        Parameters
        ----------
        mesh : TriMesh
        n_functions : int
            ``N_f``, number of LB eigenfunctions (at most the vertex count).
        n_basis_fields : int
            ``N_D``, number of basis fields.
        basis : {"gradient", "hodge"}
            The vector-field basis, see :func:`~fvfviz.core.field_basis.vector_field_basis`.
        dtype : numpy float type
            Precision of the operator-tensor products (see
            :func:`~fvfviz.core.fvf.spectral_operators`), accumulated and stored in float64.
            float32 (default) is about 3× faster, with relative errors of ~1e-6 (far below the
            discretization error); float64 for identities to round-off.
        end_at_gap : bool
            Keep fewer functions (down to half) rather than cut an eigenspace of the Laplacian;
            see :func:`~fvfviz.core.eigsolve.smallest_eigenpairs`.
        lb : LBBasis, optional
            Eigenpairs to use instead of solving (as computed with ``n_functions`` and
            ``end_at_gap``); with a :attr:`~LBBasis.shifted_solve`, the harmonic fields reuse it.
        progress : callable, optional
            ``progress(step)`` before each long step (a sentence naming it).
        eigen_progress : callable, optional
            ``eigen_progress(converged, wanted)`` during the Laplace–Beltrami eigen-solve.
        basis_progress : callable, optional
            ``basis_progress(converged, wanted)`` during the vector-field basis' eigen-solves
            (Hodge 1-forms, or the Dirichlet problem of a mesh with boundary).
        chunk_progress : callable, optional
            ``chunk_progress(done_vertices, total_vertices)`` during the operator tensor.
        dirichlet : callable, optional
            The Dirichlet eigenpairs, as in :func:`~fvfviz.core.field_basis.vector_field_basis`
            (:class:`~fvfviz.core.cache.SpaceCache` passes its stored ones).
        operators : callable, optional
            Where the operator tensor comes from, see :data:`OperatorSource` and
            :meth:`from_bases` (:class:`~fvfviz.core.cache.SpaceCache` with a directory passes
            its stored tensors).
        factorization : str, optional
            What :attr:`factorization` says for a given ``lb`` (default: the backend of its
            :attr:`~fvfviz.core.lb_basis.LBBasis.shifted_solve`, ``"unknown"`` without one);
            ignored when the eigenpairs are solved here.

        Returns
        -------
        FVFSpace
        """
        if lb is None:
            lb, factorization = build_lb_reporting(mesh, n_functions, end_at_gap=end_at_gap,
                                                   progress=progress, eigen_progress=eigen_progress)
        elif factorization is None:
            given = "unknown" if lb.shifted_solve is None else factorization_backend(lb.shifted_solve)
            factorization = given if given in FACTORIZATIONS else "unknown"
        if progress is not None:
            progress(f"{basis} vector-field basis (N_D={n_basis_fields})")
        vb = vector_field_basis(mesh, n_basis_fields, basis=basis, lb=lb, dirichlet=dirichlet,
                                progress=basis_progress)
        lb = lb.without_factor()  # the factor is freed here, before the operator tensor
        if progress is not None:
            progress("operator tensor")
        return cls.from_bases(mesh, lb, vb, dtype=dtype, progress=chunk_progress,
                              operators=operators, factorization=factorization)

    @classmethod
    def from_bases(cls, mesh: TriMesh, lb: LBBasis, basis: VectorFieldBasis, *,
                   dtype: type = np.float32,
                   progress: Callable[[int, int], None] | None = None,
                   operators: OperatorSource | None = None,
                   factorization: str = "unknown") -> FVFSpace:
        """Assemble the operator tensor for given bases (``dtype`` as in :meth:`build`,
        ``progress`` as in :func:`~fvfviz.core.fvf.spectral_operators`), or take it from
        ``operators(lb, basis, assemble)`` (checked for its shape only: the source vouches for
        its values).

        Parameters
        ----------
        mesh : TriMesh
        lb : LBBasis
        basis : VectorFieldBasis
        dtype : numpy float type, default: float32
        progress : callable, optional
        operators : callable, optional
            See :data:`OperatorSource`.
        factorization : str
            What the space's :attr:`factorization` says, one of :data:`FACTORIZATIONS`.
        """
        if lb.mesh_key != mesh.key or basis.mesh_key != mesh.key:
            raise ValueError("the bases were computed on a different mesh.")
        if factorization not in FACTORIZATIONS:
            raise ValueError(f"factorization must be one of {FACTORIZATIONS}, got "
                             f"{factorization!r}.")

        def assemble() -> FloatArray:
            return spectral_operators(mesh, lb, basis, dtype=dtype, progress=progress)

        ops = assemble() if operators is None else np.asarray(operators(lb, basis, assemble),
                                                              dtype=np.float64)
        if ops.shape != (basis.size, lb.size, lb.size):
            raise ValueError(f"the operator tensor has shape {ops.shape}, expected "
                             f"{(basis.size, lb.size, lb.size)} (N_D, N_f, N_f).")
        gram = basis.gram(dec.face_areas(mesh))
        return cls(mesh, lb, basis, readonly(ops), readonly(gram), factorization=factorization)

    @property
    def n_functions(self) -> int:
        """``N_f``."""
        return self.lb.size

    @property
    def n_basis_fields(self) -> int:
        """``N_D``."""
        return self.basis.size

    def operator(self, coeffs: ArrayLike) -> FloatArray:
        """``Σ a_i D_i``, shape (N_f, N_f).

        Parameters
        ----------
        coeffs : array_like, shape (N_D,)
        """
        return np.tensordot(self._coeffs(coeffs), self.ops, axes=1)

    def field(self, coeffs: ArrayLike) -> FloatArray:
        """``Σ a_i ψ_i``, shape (m, 3), pointwise.

        Parameters
        ----------
        coeffs : array_like, shape (N_D,)
        """
        return self.basis.combine(self._coeffs(coeffs))

    def coefficients(self, field: ArrayLike) -> FloatArray:
        """L2 projection of a per-face field on the basis: ``G⁻¹ Σ_r A_r ⟨ψ_i, V⟩``.

        Parameters
        ----------
        field : array_like, shape (m, 3)
            Per-face field (pointwise).
        """
        V = as_face_field(self.mesh, field)
        rhs = self.basis.inner(V, dec.face_areas(self.mesh))
        return sla.solve(self.gram, rhs, assume_a="pos")

    def project_operator(self, D: ArrayLike, *, block: int | None = None,
                         n_leading: int | None = None) -> tuple[FloatArray, float]:
        """Coefficients of the basis combination closest to ``D`` (Frobenius), and the
        relative residual ``‖Σ a_i D_i - D‖ / ‖D‖``. Several operators: shape (k, N_f, N_f).

        ``block`` compares only the leading ``block × block`` sub-matrices (low frequencies);
        products of truncated operators are accurate only there (see :func:`lie_bracket`).
        ``n_leading`` solves for the leading basis fields only (the others get 0): in a small
        block the high fields are nearly invisible, and the least-squares problem would be
        underdetermined and decided by round-off.

        Parameters
        ----------
        D : array_like, shape (N_f, N_f) or (k, N_f, N_f)
        block : int, optional
        n_leading : int, optional
        """
        Dm = np.asarray(D, dtype=np.float64)
        k = self.n_functions if block is None else int(block)
        if not 1 <= k <= self.n_functions:
            raise ValueError(f"block must be in 1..{self.n_functions}, got {block}.")
        n = self.n_basis_fields if n_leading is None else int(n_leading)
        A = self._design_matrix(k, n)
        b = Dm[..., :k, :k].reshape(-1, k * k).T
        coeffs = np.zeros((self.n_basis_fields, b.shape[1]))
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
            lam = self.lb.normalized_evals
            self._cache["killing"] = readonly(self._weighted_gram((lam[None, :] - lam[:, None]) ** 2))
        return self._cache["killing"]

    def operator_scale(self) -> FloatArray:
        """``EᵀE`` with ``E a = vec(D_a Λ)``, shape (N_D, N_D): the squared size against which
        :func:`akvf` measures the commutator (``Σ_kl T_ikl T_jkl λ_l²``)."""
        if "scale" not in self._cache:
            lam = self.lb.normalized_evals
            self._cache["scale"] = readonly(self._weighted_gram(np.broadcast_to(
                lam[None, :] ** 2, (self.n_functions, self.n_functions))))
        return self._cache["scale"]

    def _weighted_gram(self, w: FloatArray) -> FloatArray:
        """``Σ_kl T_ikl T_jkl w_kl`` over the operator tensor, by blocks of rows ``k``."""
        nd, nf = self.n_basis_fields, self.n_functions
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
        eigenspace (no gap above :data:`~fvfviz.core.eigsolve.DEGENERATE_RTOL`), the nearest ``k``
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
        eigenvalue is at most ``λ_block`` (default block :meth:`product_block`).

        Parameters
        ----------
        block : int, optional
        """
        k = self.product_block() if block is None else int(block)
        lam = self.lb.evals[k - 1] * (1 + 1e-9)
        return max(1, int(np.sum(self.basis.evals <= lam)))

    def _coeffs(self, coeffs: ArrayLike) -> FloatArray:
        a = np.asarray(coeffs, dtype=np.float64)
        if a.shape != (self.n_basis_fields,):
            raise ValueError(f"expected {self.n_basis_fields} coefficients, got shape {a.shape}.")
        return a

    def commutator_columns(self, M: FloatArray | None = None, *, sign: float = 1.0) -> FloatArray:
        """The matrix whose column ``i`` is ``vec(D_i M - sign · M D_i)``.

        ``M = None`` means ``Λ`` (:attr:`LBBasis.normalized_evals`; diagonal, so all ``N_f²``
        entries are exact). For a functional map ``M`` (``N_f × N_f``) the products of truncated
        matrices are compared on the leading :meth:`product_block` only, as in
        :func:`~fvfviz.core.algebra.lie_bracket`. ``sign = -1`` gives anti-commutators.

        Parameters
        ----------
        M : ndarray, shape (N_f, N_f), optional
        sign : float, default: 1.0

        Returns
        -------
        ndarray, shape (N_f² or block², N_D)
        """
        T = self.ops
        if M is None:
            lam = self.lb.normalized_evals
            C = T * (lam[None, None, :] - sign * lam[None, :, None])
        else:
            k = self.product_block()
            C = (T @ M - sign * np.einsum("kl,ilj->ikj", M, T))[:, :k, :k]
        return C.reshape(self.n_basis_fields, -1).T
