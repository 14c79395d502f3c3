"""Reading meshes: every format PyVista reads, plus OFF (read here, no meshio needed)."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
import pyvista as pv

__all__ = ["read_mesh", "read_off", "read_points"]


def read_off(path: str | os.PathLike) -> pv.PolyData:
    """Read an ASCII OFF file: polygons of any size; colours after the indices and comments are
    ignored.

    Parameters
    ----------
    path : str or path-like
    """
    lines = [ln.split("#", 1)[0].split() for ln in Path(path).read_text().splitlines()]
    lines = [ln for ln in lines if ln]
    if not lines or not lines[0][0].upper().endswith("OFF"):
        raise ValueError(f"{path}: not an OFF file (no 'OFF' header).")
    try:
        head = lines[0][1:] if len(lines[0]) > 1 else lines[1]
        start = 1 if len(lines[0]) > 1 else 2
        nv, nf = int(head[0]), int(head[1])
        verts = np.array([ln[:3] for ln in lines[start:start + nv]], dtype=np.float64)
        cells: list[int] = []
        for ln in lines[start + nv:start + nv + nf]:
            k = int(ln[0])
            cells.extend([k, *map(int, ln[1:1 + k])])
        if verts.shape != (nv, 3) or len(lines) < start + nv + nf:
            raise ValueError("fewer vertex or face lines than the header announces")
    except (IndexError, ValueError) as exc:
        raise ValueError(f"{path}: malformed OFF file ({exc}).") from exc
    return pv.PolyData(verts, faces=np.asarray(cells, dtype=np.int64))


def _read(path: str | os.PathLike) -> pv.PolyData:
    """Any file PyVista reads (and OFF) as PolyData, cells or not."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no such mesh file: {p}")
    if p.suffix.lower() == ".off":
        return read_off(p)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            data = pv.read(p)
        except Exception as exc:  # PyVista raises several types for unknown/broken files
            raise ValueError(f"{p}: cannot read this file as a mesh ({exc}).") from exc
    failed = [w for w in caught if "returned failure" in str(w.message)]
    if failed and data.n_points == 0:  # VTK's readers report a broken file only as a warning
        raise ValueError(f"{p}: cannot read this file as a mesh (the {p.suffix.upper()[1:]} "
                         f"reader failed: a damaged or truncated file?).")
    for w in caught:
        if w not in failed:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if isinstance(data, pv.MultiBlock):
        data = data.combine().extract_surface(algorithm=None)
    if not isinstance(data, pv.PolyData):
        data = data.extract_surface(algorithm=None)
    return data


def read_mesh(path: str | os.PathLike) -> pv.PolyData:
    """Read a surface mesh as PolyData: OBJ, PLY, STL, VTP, VTK, OFF (and, with the
    ``[mesh]`` extra, what meshio reads).

    The result is returned as stored (seam duplicates and polygons are handled by the filters).

    Parameters
    ----------
    path : str or path-like

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If the format is unknown or the file holds no surface.
    """
    data = _read(path)
    if data.n_cells == 0:
        hint = (" It is a point cloud: make a surface with fvf_reconstruct (fvfviz reconstruct)."
                if data.n_points else "")
        raise ValueError(f"{path}: the file holds no cells.{hint}")
    return data


def read_points(path: str | os.PathLike) -> pv.PolyData:
    """Read the points of a scan (a point cloud, or a mesh whose faces are then ignored) with
    their point arrays (e.g. ``Normals``).

    Parameters
    ----------
    path : str or path-like

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If the format is unknown or the file holds no points.
    """
    data = _read(path)
    if data.n_points == 0:
        raise ValueError(f"{path}: the file holds no points.")
    cloud = pv.PolyData(np.asarray(data.points, dtype=np.float64))
    for name, arr in data.point_data.items():
        cloud.point_data[name] = arr
    return cloud
