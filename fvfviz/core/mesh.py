"""Validated triangle meshes and their combinatorial topology.

A :class:`TriMesh` is the only mesh type the numerical core accepts. It is built by
:func:`validate_mesh`, which turns a ``(vertices, faces)`` pair into read-only arrays and raises a
:class:`ValueError` that names the problem, the number of offending elements and the fix for every
kind of input the discretization cannot handle.

Conventions
-----------
- ``vertices``: ``(n, 3)`` float64, world coordinates.
- ``faces``: ``(m, 3)`` int64, counter-clockwise seen from the outward normal.
- ``edges``: ``(e, 2)`` int64 with ``edges[k, 0] < edges[k, 1]``; the edge's orientation, used by
  the 1-forms of :mod:`fvfviz.core.dec`, goes from the lower to the higher vertex index.
- Local edge ``k`` of face ``(i0, i1, i2)`` is the edge *opposite* local vertex ``k``, oriented
  counter-clockwise: ``(i1, i2)``, ``(i2, i0)``, ``(i0, i1)``.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from scipy.sparse.csgraph import connected_components

from ._types import FloatArray, IntArray

__all__ = ["MeshValidationError", "TriMesh", "unique_rows", "validate_mesh"]


#: Faces whose area is below this fraction of the squared bounding-box diagonal are degenerate.
DEGENERATE_AREA_RTOL = 1e-14


def unique_rows(a: NDArray) -> tuple[NDArray, IntArray, IntArray, IntArray]:
    """The distinct rows of a 2-D array, as ``np.unique(a, axis=0, return_index=True,
    return_inverse=True, return_counts=True)``, by one stable lexicographic sort of the columns.

    numpy's ``axis=0`` path sorts a structured view of the rows, about 10-30× slower on
    millions of rows (it was 33 s of a 1M-vertex filter call).

    Parameters
    ----------
    a : ndarray, shape (n, k)
        Rows to compare (numbers; ``-0.0`` equals ``0.0``, as in :func:`numpy.unique`).

    Returns
    -------
    rows : ndarray, shape (u, k)
        The distinct rows in lexicographic order (first column first).
    first : ndarray of int, shape (u,)
        Index in ``a`` of each distinct row's first occurrence.
    inverse : ndarray of int, shape (n,)
        ``rows[inverse]`` is ``a``.
    counts : ndarray of int, shape (u,)

    Examples
    --------
    >>> import numpy as np
    >>> rows, first, inverse, counts = unique_rows(np.array([[2, 1], [0, 5], [2, 1]]))
    >>> rows.tolist(), first.tolist(), inverse.tolist(), counts.tolist()
    ([[0, 5], [2, 1]], [1, 0], [1, 0, 1], [1, 2])
    """
    a = np.asarray(a)
    if a.ndim != 2:
        raise ValueError(f"unique_rows needs a 2-D array, got shape {a.shape}.")
    n = a.shape[0]
    order = np.lexsort(a.T[::-1]) if a.shape[1] else np.arange(n)
    s = a[order]
    new = np.ones(n, dtype=bool)
    if n > 1:
        new[1:] = np.any(s[1:] != s[:-1], axis=1)
    starts = np.flatnonzero(new)
    inverse = np.empty(n, dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    counts = np.diff(np.append(starts, n)).astype(np.int64)
    return s[starts], order[starts].astype(np.int64), inverse, counts


def readonly(a: NDArray) -> NDArray:
    """A contiguous, read-only view or copy of ``a`` (cached results must not be modified)."""
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


_IRREGULAR_PLURALS = {"vertex": "vertices", "non-manifold vertex": "non-manifold vertices",
                      "unreferenced vertex": "unreferenced vertices"}


def _plural(n: int, word: str) -> str:
    return f"{n} {word if n == 1 else _IRREGULAR_PLURALS.get(word, word + 's')}"


def _first(idx: NDArray, k: int = 5) -> str:
    idx = np.asarray(idx)
    if idx.ndim == 2:  # edges as vertex pairs
        s = ", ".join(f"({int(a)}, {int(b)})" for a, b in idx[:k])
        return s + (", ..." if idx.shape[0] > k else "")
    idx = idx.ravel()
    s = ", ".join(str(int(i)) for i in idx[:k])
    return s + (", ..." if idx.size > k else "")


class MeshValidationError(ValueError):
    """A mesh defect found by :func:`validate_mesh`, with the offending elements.

    Attributes
    ----------
    items : {"faces", "vertices", "edges"}
        What ``ids`` index: rows of ``faces``, rows of ``vertices``, or edges as vertex pairs.
    ids : ndarray, shape (k,) or (k, 2)
        Every offender, 0-based (edges: ``(k, 2)`` vertex pairs).
    template : str
        The message with ``{first}`` where the first offenders are listed, so a caller that
        renumbered the mesh (e.g. the PyVista layer) can name its user's own ids.
    """

    def __init__(self, template: str, items: str, ids: ArrayLike) -> None:
        self.template = template
        self.items = items
        self.ids = np.asarray(ids, dtype=np.int64)
        super().__init__(template.format(first=_first(self.ids)))


@dataclass(frozen=True, eq=False)
class TriMesh:
    """An immutable, validated, manifold triangle mesh.

    Build it with :func:`validate_mesh`; the constructor does no checking.

    Attributes
    ----------
    vertices : ndarray, shape (n, 3), float64, read-only
        Vertex positions.
    faces : ndarray, shape (m, 3), int64, read-only
        Triangles, counter-clockwise.
    """

    vertices: FloatArray
    faces: IntArray
    _edge_data: tuple[IntArray, IntArray, IntArray] = field(repr=False)

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    @property
    def n_edges(self) -> int:
        return int(self.edges.shape[0])

    @property
    def edges(self) -> IntArray:
        """``(e, 2)`` unique edges, ``edges[:, 0] < edges[:, 1]``."""
        return self._edge_data[0]

    @property
    def face_edges(self) -> IntArray:
        """``(m, 3)`` index of local edge ``k`` (opposite local vertex ``k``) of each face."""
        return self._edge_data[1]

    @property
    def face_edge_signs(self) -> IntArray:
        """``(m, 3)`` +1 where the face traverses its local edge from low to high index, else -1."""
        return self._edge_data[2]

    @cached_property
    def key(self) -> str:
        """SHA-1 of the geometry and connectivity: a cache key that changes with the mesh."""
        h = hashlib.sha1()
        h.update(self.vertices.tobytes())
        h.update(self.faces.tobytes())
        return h.hexdigest()

    @cached_property
    def edge_faces(self) -> IntArray:
        """``(e, 2)`` the faces on either side of each edge; ``-1`` marks a boundary side.

        Column 0 holds the face that traverses the edge from low to high index (the face on the
        edge's left), column 1 the other one.
        """
        out = np.full((self.n_edges, 2), -1, dtype=np.int64)
        fe = self.face_edges.ravel()
        col = (self.face_edge_signs.ravel() < 0).astype(np.int64)
        out[fe, col] = np.repeat(np.arange(self.n_faces), 3)
        return readonly(out)

    @cached_property
    def vertex_faces(self) -> tuple[IntArray, ...]:
        """The faces around each vertex: ``vertex_faces[i]`` lists the faces that use vertex i."""
        order = np.argsort(self.faces.ravel(), kind="stable")
        counts = np.bincount(self.faces.ravel(), minlength=self.n_vertices)
        return tuple(readonly(a.astype(np.int64))
                     for a in np.split(order // 3, np.cumsum(counts)[:-1]))

    @cached_property
    def boundary_edges(self) -> IntArray:
        """Indices of edges with a single adjacent face."""
        return readonly(np.flatnonzero((self.edge_faces < 0).any(axis=1)).astype(np.int64))

    @cached_property
    def boundary_loops(self) -> tuple[IntArray, ...]:
        """Boundary loops as arrays of vertex indices, each in the order it is traversed."""
        be = self.boundary_edges
        if be.size == 0:
            return ()
        ef = self.edge_faces[be]
        # orient each boundary edge as its only face traverses it
        e = self.edges[be]
        oriented = np.where((ef[:, 0] >= 0)[:, None], e, e[:, ::-1])
        nxt = dict(zip(oriented[:, 0].tolist(), oriented[:, 1].tolist(), strict=True))
        loops: list[IntArray] = []
        seen: set[int] = set()
        for start in sorted(nxt):
            if start in seen:
                continue
            loop = [start]
            seen.add(start)
            v = nxt[start]
            while v != start:
                loop.append(v)
                seen.add(v)
                v = nxt[v]
            loops.append(readonly(np.asarray(loop, dtype=np.int64)))
        return tuple(loops)

    @cached_property
    def face_components(self) -> IntArray:
        """``(m,)`` connected-component label of every face (components share an edge)."""
        ef = self.edge_faces
        interior = (ef >= 0).all(axis=1)
        a, b = ef[interior, 0], ef[interior, 1]
        m = self.n_faces
        adj = sp.coo_matrix((np.ones(a.size), (a, b)), shape=(m, m))
        _, labels = connected_components(adj, directed=False)
        return readonly(labels.astype(np.int64))

    @cached_property
    def vertex_components(self) -> IntArray:
        """``(n,)`` connected-component label of every vertex (same labels as the faces)."""
        out = np.empty(self.n_vertices, dtype=np.int64)
        out[self.faces.ravel()] = np.repeat(self.face_components, 3)
        return readonly(out)

    @property
    def n_components(self) -> int:
        return int(self.face_components.max()) + 1

    @cached_property
    def euler_characteristics(self) -> IntArray:
        """``(n_components,)`` V - E + F of each connected component."""
        c = self.n_components
        nv = np.bincount(self.vertex_components, minlength=c)
        nf = np.bincount(self.face_components, minlength=c)
        edge_comp = self.face_components[self.edge_faces.max(axis=1)]
        ne = np.bincount(edge_comp, minlength=c)
        return readonly((nv - ne + nf).astype(np.int64))

    @property
    def euler_characteristic(self) -> int:
        return int(self.euler_characteristics.sum())

    @cached_property
    def boundary_counts(self) -> IntArray:
        """``(n_components,)`` number of boundary loops of each component."""
        labels = [int(self.vertex_components[loop[0]]) for loop in self.boundary_loops]
        return readonly(np.bincount(np.asarray(labels, dtype=np.int64),
                                     minlength=self.n_components).astype(np.int64))

    @cached_property
    def genera(self) -> IntArray:
        """``(n_components,)`` genus of each component: (2 - chi - b) / 2."""
        return readonly(((2 - self.euler_characteristics - self.boundary_counts) // 2)
                         .astype(np.int64))

    @property
    def genus(self) -> int:
        """Total genus (sum over components)."""
        return int(self.genera.sum())

    @cached_property
    def betti1(self) -> int:
        """First Betti number, the dimension of the harmonic 1-forms: sum of 2g + max(b - 1, 0)."""
        b = self.boundary_counts
        return int((2 * self.genera + np.maximum(b - 1, 0)).sum())

    @cached_property
    def boundary_vertex_count(self) -> int:
        """Number of vertices on a boundary loop."""
        return int(np.unique(self.edges[self.boundary_edges]).size)

    @property
    def is_closed(self) -> bool:
        return self.boundary_edges.size == 0

    @cached_property
    def mean_edge_length(self) -> float:
        """Mean length of the (unique) edges."""
        e = self.edges
        return float(np.linalg.norm(self.vertices[e[:, 0]] - self.vertices[e[:, 1]], axis=1).mean())

    @cached_property
    def bbox_diagonal(self) -> float:
        return float(np.linalg.norm(self.vertices.max(axis=0) - self.vertices.min(axis=0)))


def _as_vertices(vertices: ArrayLike) -> FloatArray:
    v = np.asarray(vertices)
    if v.dtype == object or not (np.issubdtype(v.dtype, np.number) and
                                  not np.issubdtype(v.dtype, np.complexfloating)):
        raise TypeError(f"vertices must be a real numeric array, got dtype {v.dtype}.")
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(
            f"vertices must have shape (n, 3), got {v.shape}; pass 3-D points, one per row "
            "(pad 2-D points with a zero z column).")
    v = v.astype(np.float64)
    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        raise MeshValidationError(
            f"{_plural(int(bad.sum()), 'vertex')} with NaN or inf coordinates "
            "(first: {first}); remove or fix them before building operators.",
            "vertices", np.flatnonzero(bad))
    return v


def _as_faces(faces: ArrayLike, n_vertices: int) -> IntArray:
    f = np.asarray(faces)
    if f.ndim == 2 and f.shape[0] > 0 and f.shape[1] != 3:
        raise ValueError(
            f"faces must be triangles with shape (m, 3), got {f.shape}; triangulate the mesh "
            "first (PyVista: mesh.triangulate()).")
    if f.ndim != 2:
        raise ValueError(f"faces must have shape (m, 3), got {f.shape}.")
    if f.shape[0] == 0:
        raise ValueError("the mesh has no faces; vector fields need at least one triangle "
                         "(point clouds and line sets are not surfaces).")
    if not np.issubdtype(f.dtype, np.integer):
        if np.issubdtype(f.dtype, np.floating) and np.all(np.isfinite(f)) and np.all(f == np.round(f)):
            f = f.astype(np.int64)
        else:
            raise TypeError(f"faces must be an integer array of vertex indices, got dtype {f.dtype}.")
    f = f.astype(np.int64)
    out = (f < 0) | (f >= n_vertices)
    if out.any():
        rows = np.flatnonzero(out.any(axis=1))
        raise MeshValidationError(
            f"{_plural(rows.size, 'face')} with vertex indices outside [0, {n_vertices - 1}] "
            "(first: {first}); indices are 0-based row numbers of vertices.", "faces", rows)
    rep = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
    if rep.any():
        rows = np.flatnonzero(rep)
        raise MeshValidationError(
            f"{_plural(rows.size, 'face')} with a repeated vertex index (first: {{first}}); "
            "remove these collapsed faces (mesh.fvf_repair()).", "faces", rows)
    return f


def edge_keys(f: IntArray) -> tuple[IntArray, IntArray, IntArray]:
    """Local edges of the faces, without any check.

    Local edge k of a face is opposite local vertex k, oriented counter-clockwise. Returns, for
    the ``3m`` local edges, the index of their undirected edge, their direction (+1 when the face
    runs from the lower to the higher vertex index, else -1), and the unique ``(lo, hi)`` edges.
    """
    a = f[:, [1, 2, 0]].ravel()
    b = f[:, [2, 0, 1]].ravel()
    n = int(f.max()) + 1 if f.size else 1
    keys, inverse = np.unique(np.minimum(a, b).astype(np.int64) * n + np.maximum(a, b),
                              return_inverse=True)  # 1-D keys: far faster than unique rows
    edges = np.stack([keys // n, keys % n], axis=1)
    return inverse.reshape(-1), np.where(a < b, 1, -1).astype(np.int64), edges


def _edge_structure(f: IntArray) -> tuple[IntArray, IntArray, IntArray]:
    m = f.shape[0]
    inverse, signs, edges = edge_keys(f)
    counts = np.bincount(inverse, minlength=edges.shape[0])
    if (counts > 2).any():
        bad = np.flatnonzero(counts > 2)
        raise MeshValidationError(
            f"{_plural(bad.size, 'non-manifold edge')} shared by more than two faces "
            "(first: {first}); split them (mesh.fvf_repair() or MeshLab's "
            "'repair non manifold edges').", "edges", edges[bad])
    # each interior edge must be traversed once in each direction
    fwd = np.bincount(inverse, weights=(signs > 0), minlength=edges.shape[0])
    shared = counts == 2
    bad = shared & (fwd != 1)
    if bad.any():
        faces_bad = np.unique(np.flatnonzero(np.isin(inverse, np.flatnonzero(bad))) // 3)
        raise MeshValidationError(
            f"inconsistent face orientation across {_plural(int(bad.sum()), 'edge')} "
            f"({faces_bad.size} faces involved, first: {{first}}); orient the faces "
            "consistently (mesh.fvf_repair()); a non-orientable surface (Moebius strip) has no "
            "global tangent frame and is not supported.", "faces", faces_bad)
    return (edges.astype(np.int64), inverse.reshape(m, 3).astype(np.int64), signs.reshape(m, 3))


def validate_mesh(vertices: ArrayLike, faces: ArrayLike) -> TriMesh:
    """Validate a triangle mesh and return it as an immutable :class:`TriMesh`.

    Parameters
    ----------
    vertices : array_like, shape (n, 3)
        Vertex positions (any real dtype; converted to float64).
    faces : array_like, shape (m, 3)
        Vertex indices of the triangles (integer, 0-based, counter-clockwise).

    Returns
    -------
    TriMesh
        Read-only copies of the arrays plus the edge structure.

    Raises
    ------
    TypeError
        Non-numeric vertices or non-integer faces.
    ValueError
        Wrong shapes, NaN/inf coordinates, indices out of range, repeated indices in a face,
        duplicated faces, zero-area faces, unreferenced vertices, non-manifold edges or vertices,
        inconsistently oriented faces. Each message names the count, the first offenders and a fix.

    Examples
    --------
    >>> import numpy as np
    >>> from fvfviz.core import validate_mesh
    >>> m = validate_mesh(np.eye(3), [[0, 1, 2]])
    >>> m.n_edges, m.euler_characteristic, len(m.boundary_loops)
    (3, 1, 1)
    """
    if isinstance(vertices, TriMesh):
        raise TypeError("pass (mesh.vertices, mesh.faces), not a TriMesh, to validate_mesh.")
    v = _as_vertices(vertices)
    f = _as_faces(faces, v.shape[0])
    srt = np.sort(f, axis=1)
    _, first, _, counts = unique_rows(srt)
    if (counts > 1).any():
        n_dup = int((counts - 1).sum())
        raise MeshValidationError(
            f"{_plural(n_dup, 'duplicated face')} (same three vertices as an earlier face, first "
            "original: {first}); remove duplicates (mesh.fvf_repair()).", "faces",
            np.sort(first[counts > 1]))
    used = np.zeros(v.shape[0], dtype=bool)
    used[f.ravel()] = True
    if not used.all():
        unused = np.flatnonzero(~used)
        raise MeshValidationError(
            f"{_plural(unused.size, 'unreferenced vertex')} (first: {{first}}); functions "
            "on them are undefined. Remove them (PyVista: mesh.clean(), or mesh.fvf_repair()).",
            "vertices", unused)
    x0, x1, x2 = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area2 = np.linalg.norm(np.cross(x1 - x0, x2 - x0), axis=1)
    diag = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    thin = area2 <= DEGENERATE_AREA_RTOL * max(diag, np.finfo(float).tiny) ** 2
    if thin.any():
        rows = np.flatnonzero(thin)
        raise MeshValidationError(
            f"{_plural(rows.size, 'zero-area face')} (first: {{first}}); their gradients "
            "are undefined. Remove degenerate faces (mesh.fvf_repair()).", "faces", rows)
    edges, face_edges, signs = _edge_structure(f)
    _check_manifold_vertices(f, v.shape[0])
    return TriMesh(vertices=readonly(v), faces=readonly(f),
                   _edge_data=(readonly(edges), readonly(face_edges), readonly(signs)))


def corner_fans(f: IntArray, n: int,
                edge_pairs: dict[tuple[int, int], list[tuple[int, int]]] | None = None
                ) -> IntArray:
    """Fan label of every corner ``3 r + k`` (face r, local vertex k).

    Two corners at the same vertex are in one fan when their faces share an edge through it;
    the fans of a vertex are the components of that graph. Across a non-manifold edge listed in
    ``edge_pairs`` (``{(i, j): [(face_a, face_b), ...]}``) only the paired faces count as
    sharing it, which cuts the sheets apart there.
    """
    m = f.shape[0]
    corner_v = f.ravel()
    corner = np.arange(3 * m)
    # each corner at v touches the edges (v, next) and (v, prev): key them as v * n + w
    keys = np.concatenate([corner_v * n + f[:, [1, 2, 0]].ravel(),
                           corner_v * n + f[:, [2, 0, 1]].ravel()])
    owners = np.concatenate([corner, corner])
    order = np.argsort(keys, kind="stable")
    ks, os_ = keys[order], owners[order]
    same = ks[1:] == ks[:-1]
    a, b = os_[:-1][same], os_[1:][same]
    if edge_pairs:
        cut = {i * n + j for i, j in edge_pairs} | {j * n + i for i, j in edge_pairs}
        keep = ~np.isin(ks[:-1][same], np.fromiter(cut, dtype=np.int64))
        extra = [(3 * fa + int(np.flatnonzero(f[fa] == v)[0]),
                  3 * fb + int(np.flatnonzero(f[fb] == v)[0]))
                 for (i, j), face_pairs in edge_pairs.items()
                 for fa, fb in face_pairs for v in (i, j)]
        ea = np.asarray([x for x, _ in extra], dtype=np.int64)
        eb = np.asarray([y for _, y in extra], dtype=np.int64)
        a, b = np.concatenate([a[keep], ea]), np.concatenate([b[keep], eb])
    g = sp.coo_matrix((np.ones(a.size), (a, b)), shape=(3 * m, 3 * m))
    return connected_components(g, directed=False)[1].astype(np.int64)


def _check_manifold_vertices(f: IntArray, n: int) -> None:
    """Raise if a vertex's faces form more than one fan (a 'bow-tie' vertex)."""
    fans = corner_fans(f, n)
    span = int(fans.max()) + 1 if fans.size else 1
    pairs = np.unique(f.ravel().astype(np.int64) * span + fans)  # distinct (vertex, fan)
    fans_per_vertex = np.bincount(pairs // span, minlength=n)
    bad = np.flatnonzero(fans_per_vertex > 1)
    if bad.size:
        raise MeshValidationError(
            f"{_plural(bad.size, 'non-manifold vertex')} where separate fans of faces meet at "
            "one point (first: {first}); split them (mesh.fvf_repair(), or "
            "fvfviz.core.repair.repair_mesh for arrays).", "vertices", bad)
