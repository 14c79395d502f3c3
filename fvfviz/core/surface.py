"""A surface given as points and triangles (with the input cell of each triangle) made into a
:class:`~fvfviz.core.mesh.TriMesh`, and the maps that put results back on the input's own points
and cells. Shared by the PyVista filters and the ParaView plugin (numpy only).

Texture-seam duplicates (points with identical coordinates) are merged and unused points
dropped, silently; exact duplicate faces are dropped (the duplicate takes its twin's results)
and pinch ("bow-tie") vertices split into one vertex per fan of faces, reported; other defects
raise :class:`ValueError` naming the input's own cells and points.

- point values of a dropped (unreferenced) point are NaN;
- a cell split into several triangles gets the area-weighted mean of their vectors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import dec
from ._types import FloatArray
from .mesh import MeshValidationError, TriMesh, unique_rows, validate_mesh

__all__ = ["MeshFixWarning", "Surface", "surface_from_triangles"]


class MeshFixWarning(UserWarning):
    """A lossless fix was applied to the input surface (duplicate faces dropped, pinch vertices
    split); results are mapped back to the input's own points and cells."""


@dataclass(frozen=True, eq=False)
class Surface:
    """A validated triangle mesh and the maps back to the points and cells it came from.

    Attributes
    ----------
    tri : TriMesh
    point_to_vertex : ndarray, shape (n_points,)
        Vertex of ``tri`` for each input point (-1 for points no face uses).
    vertex_to_point : ndarray, shape (n,)
        One input point for each vertex (the first of merged duplicates).
    face_to_cell : ndarray, shape (m,)
        Input cell of each triangle.
    n_cells : int
    twin_cells, twin_faces : ndarray, shape (k,)
        Input cells (their triangles) dropped as exact duplicates, and the face of ``tri`` each
        duplicates: they take that face's vectors.
    """

    tri: TriMesh
    point_to_vertex: NDArray[np.int64]
    vertex_to_point: NDArray[np.int64]
    face_to_cell: NDArray[np.int64]
    n_points: int
    n_cells: int
    twin_cells: NDArray[np.int64]
    twin_faces: NDArray[np.int64]

    # -- input → core -------------------------------------------------------------------------
    def vertex_values(self, values: NDArray) -> FloatArray:
        """Input point values ``(n_points, ...)`` → vertex values ``(n, ...)``.

        Parameters
        ----------
        values : array_like, shape (n_points, ...)
            Values at the input's points.
        """
        return np.asarray(values, dtype=np.float64)[self.vertex_to_point]

    def face_vectors(self, values: NDArray) -> FloatArray:
        """Input cell vectors ``(n_cells, 3)`` → per-triangle vectors ``(m, 3)``.

        Parameters
        ----------
        values : array_like, shape (n_cells, 3)
            Vectors on the input's cells.
        """
        return np.asarray(values, dtype=np.float64)[self.face_to_cell]

    # -- core → input -------------------------------------------------------------------------
    def point_values(self, values: NDArray, *, fill: float = np.nan) -> NDArray:
        """Vertex values ``(n, ...)`` → input point values (``fill`` at unused points).

        Parameters
        ----------
        values : array_like, shape (n, ...)
            Values at the core mesh's vertices.
        fill : float, default: NaN
            The value of points no face uses. Integer values with a whole ``fill`` (e.g. -1 for
            an index) stay integers; anything else is float64.
        """
        v = np.asarray(values)
        keep_int = np.issubdtype(v.dtype, np.integer) and float(fill).is_integer()
        v = v if keep_int else v.astype(np.float64)
        out = np.full((self.n_points, *v.shape[1:]), fill, dtype=v.dtype)
        used = self.point_to_vertex >= 0
        out[used] = v[self.point_to_vertex[used]]
        return out

    def vertex_map(self, target: Surface, correspondence: ArrayLike, *,
                   name: str = "correspondence") -> NDArray[np.int64]:
        """A point map (this input's points → ``target``'s input points) as a vertex map of the
        two core meshes, checked.

        Parameters
        ----------
        target : Surface
        correspondence : array_like of int, shape (n_points,)
            For each point of this input, the target point it maps to.
        name : str, default: "correspondence"
            Used in error messages.

        Returns
        -------
        ndarray of int, shape (n,)
            For each vertex of :attr:`tri`, a vertex of ``target.tri``.
        """
        c = np.asarray(correspondence)
        if c.ndim != 1 or c.shape[0] != self.n_points:
            raise ValueError(f"{name} must give one target point index per source point: shape "
                             f"({self.n_points},), got {c.shape}.")
        if not np.issubdtype(c.dtype, np.integer):
            raise TypeError(f"{name} must hold integer point indices, got dtype {c.dtype}.")
        if c.min() < 0 or c.max() >= target.n_points:
            raise ValueError(f"{name} has indices outside [0, {target.n_points - 1}] (the "
                             "target's points).")
        v = target.point_to_vertex[c[self.vertex_to_point]]
        if (v < 0).any():
            raise ValueError(f"{name} maps {int((v < 0).sum())} points to target points that no "
                             "target face uses.")
        return v.astype(np.int64)

    def cell_vectors(self, values: NDArray) -> FloatArray:
        """Per-triangle vectors ``(m, 3)`` → input cell vectors (area-weighted mean over a cell's
        triangles; a dropped duplicate takes its twin's).

        Parameters
        ----------
        values : array_like, shape (m, 3)
            Vectors on the core mesh's triangles.
        """
        v = np.asarray(values, dtype=np.float64)
        if (self.tri.n_faces == self.n_cells and not self.twin_cells.size
                and np.all(self.face_to_cell == np.arange(self.n_cells))):
            return v.copy()
        a = dec.face_areas(self.tri)
        faces = np.concatenate([np.arange(self.tri.n_faces), self.twin_faces])
        cells = np.concatenate([self.face_to_cell, self.twin_cells])
        shape = (-1,) + (1,) * (v.ndim - 1)
        out = np.zeros((self.n_cells, *v.shape[1:]))
        np.add.at(out, cells, a[faces].reshape(shape) * v[faces])
        wsum = np.bincount(cells, weights=a[faces], minlength=self.n_cells)
        return out / wsum.reshape(shape)


