"""A small LRU cache of :class:`~fvfviz.core.space.FVFSpace` objects, optionally backed by
a directory that keeps the Laplace–Beltrami bases across sessions.

Keys are the mesh's geometry hash (:attr:`TriMesh.key`) and the basis parameters, and the cached
objects are immutable, so an entry can never go stale: a changed mesh is a different key. The
PyVista filters share one in memory (:data:`fvfviz.filters.default_cache`) unless given another
one (or ``cache=None`` to disable).

On disk (``SpaceCache(directory=...)``) each basis is one ``.npz`` file named by the mesh key
and ``N_f``, written to a temporary file and renamed into place (atomic: concurrent writers and
a crash leave either no file or a whole one); a file that does not load, does not match its
mesh or fails a cheap check of its eigenpairs (mass-orthonormality, ascending eigenvalues and the
residual ``‖L φ − λ W φ‖`` of a few columns) is reported with a warning and recomputed.

The operator tensor of each space is kept there too (float32, one ``.npz`` per mesh key,
requested ``N_f``, ``N_D`` and basis kind, with fingerprints of the two bases it was assembled
from), checked on load: its shape, finite values, the fingerprints, and the exact test that
``Σ_i c_i D_i`` for :data:`TENSOR_CHECKS` random coefficient vectors ``c`` is the operator of
the field ``Σ_i c_i ψ_i`` recomputed face by face (one field's cost, and it sees every
operator). A space built with a directory uses the float32-rounded tensor in the session that
computed it too, so every session gives the same results.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import threading
import uuid
import warnings
from collections import OrderedDict
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from . import dec
from ._types import FloatArray
from .eigsolve import RESIDUAL_TOL, _relative_residuals, shift
from .field_basis import VectorFieldBasis, columns_key, dirichlet_eigenpairs, interior_vertices
from .fvf import _operator_basis_by_faces
from .lb_basis import LBBasis
from .mesh import TriMesh
from .space import FVFSpace, OperatorSource, build_lb_reporting

__all__ = ["SpaceCache", "atomic_path", "bases_key", "check_eigenpairs", "check_operators"]

log = logging.getLogger(__name__)

#: How many columns of a stored basis are checked on load (evenly spaced, first and last).
CHECK_COLUMNS = 8
#: Largest ``|φᵢᵀ W φⱼ − δᵢⱼ|`` of the checked columns accepted on load.
ORTHONORMAL_TOL = 1e-6
#: Largest relative residual ``‖A φ − λ W φ‖ / ‖(A − σW) φ‖`` of a checked column accepted on
#: load (the solver accepts ``RESIDUAL_TOL``).
LOAD_RESIDUAL_TOL = 100 * RESIDUAL_TOL
#: Random combinations ``Σ c_i D_i`` of a stored operator tensor recomputed on load.
TENSOR_CHECKS = 2
#: ... on this many random rows ``k`` of the operators (all rows cost as much as a sixth of
#: the tensor itself: 5 s of a 14 s cached run at 41k vertices, N = 200).
TENSOR_CHECK_ROWS = 16
#: Largest ``max |Σ c_i D_i − D_{Σ c_i ψ_i}|`` relative to the recomputed operator's largest entry
#: accepted on load (the float32 products and storage: about 1e-6).
TENSOR_RTOL = 1e-4


class SpaceCache:
    """Least-recently-used cache of FVF spaces.

    Parameters
    ----------
    maxsize : int
        Number of spaces kept (each holds ``N_D·N_f²`` operator entries plus the bases).
    directory : str or path-like, optional
        Keep the Laplace–Beltrami bases there too (created if missing), so a later session or
        another process reuses them instead of solving again.
    """

    def __init__(self, maxsize: int = 8, *, directory: str | os.PathLike | None = None) -> None:
        if maxsize < 0:
            raise ValueError(f"maxsize must be >= 0, got {maxsize}.")
        self.maxsize = maxsize
        self.directory = None if directory is None else Path(directory).expanduser()
        if self.directory is not None:
            try:
                self.directory.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise ValueError(f"cannot use {str(self.directory)!r} as a cache directory: "
                                 f"{exc.strerror or exc}.") from exc
        self._data: OrderedDict[tuple, object] = OrderedDict()
        self._lock = threading.Lock()
        self._building: dict[tuple, threading.Lock] = {}
        #: The factorization each Laplace–Beltrami basis came from, by its key (see
        #: :data:`~fvfviz.core.space.FACTORIZATIONS`; ``"cache"`` when read from the directory).
        self._factorizations: dict[tuple, str] = {}
        self.hits = 0
        self.misses = 0
        #: How many entries were computed (a key asked for by several threads at once is
        #: computed once: the others wait for it).
        self.builds = 0

    def _lookup(self, key: tuple) -> object | None:
        with self._lock:
            if key in self._data:
                self._data.move_to_end(key)
                self.hits += 1
                return self._data[key]
        self.misses += 1
        return None

    def _key_lock(self, key: tuple) -> threading.Lock:
        with self._lock:
            return self._building.setdefault(key, threading.Lock())

    def _peek(self, key: tuple) -> object | None:
        with self._lock:
            return self._data.get(key)

    def _store(self, key: tuple, value: object) -> None:
        with self._lock:
            self.builds += 1
            self._data[key] = value
            while len(self._data) > self.maxsize:
                self._data.popitem(last=False)
            self._building.pop(key, None)

    def lb(self, mesh: TriMesh, n_functions: int, *,
           progress: Callable[[str], None] | None = None,
           eigen_progress: Callable[[int, int], None] | None = None) -> LBBasis:
        """Laplace–Beltrami eigenpairs (built on a miss): the first ``n_functions``, or fewer so
        that the basis ends at a spectral gap (see ``end_at_gap`` of
        :func:`~fvfviz.core.lb_basis.laplacian_eigenbasis`). ``eigen_progress(converged, wanted)``
        follows the eigen-solve.

        Parameters
        ----------
        mesh : TriMesh
        n_functions : int
            ``N_f``.
        progress : callable, optional
            ``progress(step)`` before the eigen-solve.
        eigen_progress : callable, optional
            ``eigen_progress(converged, wanted)`` during it.
        """
        return self._lb(mesh, n_functions, progress=progress, keep_factor=False,
                        eigen_progress=eigen_progress)

    def _lb(self, mesh: TriMesh, n_functions: int, *, progress: Callable[[str], None] | None,
            keep_factor: bool, eigen_progress: Callable[[int, int], None] | None = None
            ) -> LBBasis:
        """:meth:`lb`; on a miss with ``keep_factor`` the basis returned keeps its
        :attr:`~fvfviz.core.lb_basis.LBBasis.shifted_solve` (the cache stores it without)."""
        key = ("lb", mesh.key, int(n_functions))
        hit = self._lookup(key)
        if isinstance(hit, LBBasis):
            return hit
        with self._key_lock(key):  # one thread computes a key; the others wait for it
            hit = self._peek(key)
            if isinstance(hit, LBBasis):
                return hit
            lb = self._read_lb(mesh, int(n_functions))
            if lb is None:
                log.info("Laplace-Beltrami basis: %d vertices, N_f=%d", mesh.n_vertices,
                         n_functions)
                lb, backend = build_lb_reporting(mesh, int(n_functions), keep_factor=keep_factor,
                                                 progress=progress, eigen_progress=eigen_progress)
                self._factorizations[key] = backend
                self._write_lb(mesh, int(n_functions), lb)
            else:
                self._factorizations[key] = "cache"
                if progress is not None:
                    progress(f"Laplace-Beltrami eigenpairs (N_f={n_functions}) from "
                             f"{self.directory}")
            self._store(key, lb.without_factor())
        return lb

    def _lb_path(self, mesh: TriMesh, n_functions: int) -> Path | None:
        return None if self.directory is None else (
            self.directory / f"lb_{mesh.key}_nf{n_functions}.npz")

    def _read_lb(self, mesh: TriMesh, n_functions: int) -> LBBasis | None:
        """The basis stored for this mesh and ``N_f``; None if absent or unusable (warned)."""

        def load(path: Path) -> tuple[LBBasis, str, np.ndarray, np.ndarray]:
            lb = LBBasis.load(path)
            return lb, lb.mesh_key, lb.evals, lb.evecs

        def check(lb: LBBasis, evals: np.ndarray, evecs: np.ndarray) -> None:
            areas = dec.vertex_areas(mesh)
            if lb.mass.shape != areas.shape or not np.allclose(lb.mass, areas, rtol=1e-10,
                                                               atol=0.0):
                raise ValueError("its mass matrix is not this mesh's vertex areas")
            check_eigenpairs(dec.cotan_laplacian(mesh), areas, evals, evecs, sigma=shift(mesh))

        lb = self._read_checked(self._lb_path(mesh, n_functions), mesh, "basis", load,
                                check=_eigen_check(mesh.n_vertices, n_functions, check))
        return lb if isinstance(lb, LBBasis) else None

    def _read_checked(self, path: Path | None, mesh: TriMesh, what: str,
                      load: Callable[[Path], tuple[Any, str, np.ndarray, np.ndarray]], *,
                      check: Callable[[Any, np.ndarray, np.ndarray], None]) -> Any:
        """``load(path) -> (value, mesh key, a, b)`` checked as every stored file is: this
        mesh's, ``a`` and ``b`` finite, then ``check(value, a, b)`` (raising ValueError naming
        what is wrong). None if the file is absent or fails a check (warned: it is then
        recomputed)."""
        if path is None or not path.is_file():
            return None
        try:
            value, key, a, b = load(path)
            if key != mesh.key:
                raise ValueError(f"it belongs to another mesh ({key[:12]}...)")
            if not (np.isfinite(a).all() and np.isfinite(b).all()):
                raise ValueError("it holds NaN or infinite values")
            check(value, a, b)
        except Exception as exc:  # any damage: recompute, and say so
            warnings.warn(f"ignoring the cached {what} {path} ({exc}); recomputing it.",
                          stacklevel=5)
            return None
        log.info("%s: read %s", what, path)
        return value

    def _write_lb(self, mesh: TriMesh, n_functions: int, lb: LBBasis) -> None:
        path = self._lb_path(mesh, n_functions)
        if path is not None:
            self._atomic_write(path, lb.without_factor().save)

    def get(self, mesh: TriMesh, *, n_functions: int, n_basis_fields: int, basis: str,
            progress: Callable[[str], None] | None = None,
            chunk_progress: Callable[[int, int], None] | None = None,
            eigen_progress: Callable[[int, int], None] | None = None,
            basis_progress: Callable[[int, int], None] | None = None) -> FVFSpace:
        """The space :meth:`FVFSpace.build` gives for these parameters (built on a miss,
        reusing a cached LB basis).

        ``progress(step)`` is called before each long step, ``eigen_progress(converged,
        wanted)`` during the Laplace–Beltrami eigen-solve and ``chunk_progress(done, total)``
        during the operator-tensor assembly (all optional: no output by default).

        Parameters
        ----------
        mesh : TriMesh
        n_functions : int
            ``N_f`` (the basis may end earlier, at a spectral gap).
        n_basis_fields : int
            ``N_D``.
        basis : {"gradient", "hodge"}
            The vector-field basis.
        progress, chunk_progress, eigen_progress, basis_progress : callable, optional
            As in :meth:`FVFSpace.build`.
        """
        key = ("space", mesh.key, int(n_functions), int(n_basis_fields), basis)
        hit = self._lookup(key)
        if isinstance(hit, FVFSpace):
            return hit
        with self._key_lock(key):  # one thread computes a key; the others wait for it
            hit = self._peek(key)
            if isinstance(hit, FVFSpace):
                return hit
            return self._build_space(key, mesh, n_functions, n_basis_fields, basis, progress,
                                     chunk_progress, eigen_progress, basis_progress)

    def _build_space(self, key: tuple, mesh: TriMesh, n_functions: int, n_basis_fields: int,
                     basis: str, progress: Callable[[str], None] | None,
                     chunk_progress: Callable[[int, int], None] | None,
                     eigen_progress: Callable[[int, int], None] | None,
                     basis_progress: Callable[[int, int], None] | None) -> FVFSpace:
        lb = self._lb(mesh, n_functions, progress=progress, keep_factor=True,
                      eigen_progress=eigen_progress)
        factorization = self._factorizations.get(("lb", mesh.key, int(n_functions)), "unknown")
        log.info("FVF space: %d vertices, N_f=%d, N_D=%d, %s basis, LB eigenpairs: %s",
                 mesh.n_vertices, lb.size, n_basis_fields, basis, factorization)
        space = FVFSpace.build(
            mesh, n_functions=n_functions, n_basis_fields=n_basis_fields, basis=basis, lb=lb,
            progress=progress, chunk_progress=chunk_progress, basis_progress=basis_progress,
            dirichlet=lambda k: self.dirichlet(mesh, k, progress=basis_progress),
            operators=self._operator_source(mesh, n_functions, n_basis_fields, basis),
            factorization=factorization)
        self._store(key, space)
        return space

    def dirichlet(self, mesh: TriMesh, k: int, *,
                  progress: Callable[[int, int], None] | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` smallest Dirichlet eigenpairs of a mesh with boundary
        (:func:`~fvfviz.core.field_basis.dirichlet_eigenpairs`), kept like the
        Laplace–Beltrami bases: the largest set computed per mesh, in memory and on disk.

        Parameters
        ----------
        mesh : TriMesh
        k : int
        progress : callable, optional
            ``progress(converged, wanted)`` during a solve.

        Returns
        -------
        evals : ndarray, shape (k,)
        evecs : ndarray, shape (n_interior, k)
        """
        key = ("dirichlet", mesh.key)
        with self._key_lock(key):
            have = self._peek(key)
            if not (isinstance(have, tuple) and have[0].shape[0] >= k):
                have = self._read_arrays(mesh, "dirichlet", int(interior_vertices(mesh).sum()))
                if have is None or have[0].shape[0] < k:
                    log.info("Dirichlet eigenpairs: %d vertices, k=%d", mesh.n_vertices, k)
                    have = dirichlet_eigenpairs(mesh, k, progress=progress)
                    self._write_arrays(mesh, "dirichlet", have)
                self._store(key, have)
        evals, evecs = have
        return evals[:k], evecs[:, :k]

    def _arrays_path(self, mesh: TriMesh, what: str) -> Path | None:
        return None if self.directory is None else self.directory / f"{what}_{mesh.key}.npz"

    def _read_arrays(self, mesh: TriMesh, what: str, rows: int
                     ) -> tuple[np.ndarray, np.ndarray] | None:
        """Stored (evals, evecs) of ``what`` for this mesh, ``evecs`` with ``rows`` rows; None if
        absent or unusable (warned)."""

        def load(path: Path) -> tuple[tuple[np.ndarray, np.ndarray], str, np.ndarray, np.ndarray]:
            with np.load(path) as z:
                evals, evecs = np.array(z["evals"]), np.array(z["evecs"])
                return (evals, evecs), str(z["mesh_key"]), evals, evecs

        def check(_: object, evals: np.ndarray, evecs: np.ndarray) -> None:
            if what != "dirichlet":
                raise ValueError(f"no check for stored {what} eigenpairs")
            interior = interior_vertices(mesh)
            L = dec.cotan_laplacian(mesh).tocsr()[interior][:, interior]
            check_eigenpairs(L, dec.vertex_areas(mesh)[interior], evals, evecs,
                             sigma=shift(mesh))

        got = self._read_checked(self._arrays_path(mesh, what), mesh, f"{what} eigenpairs", load,
                                 check=_eigen_check(rows, rows, check))
        return got if isinstance(got, tuple) else None

    def _write_arrays(self, mesh: TriMesh, what: str, pairs: tuple[np.ndarray, np.ndarray]
                      ) -> None:
        path = self._arrays_path(mesh, what)
        if path is not None:
            self._atomic_write(path, lambda fh: np.savez(fh, evals=pairs[0], evecs=pairs[1],
                                                         mesh_key=np.asarray(mesh.key)))

    def _atomic_write(self, path: Path, write: Callable[[Any], None], *,
                      what: str = "basis") -> None:
        """``write(fh)`` into a private temporary file renamed into place: readers never see a
        partial file; a full or read-only disk costs the reuse, not the result (a warning)."""
        try:
            with atomic_path(path) as tmp, tmp.open("wb") as fh:
                write(fh)
        except OSError as exc:
            warnings.warn(f"could not keep the {what} {path.name} in {path.parent} "
                          f"({exc.strerror or exc}).", stacklevel=5)

    def _operator_source(self, mesh: TriMesh, n_functions: int, n_basis_fields: int,
                         basis: str) -> OperatorSource | None:
        """Where :meth:`_build_space` takes the operator tensor from: the directory's copy when
        it passes :func:`check_operators`, else assembled and stored (float32); None without
        a directory."""
        if self.directory is None:
            return None
        path = self.directory / (f"ops_{mesh.key}_nf{int(n_functions)}_nd{int(n_basis_fields)}"
                                 f"_{basis}.npz")

        def operators(lb: LBBasis, vb: VectorFieldBasis, assemble: Callable[[], FloatArray]
                      ) -> FloatArray:
            key = bases_key(lb, vb)

            def load(p: Path) -> tuple[np.ndarray, str, np.ndarray, np.ndarray]:
                with np.load(p) as z:
                    if str(z["bases_key"]) != key:
                        raise ValueError("it was assembled from other bases")
                    ops = np.array(z["ops"])
                    return ops, str(z["mesh_key"]), ops, np.zeros(0)

            def check(ops: np.ndarray, _a: np.ndarray, _b: np.ndarray) -> None:
                check_operators(mesh, lb, vb, ops)

            ops = self._read_checked(path, mesh, "operator tensor", load, check=check)
            if isinstance(ops, np.ndarray):
                return ops.astype(np.float64)
            stored = assemble().astype(np.float32)
            self._atomic_write(path, lambda fh: np.savez(
                fh, ops=stored, mesh_key=np.asarray(mesh.key), bases_key=np.asarray(key)),
                what="operator tensor")
            return stored.astype(np.float64)

        return operators

    def clear(self) -> None:
        """Drop every space and basis kept in memory (files on disk stay)."""
        with self._lock:
            self._data.clear()
            self._factorizations.clear()

    def __len__(self) -> int:
        return len(self._data)


