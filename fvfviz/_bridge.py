"""PyVista ↔ core: turn a PolyData into a validated TriMesh and map results back.

The user's mesh is never modified. Texture-seam duplicates (points with identical coordinates)
are merged, polygons are triangulated, unused points are dropped; the maps kept here put every
result back on the input's own points and cells:

- point values of a dropped (unreferenced) point are NaN;
- a cell split into several triangles gets the area-weighted mean of their vectors.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyvista as pv
from numpy.typing import ArrayLike, NDArray

from .core import TriMesh, dec, validate_mesh
from .core.mesh import MeshValidationError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Bridge:
    """A validated triangle mesh and the maps back to the PolyData it came from.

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
    def point_values(self, values: NDArray) -> FloatArray:
        """Vertex values ``(n, ...)`` → input point values (NaN at unused points).

        Parameters
        ----------
        values : array_like, shape (n, ...)
            Values at the core mesh's vertices.
        """
        v = np.asarray(values, dtype=np.float64)
        out = np.full((self.n_points, *v.shape[1:]), np.nan)
        used = self.point_to_vertex >= 0
        out[used] = v[self.point_to_vertex[used]]
        return out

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


def polydata(points: ArrayLike, faces: ArrayLike) -> pv.PolyData:
    """A triangle PolyData from points (n, 3) and triangles (m, 3)."""
    f: Any = np.asarray(faces, dtype=np.int64)
    return pv.PolyData.from_regular_faces(np.asarray(points, dtype=np.float64), f)


def as_polydata(mesh: Any, *, name: str = "mesh") -> pv.PolyData:
    """Accept a PolyData, or any PyVista dataset with a surface (extracted), else TypeError."""
    if isinstance(mesh, pv.PolyData):
        return mesh
    if isinstance(mesh, pv.DataSet):
        return mesh.extract_surface(algorithm=None)
    raise TypeError(f"{name} must be a pyvista.PolyData (or a dataset with a surface), got "
                    f"{type(mesh).__name__}; read meshes with pyvista.read(path).")


def bridge(mesh: pv.PolyData) -> Bridge:
    """Validate a PolyData surface for the numerical core.

    Polygons and triangle strips are triangulated, texture-seam duplicates merged and unused
    points dropped (silently: nothing of the surface changes). Two lossless fixes are applied with
    a :class:`MeshFixWarning` that names the user's cells and points: exact duplicate faces are
    dropped (the duplicate takes its twin's results) and pinch ("bow-tie") vertices are split into
    one vertex per fan of faces (the point takes the first copy's values).

    Raises
    ------
    ValueError
        If the mesh has no polygons (a point cloud or a line set), a cell indexes a point that
        does not exist, or the triangulated, merged surface fails
        :func:`fvfviz.core.validate_mesh` (defects that need a lossy repair: ``fvf_repair``).
    """
    mesh = as_polydata(mesh)
    if mesh.n_points == 0 or mesh.n_cells == 0:
        raise ValueError("the mesh is empty: it has no points or no cells.")
    n_polys = mesh.GetNumberOfPolys() + mesh.GetNumberOfStrips()
    if n_polys == 0:
        if mesh.n_lines:
            raise ValueError("the mesh is a line set with no polygons; vector fields need a "
                             "surface.")
        raise ValueError("the mesh is a point cloud with no polygons; vector fields need a "
                         "surface: reconstruct one first with mesh.fvf_reconstruct() (on the "
                         "command line: fvfviz reconstruct).")
    if n_polys != mesh.n_cells:
        raise ValueError(
            f"the mesh mixes {n_polys} polygons with {mesh.n_cells - n_polys} vertex or line "
            "cells; keep only the surface: mesh.extract_surface().triangulate() or remove them "
            "with mesh.remove_cells(...).")
    check_connectivity(mesh)
    pts = np.asarray(mesh.points, dtype=np.float64)
    if not np.isfinite(pts).all():
        bad = np.flatnonzero(~np.isfinite(pts).all(axis=1))
        raise ValueError(f"{bad.size} points have NaN or inf coordinates (first: "
                         f"{', '.join(map(str, bad[:5]))}); remove or fix them.")
    if mesh.is_all_triangles and mesh.GetNumberOfStrips() == 0:
        faces = mesh.regular_faces.astype(np.int64)
        face_to_cell = np.arange(mesh.n_cells, dtype=np.int64)
    else:
        faces, face_to_cell = triangulate(mesh)
    tri_faces, vertices, point_to_vertex, vertex_to_point, fixes = _merge_seams(pts, faces)
    keep = fixes.kept_faces
    if fixes.split_points.size or fixes.twin.size:
        warnings.warn(_fix_message(fixes, face_to_cell), MeshFixWarning, stacklevel=3)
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
    twin_cells = face_to_cell[fixes.dropped_faces]
    return Bridge(tri, point_to_vertex, vertex_to_point, face_to_cell[keep], mesh.n_points,
                  mesh.n_cells, twin_cells, fixes.twin)


#: A mesh with more pieces than this, of fewer faces on average than ``SOUP_FACES_PER_PIECE``,
#: is refused as a triangle soup before any eigen-solve.
SOUP_MIN_PIECES = 100
SOUP_FACES_PER_PIECE = 4


class MeshFixWarning(UserWarning):
    """A lossless fix was applied to the input surface (duplicate faces dropped, pinch vertices
    split); results are mapped back to the input's own points and cells."""


