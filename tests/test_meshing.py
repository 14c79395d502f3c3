"""Meshing with PyMeshLab: remeshing, hole filling, reconstruction, sampling back.

Truths that do not depend on PyMeshLab: the sphere's radius, Gauss–Bonnet (χ = 2 for a closed
genus-0 surface), the area of a filled surface, the rotation field of a surface of revolution
(its exact Killing field), and exactly linear functions."""

from __future__ import annotations

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")
pytest.importorskip("pymeshlab")

import fvfviz  # noqa: E402
from fvfviz import datasets, meshing  # noqa: E402
from fvfviz.core import dec, validate_mesh  # noqa: E402


def _tri(mesh):
    return validate_mesh(np.asarray(mesh.points, float), mesh.regular_faces)


def _min_angle_deg(mesh) -> float:
    v, f = np.asarray(mesh.points, float), mesh.regular_faces
    worst = 180.0
    for k in range(3):
        a = v[f[:, (k + 1) % 3]] - v[f[:, k]]
        b = v[f[:, (k + 2) % 3]] - v[f[:, k]]
        c = np.einsum("ij,ij->i", a, b) / np.linalg.norm(a, axis=1) / np.linalg.norm(b, axis=1)
        worst = min(worst, float(np.degrees(np.arccos(np.clip(c, -1, 1))).min()))
    return worst


def _euler(tri) -> int:
    return tri.n_vertices - tri.n_edges + tri.n_faces


def test_remesh_a_sliver_sphere_to_the_target_length() -> None:
    """A UV sphere (slivers at the poles, min angle ~3°) remeshed to h = 0.08: mean edge length
    within 10% of h, every point on the unit sphere to 0.5% (h²/8 ≈ 0.1% is the chord error),
    closed with χ = 2, and no angle below 20°."""
    uv = pv.Sphere(radius=1.0, theta_resolution=120, phi_resolution=30)
    assert _min_angle_deg(uv) < 5
    out = uv.fvf_remesh(edge_length=0.08)
    h = out.field_data["fvf_remesh_edge_length"][0]
    assert abs(h / 0.08 - 1) < 0.1
    r = np.linalg.norm(out.points, axis=1)
    assert np.abs(r - 1).max() < 5e-3
    tri = _tri(out)
    assert tri.is_closed and _euler(tri) == 2
    assert _min_angle_deg(out) > 20
    assert uv.n_points == 120 * 28 + 2  # the input is untouched


def test_remesh_then_sample_back_gives_the_killing_field_on_the_input() -> None:
    """The vase is a surface of revolution about z: its Killing field is ẑ × p. The AKVF computed
    on a remeshed copy and sampled back onto the vase's own faces is that field (|cos| > 0.98 on
    average), and a linear function is carried back exactly up to the surfaces' O(h²) gap."""
    vase = datasets.vase()
    vase.point_data["lin"] = vase.points @ np.array([1.0, 2.0, 3.0])
    fine = vase.fvf_remesh(edge_length=0.7 * meshing._mean_edge(np.asarray(vase.points),
                                                                vase.regular_faces))
    assert fine.n_points > 1.2 * vase.n_points  # a different sampling of the surface
    assert np.abs(fine.point_data["lin"] - fine.points @ np.array([1.0, 2.0, 3.0])).max() < 1e-2
    res = fine.fvf_akvf(1, n_functions=60, n_basis_fields=60)
    back = vase.fvf_sample(res, arrays=["akvf_0"])
    assert back.n_points == vase.n_points and back.n_cells == vase.n_cells
    V = np.asarray(back.cell_data["akvf_0"])
    c = np.asarray(vase.cell_centers().points)
    K = np.cross([0.0, 0.0, 1.0], c)
    n = dec.face_normals(_tri(vase))
    K -= np.einsum("ij,ij->i", K, n)[:, None] * n
    cos = np.einsum("ij,ij->i", V, K) / (np.linalg.norm(V, axis=1) * np.linalg.norm(K, axis=1))
    assert np.abs(np.einsum("ij,ij->i", V, n)).max() < 1e-9 * np.abs(V).max()  # tangent
    assert np.abs(cos).mean() > 0.98
    # a random field is far from it
    R = np.random.default_rng(0).standard_normal(V.shape)
    R -= np.einsum("ij,ij->i", R, n)[:, None] * n
    cr = np.einsum("ij,ij->i", R, K) / (np.linalg.norm(R, axis=1) * np.linalg.norm(K, axis=1))
    assert np.abs(cr).mean() < 0.8


def _cut(mesh, centers, radii):
    """``mesh`` without the faces whose centroid is within ``radius`` of each center."""
    v, f = np.asarray(mesh.points, float), mesh.regular_faces
    c = v[f].mean(axis=1)
    keep = np.ones(len(f), bool)
    for p, r in zip(centers, radii, strict=True):
        keep &= np.linalg.norm(c - p, axis=1) > r
    return pv.PolyData.from_regular_faces(v, f[keep]).clean()