def check_eigenpairs(A: sp.spmatrix, mass: np.ndarray, evals: np.ndarray, evecs: np.ndarray, *,
                     sigma: float, n_columns: int = CHECK_COLUMNS) -> None:
    """Cheap checks of stored eigenpairs of the pencil ``A φ = λ W φ`` (``W = diag(mass)``):
    ascending eigenvalues, and for ``n_columns`` evenly spaced columns (the first and the last
    among them) ``W``-orthonormality and a small relative residual.

    Parameters
    ----------
    A : sparse, shape (n, n)
        The stiffness matrix (integrated), e.g. the cotan Laplacian.
    mass : ndarray, shape (n,)
        The diagonal of the lumped mass matrix ``W`` (integrated: vertex areas).
    evals : ndarray, shape (k,)
    evecs : ndarray, shape (n, k)
        Pointwise values, as columns.
    sigma : float
        The shift of the solve (negative); the residual is relative to ``‖(A − σW) φ‖``.
    n_columns : int, default: CHECK_COLUMNS

    Raises
    ------
    ValueError
        Naming the check that failed and by how much.
    """
    k = evals.shape[0]
    scale = max(float(np.abs(evals).max()), abs(sigma))
    drop = float(np.max(evals[:-1] - evals[1:], initial=0.0))
    if drop > 1e-10 * scale:
        raise ValueError(f"its eigenvalues are not ascending (a drop of {drop:.3g})")
    cols = np.unique(np.linspace(0, k - 1, min(k, n_columns)).round().astype(np.int64))
    X = evecs[:, cols]
    gram = X.T @ (mass[:, None] * X)
    off = float(np.abs(gram - np.eye(cols.size)).max())
    if off > ORTHONORMAL_TOL:
        raise ValueError(f"its eigenvectors are not mass-orthonormal (|φᵢᵀWφⱼ − δᵢⱼ| up to "
                         f"{off:.3g} on columns {cols.tolist()})")
    rel = _relative_residuals(A, mass, evals[cols], X, sigma)
    worst = int(np.argmax(rel))
    if not rel[worst] <= LOAD_RESIDUAL_TOL:
        raise ValueError(f"its eigenpairs do not solve the eigenproblem (relative residual "
                         f"{rel[worst]:.3g} on column {int(cols[worst])})")