@dataclass(frozen=True)
class _Fixes:
    kept_faces: NDArray[np.int64]     # input triangles kept, in order
    dropped_faces: NDArray[np.int64]  # input triangles dropped as exact duplicates
    twin: NDArray[np.int64]           # for each dropped triangle, the kept face it duplicates
    split_points: NDArray[np.int64]   # input points split into several vertices (pinches)


def check_connectivity(mesh: pv.PolyData) -> None:
    """Every cell's point ids in ``0..n_points-1`` (VTK would read past the end or wrap)."""
    from vtkmodules.util.numpy_support import vtk_to_numpy

    for what, cells in (("polygon", mesh.GetPolys()), ("triangle strip", mesh.GetStrips())):
        if cells.GetNumberOfCells() == 0:
            continue
        conn = vtk_to_numpy(cells.GetConnectivityArray()).astype(np.int64)
        offs = vtk_to_numpy(cells.GetOffsetsArray()).astype(np.int64)
        bad = (conn < 0) | (conn >= mesh.n_points)
        if bad.any():
            pos = int(np.flatnonzero(bad)[0])
            cell = int(np.searchsorted(offs, pos, side="right") - 1)
            if what == "triangle strip":
                cell += mesh.GetNumberOfVerts() + mesh.GetNumberOfLines() + mesh.GetNumberOfPolys()
            else:
                cell += mesh.GetNumberOfVerts() + mesh.GetNumberOfLines()
            raise ValueError(
                f"cell {cell} (a {what}) uses point id {int(conn[pos])}, but the mesh has "
                f"{mesh.n_points} points (ids 0..{mesh.n_points - 1}); "
                f"{int(bad.sum())} point id(s) out of range in all. Fix the file's connectivity.")


def triangulate(mesh: pv.PolyData) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Triangles of every polygon and strip, and the input cell each came from."""
    work = pv.PolyData()
    work.points = mesh.points
    work.SetPolys(mesh.GetPolys())
    work.SetStrips(mesh.GetStrips())
    work.cell_data["_fvf_cell"] = np.arange(mesh.n_cells, dtype=np.int64)
    tri = work.triangulate()
    if tri.n_cells and not tri.is_all_triangles:
        raise ValueError("some polygons could not be triangulated (fewer than three distinct "
                         "points); remove them (mesh.fvf_repair()).")
    return (tri.regular_faces.astype(np.int64) if tri.n_cells else np.zeros((0, 3), np.int64),
            np.asarray(tri.cell_data["_fvf_cell"], dtype=np.int64))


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
    from .core.repair import pair_nonmanifold_edges, split_bowties

    uniq, inverse = np.unique(pts, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    merged = inverse[faces]
    # exact duplicates (same three vertices after merging): keep the first of each
    _, first, which = np.unique(np.sort(merged, axis=1), axis=0, return_index=True,
                                return_inverse=True)
    which = which.reshape(-1)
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
    pairs = np.unique(np.stack([corner_in, corner_new], 1), axis=0)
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


def _checked(arr: NDArray, shape: tuple[int, ...], name: str, what: str, hint: str = ""
             ) -> FloatArray:
    """Numeric dtype, the expected shape and finite values, else a TypeError / ValueError."""
    if arr.dtype == object or not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
        raise TypeError(f"{name} must be real numbers, got dtype {arr.dtype}"
                        + (" (pass the real part explicitly, e.g. values.real)."
                           if np.iscomplexobj(arr) else "."))
    if arr.shape != shape:
        raise ValueError(f"{name} must be {what}, shape {shape}, got {arr.shape}.{hint}")
    bad = ~np.isfinite(arr)
    if bad.any():
        rows = int(bad.reshape(arr.shape[0], -1).any(axis=1).sum())
        raise ValueError(f"{name} has NaN or inf values at {rows} {what.split()[-1]}s.")
    return arr.astype(np.float64)


def point_array(mesh: pv.PolyData, f: ArrayLike | str, *, name: str = "f") -> FloatArray:
    """A point scalar given by name or as an array, shape (n_points,)."""
    if isinstance(f, str):
        if f not in mesh.point_data:
            hint = " (it is a cell array)" if f in mesh.cell_data else ""
            raise ValueError(f"no point array named {f!r}{hint}; available: "
                             f"{sorted(mesh.point_data.keys())}.")
        arr = np.asarray(mesh.point_data[f])
    else:
        arr = np.asarray(f)
    return _checked(arr, (mesh.n_points,), name, "one scalar per point")


def cell_vectors(mesh: pv.PolyData, field: ArrayLike | str | None, *, name: str = "field"
                 ) -> FloatArray:
    """A per-cell 3-vector field given by name or as an array, shape (n_cells, 3).

    ``None`` takes the active vectors if they are cell data.
    """
    if field is None:
        active = mesh.active_vectors_name
        if active is None or active not in mesh.cell_data:
            raise ValueError(f"no {name} given and the mesh has no active cell vectors; pass the "
                             f"name of a cell array, e.g. {name}='akvf_0'.")
        field = active
    if isinstance(field, str):
        if field not in mesh.cell_data:
            hint = (" It is point data: convert with mesh.point_data_to_cell_data()."
                    if field in mesh.point_data else "")
            raise ValueError(f"no cell array named {field!r}.{hint} Available: "
                             f"{sorted(mesh.cell_data.keys())}.")
        arr = np.asarray(mesh.cell_data[field])
    else:
        arr = np.asarray(field)
    hint = (" It has one vector per point: vector fields here are per cell "
            "(mesh.point_data_to_cell_data())." if arr.shape == (mesh.n_points, 3) else "")
    return _checked(arr, (mesh.n_cells, 3), name, "one 3-vector per cell", hint)
