"""Bases of tangent vector fields ``ψ_i`` (``N_D`` of them), ordered by Hodge eigenvalue, the
harmonic fields (eigenvalue 0) first.

``"hodge"``
    The paper's basis: the smallest eigen-1-forms of the Hodge Laplacian
    (:func:`~fvfviz.core.dec.hodge_laplacian_1form`, Whitney mass), turned into per-face vectors
    by the Whitney sharp. Needs an eigenproblem of the size of the edge count.
``"gradient"``
    ``{∇φ_i/√λ_i, N×∇φ_i/√λ_i}`` from the Laplace–Beltrami eigenfunctions plus the harmonic fields
    (tree–cotree cohomology generators made co-closed). On a closed surface these are, in the
    smooth limit, exactly the Hodge eigenfields, with the same eigenvalues; the eigenproblem is of
    vertex size, so it is several times faster. On a closed mesh the basis is orthonormal in the
    face-area inner product ``Σ_r A_r ⟨u_r, v_r⟩`` exactly (up to round-off). Its fields are kept
    as the functions they are gradients of (:class:`GradientRecipe`), so the ``N_D × m × 3``
    array is only built when asked for.
"""

from __future__ import annotations

import hashlib
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from . import dec
from ._types import FloatArray
from .eigsolve import (
    EigenSolverError,
    SplitEigenspaceWarning,
    orthonormalize,
    shift,
    smallest_eigenpairs,
)
from .harmonic import harmonic_forms
from .lb_basis import LBBasis, laplacian_eigenbasis
from .mesh import TriMesh, readonly

__all__ = [
    "BASES",
    "GradientRecipe",
    "VectorFieldBasis",
    "columns_key",
    "dirichlet_eigenpairs",
    "fields_from_forms",
    "interior_vertices",
    "max_basis_fields",
    "vector_field_basis",
]


