"""Every real mesh (the shipped models, and the shared meshes when ../shared is here): filters
work after fvf_repair (or say exactly what is wrong), outputs are finite and tangent, and the
input is never modified."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from fvfviz import MeshFixWarning, datasets
from fvfviz.io import read_mesh

from .conftest import SHARED_MESHES, real_mesh_names
from .test_filters import assert_unchanged, snapshot

MESHES = real_mesh_names()
needs_shared = pytest.mark.skipif(not SHARED_MESHES.is_dir(),
                                  reason="../shared/meshes is absent (this test needs its file)")
#: meshes that need a lossy repair: what validation says before fvf_repair
EXPECTED_ERROR = {
    "suzanne.obj": "non-manifold edge",
}
#: lossless defects fixed inside every filter, with a MeshFixWarning
EXPECTED_FIX = {
    "model:camel-gallop-01": "dropped 2 exact duplicate face",
    "cow.obj": "split 1 pinch vertex",
    "teapot.obj": "split 1 pinch vertex",
}

def _mesh(name: str):
    if name.startswith("model:"):
        return datasets.model(name.removeprefix("model:"))
    return read_mesh(SHARED_MESHES / name)


@pytest.mark.parametrize("name", MESHES)
def test_shared_mesh(name) -> None:
    mesh = _mesh(name)
    before = snapshot(mesh)
    kw = {"n_functions": 40, "n_basis_fields": 40}
    work = mesh
    if name in EXPECTED_ERROR:
        with pytest.raises(ValueError, match=EXPECTED_ERROR[name]) as info:
            mesh.fvf_akvf(1, **kw)
        assert "fvf_repair" in str(info.value)
        work = mesh.fvf_repair()
    elif name in EXPECTED_FIX:
        with pytest.warns(MeshFixWarning, match=EXPECTED_FIX[name]):
            mesh.fvf_akvf(1, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # AKVFQualityWarning, MeshFixWarning
        out = work.fvf_akvf(1, **kw)
    V = np.asarray(out["akvf_0"])
    assert V.shape == (work.n_cells, 3) and np.isfinite(V).all()
    n = out.compute_normals(cell_normals=True, point_normals=False, split_vertices=False,
                            consistent_normals=False, auto_orient_normals=False).cell_normals
    assert np.abs(np.einsum("ij,ij->i", V, n)).max() < 1e-5 * np.abs(V).max()
    out.point_data["x"] = np.asarray(out.points[:, 0], float)
    fl = out.fvf_flow("x", 0.1, field="akvf_0", n_functions=40)
    assert np.isfinite(fl["fvf_flow"][~np.isnan(fl["fvf_flow"])]).all()
    lines = out.fvf_streamlines("akvf_0", n_seeds=20)
    assert lines.n_lines > 0 and np.isfinite(lines.points).all()
    assert_unchanged(mesh, before)


@needs_shared  # the shipped spot has no seams
@pytest.mark.filterwarnings("ignore::fvfviz.core.NonTangentFieldWarning")
def test_seams_map_back_to_input_points() -> None:
    """spot.obj stores 17568 points for 2930 vertices (UV seams): arrays line up with the input."""
    mesh = read_mesh(SHARED_MESHES / "spot.obj")
    mesh.cell_data["v"] = np.cross([0, 0, 1.0], mesh.cell_centers().points)
    mesh.point_data["x"] = np.asarray(mesh.points[:, 0], float)
    out = mesh.fvf_flow("x", 0.2, field="v", n_functions=40)
    f = out["fvf_flow"]
    assert f.shape == (mesh.n_points,)
    pts = np.asarray(mesh.points)
    _, inv = np.unique(pts, axis=0, return_inverse=True)
    used = ~np.isnan(f)
    for g in np.unique(inv[used])[:200]:  # coincident points carry equal values
        vals = f[(inv == g) & used]
        assert np.ptp(vals) == 0.0


@needs_shared
def test_cow_topology_explained() -> None:
    """cow.obj has V - E + F = 1 although it looks closed: one vertex is a pinch where two fans of
    faces meet. The filters split it losslessly (with a warning naming the input point), which
    gives a closed genus-0 surface (V - E + F = 2), the same one fvf_repair makes."""
    from fvfviz._bridge import bridge

    mesh = read_mesh(SHARED_MESHES / "cow.obj")
    with pytest.warns(MeshFixWarning, match=r"split 1 pinch vertex.*points 253"):
        tri = bridge(mesh).tri
    assert tri.euler_characteristic == 2 and tri.is_closed and tri.genus == 0
    fixed = mesh.fvf_repair()
    assert int(fixed.field_data["fvf_repair_split_vertices"][0]) == 1
    tri2 = bridge(fixed).tri
    assert tri2.euler_characteristic == 2 and tri2.n_faces == tri.n_faces