def _eigen_check(rows: int, max_size: int, check: Callable[[Any, np.ndarray, np.ndarray], None]
                 ) -> Callable[[Any, np.ndarray, np.ndarray], None]:
    """``check`` after the shape test of stored eigenpairs: ``evecs`` of shape ``(rows, k)``
    with ``1 <= k <= max_size``."""

    def checked(value: Any, evals: np.ndarray, evecs: np.ndarray) -> None:
        if evecs.shape != (rows, evals.shape[0]) or not 1 <= evals.shape[0] <= max_size:
            raise ValueError(f"its eigenvectors have shape {evecs.shape}")
        check(value, evals, evecs)

    return checked


def bases_key(lb: LBBasis, vb: VectorFieldBasis) -> str:
    """Fingerprint of the two bases an operator tensor is assembled from: every column of the
    LB basis (:func:`~fvfviz.core.field_basis.columns_key`) and the vector-field basis' kind,
    eigenvalues, sources and a strided sample of its first and last fields.

    Parameters
    ----------
    lb : LBBasis
    vb : VectorFieldBasis
    """
    h = hashlib.blake2b(digest_size=16)
    h.update(columns_key(lb.evecs, np.arange(lb.size)).encode())
    h.update(f"{vb.kind}|{vb.size}|{vb.n_harmonic}|{vb.sources_key}".encode())
    h.update(np.ascontiguousarray(vb.evals, dtype=np.float64).tobytes())
    if vb.sources is not None and vb.rotated is not None:
        h.update(np.ascontiguousarray(vb.sources).tobytes() + np.asarray(vb.rotated).tobytes())
    h.update(np.ascontiguousarray(vb.fields_at(np.unique([0, vb.size - 1]))[:, ::97]).tobytes())
    return h.hexdigest()


