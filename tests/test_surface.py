"""The input's own numbering (fvfviz.core.surface through the filters): lossless fixes made
inside the filters and mapped back, strips and polygons, errors naming the user's cells and
points."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from fvfviz import _bridge
from fvfviz.core import shapes


def _poly(v, f):
    import pyvista as pv

    return pv.PolyData.from_regular_faces(np.asarray(v, float), np.asarray(f))


def test_lossless_fixes_are_made_inside_filters_and_mapped_back() -> None:
    """Two icospheres touching at one vertex (a pinch) and a duplicated face: every filter
    works on the input as it is, warns naming the input's own cells and points, returns arrays
    on the input's cells (the duplicate cell carries its twin's vector) and leaves the input
    unchanged; the pinch is split into two closed components."""
    import fvfviz

    v, f = shapes.icosphere(2)
    top = int(np.argmax(v[:, 2]))
    v2 = v.copy()
    v2[:, 2] = -v2[:, 2] + 2 * v[top, 2]  # mirrored: its lowest vertex meets the top one
    f2 = f[:, [0, 2, 1]] + len(v)
    bottom2 = len(v) + int(np.argmin(v2[:, 2]))
    verts = np.vstack([v, v2])
    faces = np.vstack([f, f2])
    faces[faces == bottom2] = top  # glue: one shared point, two fans
    verts = verts[np.r_[0:bottom2, bottom2 + 1:len(verts)]]
    faces = np.where(faces > bottom2, faces - 1, faces)
    faces = np.vstack([faces, faces[7]])  # an exact duplicate of cell 7
    mesh = _poly(verts, faces)
    before = mesh.copy(deep=True)
    with pytest.warns(fvfviz.MeshFixWarning, match=rf"cells {len(faces) - 1}\b.*points {top}\b"):
        out = mesh.fvf_gradient(mesh.points[:, 0])
    g = np.asarray(out["gradient"])
    assert g.shape == (mesh.n_cells, 3)
    assert np.array_equal(g[-1], g[7])
    assert mesh == before and "gradient" not in mesh.cell_data
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fvfviz.MeshFixWarning)
        br = _bridge.bridge(mesh)
    assert br.tri.n_components == 2 and br.tri.euler_characteristic == 4


def test_face_indices_are_validated_in_the_users_numbering() -> None:
    """A face with index -1 (VTK would wrap to the last point) or past the last point: a
    ValueError naming the cell and the bad id, before anything runs."""
    import pyvista as pv

    pts = np.eye(3)
    for bad in (-1, 7):
        m = pv.PolyData(pts, faces=[3, 0, 1, 2, 3, 0, 2, bad])
        with pytest.raises(ValueError, match=rf"cell 1 \(a polygon\) uses point id {bad}"):
            m.fvf_gradient(m.points[:, 0])


def test_triangle_strips_are_triangulated_and_mapped_back() -> None:
    """sphere.strip() (and PLY scans stored as strips) failed with an internal error; the
    filters triangulate strips and map results back to the strip cells."""
    import pyvista as pv

    s = pv.Sphere(theta_resolution=24, phi_resolution=24)
    st = s.strip()
    assert st.GetNumberOfStrips() > 0
    g = st.fvf_gradient(st.points[:, 2])
    assert g["gradient"].shape == (st.n_cells, 3) and np.isfinite(g["gradient"]).all()
    out = st.fvf_akvf(1, n_functions=40, n_basis_fields=40)
    assert out.field_data["akvf_residuals"][0] < 0.05  # still a sphere


def test_errors_name_the_users_cells_and_points() -> None:
    """Quads with one degenerate (collapsed) quad: the error names the input cell (not a
    triangle of the triangulation); a non-manifold vertex is named by its input point after
    merging seam duplicates (the 'first original: 27737' of beast was a triangle id)."""
    import pyvista as pv

    plane = pv.Plane(i_resolution=6, j_resolution=6)  # 36 quads
    pts = np.asarray(plane.points).copy()
    quads = plane.faces.reshape(-1, 5)[:, 1:].copy()
    q = 20
    pts[quads[q, 2]] = pts[quads[q, 1]] + 1e-17  # quad 20 has a zero-area triangle
    pts[quads[q, 3]] = pts[quads[q, 0]] + 1e-17
    mesh = pv.PolyData(pts, faces=np.hstack([np.full((36, 1), 4), quads]).ravel())
    with pytest.raises(ValueError, match=rf"input cells, first: {q}\b"):
        mesh.fvf_gradient(mesh.points[:, 0])

