"""Functional vector fields: the operator ``D_V : f ↦ ⟨∇f, V⟩`` (paper Section 4).

Hat basis (Eq. 10, 11)
    ``D_V = W⁻¹ S = P D^F_V`` with ``(D^F_V)_{ri} = ⟨∇γ_i, V_r⟩`` (``|F| × |X|``, pointwise per face)
    and ``P_{ir} = A_r / (3 w_i)`` (``|X| × |F|``, averages faces to vertices; rows sum to one with
    barycentric ``w``). ``D_V`` maps vertex values to vertex values (pointwise).
Laplace–Beltrami basis (Eq. 12)
    ``D^LB_V = B⁺ D_V B = Bᵀ W D_V B`` (``N_f × N_f``) for ``W``-orthonormal eigenfunctions ``B``:
    ``(D^LB_V)_{kl} = Σ_r A_r φ̄_k(r) ⟨∇φ_l, V⟩_r`` where ``φ̄_k(r)`` is the mean of ``φ_k`` over
    the corners of face ``r``. It acts on spectral coefficients.

Non-tangent fields: ``D_V`` sees only the tangential part of ``V``. Every function here projects
the field onto the face planes. Smooth fields sampled at face centers (``axis × center``) lie
O(h) off the faces, which is expected; a :class:`NonTangentFieldWarning` is raised only when the
normal part exceeds :data:`TANGENT_RTOL` (10%) of the largest vector, which usually means the
wrong array (normals, per-vertex data) was passed.
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from types import ModuleType
from typing import Any, cast

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from . import dec
from ._types import FloatArray
from .field_basis import VectorFieldBasis, columns_key
from .lb_basis import LBBasis
from .mesh import TriMesh

__all__ = [
    "NonTangentFieldWarning",
    "as_face_field",
    "face_operator",
    "face_to_vertex_operator",
    "hat_operator",
    "spectral_operator",
    "spectral_operators",
    "to_spectral",
]


#: Relative normal component above which a field is reported as not tangent.
TANGENT_RTOL = 0.1
#: Bounds on the bytes of the per-vertex products ``P_v`` (chunk · columns floats) held at once
#: when assembling spectral operators, and the number of chunks aimed at in between: ~650 to
#: ~2600 vertices a chunk at N_D = N_f = 200 in float32. Fewer, larger chunks make the wide
#: product faster (the chunk is its inner dimension) and add the float64 accumulator less often
#: (the 205k torus's tensor: 27 s at 80 MiB, 24 s at 320 MiB), but the buffer's first touch is a
#: fixed cost that a small mesh does not win back (10k vertices: 1.4 s at 80 MiB, 1.8 s at 320).
CHUNK_BYTES = (80 * 2**20, 320 * 2**20)
CHUNKS = 80
#: Below this many fields :func:`spectral_operators` sums face by face instead of per vertex, in
#: chunks of CHUNK_FACES faces (measured best: larger chunks leave the cache).
FEW_FIELDS = 8
CHUNK_FACES = 512
#: Rows per block in the (anti)symmetric products of gradient fields (see _ring_products).
SOURCE_BLOCK = 20
#: The rotated gradients' totally antisymmetric products on a closed mesh (see _ring_products):
#: rows per block of their pair triangles (pairs within the sources, pairs within the others).
ROTATED_BLOCK = 10
#: Use that total antisymmetry (False: the rotated products go with the gradients' through the
#: (m, l)-antisymmetric path; both are exact, this switch is for measuring one against the other).
ROTATED_SIXTH = True


class NonTangentFieldWarning(UserWarning):
    """A per-face field had a normal component; it was projected onto the faces."""


def as_face_field(mesh: TriMesh, field: ArrayLike, *, name: str = "field") -> FloatArray:
    """Validate a per-face field and return its tangential part, shape ``(m, 3)``.

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
        Per-face vectors.
    name : str, default: "field"
        Used in error messages.

    Raises
    ------
    ValueError
        Wrong shape (e.g. a per-vertex field) or non-finite values.
    """
    V = np.asarray(field)
    if V.dtype == object or not np.issubdtype(V.dtype, np.number):
        raise TypeError(f"{name} must be a numeric array, got dtype {V.dtype}.")
    if V.shape != (mesh.n_faces, 3):
        hint = ""
        if V.shape == (mesh.n_vertices, 3):
            hint = (" It looks like a per-vertex field: average it to faces first "
                    "(PyVista: mesh.point_data_to_cell_data()).")
        raise ValueError(f"{name} must have shape (n_faces, 3) = ({mesh.n_faces}, 3), got "
                         f"{V.shape}.{hint}")
    V = V.astype(np.float64)
    if not np.isfinite(V).all():
        bad = int((~np.isfinite(V)).any(axis=1).sum())
        raise ValueError(f"{name} has NaN or inf values on {bad} faces.")
    Vt, rel = dec.tangent_part(mesh, V)
    if rel > TANGENT_RTOL:
        warnings.warn(f"{name} is not tangent to the faces (normal part up to {rel:.2e} of its "
                      "largest vector); using its projection onto the face planes.",
                      NonTangentFieldWarning, stacklevel=3)
    return Vt


def face_operator(mesh: TriMesh, field: ArrayLike) -> sp.csr_matrix:
    """``D^F_V`` of Eq. 11, shape ``(m, n)``: per-face directional derivative, pointwise.

    ``(D^F_V f)_r = ⟨∇f, V_r⟩`` on face ``r``. By Lemma 4.1 it determines ``V`` uniquely.

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
        Per-face tangent vectors (pointwise).
    """
    V = as_face_field(mesh, field)
    g = dec.hat_gradients(mesh)
    vals = np.einsum("rjc,rc->rj", g, V)
    vals[:, 0] = -(vals[:, 1] + vals[:, 2])  # rows sum to zero (the constants are in the kernel)
    m = mesh.n_faces
    return sp.csr_matrix((vals.ravel(), (np.repeat(np.arange(m), 3), mesh.faces.ravel())),
                         shape=(m, mesh.n_vertices))


def face_to_vertex_operator(mesh: TriMesh) -> sp.csr_matrix:
    """``P`` of Eq. 11, shape ``(n, m)``: ``P_{ir} = A_r / (3 w_i)``; rows sum to one.

    Parameters
    ----------
    mesh : TriMesh
    """
    a = dec.face_areas(mesh)
    w = dec.vertex_areas(mesh)
    f = mesh.faces
    vals = (a[:, None] / 3.0) / w[f]
    return sp.csr_matrix((vals.ravel(), (f.ravel(), np.repeat(np.arange(mesh.n_faces), 3))),
                         shape=(mesh.n_vertices, mesh.n_faces))


def hat_operator(mesh: TriMesh, field: ArrayLike) -> sp.csr_matrix:
    """``D_V = W⁻¹ S = P D^F_V`` of paper Eq. 10: the functional vector field on hat functions.

    Parameters
    ----------
    mesh : TriMesh
        E.g. ``validate_mesh(vertices, faces)``.
    field : array_like, shape (m, 3)
        Per-face tangent vectors (world coordinates, pointwise).

    Returns
    -------
    scipy.sparse.csr_matrix, shape (n, n)
        Maps vertex values ``f`` to vertex values of ``⟨∇f, V⟩`` (averaged to vertices with
        barycentric weights, pointwise). Non-zero only on the diagonal and on edges; rows sum to
        zero.

    Examples
    --------
    Rotation about z on a sphere: ``D_V x = -y``.

    >>> import numpy as np
    >>> from fvfviz.core import hat_operator, shapes, validate_mesh
    >>> mesh = validate_mesh(*shapes.icosphere(3))
    >>> c = mesh.vertices[mesh.faces].mean(axis=1)
    >>> D = hat_operator(mesh, np.cross([0.0, 0.0, 1.0], c))
    >>> err = np.abs(D @ mesh.vertices[:, 0] + mesh.vertices[:, 1]).max()
    >>> bool(err < 0.05)
    True
    """
    return (face_to_vertex_operator(mesh) @ face_operator(mesh, field)).tocsr()


def to_spectral(lb: LBBasis, D: sp.spmatrix | NDArray) -> FloatArray:
    """Any ``|X| × |X|`` operator in the eigenbasis: ``B⁺ D B = Bᵀ W D B``, shape (N_f, N_f).

    Parameters
    ----------
    lb : LBBasis
    D : sparse or ndarray, shape (n, n)
    """
    B = lb.evecs
    return B.T @ (lb.mass[:, None] * (D @ B))


def spectral_operator(mesh: TriMesh, lb: LBBasis, field: ArrayLike) -> FloatArray:
    """``D^LB_V`` of Eq. 12 for one field, shape ``(N_f, N_f)``, without forming ``D_V``.

    Equal to ``to_spectral(lb, hat_operator(mesh, field))`` to round-off.

    Parameters
    ----------
    mesh : TriMesh
    lb : LBBasis
        The ``N_f`` eigenfunctions.
    field : array_like, shape (m, 3)
        Per-face tangent vectors (pointwise).
    """
    V = as_face_field(mesh, field)
    return spectral_operators(mesh, lb, V[None])[0]


def _vertex_chunks(mesh: TriMesh, size: int
                   ) -> Iterator[tuple[int, int, NDArray, NDArray, NDArray, NDArray]]:
    """Chunks of consecutive vertices with their incident faces, padded to the chunk's largest
    valence: ``(v0, v1, faces (c, D), valid (c, D), uf, loc)``; padded slots repeat a real face
    and are marked invalid. ``uf`` are the chunk's distinct faces (so per-face work is done once)
    and ``faces = uf[loc]``."""
    flat = mesh.faces.ravel()
    order = np.argsort(flat, kind="stable") // 3
    counts = np.bincount(flat, minlength=mesh.n_vertices)
    starts = np.concatenate([[0], np.cumsum(counts)])
    for v0 in range(0, mesh.n_vertices, size):
        v1 = min(mesh.n_vertices, v0 + size)
        cnt = counts[v0:v1]
        j = np.arange(max(1, int(cnt.max())))
        valid = j[None, :] < cnt[:, None]
        pos = np.minimum(starts[v0:v1, None] + j[None, :], max(starts[v1] - 1, 0))
        vf = order[pos]
        uf, loc = np.unique(vf, return_inverse=True)
        yield v0, v1, vf, valid, uf, loc.reshape(vf.shape)


def _operator_basis_by_faces(mesh: TriMesh, lb: LBBasis, psi: FloatArray,
                             rows: NDArray[np.int64] | None = None) -> FloatArray:
    """:func:`spectral_operators` summed face by face in float64: for a few fields (e.g. one, in
    :func:`spectral_operator`) the per-vertex gathers cost more than they save. ``rows``: only
    those rows ``k`` of each operator, shape ``(N_D, len(rows), N_f)`` (default all)."""
    nd, nf = psi.shape[0], lb.size
    k = np.arange(nf) if rows is None else np.asarray(rows, dtype=np.int64)
    out = np.zeros((k.size, nd * nf))
    a3 = dec.face_areas(mesh) / 3.0
    for s in range(0, mesh.n_faces, CHUNK_FACES):
        sl = slice(s, min(mesh.n_faces, s + CHUNK_FACES))
        Bs = lb.evecs[mesh.faces[sl]]  # (c, 3 corners, N_f)
        grad_phi = np.matmul(dec.hat_gradients(mesh, sl).transpose(0, 2, 1), Bs)  # (c, 3, N_f)
        q = np.matmul(psi[:, sl].transpose(1, 0, 2), grad_phi)  # (c, N_D, N_f)
        out += (a3[sl, None] * Bs[:, :, k].sum(axis=1)).T @ q.reshape(q.shape[0], -1)
    return np.ascontiguousarray(out.reshape(k.size, nd, nf).transpose(1, 0, 2))


def spectral_operators(mesh: TriMesh, lb: LBBasis, fields: VectorFieldBasis | NDArray, *,
                       dtype: type = np.float64, chunk_vertices: int | None = None,
                       progress: Callable[[int, int], None] | None = None,
                       xp: ModuleType | str | None = None) -> FloatArray:
    """The basis operators ``D^LB_{ψ_i}`` for many fields at once, shape ``(N_D, N_f, N_f)``.

    ``T[i, k, l] = Σ_r A_r φ̄_k(r) ⟨∇φ_l, ψ_i⟩_r`` (Eq. 12 with Eq. 10–11). Since
    ``φ̄_k(r)`` is the mean of ``φ_k`` over the corners of ``r``, this is
    ``Σ_v φ_k(v) P_v[i, l]`` with ``P_v = Σ_{r ∋ v} (A_r / 3) ⟨ψ_i, ∇φ_l⟩_r``, a bilinear
    (for gradient fields) or linear (any field) form in the values of ``φ`` on the closed
    one-ring of ``v``: one small product per vertex (inner size about 7) and one wide product
    over vertices (see :func:`_ring_products`). Vertices are taken in chunks (default: about
    :data:`CHUNKS` of them, each between the bounds of :data:`CHUNK_BYTES`), so no array of
    size ``|F| · N_f · 3`` is held at once.
    Fewer than :data:`FEW_FIELDS` fields are summed face by face, in float64.

    The fields of a gradient basis are not read at all but taken as the functions they are
    gradients of (:class:`~fvfviz.core.field_basis.GradientRecipe`); those built from ``lb`` itself
    (``ψ_i = ∇φ_m/√λ_m`` or ``N × ∇φ_m/√λ_m``, see :attr:`VectorFieldBasis.sources`) have a
    ``P_v[m, l]`` symmetric (resp. antisymmetric) in ``(m, l)``, so only one of each pair goes
    through the wide product — a quarter fewer operations. On a closed mesh the rotated ones
    are moreover totally antisymmetric in ``(k, m, l)`` (see :func:`_rotated_from_pairs`), so
    only the pairs of sources (with every row) and of the other columns (with the source rows)
    are computed: about a third of them at ``N_D = N_f``.

    Parameters
    ----------
    mesh : TriMesh
    lb : LBBasis
        The ``N_f`` eigenfunctions.
    fields : VectorFieldBasis or ndarray, shape (N_D, m, 3)
        Tangent per-face fields (not re-projected).
    dtype : numpy float type
        Precision of the per-chunk products; they are accumulated in float64. ``np.float32`` is
        about 2× faster, with relative errors of ~1e-6 (far below the discretization error).
    chunk_vertices : int, optional
        Vertices per chunk.
    progress : callable, optional
        Called as ``progress(done_vertices, total_vertices)`` after each chunk.
    xp : module or ``"cupy"``, optional
        An array namespace (``numpy``, ``cupy``, or any with ``asarray``, ``matmul`` and
        ``zeros``) for the wide products and their float64 accumulators, e.g. ``"cupy"`` to run
        them on a GPU; the per-vertex products stay in numpy and each chunk is sent over. Off by
        default (numpy, with preallocated products); the face-by-face path for fewer than
        :data:`FEW_FIELDS` fields ignores it. Not measured on a GPU.
    """
    ns = _namespace(xp)
    if lb.mesh_key != mesh.key:
        raise ValueError("the Laplace-Beltrami basis was computed on a different mesh.")
    if isinstance(fields, VectorFieldBasis):
        if fields.mesh_key != mesh.key:
            raise ValueError("the vector-field basis was computed on a different mesh.")
        if fields.size < FEW_FIELDS:
            return _operator_basis_by_faces(mesh, lb, fields.fields)
        parts = _basis_parts(fields, lb)
    else:
        psi = np.asarray(fields, float)
        if psi.ndim != 3 or psi.shape[1:] != (mesh.n_faces, 3):
            raise ValueError(f"fields must have shape (N_D, {mesh.n_faces}, 3), got {psi.shape}.")
        if psi.shape[0] < FEW_FIELDS:
            return _operator_basis_by_faces(mesh, lb, psi)
        parts = _Parts(psi.shape[0], face=(np.arange(psi.shape[0]), psi))
    return _ring_products(mesh, lb, parts, dtype, chunk_vertices, progress, ns)


@dataclass(frozen=True)
class _Parts:
    """A basis of ``n`` fields split by how :func:`_ring_products` builds their ``P_v``.

    ``lb``: ``(slots, columns, rotated, scale)``, fields ``scale · ∇φ_c`` (``N × ∇φ_c`` where
    rotated) of columns ``c`` of the LB basis itself; ``funcs``: ``(slots, F (n, q), rotated)``,
    gradients (rotated) of other vertex functions, already scaled; ``face``:
    ``(slots, fields (q, m, 3))``, any per-face fields."""

    n: int
    lb: tuple[NDArray, NDArray, NDArray, NDArray] | None = None
    funcs: tuple[tuple[NDArray, FloatArray, bool], ...] = ()
    face: tuple[NDArray, FloatArray] | None = None


def _basis_parts(basis: VectorFieldBasis, lb: LBBasis) -> _Parts:
    covered = np.zeros(basis.size, dtype=bool)
    lb_part = None
    src = _lb_sources(basis, lb)
    if src is not None:
        s, r = src
        slots = np.flatnonzero(s >= 0)
        lb_part = (slots, s[slots], r[slots], 1.0 / np.sqrt(basis.evals[slots]))
        covered[slots] = True
    funcs = []
    rec = basis.recipe
    if rec is not None:
        for F, vals, slot_of, rotated in ((rec.phi, rec.lam, rec.g_slots, False),
                                         (rec.psi, rec.mu, rec.r_slots, True)):
            j = np.flatnonzero(slot_of >= 0)
            j = j[~covered[slot_of[j]]]
            if j.size:
                funcs.append((slot_of[j], F[:, j] / np.sqrt(vals[j]), rotated))
                covered[slot_of[j]] = True
    rest = np.flatnonzero(~covered)
    face = (rest, basis.fields_at(rest)) if rest.size else None
    return _Parts(basis.size, lb_part, tuple(funcs), face)


def _lb_sources(fields: VectorFieldBasis, lb: LBBasis) -> tuple[NDArray, NDArray] | None:
    """``(sources, rotated)`` if the fields record gradients of columns of this very ``lb``."""
    s, r = fields.sources, fields.rotated
    if s is None or r is None or not fields.sources_key or not (s >= 0).any():
        return None
    used = np.unique(s[s >= 0])
    if used[-1] >= lb.size or columns_key(lb.evecs, used) != fields.sources_key:
        return None
    return s, r


def _ring_forms(mesh: TriMesh, v0: int, vf: NDArray, valid: NDArray, loc: NDArray,
                forms: list[FloatArray]) -> tuple[NDArray, NDArray, list[NDArray]]:
    """Per-face corner forms gathered per vertex of a chunk from :func:`_vertex_chunks`.

    ``forms`` are ``(u, 3, 3)`` matrices over the corners of the chunk's distinct faces. Returns
    ``ring`` (c, R): each vertex's closed one-ring (the corners of its faces; padded with the
    vertex itself), ``pos`` (c, valence, 3): the ring slot of each corner of each face, and, per
    form, ``K`` (c, R, R) with ``K[v, a, b]`` the sum over the faces ``r ∋ v`` of the form's
    entry for the corners ``ring[v, a]``, ``ring[v, b]`` of ``r``."""
    c, deg = vf.shape
    n = mesh.n_vertices
    rows = np.arange(c)
    own = v0 + rows
    corners = np.where(valid[:, :, None], mesh.faces[vf], own[:, None, None])  # (c, deg, 3)
    uk, inv = np.unique((rows[:, None, None] * n + corners).ravel(), return_inverse=True)
    owner = uk // n
    slot = np.arange(uk.size) - np.searchsorted(owner, rows)[owner]
    R = int(slot.max()) + 1
    ring = np.repeat(own[:, None], R, axis=1)
    ring[owner, slot] = uk - owner * n
    pos = slot[inv].reshape(c, deg, 3)
    flat = ((rows[:, None, None, None] * R + pos[:, :, :, None]) * R + pos[:, :, None, :]).ravel()
    keep = valid[:, :, None, None]
    return ring, pos, [np.bincount(flat, weights=np.where(keep, F[loc], 0.0).ravel(),
                                   minlength=c * R * R).reshape(c, R, R) for F in forms]


def _ring_weights(pos: NDArray, valid: NDArray, loc: NDArray, R: int, g: FloatArray
                  ) -> FloatArray:
    """``w[v, i, a]``: the per-face corner weights ``g`` (u, 3, q) summed per vertex of the
    chunk over its faces into its ring slots; shape (c, q, R)."""
    c = valid.shape[0]
    rows = (np.arange(c)[:, None, None] * R + pos).ravel()
    cols = (3 * loc[:, :, None] + np.arange(3)).ravel()
    S = sp.csr_matrix((np.repeat(valid.ravel(), 3).astype(np.float64), (rows, cols)),
                      shape=(c * R, g.shape[0] * 3))
    return (S @ g.reshape(-1, g.shape[2])).reshape(c, R, -1).transpose(0, 2, 1)


def _matmul_into(X: NDArray, start: int, left: NDArray, right: NDArray) -> None:
    """``left @ right`` (c, p, q) written into the columns ``start : start + p·q`` of ``X``."""
    c, p, q = left.shape[0], left.shape[1], right.shape[2]
    dst = X[:, start:start + p * q].reshape(c, p, q)
    assert np.may_share_memory(dst, X)  # a view: the product lands in X
    np.matmul(left, right, out=dst)


def _namespace(xp: ModuleType | str | None) -> ModuleType | None:
    """The array namespace asked for by :func:`spectral_operators` (None: plain numpy)."""
    if xp is None:
        return None
    if isinstance(xp, str):
        if xp != "cupy":
            raise ValueError(f"xp must be a module or 'cupy', got {xp!r}.")
        try:
            return importlib.import_module("cupy")
        except ImportError as err:
            raise ValueError("xp='cupy' needs CuPy (pip install cupy-cuda12x, with a CUDA GPU); "
                             "leave xp unset to use numpy.") from err
    missing = [f for f in ("asarray", "matmul", "zeros", "float64") if not hasattr(xp, f)]
    if missing:
        raise TypeError(f"xp must be an array namespace (numpy, cupy, ...); {xp!r} has no "
                        f"{', '.join(missing)}.")
    return cast(ModuleType, xp)


def _zeros(xp: ModuleType | None, shape: tuple[int, int]) -> Any:
    """A float64 accumulator of ``shape`` in the namespace ``xp`` (None: numpy)."""
    return np.zeros(shape) if xp is None else xp.zeros(shape, dtype=xp.float64)


def _accumulate(xp: ModuleType | None, acc: Any, Xt: NDArray, Bc: NDArray, out: NDArray) -> None:
    """``acc += Xt @ Bc`` (a chunk's wide product, ``(columns, c) @ (c, rows)``, in ``Bc``'s
    precision, added in float64): in numpy into the preallocated ``out``, else in ``xp`` with
    the operands sent there."""
    if xp is None:
        acc += np.matmul(Xt, Bc, out=out)
    else:
        acc += xp.matmul(xp.asarray(Xt), xp.asarray(Bc))


def _to_host(a: Any) -> FloatArray:
    """A namespace's array as a numpy array (CuPy's ``get``; numpy's own as it is)."""
    return np.asarray(a.get() if hasattr(a, "get") and not isinstance(a, np.ndarray) else a)


