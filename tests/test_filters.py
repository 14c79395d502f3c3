"""The PyVista filter layer: the public contract, error messages, and mapping back to the input."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import pyvista as pv

import fvfviz
from fvfviz.core import NonTangentFieldWarning, shapes
from fvfviz.core.cache import SpaceCache


def polydata(v: np.ndarray, f: np.ndarray) -> pv.PolyData:
    return pv.PolyData.from_regular_faces(v, f)


@pytest.fixture(scope="module")
def sphere() -> pv.PolyData:
    s = polydata(*shapes.icosphere(3))
    c = s.cell_centers().points
    s.cell_data["rot_z"] = np.cross([0.0, 0.0, 1.0], c)
    s.cell_data["rot_x"] = np.cross([1.0, 0.0, 0.0], c)
    s.point_data["x"] = s.points[:, 0]
    return s


def snapshot(mesh: pv.PolyData) -> dict:
    return {"points": mesh.points.copy(), "faces": mesh.faces.copy(),
            "point_data": {k: np.array(v) for k, v in mesh.point_data.items()},
            "cell_data": {k: np.array(v) for k, v in mesh.cell_data.items()},
            "field_data": sorted(mesh.field_data.keys()), "active": mesh.active_vectors_name}


def assert_unchanged(mesh: pv.PolyData, before: dict) -> None:
    after = snapshot(mesh)
    assert np.array_equal(after["points"], before["points"])
    assert np.array_equal(after["faces"], before["faces"])
    for kind in ("point_data", "cell_data"):
        assert after[kind].keys() == before[kind].keys()
        for k in before[kind]:
            assert np.array_equal(after[kind][k], before[kind][k])
    assert after["field_data"] == before["field_data"] and after["active"] == before["active"]


CALLS = {
    "akvf": (lambda m: m.fvf_akvf(2), ["akvf_0", "akvf_1"], "akvf_0"),
    "flow": (lambda m: m.fvf_flow("x", 0.5, field="rot_z"), ["fvf_flow"], None),
    "flow_seq": (lambda m: m.fvf_flow("x", [0.1, 0.2], field="rot_z"),
                 ["fvf_flow_0", "fvf_flow_1"], None),
    "bracket": (lambda m: m.fvf_lie_bracket("rot_x", "rot_z"), ["lie_bracket"], "lie_bracket"),
    "covd": (lambda m: m.fvf_covariant_derivative("rot_x", "rot_z"), ["covariant_derivative"],
             "covariant_derivative"),
    "design": (lambda m: m.fvf_design(killing=1.0, zeros=[0]), ["design"], "design"),
    "symmetrize": (lambda m: m.fvf_symmetrize("x", field="rot_z"), ["symmetrized"], None),
    "self_map": (lambda m: m.fvf_self_map(reflection_normal=[1, 0, 0]), ["self_map"], None),
}


@pytest.mark.parametrize("name", list(CALLS))
def test_filter_contract(sphere, name) -> None:
    call, arrays, active = CALLS[name]
    mesh = sphere.copy(deep=True)
    before = snapshot(mesh)
    out = call(mesh)
    assert_unchanged(mesh, before)
    assert out is not mesh and out.n_points == mesh.n_points
    for a in arrays:
        assert a in out.array_names
        arr = np.asarray(out[a])
        assert np.isfinite(arr).all()
        if arr.ndim == 2:
            assert arr.shape == (mesh.n_cells, 3)
            n = out.cell_normals  # float32 in PyVista: tangency to float32 precision
            assert np.abs(np.einsum("ij,ij->i", arr, n)).max() < 1e-6 * max(1.0, np.abs(arr).max())
    if active is not None:
        assert out.active_vectors_name == active


def test_inplace(sphere) -> None:
    mesh = sphere.copy(deep=True)
    out = mesh.fvf_akvf(1, inplace=True)
    assert out is mesh and "akvf_0" in mesh.cell_data


def test_function_api_equals_accessor(sphere) -> None:
    a = fvfviz.akvf(sphere, 2)
    b = sphere.fvf_akvf(2)
    assert np.array_equal(a["akvf_1"], b["akvf_1"])


def test_akvf_sphere_filter(sphere) -> None:
    out = sphere.fvf_akvf(3)
    F = np.stack([out[f"akvf_{k}"] for k in range(3)])
    a = np.repeat(out.compute_cell_sizes()["Area"], 3)
    for axis in np.eye(3):
        V = np.cross(axis, sphere.cell_centers().points)
        V -= np.einsum("ij,ij->i", V, out.cell_normals)[:, None] * out.cell_normals
        A = F.reshape(3, -1).T * np.sqrt(a)[:, None]
        b = V.ravel() * np.sqrt(a)
        x, *_ = np.linalg.lstsq(A, b, rcond=None)
        assert np.linalg.norm(A @ x - b) < 0.05 * np.linalg.norm(b)
    assert out.field_data["akvf_residuals"].shape == (3,)


def test_deterministic(sphere) -> None:
    a = sphere.fvf_akvf(3, cache=None)
    b = sphere.fvf_akvf(3, cache=None)
    for k in range(3):
        assert np.array_equal(a[f"akvf_{k}"], b[f"akvf_{k}"])


def test_cache_reuse(sphere) -> None:
    cache = SpaceCache()
    sphere.fvf_akvf(1, cache=cache)
    misses = cache.misses
    sphere.fvf_akvf(2, cache=cache)
    assert cache.misses == misses and cache.hits >= 1
    moved = sphere.copy(deep=True)
    moved.points[0] += 0.01
    moved.fvf_akvf(1, cache=cache)
    assert cache.misses > misses  # a changed mesh is a new key


def test_progress_bar_reports_long_steps(sphere, capsys) -> None:
    sphere.fvf_akvf(1, cache=None, progress_bar=True)
    err = capsys.readouterr().err
    assert "Laplace-Beltrami eigenpairs" in err and "operator tensor" in err
    sphere.fvf_akvf(1, cache=None)
    assert capsys.readouterr().err == ""  # silent by default
    with pytest.raises(TypeError, match="progress_bar must be a bool"):
        sphere.fvf_akvf(1, cache=None, progress_bar="yes")


def test_flow_matches_rotation(sphere) -> None:
    out = sphere.fvf_flow("x", np.pi / 2, field="rot_z")
    y = sphere.points[:, 1]
    assert np.sqrt(np.mean((out["fvf_flow"] + y) ** 2) / np.mean(y ** 2)) < 0.05
    hat = sphere.fvf_flow("x", np.pi / 2, field="rot_z", method="hat", name="h")
    assert np.sqrt(np.mean((hat["h"] + y) ** 2) / np.mean(y ** 2)) < 0.05


def test_seam_duplicates_are_merged_and_mapped_back() -> None:
    """A sphere whose points are duplicated along a seam (as OBJ texture seams are)."""
    v, f = shapes.icosphere(3)
    seam = np.flatnonzero(v[:, 0] > 0.5)[:20]
    dup = np.concatenate([v, v[seam]])
    f2 = f.copy()
    remap = {int(s): len(v) + k for k, s in enumerate(seam)}
    for r in range(0, len(f2), 2):  # half of the faces use the duplicates
        f2[r] = [remap.get(int(i), int(i)) for i in f2[r]]
    mesh = polydata(dup, f2)
    mesh.point_data["x"] = mesh.points[:, 0]
    out = mesh.fvf_akvf(3)
    assert out["akvf_0"].shape == (mesh.n_cells, 3)
    c = mesh.cell_centers().points
    mesh.cell_data["rot"] = np.cross([0, 0, 1.0], c)
    fl = mesh.fvf_flow("x", 1.0, field="rot")["fvf_flow"]
    assert np.allclose(fl[seam], fl[len(v):], atol=0, rtol=0)  # duplicates get equal values
    ref = polydata(v, f)
    ref.point_data["x"] = v[:, 0]
    ref.cell_data["rot"] = np.cross([0, 0, 1.0], ref.cell_centers().points)
    assert np.allclose(fl[:len(v)], ref.fvf_flow("x", 1.0, field="rot")["fvf_flow"], atol=1e-9)


def test_quads_are_triangulated_and_mapped_back() -> None:
    plane = pv.Plane(i_resolution=12, j_resolution=12)
    assert not plane.is_all_triangles
    plane.cell_data["v"] = np.tile([1.0, 0.0, 0.0], (plane.n_cells, 1))
    plane.point_data["f"] = plane.points[:, 1]
    out = plane.fvf_akvf(1)
    assert out["akvf_0"].shape == (plane.n_cells, 3)
    fl = plane.fvf_flow("f", 0.1, field="v", method="hat")
    assert fl["fvf_flow"].shape == (plane.n_points,)


def test_unused_points_get_nan() -> None:
    v, f = shapes.icosphere(2)
    mesh = polydata(np.concatenate([v, [[5.0, 5.0, 5.0]]]), f)
    mesh.point_data["x"] = mesh.points[:, 0]
    mesh.cell_data["rot"] = np.cross([0, 0, 1.0], mesh.cell_centers().points)
    fl = mesh.fvf_flow("x", 0.5, field="rot")["fvf_flow"]
    assert np.isnan(fl[-1]) and np.isfinite(fl[:-1]).all()


def test_non_tangent_field_warns(sphere) -> None:
    mesh = sphere.copy()
    mesh.cell_data["bad"] = mesh["rot_z"] + 0.5 * mesh.cell_normals
    with pytest.warns(NonTangentFieldWarning):
        mesh.fvf_flow("x", 0.1, field="bad")


def test_transport_filter() -> None:
    Q = shapes.random_rotation(3)
    a = polydata(*shapes.icosphere(3))
    v2, f2 = shapes.ellipsoid(1.0, 1.0, nu=48, nz=30)
    b = polydata(v2 @ Q.T, f2)
    from scipy.spatial import cKDTree

    _, corr = cKDTree(b.points).query(a.points @ Q.T)
    a.cell_data["rot"] = np.cross([0, 0, 1.0], a.cell_centers().points)
    for method in ("pushforward", "potentials", "differential"):
        out = a.fvf_transport(b, "rot", correspondence=corr, method=method)
        exp = np.cross(Q @ [0, 0, 1.0], out.cell_centers().points)
        got = out["transported"]
        assert np.sum(got * exp) / np.sqrt(np.sum(got ** 2) * np.sum(exp ** 2)) > 0.9
        assert out.active_vectors_name == "transported"


def test_joint_design_function() -> None:
    a = polydata(*shapes.icosphere(3))
    b = polydata(*shapes.ellipsoid(1.0, 1.0, nu=48, nz=30))
    from scipy.spatial import cKDTree

    _, ab = cKDTree(b.points).query(a.points)
    d = np.cross([0, 0, 1.0], a.cell_centers().points[10])
    outs = fvfviz.joint_design([a, b], [{"directions": [(10, d)], "killing": 1.0},
                                        {"killing": 1.0}], [(0, 1, ab, 1.0)])
    assert len(outs) == 2 and all("design" in o.cell_data for o in outs)


BAD = [
    (lambda m: m.fvf_flow("nope", 1.0, field="rot_z"), ValueError, "no point array named 'nope'"),
    (lambda m: m.fvf_flow("x", 1.0, field="x"), ValueError, "no cell array named 'x'"),
    (lambda m: m.fvf_flow("x", 1.0, field=np.zeros((3, 3))), ValueError, "one 3-vector per cell"),
    (lambda m: m.fvf_flow("x", 1.0, field=np.zeros((m.n_points, 3))), ValueError,
     "one vector per point"),
    (lambda m: m.fvf_flow("x", float("nan"), field="rot_z"), ValueError, "finite"),
    (lambda m: m.fvf_flow(np.zeros(5), 1.0, field="rot_z"), ValueError, "one scalar per point"),
    (lambda m: m.fvf_flow("x", 1.0, field="rot_z", method="rk4"), ValueError, "'spectral' or 'hat'"),
    (lambda m: m.fvf_akvf(0), ValueError, "n_fields must be >= 1, got 0"),
    (lambda m: m.fvf_akvf(2.5), TypeError, "must be an int"),
    (lambda m: m.fvf_akvf(1, basis="fourier"), ValueError, "'gradient' or 'hodge'"),
    (lambda m: m.fvf_akvf(1, method="magic"), ValueError, "'fvf' or 'killing_energy'"),
    (lambda m: m.fvf_akvf(500, n_basis_fields=20), ValueError, "exceeds the basis size"),
    (lambda m: m.fvf_design(), ValueError, "no constraints"),
    (lambda m: m.fvf_design(directions=[(10**6, [1, 0, 0])]), ValueError, "cells are 0.."),
    (lambda m: m.fvf_design(symmetries=[{"mirror": 1}]), ValueError, "a symmetry must be"),
    (lambda m: m.fvf_transport(m, "rot_z", correspondence=np.zeros(3, int)), ValueError,
     "one target point index per source point"),
    (lambda m: m.fvf_symmetrize("x", field="rot_z", tol=2.0), ValueError, "tol must be <= 1"),
    (lambda m: fvfviz.akvf("mesh.obj"), TypeError, "must be a pyvista.PolyData"),
    (lambda m: m.fvf_akvf(1, cache=3), TypeError, "SpaceCache, a directory or None"),
    (lambda m: m.fvf_lie_bracket("rot_x", "rot_z", name=""), ValueError, "name must not be empty"),
    # reliability battery (issue 20): no silent nonsense, no internal errors
    (lambda m: m.fvf_flow("x", 1.0, field=np.asarray(m["rot_z"]) * 1j), TypeError, "real numbers"),
    (lambda m: m.fvf_flow(m["x"] + 0j, 1.0, field="rot_z"), TypeError, "real numbers"),
    (lambda m: m.fvf_flow("x", True, field="rot_z"), TypeError, "t must be a real number, got bool True"),
    (lambda m: m.fvf_flow("x", "1.0", field="rot_z"), TypeError, "t must be a real number, got str '1.0'"),
    (lambda m: m.fvf_flow("x", [0.5, "1"], field="rot_z"), TypeError, "t must be a real number"),
    (lambda m: m.fvf_flow("x", 1e300, field=np.asarray(m["rot_z"]) * 1e300), ValueError,
     "overflows"),
    (lambda m: m.fvf_flow("x", 1e12, field="rot_z", method="hat"), ValueError,
     "too large for the hat-basis"),
    (lambda m: m.fvf_flow("x", 1.0, field="rot_z", name=5), TypeError, "name must be a string, got int"),
    (lambda m: m.fvf_glyphs("rot_z", n_glyphs=0), ValueError, "n_glyphs must be a positive int"),
    (lambda m: m.fvf_glyphs("rot_z", scale=float("nan")), ValueError, "scale must be a finite"),
    (lambda m: m.fvf_design(killing=float("nan")), ValueError, "killing must be finite, got nan"),
    (lambda m: m.fvf_design(killing=-1.0), ValueError, "killing must be >= 0, got -1.0"),
    (lambda m: m.fvf_design(directions=[(0, [1.0, 0, 0])], direction_weight=float("nan")),
     ValueError, "direction_weight must be finite"),
    (lambda m: m.fvf_design(directions=[(3, m.cell_normals[3])]), ValueError,
     "along the face's normal"),
    (lambda m: m.fvf_design(singularities=[(0, "spiral")]), ValueError,
     "singularity kind must be one of"),
    (lambda m: m.fvf_design(singularities=[((0.0, 1.0), "source")]), ValueError,
     "a singularity's location must be a point id or a finite 3-D point"),
    (lambda m: m.fvf_design(singularities=[(10**6, "source")]), ValueError,
     "singularity at point 1000000: not a point of the surface"),
    (lambda m: m.fvf_self_map(rotation_axis=[0, 0, 0]), ValueError, "rotation_axis is the zero"),
    (lambda m: m.fvf_self_map(reflection_normal=[0.0, 0.0, 0.0]), ValueError,
     "reflection_normal is the zero"),
    (lambda m: m.fvf_self_map(), ValueError, "exactly one of reflection_normal"),
    (lambda m: m.fvf_repair(merge_tolerance=0.5), ValueError, "merge_tolerance is a fraction"),
    (lambda m: m.fvf_repair(merge_tolerance="tiny"), TypeError, "merge_tolerance must be a number"),
    (lambda m: m.fvf_transport(m, "rot_z", correspondence=np.zeros(m.n_points)), TypeError,
     "integer point indices"),
    (lambda m: m.fvf_transport(m, "rot_z", correspondence=np.full(m.n_points, m.n_points)),
     ValueError, "indices outside"),
    (lambda m: m.fvf_transport(m, "rot_z", correspondence=np.arange(m.n_points), method="x"),
     ValueError, "'pushforward', 'potentials', 'operator' or 'differential'"),
    (lambda m: m.fvf_akvf(1, n_functions=3), ValueError, "n_functions=3 is too small"),
    (lambda m: m.fvf_akvf(1, inplace="no"), TypeError, "inplace must be a bool"),
    (lambda m: m.fvf_singularities(None), ValueError, "no field given"),
    (lambda m: m.fvf_gradient("x", rotated="yes"), TypeError, "rotated must be a bool"),
    (lambda m: m.fvf_gradient("nope"), ValueError, "no point array named 'nope'"),
]


@pytest.mark.parametrize(("call", "exc", "fragment"), BAD, ids=[b[2][:30] for b in BAD])
def test_bad_input(sphere, call, exc, fragment) -> None:
    mesh = sphere.copy(deep=True)
    before = snapshot(mesh)
    with pytest.raises(exc) as info:
        call(mesh)
    assert fragment in str(info.value)
    assert_unchanged(mesh, before)


def test_point_cloud_and_lines_rejected() -> None:
    cloud = pv.PolyData(np.random.default_rng(0).random((20, 3)))
    with pytest.raises(ValueError, match="point cloud"):
        cloud.fvf_akvf()
    line = pv.Line()
    with pytest.raises(ValueError, match="line set"):
        line.fvf_akvf()


def test_tiny_meshes() -> None:
    """A tetrahedron or one triangle has too few eigenfunctions for a meaningful commutator
    (N_f(N_f-1) < 2 N_D: some field has residual 0 on any shape): a clear error, not a field
    reported as exactly Killing. Other filters still work there."""
    tet = polydata(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float),
                   np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]))
    with pytest.raises(ValueError, match=r"too small for 6 basis fields \(the mesh has 4 vertices\)"):
        tet.fvf_akvf(1)
    tri = polydata(np.eye(3), np.array([[0, 1, 2]]))
    with pytest.raises(ValueError, match="too small"):
        tri.fvf_akvf(1)
    tet.cell_data["v"] = np.cross(tet.cell_normals, [1.0, 0.0, 0.0])
    out = tet.fvf_flow(tet.points[:, 0], 0.5, field="v")
    assert np.isfinite(out["fvf_flow"]).all()


def test_akvf_small_sizes_are_rejected(bumpy_mesh) -> None:
    """n_functions = 1..3 made the commutator underdetermined (residual 0 reported on a bumpy
    sphere whose true best residual is ~0.006-0.02)."""
    bumpy = polydata(bumpy_mesh.vertices, bumpy_mesh.faces)
    for nf in (1, 2, 3):
        with pytest.raises(ValueError, match="too small"):
            bumpy.fvf_akvf(1, n_functions=nf)
    out = bumpy.fvf_akvf(1, n_functions=20, n_basis_fields=20)
    assert out.field_data["akvf_residuals"][0] > 1e-4


def test_copy_semantics_of_deepcopy(sphere) -> None:
    m = copy.deepcopy(sphere)
    m.fvf_akvf(1)
    assert "akvf_0" not in m.cell_data


def test_accessors_show_the_filters_signature_and_work_on_unstructured_grids(tmp_path) -> None:
    """help()/IDEs see the real parameters (not *args, **kwargs); pv.read of a volume-mesh file
    gives an UnstructuredGrid, whose surface the filters use; inplace=True is refused there."""
    import inspect

    from fvfviz import datasets, filters, render

    m = datasets.vase()
    for acc, func in (("fvf_akvf", filters.akvf), ("fvf_flow", filters.flow),
                      ("fvf_streamlines", render.streamlines), ("fvf_repair", filters.repair)):
        bound = getattr(m, acc)
        want = list(inspect.signature(func).parameters)[1:]
        assert list(inspect.signature(bound).parameters) == want, acc
        assert bound.__doc__ == func.__doc__
    path = tmp_path / "vase.vtu"
    m.cast_to_unstructured_grid().save(path)
    grid = pv.read(path)
    assert isinstance(grid, pv.UnstructuredGrid)
    out = grid.fvf_akvf(1)
    ref = m.fvf_akvf(1)
    assert isinstance(out, pv.PolyData) and out.n_cells == m.n_cells
    np.testing.assert_allclose(out.field_data["akvf_residuals"], ref.field_data["akvf_residuals"],
                               rtol=1e-8)
    with pytest.raises(ValueError, match="inplace=True needs a PolyData"):
        grid.fvf_akvf(1, inplace=True)
