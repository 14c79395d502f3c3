"""Plain-VTK helpers (no PyVista), shared by the PyVista layer and the ParaView plugin."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkPolyData
from vtkmodules.vtkFiltersCore import vtkTriangleFilter

__all__ = ["triangulate"]


def triangulate(poly: vtkPolyData) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Triangles of every polygon and strip of ``poly``, and the cell of ``poly`` each came from
    (in its own numbering: vertex and line cells come first in a vtkPolyData).

    Parameters
    ----------
    poly : vtkPolyData
        Its vertex and line cells are ignored.

    Returns
    -------
    faces : ndarray of int, shape (m, 3)
    face_to_cell : ndarray of int, shape (m,)

    Raises
    ------
    ValueError
        If some polygon could not be made into triangles.
    """
    n_polys = poly.GetNumberOfPolys() + poly.GetNumberOfStrips()
    work = vtkPolyData()
    work.SetPoints(poly.GetPoints())
    work.SetPolys(poly.GetPolys())
    work.SetStrips(poly.GetStrips())
    first = poly.GetNumberOfVerts() + poly.GetNumberOfLines()
    ids = numpy_to_vtk(np.arange(first, first + n_polys, dtype=np.int64), deep=True)
    ids.SetName("fvf_cell")
    work.GetCellData().AddArray(ids)
    tri = vtkTriangleFilter()
    tri.SetInputData(work)
    tri.Update()
    out = tri.GetOutput()
    if out.GetNumberOfCells() == 0:
        return np.zeros((0, 3), np.int64), np.zeros(0, np.int64)
    offsets = vtk_to_numpy(out.GetPolys().GetOffsetsArray())
    if out.GetNumberOfCells() != out.GetNumberOfPolys() or np.any(np.diff(offsets) != 3):
        raise ValueError("some polygons could not be triangulated (fewer than three distinct "
                         "points); remove them (mesh.fvf_repair()).")
    faces = vtk_to_numpy(out.GetPolys().GetConnectivityArray()).reshape(-1, 3).astype(np.int64)
    cells = vtk_to_numpy(out.GetCellData().GetArray("fvf_cell")).astype(np.int64)
    return faces, cells