def test_fill_holes_restores_a_closed_surface_of_the_same_area() -> None:
    """Spot (closed, χ = 2) with a small and a large hole cut out: ``fill_holes`` larger than
    both closes the surface (χ = 2 again, area within 3% of the original); a limit between
    their sizes fills only the small one."""
    spot = datasets.model("spot")
    area = float(spot.area)
    v = np.asarray(spot.points)
    holed = _cut(spot, [v[500], v[2000]], [0.04, 0.15])
    assert holed.fvf_repair().field_data["fvf_repair_summary"][0] == "no changes"  # manifold
    tri = _tri(holed)
    assert len(tri.boundary_loops) == 2
    sizes = sorted(len(loop) for loop in tri.boundary_loops)  # edges = vertices on a loop
    both = holed.fvf_repair(fill_holes=sizes[1] + 5)
    t2 = _tri(both)
    assert t2.is_closed and _euler(t2) == 2
    assert abs(float(both.area) / area - 1) < 0.03
    assert both.field_data["fvf_repair_filled_holes"][0] == 2
    assert (both.point_data["fvf_input_point"] < 0).sum() > 0  # new points are marked
    one = holed.fvf_repair(fill_holes=(sizes[0] + sizes[1]) // 2)
    assert len(_tri(one).boundary_loops) == 1
    assert one.field_data["fvf_repair_filled_holes"][0] == 1
    assert holed.fvf_repair().n_cells == holed.n_cells  # nothing filled unless asked


def test_reconstruct_a_sphere_from_points() -> None:
    """3000 random points on the unit sphere, no normals: the Poisson surface is closed, of genus
    0, and within 3% of the radius everywhere (octree depth 6: cells of 1/32 of the box)."""
    p = np.random.default_rng(0).standard_normal((3000, 3))
    cloud = pv.PolyData(p / np.linalg.norm(p, axis=1, keepdims=True))
    surf = cloud.fvf_reconstruct(depth=6)
    tri = _tri(surf)
    assert tri.is_closed and _euler(tri) == 2
    assert np.abs(np.linalg.norm(surf.points, axis=1) - 1).max() < 0.03
    assert surf.field_data["fvf_reconstruct_method"][0] == "poisson"


def test_reconstruct_spot_from_its_points_and_normals() -> None:
    """Spot's vertices with their normals: the Poisson surface is within 1.5% of the bounding-box
    diagonal of spot everywhere, and ball pivoting puts its vertices on spot's points."""
    spot = datasets.model("spot").compute_normals(cell_normals=False)
    cloud = pv.PolyData(np.asarray(spot.points))
    cloud.point_data["Normals"] = spot.point_data["Normals"]
    diag = spot.length
    surf = cloud.fvf_reconstruct(depth=8)
    _, closest = spot.find_closest_cell(np.asarray(surf.points), return_closest_point=True)
    assert np.linalg.norm(surf.points - closest, axis=1).max() < 0.015 * diag
    bp = cloud.fvf_reconstruct(method="ball_pivoting")
    _, closest = spot.find_closest_cell(np.asarray(bp.points), return_closest_point=True)
    assert np.linalg.norm(bp.points - closest, axis=1).max() < 1e-6 * diag
    assert bp.n_cells > 0.9 * spot.n_cells


@pytest.mark.parametrize(("call", "error", "match"), [
    (lambda: pv.PolyData(np.random.default_rng(0).random((50, 3))).fvf_remesh(),
     ValueError, "fvf_reconstruct"),
    (lambda: pv.Sphere().fvf_remesh(edge_length=-1), ValueError, "edge_length"),
    (lambda: pv.Sphere().fvf_remesh(edge_length=10.0), ValueError, "half the bounding-box"),
    (lambda: pv.Sphere().fvf_remesh(edge_length="1"), TypeError, "edge_length"),
    (lambda: pv.Sphere().fvf_remesh(iterations=0), ValueError, "iterations"),
    (lambda: pv.PolyData(np.zeros((5, 3))).fvf_reconstruct(), ValueError, "at least 20"),
    (lambda: pv.Sphere().fvf_reconstruct(method="marching"), ValueError, "method"),
    (lambda: pv.Sphere().fvf_reconstruct(depth=20), ValueError, "depth"),
    (lambda: pv.Sphere().fvf_reconstruct(normals="nope"), ValueError, "nope"),
    (lambda: pv.Sphere().fvf_repair(fill_holes=True), TypeError, "fill_holes"),
    (lambda: pv.Sphere().fvf_repair(fill_holes=2), ValueError, "fill_holes"),
    (lambda: pv.Sphere().fvf_sample(pv.Sphere(), arrays=["nope"]), ValueError, "nope"),
])
def test_bad_meshing_input_is_refused_clearly(call, error, match) -> None:
    with pytest.raises(error, match=match):
        call()


def test_missing_pymeshlab_names_the_extra(monkeypatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "pymeshlab", None)  # import pymeshlab: ImportError
    with pytest.raises(fvfviz._extras.MissingExtraError, match=r'pip install "fvfviz\[mesh\]"'):
        pv.Sphere().fvf_remesh()


def test_the_shared_bunny_filled_and_remeshed_runs_the_filters() -> None:
    """The Stanford bunny has holes in its base: filled, it is closed with χ = 2; remeshed to
    1.5 mean edge lengths it keeps its area to 2% and gives AKVFs."""
    shared = datasets.shared_meshes()
    if shared is None or not (shared / "stanford-bunny.obj").is_file():
        pytest.skip("../shared/meshes is not here")
    bunny = pv.read(shared / "stanford-bunny.obj")
    holes = len(_tri(bunny.fvf_repair()).boundary_loops)
    assert holes >= 1
    with pytest.warns(fvfviz.MeshFixWarning, match="cross the surface"):  # one narrow hole
        closed = bunny.fvf_repair(fill_holes=1000)
    tri = _tri(closed)
    assert tri.is_closed and _euler(tri) == 2
    h = 1.5 * meshing._mean_edge(np.asarray(closed.points), closed.regular_faces)
    coarse = closed.fvf_remesh(edge_length=h, keep_arrays=False)
    assert coarse.n_points < 0.7 * closed.n_points
    assert abs(coarse.area / closed.area - 1) < 0.02
    with pytest.warns(fvfviz.AKVFQualityWarning):  # the bunny has no symmetry
        res = coarse.fvf_akvf(1, n_functions=40, n_basis_fields=40)
    assert np.isfinite(res.cell_data["akvf_0"]).all()