def _pair_blocks(n: int, block: int) -> list[tuple[int, int]]:
    """Blocks ``(j0, j1)`` of :data:`SOURCE_BLOCK`-like size covering ``range(n)``."""
    return [(j0, min(j0 + block, n)) for j0 in range(0, n, block)]


def _pair_block_width(blocks: list[tuple[int, int]], n: int, groups: int = 1) -> list[int]:
    """Columns of each block of rows ``j0 <= j < j1`` against the columns ``j0 <= l < n``."""
    return [(j1 - j0) * (n - j0) * groups for j0, j1 in blocks]


def _from_pair_blocks(parts: list[FloatArray], blocks: list[tuple[int, int]], rows: int, s: int,
                      n: int, *, antisymmetric: bool, groups: int = 1, group: int = 0
                      ) -> FloatArray:
    """The ``(rows, s, n)`` tensor ``U[k, j, l]`` (pairs ``(j, l)`` symmetric, or antisymmetric,
    where ``l < s``) from its row blocks: ``parts[b]`` holds, for the block ``(j0, j1)``, the
    columns ``(group, j, l)`` with ``j0 <= j < j1``, ``j0 <= l < n`` of ``groups`` groups side by
    side, shape ``(rows, groups · (j1 - j0) · (n - j0))``; the entries ``l < j0`` are mirrored."""
    U = np.zeros((rows, s, n))
    for a, (j0, j1) in zip(parts, blocks, strict=True):
        U[:, j0:j1, j0:] = a.reshape(rows, groups, j1 - j0, n - j0)[:, group]
        mirror = U[:, :j0, j0:j1].transpose(0, 2, 1)
        U[:, j0:j1, :j0] = -mirror if antisymmetric else mirror
    return U


