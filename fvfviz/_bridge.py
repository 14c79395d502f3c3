"""PyVista ↔ core: turn a PolyData into a validated TriMesh and map results back.

The user's mesh is never modified. Texture-seam duplicates (points with identical coordinates)
are merged, polygons are triangulated, unused points are dropped; the maps kept here put every
result back on the input's own points and cells:

- point values of a dropped (unreferenced) point are NaN;
- a cell split into several triangles gets the area-weighted mean of their vectors.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pyvista as pv
from numpy.typing import ArrayLike, NDArray

from .core import TriMesh, dec, validate_mesh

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
    """

    tri: TriMesh
    point_to_vertex: NDArray[np.int64]
    vertex_to_point: NDArray[np.int64]
    face_to_cell: NDArray[np.int64]
    n_points: int
    n_cells: int

    # -- input → core -------------------------------------------------------------------------
    def vertex_values(self, values: NDArray) -> FloatArray:
        """Input point values ``(n_points, ...)`` → vertex values ``(n, ...)``."""
        return np.asarray(values, dtype=np.float64)[self.vertex_to_point]

    def face_vectors(self, values: NDArray) -> FloatArray:
        """Input cell vectors ``(n_cells, 3)`` → per-triangle vectors ``(m, 3)``."""
        return np.asarray(values, dtype=np.float64)[self.face_to_cell]

    # -- core → input -------------------------------------------------------------------------
    def point_values(self, values: NDArray) -> FloatArray:
        """Vertex values ``(n, ...)`` → input point values (NaN at unused points)."""
        v = np.asarray(values, dtype=np.float64)
        out = np.full((self.n_points, *v.shape[1:]), np.nan)
        used = self.point_to_vertex >= 0
        out[used] = v[self.point_to_vertex[used]]
        return out

    def cell_vectors(self, values: NDArray) -> FloatArray:
        """Per-triangle vectors ``(m, 3)`` → input cell vectors (area-weighted mean)."""
        v = np.asarray(values, dtype=np.float64)
        if self.tri.n_faces == self.n_cells and np.all(self.face_to_cell == np.arange(self.n_cells)):
            return v.copy()
        a = dec.face_areas(self.tri)
        out = np.zeros((self.n_cells, *v.shape[1:]))
        np.add.at(out, self.face_to_cell, a.reshape((-1,) + (1,) * (v.ndim - 1)) * v)
        wsum = np.bincount(self.face_to_cell, weights=a, minlength=self.n_cells)
        return out / wsum.reshape((-1,) + (1,) * (v.ndim - 1))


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

    Raises
    ------
    ValueError
        If the mesh has no polygons (a point cloud or a line set), or the triangulated, merged
        surface fails :func:`fvfviz.core.validate_mesh`.
    """
    mesh = as_polydata(mesh)
    if mesh.n_points == 0 or mesh.n_cells == 0:
        raise ValueError("the mesh is empty: it has no points or no cells.")
    n_polys = mesh.GetNumberOfPolys() + mesh.GetNumberOfStrips()
    if n_polys == 0:
        kind = "a line set" if mesh.n_lines else "a point cloud"
        raise ValueError(f"the mesh is {kind} with no polygons; vector fields need a surface. "
                         "Reconstruct one first (e.g. PyVista's delaunay_2d or reconstruct_surface).")
    if n_polys != mesh.n_cells:
        raise ValueError(
            f"the mesh mixes {n_polys} polygons with {mesh.n_cells - n_polys} vertex or line "
            "cells; keep only the surface: mesh.extract_surface().triangulate() or remove them "
            "with mesh.remove_cells(...).")
    if mesh.is_all_triangles:
        faces = mesh.regular_faces.astype(np.int64)
        face_to_cell = np.arange(mesh.n_cells, dtype=np.int64)
    else:
        work = pv.PolyData(mesh.points.copy(), faces=mesh.faces.copy())
        work.cell_data["_fvf_cell"] = np.arange(mesh.n_cells, dtype=np.int64)
        tri = work.triangulate()
        faces = tri.regular_faces.astype(np.int64)
        face_to_cell = np.asarray(tri.cell_data["_fvf_cell"], dtype=np.int64)
    pts = np.asarray(mesh.points, dtype=np.float64)
    if not np.isfinite(pts).all():
        bad = int((~np.isfinite(pts)).any(axis=1).sum())
        raise ValueError(f"{bad} points have NaN or inf coordinates; remove or fix them.")
    tri_faces, vertices, point_to_vertex, vertex_to_point = _merge_seams(pts, faces)
    tri = validate_mesh(vertices, tri_faces)
    return Bridge(tri, point_to_vertex, vertex_to_point, face_to_cell, mesh.n_points,
                  mesh.n_cells)


def _merge_seams(pts: FloatArray, faces: NDArray[np.int64]
                 ) -> tuple[NDArray[np.int64], FloatArray, NDArray[np.int64], NDArray[np.int64]]:
    """Merge points with identical coordinates (texture seams) and drop unused points.

    A merge that would glue separate fans of faces into a bow-tie vertex, or sheets along a
    non-manifold edge, is undone when they came from different input points (e.g. vertices split
    by :func:`fvfviz.filters.repair`). A bow-tie or non-manifold edge at single input points is
    kept, for :func:`validate_mesh` to report.

    Returns faces, vertices, point → vertex (-1: unused) and vertex → first input point, with
    vertices in the order of their first input point (the identity on a clean mesh).
    """
    from .core.repair import _pair_nonmanifold_edges, _split_bowties

    uniq, inverse = np.unique(pts, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    merged = inverse[faces]
    if uniq.shape[0] == pts.shape[0]:  # nothing merged, so no fans or sheets were glued
        split, origin, n_split = merged, np.arange(uniq.shape[0]), 0
    else:
        edge_pairs = _pair_nonmanifold_edges(uniq, merged)  # sheets glued along an edge
        split, origin, n_split = _split_bowties(merged, uniq.shape[0], edge_pairs or None)
    corner_in, corner_new = faces.ravel(), split.ravel()
    if n_split:
        pairs = np.unique(np.stack([corner_in, corner_new], 1), axis=0)
        if np.any(pairs[1:, 0] == pairs[:-1, 0]):  # one input point in two fans: a real bow-tie
            split, origin = merged, np.arange(uniq.shape[0])
            corner_new = split.ravel()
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
    point_to_vertex[corner_in] = new_index[corner_new]
    vertex_to_point = first_point[used][order]
    return new_index[split], vertices, point_to_vertex, vertex_to_point


def _checked(arr: NDArray, shape: tuple[int, ...], name: str, what: str, hint: str = ""
             ) -> FloatArray:
    """Numeric dtype, the expected shape and finite values, else a TypeError / ValueError."""
    if arr.dtype == object or not np.issubdtype(arr.dtype, np.number):
        raise TypeError(f"{name} must be numeric, got dtype {arr.dtype}.")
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
