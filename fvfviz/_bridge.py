"""PyVista ↔ core: turn a PolyData into a validated TriMesh and map results back.

The user's mesh is never modified. Here polygons and strips are triangulated (with VTK) and the
input checked; the merging of seam duplicates, the lossless fixes and the maps that put every
result back on the input's own points and cells are :mod:`fvfviz.core.surface` (shared with the
ParaView plugin).
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pyvista as pv
from numpy.typing import ArrayLike, NDArray

from ._vtk import triangulate
from .core._types import FloatArray
from .core.surface import MeshFixWarning, Surface, surface_from_triangles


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


def bridge(mesh: pv.PolyData) -> Surface:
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
    surface, fixed = surface_from_triangles(pts, faces, face_to_cell, n_cells=mesh.n_cells)
    if fixed:
        warnings.warn(fixed, MeshFixWarning, stacklevel=3)
    return surface


def coordinate_function(mesh: pv.PolyData, axis: str) -> tuple[pv.PolyData, str]:
    """A copy of ``mesh`` with the coordinate ``axis`` ("x", "y" or "z") as the point array
    ``coord_<axis>``, and that name: what the CLI's and the batch chain's flow of "x" flows."""
    name = f"coord_{axis}"
    out = mesh.copy()
    out.point_data[name] = np.asarray(out.points[:, "xyz".index(axis)], float)
    return out, name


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