def _rotated_from_pairs(Q1: FloatArray, Q2: FloatArray) -> FloatArray:
    """A totally antisymmetric ``R[k, m, l]`` (``k, l < n``, ``m < s``) from two pieces of it.

    With ``S = range(s)`` and ``U = range(s, n)``: ``Q1[k, a, b] = R[k, a, b]`` for all ``k``
    and ``a, b ∈ S`` (shape ``(n, s, s)``) and ``Q2[a, u, w] = R[a, s + u, s + w]`` for
    ``a ∈ S`` (shape ``(s, n - s, n - s)``). Every triple with an index in ``S`` has two indices
    in ``S`` (a pair of ``Q1``) or one in ``S`` and two in ``U`` (a pair of ``Q2``), so these
    determine ``R[:, S, :]``: for ``l ∈ S`` it is ``Q1``; for ``l ∈ U`` and ``k ∈ S``,
    ``R[k, m, l] = R[l, k, m]`` (an even permutation) ``= Q1[l, k, m]``; for ``k, l ∈ U``,
    ``R[k, m, l] = R[m, l, k] = Q2[m, l, k]``.

    Parameters
    ----------
    Q1 : ndarray, shape (n, s, s)
    Q2 : ndarray, shape (s, n - s, n - s)

    Returns
    -------
    ndarray, shape (n, s, n)
        ``R[k, m, l]`` for the ``m`` in ``S``.
    """
    n, s, _ = Q1.shape
    R = np.empty((n, s, n))
    R[:, :, :s] = Q1
    R[:s, :, s:] = Q1[s:].transpose(1, 2, 0)
    R[s:, :, s:] = Q2.transpose(2, 0, 1)
    return R


