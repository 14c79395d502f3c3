"""Meshing with PyMeshLab (the ``[mesh]`` extra): isotropic remeshing, hole filling, surface
reconstruction of point clouds, and moving arrays between two samplings of one surface.

Scans and CAD exports often have slivers, holes or no faces at all; the FVF filters need a
manifold triangle mesh with reasonable triangles. The usual round trip::

    fine = scan.fvf_remesh(edge_length=h)       # a well-shaped mesh of the same surface
    res = fine.fvf_akvf(2)                      # any filter chain
    back = scan.fvf_sample(res)                 # its results on the scan's own points and cells
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
import pyvista as pv
from numpy.typing import ArrayLike, NDArray

from . import _accessors, _bridge
from ._bridge import MeshFixWarning
from ._extras import require
from ._vtk import triangulate
from .core._types import FloatArray
from .core.mesh import unique_rows
from .core.trace import barycentric

__all__ = ["close_holes", "reconstruct", "remesh", "sample"]


def _pymeshlab(feature: str) -> Any:
    return require("pymeshlab", "mesh", feature)


def _triangles(mesh: pv.DataSet, what: str) -> tuple[FloatArray, NDArray[np.int64]]:
    """Points and triangles of a surface (polygons triangulated), with a clear error otherwise."""
    poly = _bridge.as_polydata(mesh)
    if poly.n_points == 0 or poly.GetNumberOfPolys() + poly.GetNumberOfStrips() == 0:
        raise ValueError(f"{what} needs a surface with polygons; this has none (a point cloud: "
                         "use fvf_reconstruct first).")
    faces, _ = triangulate(poly)
    return np.asarray(poly.points, dtype=np.float64), faces


def _positive(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}.")
    x = float(value)
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}.")
    return x


def _count(value: Any, name: str, *, low: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int, got {type(value).__name__}.")
    if value < low:
        raise ValueError(f"{name} must be at least {low}, got {value}.")
    return int(value)


def _from_meshset(ms: Any) -> pv.PolyData:
    m = ms.current_mesh()
    v = np.asarray(m.vertex_matrix(), dtype=np.float64)
    f = np.asarray(m.face_matrix(), dtype=np.int64)
    if f.shape[0] == 0:
        return pv.PolyData(v)
    return _bridge.polydata(v, f)


def _mean_edge(v: ArrayLike, f: ArrayLike) -> float:
    v, f = np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    return float(np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1).mean())


def remesh(mesh: pv.DataSet, *, edge_length: float | None = None, iterations: int = 10,
           feature_angle: float = 30.0, keep_arrays: bool = True) -> pv.PolyData:
    """Isotropic remeshing to a target edge length (PyMeshLab's explicit isotropic remeshing:
    edge splits, collapses, flips and tangential smoothing, projected back on the input).

    Parameters
    ----------
    mesh : pyvista.PolyData or UnstructuredGrid
        A triangle or polygon surface (its surface is used).
    edge_length : float, optional
        Target edge length in the mesh's units (default: the input's mean edge length, so the
        size stays and the triangles become well-shaped).
    iterations : int, default: 10
    feature_angle : float, default: 30
        Dihedral angle (degrees) above which an edge is kept as a crease.
    keep_arrays : bool, default: True
        Carry the input's point and cell arrays over (:func:`sample`).

    Returns
    -------
    pyvista.PolyData
        A new triangle mesh (the input is not modified), with field data
        ``fvf_remesh_edge_length`` (its mean edge length, as reached). Map results back with
        ``mesh.fvf_sample(result)``.

    Examples
    --------
    >>> import pyvista as pv
    >>> import fvfviz
    >>> fine = pv.Sphere().fvf_remesh(edge_length=0.05)
    >>> bool(0.8 < fine.field_data["fvf_remesh_edge_length"][0] / 0.05 < 1.2)
    True
    """
    ml = _pymeshlab("fvf_remesh")
    v, f = _triangles(mesh, "fvf_remesh")
    h = _mean_edge(v, f) if edge_length is None else _positive(edge_length, "edge_length")
    diag = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    if h > 0.5 * diag:
        raise ValueError(f"edge_length={h:g} is more than half the bounding-box diagonal "
                         f"({diag:g}): the surface would collapse. Give a length in the mesh's "
                         "units, e.g. a few percent of the diagonal.")
    if h < 1e-4 * diag:
        raise ValueError(f"edge_length={h:g} is below 1e-4 of the bounding-box diagonal "
                         f"({diag:g}): that is over 10^8 triangles. Give a larger length.")
    iterations = _count(iterations, "iterations")
    feature_angle = _positive(feature_angle, "feature_angle")
    ms = ml.MeshSet()
    ms.add_mesh(ml.Mesh(vertex_matrix=v, face_matrix=f))
    ms.meshing_isotropic_explicit_remeshing(targetlen=ml.PureValue(h), iterations=iterations,
                                            featuredeg=feature_angle)
    out = _from_meshset(ms)
    if keep_arrays:
        out = sample(out, mesh)
    out.field_data["fvf_remesh_edge_length"] = np.array([_mean_edge(
        np.asarray(out.points, float), out.regular_faces)])
    return out


def close_holes(points: FloatArray, faces: NDArray[np.int64], max_edges: int
                ) -> tuple[FloatArray, NDArray[np.int64], int]:
    """Fill every hole bounded by at most ``max_edges`` edges (PyMeshLab's hole closing, new
    triangles refined to the surrounding edge length).

    Parameters
    ----------
    points : ndarray, shape (n, 3)
    faces : ndarray of int, shape (m, 3)
        A manifold, consistently oriented triangle mesh.
    max_edges : int
        Largest hole to fill, in boundary edges (at least 3).

    Returns
    -------
    points : ndarray, shape (n', 3)
        The input points first (unchanged), then the points added inside holes.
    faces : ndarray, shape (m', 3)
    n_filled : int
        Holes filled.
    """
    ml = _pymeshlab("fvf_repair(fill_holes=...)")
    max_edges = _count(max_edges, "fill_holes", low=3)
    ms = ml.MeshSet()
    ms.add_mesh(ml.Mesh(vertex_matrix=points, face_matrix=faces))
    before = _boundary_loops(faces)
    h = ml.PureValue(_mean_edge(points, faces))
    ms.meshing_close_holes(maxholesize=max_edges, refinehole=True, refineholeedgelen=h)
    left = _boundary_loops(np.asarray(ms.current_mesh().face_matrix()))
    if left:  # holes whose fill would cross the surface are skipped by the careful pass
        ms.meshing_close_holes(maxholesize=max_edges, refinehole=True, refineholeedgelen=h,
                               selfintersection=False)
        still = _boundary_loops(np.asarray(ms.current_mesh().face_matrix()))
        if still < left:
            warnings.warn(f"{left - still} hole(s) could only be filled with triangles that may "
                          "cross the surface nearby (a narrow hole); look at the result.",
                          MeshFixWarning, stacklevel=3)
    m = ms.current_mesh()
    v = np.asarray(m.vertex_matrix(), dtype=np.float64)
    f = np.asarray(m.face_matrix(), dtype=np.int64)
    # a fill may join two copies of a split (bow-tie) vertex: drop its zero-area triangles, and
    # any new point they leave unused
    a = np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    keep = np.ones(len(f), dtype=bool)
    keep[len(faces):] = a[len(faces):] > 1e-12 * float(np.median(a[:len(faces)]))
    f = f[keep]
    used = np.zeros(len(v), dtype=bool)
    used[: len(points)] = True
    used[f.ravel()] = True
    remap = np.cumsum(used) - 1
    return v[used], remap[f], before - _boundary_loops(remap[f])


def _boundary_loops(faces: NDArray[np.int64]) -> int:
    """Number of boundary loops of a manifold triangle mesh (each boundary vertex has two
    boundary edges)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    uniq, _, _, counts = unique_rows(e)
    b = uniq[counts == 1]
    if b.size == 0:
        return 0
    nodes, inv = np.unique(b, return_inverse=True)
    inv = inv.reshape(-1, 2)
    g = coo_matrix((np.ones(len(b)), (inv[:, 0], inv[:, 1])), shape=(nodes.size, nodes.size))
    return int(connected_components(g, directed=False)[0])


def reconstruct(points: pv.DataSet | ArrayLike, *, method: str = "poisson", depth: int = 8,
                normals: ArrayLike | str | None = None, neighbours: int = 10) -> pv.PolyData:
    """A surface through a point cloud (a scan without faces).

    Parameters
    ----------
    points : pyvista.DataSet or array_like, shape (n, 3)
        The points (any faces are ignored).
    method : {"poisson", "ball_pivoting"}
        ``"poisson"`` (screened Poisson, Kazhdan & Hoppe 2013): a closed, smooth surface, needs
        oriented normals. ``"ball_pivoting"``: triangles through the points themselves, may leave
        holes where the sampling is sparse.
    depth : int, default: 8
        Octree depth of the Poisson solve (resolution about ``2^-depth`` of the bounding box).
    normals : array_like (n, 3) or str, optional
        Oriented normals, or the name of a point array holding them (default: the ``Normals``
        point array if there is one, else estimated from ``neighbours`` nearest points and
        oriented away from the centroid, which suits closed, star-shaped scans).
    neighbours : int, default: 10

    Returns
    -------
    pyvista.PolyData
        A new triangle surface; field data ``fvf_reconstruct_method``.

    Examples
    --------
    >>> import numpy as np
    >>> import pyvista as pv
    >>> import fvfviz
    >>> p = np.random.default_rng(0).standard_normal((3000, 3))
    >>> cloud = pv.PolyData(p / np.linalg.norm(p, axis=1, keepdims=True))
    >>> surf = cloud.fvf_reconstruct(depth=6)
    >>> r = np.linalg.norm(surf.points, axis=1)
    >>> bool(np.abs(r - 1).max() < 0.05)
    True
    """
    ml = _pymeshlab("fvf_reconstruct")
    ds = points if isinstance(points, pv.DataSet) else None
    p = np.asarray(ds.points if ds is not None else points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 20:
        raise ValueError(f"reconstruct needs at least 20 points of shape (n, 3), got {p.shape}.")
    if not np.isfinite(p).all():
        raise ValueError("the points hold NaN or infinite coordinates; remove them first.")
    if method not in ("poisson", "ball_pivoting"):
        raise ValueError(f"method must be 'poisson' or 'ball_pivoting', got {method!r}.")
    depth = _count(depth, "depth", low=2)
    if depth > 12:
        raise ValueError(f"depth={depth} is above 12 (over 10^7 octree cells); use 6 to 10.")
    n = None
    if isinstance(normals, str):
        if ds is None or normals not in ds.point_data:
            raise ValueError(f"no point array {normals!r} holds normals.")
        n = np.asarray(ds.point_data[normals], dtype=np.float64)
    elif normals is not None:
        n = np.asarray(normals, dtype=np.float64)
    elif ds is not None and "Normals" in ds.point_data:
        n = np.asarray(ds.point_data["Normals"], dtype=np.float64)
    if n is not None and (n.shape != p.shape or not np.isfinite(n).all()):
        raise ValueError(f"normals must be finite, one 3-vector per point {p.shape}, got {n.shape}.")
    ms = ml.MeshSet()
    ms.add_mesh(ml.Mesh(vertex_matrix=p) if n is None else
                ml.Mesh(vertex_matrix=p, v_normals_matrix=n))
    if n is None:
        ms.compute_normal_for_point_clouds(k=_count(neighbours, "neighbours", low=3),
                                           viewpos=p.mean(axis=0), flipflag=True)
    if method == "poisson":
        ms.generate_surface_reconstruction_screened_poisson(depth=depth, preclean=True)
    else:
        ms.generate_surface_reconstruction_ball_pivoting()
    ms.meshing_remove_unreferenced_vertices()
    out = _from_meshset(ms)
    if out.n_cells == 0:
        raise ValueError(f"{method} reconstruction gave no surface for these points; try the "
                         "other method or give oriented normals.")
    out.field_data["fvf_reconstruct_method"] = [method]
    return out


def sample(mesh: pv.DataSet, source: pv.DataSet, *, arrays: list[str] | None = None,
           tangent: bool = True) -> pv.PolyData:
    """The point and cell arrays of ``source`` (another sampling of the same surface, e.g. a
    remeshed copy with filter results) on this mesh's own points and cells.

    Point arrays are interpolated barycentrically at the closest point of ``source`` to each
    point; cell arrays are taken from the cell of ``source`` closest to each cell's centroid,
    and 3-vectors among them are projected on this mesh's triangle planes when ``tangent`` (so
    vector fields stay tangent).

    Parameters
    ----------
    mesh : pyvista.PolyData or UnstructuredGrid
    source : pyvista.PolyData or UnstructuredGrid
    arrays : list of str, optional
        Only these arrays (default: all point and cell arrays of ``source``).
    tangent : bool, default: True

    Returns
    -------
    pyvista.PolyData
        A copy of ``mesh`` (its surface) with the arrays added.
    """
    target = _bridge.as_polydata(mesh).copy()
    src = _bridge.as_polydata(source).triangulate()
    if src.n_cells == 0 or src.GetNumberOfPolys() == 0:
        raise ValueError("source has no polygons to sample from.")
    names = list(src.point_data) + list(src.cell_data) if arrays is None else list(arrays)
    missing = [a for a in names if a not in src.point_data and a not in src.cell_data]
    if missing:
        raise ValueError(f"source has no arrays {missing}; it has {list(src.array_names)}.")
    point_names = [a for a in names if a in src.point_data and not a.startswith("vtk")]
    cell_names = [a for a in names if a in src.cell_data and a not in src.point_data
                  and not a.startswith("vtk")]
    sf = src.regular_faces
    sv = np.asarray(src.points, dtype=np.float64)
    if point_names and target.n_points:
        cells, closest = src.find_closest_cell(np.asarray(target.points), return_closest_point=True)
        w = barycentric(sv[sf[cells]], closest)
        for a in point_names:
            vals = np.asarray(src.point_data[a])
            if not np.issubdtype(vals.dtype, np.number):
                continue
            corner = vals[sf[cells]].astype(np.float64)  # (n, 3, ...)
            target.point_data[a] = np.einsum("nk,nk...->n...", w, corner)
    if cell_names and target.n_cells:
        cells = src.find_closest_cell(np.asarray(target.cell_centers().points))
        normals = _cell_normals(target) if tangent else None
        for a in cell_names:
            vals = np.asarray(src.cell_data[a])
            if not np.issubdtype(vals.dtype, np.number):
                continue
            got = vals[cells].astype(np.float64)
            if normals is not None and got.ndim == 2 and got.shape[1] == 3:
                got = got - np.einsum("ij,ij->i", got, normals)[:, None] * normals
            target.cell_data[a] = got
    return target


def _cell_normals(mesh: pv.PolyData) -> FloatArray:
    """Unit normal of each cell, shape (n_cells, 3), as oriented: in float64 for triangles, VTK's
    (float32) polygon normals otherwise."""
    if mesh.is_all_triangles:
        p = np.asarray(mesh.points, dtype=np.float64)
        f = np.asarray(mesh.regular_faces, dtype=np.int64)
        c = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
        ln = np.linalg.norm(c, axis=1, keepdims=True)
        return np.divide(c, ln, out=np.zeros_like(c), where=ln > 0)
    n = mesh.compute_normals(cell_normals=True, point_normals=False, split_vertices=False,
                             consistent_normals=False, auto_orient_normals=False)
    return np.asarray(n.cell_data["Normals"], dtype=np.float64)


_accessors.register(remesh)
_accessors.register(reconstruct)
_accessors.register(sample)