#: The vector-field bases, as the ``basis=`` argument names them.
BASES = ("gradient", "hodge")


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
    n_basis_fields: int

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
        (len(idx), len(faces), 3), pointwise.

        Parameters
        ----------
        idx : array of int, optional
            Field indices (default all).
        faces : array of int, optional
            Face indices (default all).
        """
        idx = np.arange(self.n_basis_fields) if idx is None else np.asarray(idx, dtype=np.int64)
        pos = np.full(self.n_basis_fields + 1, -1, dtype=np.int64)  # pos[-1] = -1 for unused slots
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
        """``Σ_i a_i ψ_i``, shape (m, 3): the gradient of one function plus a rotated one.

        Parameters
        ----------
        a : ndarray, shape (N_D,)
            Coefficients.
        """
        Pg, sg = self._scaled(self.phi, self.lam, self.g_slots)
        Pr, sr = self._scaled(self.psi, self.mu, self.r_slots)
        V = dec.gradient(self.mesh, Pg @ a[sg])
        V += dec.rotate_field(self.mesh, dec.gradient(self.mesh, Pr @ a[sr]))
        n_h = self.harmonic.shape[0]
        if n_h:
            V += np.tensordot(a[:n_h], self.harmonic, axes=1)
        return V

    def inner(self, W: FloatArray) -> FloatArray:
        """``Σ_r ⟨ψ_i, W_r⟩`` for an integrated per-face field ``W`` (m, 3): shape (N_D,).

        Parameters
        ----------
        W : ndarray, shape (m, 3)
            Integrated per-face field (pointwise values times face areas).
        """
        w = np.asarray(W, dtype=np.float64).ravel()
        out = np.zeros(self.n_basis_fields)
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
        ``Σ_r A_r ⟨∇f, N × ∇g⟩ = fᵀ K g`` (:func:`~fvfviz.core.dec.rotated_stiffness`).

        Parameters
        ----------
        face_areas : ndarray, shape (m,)
            Unused (the stiffness matrices hold the areas); kept for the interface of
            :meth:`VectorFieldBasis.gram`.
        """
        L, K = dec.cotan_laplacian(self.mesh), dec.rotated_stiffness(self.mesh)
        same = (self.psi is self.phi and self.mu is self.lam
                and np.array_equal(np.flatnonzero(self.g_slots >= 0),
                                   np.flatnonzero(self.r_slots >= 0)))
        Pg, sg = self._scaled(self.phi, self.lam, self.g_slots)
        Pr, sr = (Pg, self.r_slots[self.r_slots >= 0]) if same else self._scaled(
            self.psi, self.mu, self.r_slots)
        out = np.zeros((self.n_basis_fields, self.n_basis_fields))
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
        """The recipe of the first ``k`` fields.

        Parameters
        ----------
        k : int
            ``1..N_D``.
        """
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
        -1 for other fields. Lets :func:`~fvfviz.core.fvf.spectral_operators` use the symmetry of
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
        building the ``N_D × m × 3`` array of a lazy basis).

        Parameters
        ----------
        faces : array of int, shape (k,)
        """
        faces = np.asarray(faces, dtype=np.int64)
        if self.recipe is not None and "fields" not in self.__dict__:
            return self.recipe.build(faces=faces)
        return self.fields[:, faces]

    def fields_at(self, idx: NDArray) -> FloatArray:
        """The fields ``idx`` only, shape (len(idx), m, 3) (without building the others).

        Parameters
        ----------
        idx : array of int, shape (k,)
        """
        if self.recipe is not None and "fields" not in self.__dict__:
            return self.recipe.build(idx)
        return self.fields[np.asarray(idx, dtype=np.int64)]

    def combine(self, coeffs: NDArray) -> FloatArray:
        """The field ``Σ_i a_i ψ_i`` for coefficients ``a`` of shape (N_D,): shape (m, 3).

        Parameters
        ----------
        coeffs : array_like, shape (N_D,)
        """
        a = np.asarray(coeffs, dtype=np.float64)
        if a.shape != (self.size,):
            raise ValueError(f"expected {self.size} coefficients, got shape {a.shape}.")
        if self.recipe is not None:
            return self.recipe.combine(a)
        return np.tensordot(a, self.fields, axes=1)

    def inner(self, field: NDArray, face_areas: NDArray) -> FloatArray:
        """``Σ_r A_r ⟨ψ_i, V_r⟩`` for a pointwise per-face field ``V`` (m, 3): shape (N_D,).

        Parameters
        ----------
        field : array_like, shape (m, 3)
            Pointwise per-face field.
        face_areas : ndarray, shape (m,)
        """
        W = np.asarray(face_areas, dtype=np.float64)[:, None] * np.asarray(field, dtype=np.float64)
        if self.recipe is not None:
            return self.recipe.inner(W)
        return np.einsum("kri,ri->k", self.fields, W)

    def gram(self, face_areas: NDArray, *, chunk_faces: int = 8192) -> FloatArray:
        """Gram matrix ``Σ_r A_r ⟨ψ_i, ψ_j⟩``, shape (N_D, N_D) (accumulated over face chunks,
        so no temporary of the size of the fields is made).

        Parameters
        ----------
        face_areas : ndarray, shape (m,)
        chunk_faces : int, default: 8192
            Faces per accumulation step (stored bases only).
        """
        if self.recipe is not None:
            return self.recipe.gram(face_areas)
        a = np.asarray(face_areas, dtype=np.float64)
        G = np.zeros((self.size, self.size))
        for s in range(0, a.size, chunk_faces):
            f = self.fields[:, s:s + chunk_faces].reshape(self.size, -1)
            G += (f * np.repeat(a[s:s + chunk_faces], 3)) @ f.T
        return G

    def truncate(self, k: int) -> VectorFieldBasis:
        """The first ``k`` fields (still lazy for a gradient basis).

        Parameters
        ----------
        k : int
            ``1..N_D``.
        """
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
        """Write to a ``.npz`` file (the fields are built and stored, so a lazy basis is saved as
        a stored one).

        Parameters
        ----------
        path : str or path-like
        """
        arrays: dict[str, Any] = {
            "fields": self.fields, "evals": self.evals, "kind": np.asarray(self.kind),
            "n_harmonic": np.asarray(self.n_harmonic), "mesh_key": np.asarray(self.mesh_key)}
        if self.sources is not None and self.rotated is not None:
            arrays |= {"sources": self.sources, "rotated": self.rotated,
                       "sources_key": np.asarray(self.sources_key)}
        np.savez(path, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> VectorFieldBasis:
        """Read a basis written by :meth:`save`.

        Parameters
        ----------
        path : str or path-like
        """
        with np.load(path) as z:
            src = readonly(z["sources"]) if "sources" in z else None
            rot = readonly(z["rotated"]) if "rotated" in z else None
            key = str(z["sources_key"]) if "sources_key" in z else ""
            return cls(readonly(z["fields"]), readonly(z["evals"]), str(z["kind"]), int(z["n_harmonic"]),
                       str(z["mesh_key"]), src, rot, key)


def columns_key(evecs: NDArray, columns: NDArray) -> str:
    """Fingerprint of some columns of an eigenvector matrix (a strided sample of their rows).

    Parameters
    ----------
    evecs : ndarray, shape (n, k)
    columns : array of int
        The columns to fingerprint.
    """
    sample = np.ascontiguousarray(np.asarray(evecs)[::97][:, columns])
    h = hashlib.blake2b(sample.tobytes(), digest_size=16)
    h.update(np.asarray([evecs.shape[0], *np.asarray(columns).tolist()]).tobytes())
    return h.hexdigest()


def fields_from_forms(mesh: TriMesh, forms: FloatArray) -> FloatArray:
    """Per-face fields of edge 1-forms ``forms`` (e, k) by the Whitney sharp: shape (k, m, 3),
    pointwise.

    Parameters
    ----------
    mesh : TriMesh
    forms : ndarray, shape (e, k)
        Edge values (integrated along edges).
    """
    return np.moveaxis(dec.whitney_sharp(mesh, forms), -1, 0)


def max_basis_fields(mesh: TriMesh, basis: str = "gradient") -> int:
    """How many fields the vector-field basis ``basis`` can have on this mesh.

    ``"hodge"``: the number of edges. ``"gradient"``: ``betti1`` harmonic fields, one gradient per
    non-constant Neumann eigenfunction and one rotated gradient per Dirichlet eigenfunction
    (interior vertices; the Neumann ones on closed components).

    Parameters
    ----------
    mesh : TriMesh
    basis : {"gradient", "hodge"}
    """
    if basis == "hodge":
        return mesh.n_edges
    if basis != "gradient":
        raise ValueError(f"basis must be 'gradient' or 'hodge', got {basis!r}.")
    c = mesh.n_components
    n_closed = int((mesh.boundary_counts == 0).sum())
    n_dir = mesh.n_vertices - mesh.boundary_vertex_count - n_closed
    return mesh.betti1 + (mesh.n_vertices - c) + n_dir


#: ``dirichlet(k) -> (μ, ψ)``: the k smallest Dirichlet eigenpairs (see
#: :func:`dirichlet_eigenpairs`), e.g. from a cache.
DirichletSolver = Callable[[int], tuple[FloatArray, FloatArray]]
#: ``progress(converged, wanted)`` of an eigen-solve.
EigenProgress = Callable[[int, int], None]


def _nonzero_eigenpairs(mesh: TriMesh, A: sp.spmatrix, M: sp.spmatrix, k: int, n_zero: int,
                        what: str, progress: EigenProgress | None = None
                        ) -> tuple[FloatArray, FloatArray]:
    """The k smallest eigenpairs after the n_zero zero ones."""
    k_all = min(A.shape[0], k + n_zero)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SplitEigenspaceWarning)
        evals, evecs = smallest_eigenpairs(A, M, k_all, sigma=shift(mesh), what=what,
                                           progress=progress)
    return evals[n_zero:], evecs[:, n_zero:]


def interior_vertices(mesh: TriMesh) -> NDArray[np.bool_]:
    """Mask of the vertices not on the boundary, shape (n,).

    Parameters
    ----------
    mesh : TriMesh
    """
    interior = np.ones(mesh.n_vertices, dtype=bool)
    interior[mesh.edges[mesh.boundary_edges].ravel()] = False
    return interior


def dirichlet_eigenpairs(mesh: TriMesh, k: int, *, progress: EigenProgress | None = None
                         ) -> tuple[FloatArray, FloatArray]:
    """The ``k`` smallest non-zero eigenpairs of the Laplacian with zero boundary values (the
    functions whose rotated gradients are the basis fields on components with boundary).

    Parameters
    ----------
    mesh : TriMesh
    k : int
        At most the number of interior vertices minus the closed components (whose constant
        functions are the zero eigenpairs skipped).
    progress : callable, optional
        ``progress(converged, wanted)`` during the eigen-solve.

    Returns
    -------
    evals : ndarray, shape (k,), ascending
    evecs : ndarray, shape (n_interior, k)
        Values at the interior vertices (:func:`interior_vertices`), ``W``-orthonormal there.
    """
    interior = interior_vertices(mesh)
    n_closed = int((mesh.boundary_counts == 0).sum())
    L, W = dec.cotan_laplacian(mesh), dec.hodge0(mesh)
    LI = L.tocsr()[interior][:, interior]
    WI = W.tocsr()[interior][:, interior]
    return _nonzero_eigenpairs(mesh, LI, WI, k, n_closed, "Dirichlet eigenpairs", progress)


def _gradient_pairs(mesh: TriMesh, n: int, lb: LBBasis | None, *,
                    dirichlet: DirichletSolver | None = None,
                    progress: EigenProgress | None = None
                    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray | None]:
    """Eigenfunctions for the gradient basis: Neumann ``(φ, λ)`` for the gradients and
    ``(ψ, μ)`` for the rotated gradients (Dirichlet on components with boundary, ψ = φ on closed
    ones), enough of each to pick the n smallest eigenvalues; and the LB eigenvectors ``φ`` are
    the columns ``c, c+1, …`` of (``c`` components), or None if computed apart."""
    c = mesh.n_components
    if mesh.is_closed:
        k = (n + 1) // 2
        if lb is None or lb.size < c + k or lb.mesh_key != mesh.key:
            lb = laplacian_eigenbasis(mesh, c + k, progress=progress)
        phi, lam = lb.evecs[:, c:c + k], lb.evals[c:c + k]
        return phi, lam, phi, lam, lb.evecs
    L, W = dec.cotan_laplacian(mesh), dec.hodge0(mesh)
    interior = interior_vertices(mesh)
    n_closed = int((mesh.boundary_counts == 0).sum())
    if dirichlet is None:
        def dirichlet(kk: int) -> tuple[FloatArray, FloatArray]:
            return dirichlet_eigenpairs(mesh, kk, progress=progress)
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
            ln, phi = _nonzero_eigenpairs(mesh, L, W, kn, c, "Neumann eigenpairs", progress)
        ld, psi_i = dirichlet(kd) if kd else (np.zeros(0), np.zeros((int(interior.sum()), 0)))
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


def vector_field_basis(mesh: TriMesh, n_basis_fields: int, *, basis: str = "gradient",
                       lb: LBBasis | None = None, dirichlet: DirichletSolver | None = None,
                       progress: EigenProgress | None = None) -> VectorFieldBasis:
    """The first ``n_basis_fields`` basis fields ``ψ_i`` (``N_D``), ordered by Hodge eigenvalue.

    Parameters
    ----------
    mesh : TriMesh
    n_basis_fields : int
        ``N_D``. Fields are taken in order of eigenvalue; on a closed mesh an odd
        ``N_D - betti1`` keeps only the gradient of the last eigenfunction (its rotated twin, with
        the same eigenvalue, is cut).
    basis : {"gradient", "hodge"}
        Which basis; see the module docstring.
    lb : LBBasis, optional
        For ``basis="gradient"``: reuse these eigenfunctions if there are enough of them, and
        their :attr:`~LBBasis.shifted_solve` (if kept) for the harmonic fields.
    dirichlet : callable, optional
        ``dirichlet(k)`` giving the k smallest Dirichlet eigenpairs as
        :func:`dirichlet_eigenpairs` does (e.g. from a cache); default: solve.
    progress : callable, optional
        ``progress(converged, wanted)`` during the basis' eigen-solves (Hodge 1-forms, or the
        Neumann and Dirichlet problems of a mesh with boundary).

    Returns
    -------
    VectorFieldBasis
    """
    if not isinstance(n_basis_fields, (int, np.integer)) or isinstance(n_basis_fields, bool):
        raise TypeError(f"n_basis_fields must be an int, got {type(n_basis_fields).__name__}.")
    n_basis_fields = int(n_basis_fields)
    if n_basis_fields < 1:
        raise ValueError(f"n_basis_fields must be at least 1, got {n_basis_fields}.")
    nb = mesh.betti1
    if basis == "hodge":
        if n_basis_fields > mesh.n_edges:
            raise ValueError(f"n_basis_fields={n_basis_fields} exceeds the number of edges ({mesh.n_edges}).")
        K, M1 = dec.hodge_laplacian_1form(mesh)
        evals, forms = smallest_eigenpairs(K, M1, n_basis_fields, sigma=shift(mesh),
                                           what="Hodge 1-form eigenpairs", progress=progress)
        tol = 1e-8 * abs(evals[-1])  # relative: eigenvalues scale as 1/length²
        n_harm = int(np.sum(np.abs(evals) < tol))
        evals = np.where(np.abs(evals) < tol, 0.0, evals)
        fields = fields_from_forms(mesh, forms)
        return VectorFieldBasis(readonly(fields), readonly(evals), "hodge", n_harm, mesh.key)
    if basis != "gradient":
        raise ValueError(f"basis must be 'gradient' or 'hodge', got {basis!r}.")
    n_h = min(nb, n_basis_fields)
    n_rest = n_basis_fields - n_h
    n_max = max_basis_fields(mesh, "gradient")
    if n_basis_fields > n_max:
        raise ValueError(f"n_basis_fields={n_basis_fields} exceeds the {n_max} gradient-basis fields this "
                         "mesh has; ask for fewer.")
    evals = np.zeros(n_basis_fields)
    harmonic = np.zeros((0, mesh.n_faces, 3))
    if n_h:
        H = fields_from_forms(mesh, harmonic_forms(mesh, lb=lb)[:, :n_h])
        # orthonormalize the harmonic fields in the face-area inner product
        flat_h = H.reshape(n_h, -1)
        G = (flat_h * np.repeat(dec.face_areas(mesh), 3)) @ flat_h.T
        harmonic = orthonormalize(flat_h, G).reshape(n_h, -1, 3)
    sources = np.full(n_basis_fields, -1, dtype=np.int64)
    rotated = np.zeros(n_basis_fields, dtype=bool)
    sources_key = ""
    none = np.zeros(0, dtype=np.int64)
    phi = psi = np.zeros((mesh.n_vertices, 0))
    lam = mu = np.zeros(0)
    gs = rs = none
    if n_rest:
        phi, lam, psi, mu, origin = _gradient_pairs(mesh, n_rest, lb, dirichlet=dirichlet,
                                                    progress=progress)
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
    recipe = GradientRecipe(mesh, readonly(harmonic), phi, lam, gs, psi, mu, rs, n_basis_fields)
    return VectorFieldBasis(None, readonly(evals), "gradient", n_h, mesh.key, readonly(sources),
                            readonly(rotated), sources_key, recipe)