def _ring_products(mesh: TriMesh, lb: LBBasis, parts: _Parts, dtype: type,
                   chunk_vertices: int | None, progress: Callable[[int, int], None] | None,
                   xp: ModuleType | None = None) -> FloatArray:
    """:func:`spectral_operators` from per-vertex ring forms, shape ``(N_D, N_f, N_f)``.

    On a face ``r`` the integrands are forms of the corner values:
    ``(A_r/3) ⟨∇a, ∇b⟩_r = aᵀ S_r b`` (the face's cotan stiffness over 3),
    ``(A_r/3) ⟨N × ∇a, ∇b⟩_r = aᵀ J_r b`` (antisymmetric) and, for any field,
    ``(A_r/3) ⟨ψ, ∇b⟩_r = g_rᵀ b``. Summed over the faces at a vertex,
    ``P_v[s, l] = F_ringᵀ K_v Φ_ring`` (``K_v`` of the size of the closed one-ring, about 7)
    or ``w_vᵀ Φ_ring``: per vertex a product of inner size about 7, and all fields side by side
    in one wide product with ``Φ`` per chunk.

    For the fields from columns of ``lb`` (gradient and rotated share ``Φ_ring`` when their
    sources agree), ``P_v[s_j, l]`` is symmetric (antisymmetric) in ``(s_j, l)`` where ``l`` is
    a source too. With the sources ordered first, the rows ``j`` are taken in blocks of
    :data:`SOURCE_BLOCK` against the columns from the block's first source on: an upper block
    triangle (about 80% of the products) whose mirror fills the rest.

    On a closed mesh the rotated products ``R[k, m, l] = Σ_r A_r φ̄_k ⟨N × ∇φ_m, ∇φ_l⟩_r`` are
    totally antisymmetric (see :func:`_rotated_from_pairs` and ``docs/performance.rst``). With
    ``S`` the sources and ``U`` the other columns (source-first order), only the pairs
    ``(a, b)`` within ``S`` go through the wide product with all rows ``k``, and the pairs
    within ``U`` with the rows ``k ∈ S`` only (each in upper block triangles of
    :data:`ROTATED_BLOCK`): about ``N_f · |S|²/2 + |S| · |U|²/2`` products instead of
    ``N_f · |S| · N_f`` (a third at ``|S| = N_f/2``), in two full-width products."""
    nf = lb.size
    B = lb.evecs
    # bundles of lb-column fields with the same sources: (sources, column order, rotated flags)
    bundles: list[tuple[NDArray, NDArray, list[bool]]] = []
    if parts.lb is not None:
        slots_lb, cols_lb, rot_lb, scale_lb = parts.lb
        for rot in (False, True):
            src = np.unique(cols_lb[rot_lb == rot])
            if not src.size:
                continue
            if bundles and np.array_equal(bundles[0][0], src):
                bundles[0][2].append(rot)
            else:
                order = np.concatenate([src, np.setdiff1d(np.arange(nf), src)])
                bundles.append((src, order, [rot]))
    # closed mesh: the rotated groups by total antisymmetry (sources, order)
    tri: list[tuple[NDArray, NDArray]] = []
    if mesh.is_closed and ROTATED_SIXTH:
        for src, order, rs in bundles:
            if True in rs:
                rs.remove(True)
                tri.append((src, order))
        bundles = [b for b in bundles if b[2]]
    blocks = [_pair_blocks(src.size, SOURCE_BLOCK) for src, _, _ in bundles]
    s_blocks = [_pair_blocks(src.size, ROTATED_BLOCK) for src, _ in tri]
    u_blocks = [_pair_blocks(nf - src.size, ROTATED_BLOCK) for src, _ in tri]
    widths = [w for (_, _, rs), bl in zip(bundles, blocks, strict=True)
              for w in _pair_block_width(bl, nf, len(rs))]
    widths += [F.shape[1] * nf for _, F, _ in parts.funcs]
    if parts.face is not None:
        widths.append(parts.face[1].shape[0] * nf)
    for (src, _), bl in zip(tri, s_blocks, strict=True):
        widths += _pair_block_width(bl, src.size)
    n_main = len(widths)
    main = int(np.sum(widths))  # the columns whose wide product has all N_f rows
    for (src, _), bl in zip(tri, u_blocks, strict=True):
        widths += _pair_block_width(bl, nf - src.size)
    offsets = np.cumsum([0, *widths])
    cols = int(offsets[-1])
    row_bytes = np.dtype(dtype).itemsize * cols
    size = chunk_vertices or int(np.clip(np.clip(-(-mesh.n_vertices // CHUNKS),
                                                 CHUNK_BYTES[0] // row_bytes,
                                                 CHUNK_BYTES[1] // row_bytes), 32, 4096))
    forms = sorted({r for _, _, rs in bundles for r in rs} | {r for _, _, r in parts.funcs}
                   | ({True} if tri else set()))
    a3 = dec.face_areas(mesh) / 3.0
    # accumulated transposed, (columns, N_f): Xᵀ B runs at twice the rate of Bᵀ X here
    acc_t = _zeros(xp, (main, nf))
    # the rotated pairs within U, against the rows k ∈ S only: (columns, |S|) per bundle
    u_span = [(int(offsets[n_main + sum(len(b) for b in u_blocks[:i])]),
               int(offsets[n_main + sum(len(b) for b in u_blocks[:i + 1])]))
              for i in range(len(tri))]
    u_acc = [_zeros(xp, (c1 - c0, src.size))
             for (c0, c1), (src, _) in zip(u_span, tri, strict=True)]
    # buffers reused by every chunk: a fresh one would cost its size in page faults each time
    X_buf: NDArray = np.empty((min(size, mesh.n_vertices), cols), dtype)
    prod: NDArray = np.empty((main, nf) if xp is None else (0, 0), dtype)
    u_prod: list[NDArray] = [np.empty(a.shape if xp is None else (0, 0), dtype) for a in u_acc]
    for v0, v1, vf, valid, uf, loc in _vertex_chunks(mesh, size):
        c = vf.shape[0]
        # (A_r/3) ⟨∇a, ∇b⟩ and (A_r/3) ⟨N × ∇a, ∇b⟩ = -(A_r/3) ⟨∇a, N × ∇b⟩ as corner forms
        ring, pos, Ks = _ring_forms(mesh, v0, vf, valid, loc,
                                    [dec.face_stiffness(mesh, uf, rotate=r) / (-3.0 if r else 3.0)
                                     for r in forms])
        Ks = [K.astype(dtype) for K in Ks]
        R = ring.shape[1]
        Phi_all = B[ring].astype(dtype)  # (c, R, N_f)
        X = X_buf[:c]  # the chunk's P_v blocks, side by side
        k = 0
        for (src, order, rs), bl in zip(bundles, blocks, strict=True):
            Phi = Phi_all[:, :, order]
            # left[v, g, s, :] = Φ_ring[:, s]ᵀ K_g: both groups against the same right factor
            left_t = Phi[:, :, :src.size].transpose(0, 2, 1)  # (c, |s|, R)
            left = np.stack([np.matmul(left_t, Ks[forms.index(r)]) for r in rs],
                            axis=1)  # (c, G, |s|, R)
            for j0, j1 in bl:
                _matmul_into(X, offsets[k], left[:, :, j0:j1].reshape(c, -1, R), Phi[:, :, j0:])
                k += 1
        for _, F, rot in parts.funcs:
            Fr = F[ring].astype(dtype).transpose(0, 2, 1)  # (c, q, R)
            _matmul_into(X, offsets[k], np.matmul(Fr, Ks[forms.index(rot)]), Phi_all)
            k += 1
        if parts.face is not None:
            psi = parts.face[1][:, uf]  # (q, u, 3)
            g = a3[uf, None, None] * np.matmul(dec.hat_gradients(mesh, uf), psi.transpose(1, 2, 0))
            _matmul_into(X, offsets[k], _ring_weights(pos, valid, loc, R, g).astype(dtype), Phi_all)
            k += 1
        lefts = []
        for (src, order), bl in zip(tri, s_blocks, strict=True):
            Phi = Phi_all[:, :, order]
            left = np.matmul(Phi.transpose(0, 2, 1), Ks[forms.index(True)])  # (c, N_f, R)
            lefts.append((src.size, Phi, left))
            for j0, j1 in bl:
                _matmul_into(X, offsets[k], left[:, j0:j1], Phi[:, :, j0:src.size])
                k += 1
        if main:
            _accumulate(xp, acc_t, X[:, :main].T, B[v0:v1].astype(dtype), prod)
        for (src, _), (ns, Phi, left), bl, (c0, c1), a_, p_ in zip(tri, lefts, u_blocks, u_span,
                                                                  u_acc, u_prod, strict=True):
            for j0, j1 in bl:
                _matmul_into(X, offsets[k], left[:, ns + j0:ns + j1], Phi[:, :, ns + j0:])
                k += 1
            _accumulate(xp, a_, X[:, c0:c1].T, B[v0:v1, src].astype(dtype), p_)
        if progress is not None:
            progress(v1, mesh.n_vertices)
    del X_buf, prod, u_prod  # the chunk buffers are not needed for the assembly below
    acc = _to_host(acc_t).T  # (N_f, columns)
    u_acc = [_to_host(a_) for a_ in u_acc]
    T = np.empty((parts.n, nf, nf))
    k = 0

    def spans(n_blocks: int) -> list[FloatArray]:
        return [acc[:, offsets[k + b]:offsets[k + b + 1]] for b in range(n_blocks)]

    for (src, order, rs), bl in zip(bundles, blocks, strict=True):
        inv = np.empty(nf, dtype=np.int64)
        inv[order] = np.arange(nf)  # column l of T is column inv[l] of U (columns in `order`)
        for g_, rotated in enumerate(rs):  # one group at a time: one (N_f, |s|, N_f) buffer
            U = _from_pair_blocks(spans(len(bl)), bl, nf, src.size, nf, antisymmetric=rotated,
                                  groups=len(rs), group=g_)
            mine = np.flatnonzero(rot_lb == rotated)
            j = np.searchsorted(src, cols_lb[mine])
            for slot, jj, sc in zip(slots_lb[mine], j, scale_lb[mine], strict=True):
                np.multiply(U[:, jj, inv], sc, out=T[slot])
        k += len(bl)
    for slots, _, _ in parts.funcs:
        T[slots] = acc[:, offsets[k]:offsets[k + 1]].reshape(nf, -1, nf).transpose(1, 0, 2)
        k += 1
    if parts.face is not None:
        T[parts.face[0]] = acc[:, offsets[k]:offsets[k + 1]].reshape(nf, -1, nf
                                                                      ).transpose(1, 0, 2)
        k += 1
    q1 = []
    for (src, order), bl in zip(tri, s_blocks, strict=True):
        # rows k in the original order, pairs in the source-first one
        q1.append(_from_pair_blocks(spans(len(bl)), bl, nf, src.size, src.size,
                                    antisymmetric=True)[order])
        k += len(bl)
    for (src, order), bl, (c0, _), a_, Q1 in zip(tri, u_blocks, u_span, u_acc, q1, strict=True):
        parts_u = [a_[offsets[k + b] - c0:offsets[k + b + 1] - c0].T for b in range(len(bl))]
        nu = nf - src.size
        Q2 = _from_pair_blocks(parts_u, bl, src.size, nu, nu, antisymmetric=True)
        k += len(bl)
        U = _rotated_from_pairs(Q1, Q2)
        inv = np.empty(nf, dtype=np.int64)
        inv[order] = np.arange(nf)
        mine = np.flatnonzero(rot_lb)
        j = np.searchsorted(src, cols_lb[mine])
        for slot, jj, sc in zip(slots_lb[mine], j, scale_lb[mine], strict=True):
            np.multiply(U[inv, jj][:, inv], sc, out=T[slot])
    return T