def check_operators(mesh: TriMesh, lb: LBBasis, vb: VectorFieldBasis, ops: np.ndarray, *,
                    n_checks: int = TENSOR_CHECKS, seed: int = 0) -> None:
    """Cheap exact checks of a stored operator tensor ``ops`` (``D_i = D^LB_{ψ_i}``): its
    shape ``(N_D, N_f, N_f)``, finite values, and for ``n_checks`` random coefficient vectors
    ``c`` (fixed seed), ``Σ_i c_i D_i`` against the operator of the field ``Σ_i c_i ψ_i``
    recomputed face by face in float64 (Eq. 12 is linear in the field), on
    :data:`TENSOR_CHECK_ROWS` random rows.

    Parameters
    ----------
    mesh : TriMesh
    lb : LBBasis
    vb : VectorFieldBasis
    ops : ndarray, shape (N_D, N_f, N_f)
    n_checks : int, default: TENSOR_CHECKS
    seed : int, default: 0

    Raises
    ------
    ValueError
        Naming the check that failed and by how much.
    """
    want = (vb.size, lb.size, lb.size)
    if ops.shape != want:
        raise ValueError(f"its shape is {ops.shape}, not (N_D, N_f, N_f) = {want}")
    if not np.isfinite(ops).all():
        raise ValueError("it holds NaN or infinite values")
    rng = np.random.default_rng(seed)
    C = rng.standard_normal((n_checks, vb.size))
    rows = np.sort(rng.choice(lb.size, size=min(lb.size, TENSOR_CHECK_ROWS), replace=False))
    fields = np.stack([vb.combine(c) for c in C])
    ref = _operator_basis_by_faces(mesh, lb, fields, rows)  # (n_checks, rows, N_f), float64
    got = np.tensordot(C, ops[:, rows].astype(np.float64), axes=1)
    err = float(np.abs(got - ref).max() / max(float(np.abs(ref).max()), np.finfo(float).tiny))
    if not err <= TENSOR_RTOL:
        raise ValueError(f"its random combinations differ from the recomputed operators by "
                         f"{err:.3g} (relative)")


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write (hidden, with the same suffix, since writers
    choose the format by it); on success it is renamed to ``path`` (atomic on one file system),
    on any error or interrupt it is removed and ``path`` is left as it was.

    Parameters
    ----------
    path : Path
        The file to write.
    """
    tmp = path.with_name(f".{path.stem}.{uuid.uuid4().hex[:8]}.tmp{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