#: A mesh with more pieces than this, of fewer faces on average than ``SOUP_FACES_PER_PIECE``,
#: is refused as a triangle soup before any eigen-solve.
SOUP_MIN_PIECES = 100
SOUP_FACES_PER_PIECE = 4
#: A mesh with more than ``MAX_SMALL_PIECES`` pieces of fewer than ``SMALL_PIECE_FACES`` faces
#: (decimation debris beside a large piece, say) is refused before any eigen-solve: each piece
#: adds one zero Laplace–Beltrami eigenvalue, and the tiny ones slow block Lanczos most (two
#: stray triangles beside a 1.5k-vertex sphere: 0.35 s -> 5.5 s; 5,239 pieces: over 300 s).
MAX_SMALL_PIECES = 10
SMALL_PIECE_FACES = 10


def surface_from_triangles(points: NDArray, faces: NDArray, face_to_cell: NDArray, *,
                           n_cells: int) -> tuple[Surface, str]:
    """Merge, fix and validate a triangulated surface.

    Parameters
    ----------
    points : ndarray, shape (n_points, 3)
        The input's points (finite).
    faces : ndarray of int, shape (m, 3)
        Triangles, indices into ``points``.
    face_to_cell : ndarray of int, shape (m,)
        The input cell each triangle comes from.
    n_cells : int
        The input's number of cells.

    Returns
    -------
    surface : Surface
    fixed : str
        A sentence naming the lossless fixes applied (exact duplicate faces dropped, pinch
        vertices split) in the input's numbering, or ``""``.

    Raises
    ------
    ValueError
        If the merged surface fails :func:`~fvfviz.core.mesh.validate_mesh`, or is a triangle
        soup (neighbouring triangles do not share their vertices).
    """
    pts = np.asarray(points, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    face_to_cell = np.asarray(face_to_cell, dtype=np.int64)
    tri_faces, vertices, point_to_vertex, vertex_to_point, fixes = _merge_seams(pts, faces)
    keep = fixes.kept_faces
    fixed = _fix_message(fixes, face_to_cell) if fixes.split_points.size or fixes.twin.size else ""
    try:
        tri = validate_mesh(vertices, tri_faces)
    except MeshValidationError as exc:
        raise ValueError(_in_user_numbering(exc, face_to_cell[keep], vertex_to_point)) from None
    if tri.n_components > SOUP_MIN_PIECES and tri.n_faces < SOUP_FACES_PER_PIECE * tri.n_components:
        raise ValueError(
            f"the surface falls apart into {tri.n_components} pieces of "
            f"{tri.n_faces / tri.n_components:.1f} faces on average: a triangle soup (neighbouring "
            "triangles do not share their vertices). Merge nearby vertices first: "
            "mesh.fvf_repair(merge_tolerance=1e-6) (a fraction of the bounding-box diagonal).")
    _check_small_pieces(tri)
    twin_cells = face_to_cell[fixes.dropped_faces]
    return Surface(tri, point_to_vertex, vertex_to_point, face_to_cell[keep], pts.shape[0],
                   n_cells, twin_cells, fixes.twin), fixed


def _check_small_pieces(tri: TriMesh) -> None:
    """Refuse a mesh with more than :data:`MAX_SMALL_PIECES` pieces of fewer than
    :data:`SMALL_PIECE_FACES` faces (the eigen-solve's work grows with them), naming the fix.

    Raises
    ------
    ValueError
    """
    faces_per_piece = np.bincount(tri.face_components, minlength=tri.n_components)
    small = faces_per_piece < SMALL_PIECE_FACES
    n_small = int(small.sum())
    if n_small <= MAX_SMALL_PIECES:
        return
    share = faces_per_piece[small].sum() / tri.n_faces
    raise ValueError(
        f"the surface falls apart into {tri.n_components} pieces, {n_small} of them of fewer "
        f"than {SMALL_PIECE_FACES} faces ({share:.0%} of the faces): each piece adds a zero "
        "eigenvalue that the eigen-solve must resolve first, and this many would keep it running "
        f"for a very long time (at most {MAX_SMALL_PIECES} small pieces are accepted). Keep the "
        "largest piece: mesh.connectivity('largest'); or, if the pieces are cracks of one "
        "surface, merge their vertices: mesh.fvf_repair(merge_tolerance=1e-6).")


@dataclass(frozen=True)
class _Fixes:
    kept_faces: NDArray[np.int64]     # input triangles kept, in order
    dropped_faces: NDArray[np.int64]  # input triangles dropped as exact duplicates
    twin: NDArray[np.int64]           # for each dropped triangle, the kept face it duplicates
    split_points: NDArray[np.int64]   # input points split into several vertices (pinches)


def _listing(ids: NDArray[np.int64], k: int = 5) -> str:
    """The first ``k`` ids (edges, shape (n, 2), as pairs) and how many there are."""
    items = [f"({int(a)}, {int(b)})" for a, b in ids[:k]] if ids.ndim == 2 else [
        str(int(i)) for i in ids[:k]]
    return ", ".join(items) + (f", … ({len(ids)} in all)" if len(ids) > k else "")


def _fix_message(fixes: _Fixes, face_to_cell: NDArray[np.int64]) -> str:
    parts = []
    if fixes.twin.size:
        cells = np.unique(face_to_cell[fixes.dropped_faces])
        parts.append(f"dropped {fixes.twin.size} exact duplicate face(s) (cells {_listing(cells)}; "
                     "they take the results of the face they duplicate)")
    if fixes.split_points.size:
        parts.append(f"split {fixes.split_points.size} pinch vertex(es) where separate fans of "
                     f"faces meet (points {_listing(fixes.split_points)}; each takes its first "
                     "fan's values)")
    return ("lossless mesh fixes: " + "; ".join(parts) + ". Results are on the input's own points "
            "and cells; mesh.fvf_repair() makes the fixes explicit.")


def _in_user_numbering(exc: MeshValidationError, face_to_cell: NDArray[np.int64],
                       vertex_to_point: NDArray[np.int64]) -> str:
    """The message of a validation error on the triangulated, merged mesh, naming the user's own
    cells and points."""
    table = face_to_cell if exc.items == "faces" else vertex_to_point
    ids = table[exc.ids]
    if exc.items == "faces":
        ids = np.unique(ids)  # several triangles of one polygon
    word = {"faces": "cells", "vertices": "points", "edges": "points"}[exc.items]
    return exc.template.replace("(first", f"(input {word}, first").replace("{first}", _listing(ids))


def _merge_seams(pts: FloatArray, faces: NDArray[np.int64]
                 ) -> tuple[NDArray[np.int64], FloatArray, NDArray[np.int64], NDArray[np.int64],
                            _Fixes]:
    """Merge points with identical coordinates (texture seams), drop exact duplicate triangles,
    split pinch vertices and drop unused points.

    A vertex where separate fans of faces meet (after merging, or already in the input) gets one
    copy per fan, and sheets that touch along an edge with consistently paired faces are cut
    apart there; neither changes a face. Non-manifold edges whose faces do not pair up are kept,
    for :func:`validate_mesh` to report (they need a lossy repair).

    Returns faces, vertices, point → vertex (-1: unused; a split point: its first copy), vertex →
    first input point, with vertices in the order of their first input point (the identity on a
    clean mesh), and the fixes made (duplicates dropped, input points split).
    """
    from .repair import pair_nonmanifold_edges, split_bowties

    uniq, _, inverse, _ = unique_rows(pts)
    merged = inverse[faces]
    # exact duplicates (same three vertices after merging): keep the first of each
    _, first, which, _ = unique_rows(np.sort(merged, axis=1))
    is_first = np.zeros(merged.shape[0], dtype=bool)
    is_first[first] = True
    kept, dropped = np.flatnonzero(is_first), np.flatnonzero(~is_first)
    pos = np.full(merged.shape[0], -1, dtype=np.int64)
    pos[kept] = np.arange(kept.size)
    twin = pos[first[which[dropped]]]
    merged, faces = merged[kept], faces[kept]
    edge_pairs = pair_nonmanifold_edges(uniq, merged)  # sheets touching along an edge
    split, origin, _ = split_bowties(merged, uniq.shape[0], edge_pairs or None)
    corner_in, corner_new = faces.ravel(), split.ravel()
    pairs = unique_rows(np.stack([corner_in, corner_new], 1))[0]
    split_points = np.unique(pairs[1:, 0][pairs[1:, 0] == pairs[:-1, 0]])  # in two vertices
    n_new = origin.size
    big = np.iinfo(np.int64).max
    first_point = np.full(n_new, big, dtype=np.int64)
    np.minimum.at(first_point, corner_new, corner_in)
    used = first_point < big
    order = np.argsort(first_point[used], kind="stable")
    rank = np.empty(order.size, dtype=np.int64)
    rank[order] = np.arange(order.size)
    new_index = np.full(n_new, -1, dtype=np.int64)
    new_index[np.flatnonzero(used)] = rank
    vertices = uniq[origin[used]][order]
    # points no face uses take the vertex of a coincident point (if any), else -1
    by_coord = np.full(uniq.shape[0], -1, dtype=np.int64)
    by_coord[origin[corner_new]] = new_index[corner_new]
    point_to_vertex = by_coord[inverse]
    # a used point: the lowest-numbered of its vertices (a split point: its first fan)
    best = np.full(pts.shape[0], big, dtype=np.int64)
    np.minimum.at(best, corner_in, new_index[corner_new])
    point_to_vertex[corner_in] = best[corner_in]
    vertex_to_point = first_point[used][order]
    fixes = _Fixes(kept, dropped, twin, split_points.astype(np.int64))
    return new_index[split], vertices, point_to_vertex, vertex_to_point, fixes
