"""The Laplace–Beltrami eigenbasis ``L φ = λ W φ`` (cotan stiffness, barycentric mass): the
functions of every spectral operator (paper Eq. 12).

The result is a frozen dataclass holding read-only arrays plus the mesh's :attr:`TriMesh.key`, so
it can be cached and compared; ``save``/``load`` round-trip it through ``.npz``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import BinaryIO

import numpy as np
from numpy.typing import NDArray

from . import dec, lanczos
from ._types import FloatArray
from .eigsolve import eigenpairs_and_factor, shift
from .mesh import TriMesh, readonly

__all__ = ["LBBasis", "laplacian_eigenbasis"]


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
        """``N_f``, the number of eigenpairs."""
        return int(self.evals.shape[0])

    @property
    def normalized_evals(self) -> FloatArray:
        """``Λ``: the eigenvalues over the largest, shape (N_f,) (dimensionless, so residuals
        measured against it do not depend on the mesh's scale)."""
        return self.evals / max(float(self.evals[-1]), np.finfo(float).tiny)

    def project(self, f: NDArray) -> FloatArray:
        """Spectral coefficients ``Bᵀ W f`` of vertex values ``f`` (shape (n,) or (n, j)).

        Parameters
        ----------
        f : array_like, shape (n,) or (n, j)
            Vertex values.
        """
        f = np.asarray(f, dtype=np.float64)
        w = self.mass if f.ndim == 1 else self.mass[:, None]
        return self.evecs.T @ (w * f)

    def reconstruct(self, c: NDArray) -> FloatArray:
        """Vertex values ``B c`` of spectral coefficients ``c`` (shape (k,) or (k, j)).

        Parameters
        ----------
        c : array_like, shape (k,) or (k, j)
            Spectral coefficients.
        """
        return self.evecs @ np.asarray(c, dtype=np.float64)

    def truncate(self, k: int) -> LBBasis:
        """The first ``k`` eigenpairs.

        Parameters
        ----------
        k : int
            ``1..N_f``.
        """
        if not 1 <= k <= self.size:
            raise ValueError(f"cannot truncate a basis of {self.size} functions to {k}.")
        return LBBasis(readonly(self.evals[:k]), readonly(self.evecs[:, :k]), self.mass, self.mesh_key,
                       self.shifted_solve)

    def without_factor(self) -> LBBasis:
        """The same eigenpairs without :attr:`shifted_solve` (so its memory can be freed)."""
        return self if self.shifted_solve is None else replace(self, shifted_solve=None)

    def save(self, path: str | Path | BinaryIO) -> None:
        """Write to a ``.npz`` file or an open binary file (arrays ``evals``, ``evecs``,
        ``mass``, ``mesh_key``).

        Parameters
        ----------
        path : str, path-like or binary file
        """
        np.savez(path, evals=self.evals, evecs=self.evecs, mass=self.mass,
                 mesh_key=np.asarray(self.mesh_key))

    @classmethod
    def load(cls, path: str | Path) -> LBBasis:
        """Read a basis written by :meth:`save` (without a :attr:`shifted_solve`).

        Parameters
        ----------
        path : str or path-like
        """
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
    evals, evecs, solve = eigenpairs_and_factor(L, W, int(n_functions), sigma=shift(mesh),
                                                 what="Laplace-Beltrami eigenpairs",
                                                 end_at_gap=end_at_gap, progress=progress)
    evals = np.where(np.abs(evals) < 1e-10 * abs(evals[-1]), 0.0, evals)  # scale-invariant
    return LBBasis(readonly(evals), readonly(evecs), readonly(np.asarray(W.diagonal())), mesh.key,
                   solve if keep_factor else None)
