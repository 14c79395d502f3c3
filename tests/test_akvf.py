"""The AKVF operation on real and known shapes: the quality warning separates symmetric from
generic shapes, known answers (two spheres, the teapot's body), scale invariance, symmetrization
with a zero field, and the Ben-Chen baseline's energies."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from fvfviz import _bridge
from fvfviz import core as fc
from fvfviz.core import dec, shapes, validate_mesh
from fvfviz.io import read_mesh

from .conftest import SHARED_MESHES


def _poly(v, f):
    import pyvista as pv

    return pv.PolyData.from_regular_faces(np.asarray(v, float), np.asarray(f))


def _ascending(r) -> bool:
    """Residuals ascend, up to ties (equal to AKVF_DEGENERATE_RTOL), which come in the canonical
    order of their span's basis."""
    from fvfviz.core.algebra import AKVF_DEGENERATE_RTOL

    return bool(np.all(np.diff(r) >= -AKVF_DEGENERATE_RTOL * np.asarray(r)[1:]))


def fvfviz_core_cache():
    from fvfviz.filters import default_cache

    return default_cache


def _two_pieces(v1, f1, v2, f2, offset):
    return _poly(np.vstack([v1, v2 + offset]), np.vstack([f1, f2 + len(v1)]))


def test_akvf_warning_separates_symmetric_from_generic_shapes() -> None:
    """Surfaces of revolution (vase, spheroid, torus) do not warn; a shape with no continuous
    symmetry (a sphere with strong random bumps: residual ~0.1, like homer or spot) does. The
    order of the fields follows the reported residual."""
    import fvfviz
    from fvfviz import datasets

    for mesh in (datasets.vase(), datasets.ellipsoid(), datasets.torus()):
        with warnings.catch_warnings():
            warnings.simplefilter("error", fvfviz.AKVFQualityWarning)
            out = mesh.fvf_akvf(3)
        r = out.field_data["akvf_residuals"]
        assert r[0] < 0.02 and _ascending(r)
    v, f = shapes.icosphere(4)
    rng = np.random.default_rng(5)
    c = rng.standard_normal((12, 3))
    bump = sum(0.25 * np.exp(-12.0 * np.sum((v - ci / np.linalg.norm(ci)) ** 2, 1)) for ci in c)
    with pytest.warns(fvfviz.AKVFQualityWarning, match="no near-isometric flow"):
        out = _poly(v * (1 + bump)[:, None], f).fvf_akvf(3)
    r = out.field_data["akvf_residuals"]
    assert r[0] > 0.05 and _ascending(r)


def test_akvf_teapot_body_rotation_comes_first() -> None:
    """teapot.obj (several pieces, boundaries): the rotation of the body about the vertical
    axis is the best field and is reported first (it was field 4, behind residuals ~1)."""
    if not SHARED_MESHES.is_dir():
        pytest.skip("../shared/meshes is absent")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = read_mesh(SHARED_MESHES / "teapot.obj").fvf_akvf(4)
    r = out.field_data["akvf_residuals"]
    assert r[0] < 0.02 and _ascending(r)
    # the body's axis: the direction the field's rotation is about (least-squares axis)
    c = np.asarray(out.cell_centers().points)
    V = np.asarray(out["akvf_0"])
    a = np.asarray(out.compute_cell_sizes()["Area"])
    big = np.linalg.norm(V, axis=1) > 0.2 * np.linalg.norm(V, axis=1).max()
    center = (a[big, None] * c[big]).sum(0) / a[big].sum()
    # V ≈ ω × (p - center): solve for ω
    P = c[big] - center
    A = np.zeros((3 * big.sum(), 3))
    A[0::3] = np.stack([np.zeros(len(P)), P[:, 2], -P[:, 1]], 1)
    A[1::3] = np.stack([-P[:, 2], np.zeros(len(P)), P[:, 0]], 1)
    A[2::3] = np.stack([P[:, 1], -P[:, 0], np.zeros(len(P))], 1)
    omega = np.linalg.lstsq(A, V[big].ravel(), rcond=None)[0]
    axis = omega / np.linalg.norm(omega)
    assert abs(axis[1]) > 0.95, axis  # the teapot's y is its vertical axis
    # stable under the basis size (it swung 0.049 / 0.18 / 1.04 at N = 40 / 60 / 100)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mesh = read_mesh(SHARED_MESHES / "teapot.obj")
        for n in (40, 60):
            r = mesh.fvf_akvf(1, n_functions=n, n_basis_fields=n).field_data["akvf_residuals"]
            assert r[0] < 0.02, (n, r)


def test_symmetrize_with_a_zero_field_keeps_the_function() -> None:
    """Under V = 0 every function is invariant: the result is f's projection on the
    eigenbasis (it was all zeros), so in particular its mean is f's mean."""
    s = _poly(*shapes.icosphere(3))
    s.cell_data["zero"] = np.zeros((s.n_cells, 3))
    f = s.points[:, 0] + 0.3
    out = s.fvf_symmetrize(f, field="zero", n_functions=40)
    g = out["symmetrized"]
    w = dec.vertex_areas(_bridge.bridge(s).tri)
    assert abs((w * g).sum() / w.sum() - (w * f).sum() / w.sum()) < 1e-12
    lb = fvfviz_core_cache().lb(_bridge.bridge(s).tri, 40)
    assert np.abs(g - lb.reconstruct(lb.project(f))).max() < 1e-10  # the whole projection
    assert np.sqrt((w * (g - f) ** 2).sum() / (w * f * f).sum()) < 1e-3
    assert int(out.field_data["symmetrized_kernel_dim"][0]) == lb.size


def test_killing_baseline_energies_are_non_negative() -> None:
    """The Killing energy is >= 0; its discrete eigenvalues on an ellipsoid dipped to -8e-5."""
    m = validate_mesh(*shapes.ellipsoid(1.0, 0.6, nu=48, nz=25))
    _, e = fc.killing_baseline(m, 4)
    assert (e >= 0).all() and e[0] < 0.1 * e[1]  # the rotation about the axis, separated


@pytest.mark.parametrize("scale", [1e-6, 1e6, 1e9])
def test_results_are_scale_invariant(scale) -> None:
    """A spheroid scaled by s (CAD in micrometres, geodata): the same residuals and the same
    unit-L2 Killing field scaled by 1/s (a radius of 1e6 raised 'more zero eigenvalues than
    components': the zero cutoff was absolute); the flow of f = x scales with it."""
    v, f = shapes.ellipsoid(1.0, 0.6, nu=40, nz=21)
    ref = _poly(v, f).fvf_akvf(1, n_functions=40, n_basis_fields=40)
    out = _poly(v * scale, f).fvf_akvf(1, n_functions=40, n_basis_fields=40)
    r0, r1 = ref.field_data["akvf_residuals"], out.field_data["akvf_residuals"]
    assert np.allclose(r0, r1, rtol=1e-4, atol=1e-9)  # float32 tensor products
    V0, V1 = np.asarray(ref["akvf_0"]), np.asarray(out["akvf_0"]) * scale
    V1 = V1 * np.sign(np.sum(V0 * V1))  # the sign inside an eigenvector is a convention
    # the operator tensor's products are float32 (float64 sums): agreement to ~1e-3
    assert np.abs(V1 - V0).max() < 5e-3 * np.abs(V0).max()
    ref["x"], out["x"] = ref.points[:, 0], out.points[:, 0]
    a = ref.fvf_flow("x", 0.5, field=V0)["fvf_flow"]
    b = out.fvf_flow("x", 0.5 * scale ** 2, field=V0 / scale)["fvf_flow"]  # |V| ~ 1/s
    assert np.allclose(b / scale, a, atol=1e-9)


def test_akvf_two_spheres_known_answer() -> None:
    """Two unit spheres apart: exactly six Killing fields (three rotations each), then a gap;
    the six fields span the six rotations (each of which lives on one piece), whatever mixing
    the equal residuals allow."""
    from fvfviz.core import metrics

    v, f = shapes.icosphere(3)
    mesh = _two_pieces(v, f, v, f, [3.0, 0.0, 0.0])
    out = mesh.fvf_akvf(7, n_functions=80, n_basis_fields=80)
    r = out.field_data["akvf_residuals"]
    assert r[5] < 0.02 and r[6] > 10 * r[5]
    tri = _bridge.bridge(mesh).tri
    fields = np.stack([np.asarray(out[f"akvf_{k}"]) for k in range(6)])
    c = tri.vertices[tri.faces].mean(axis=1)
    piece = tri.face_components
    for p, center in ((piece[0], np.zeros(3)), (piece[-1], np.array([3.0, 0.0, 0.0]))):
        for axis in np.eye(3):
            R = np.where((piece == p)[:, None], np.cross(axis, c - center), 0.0)
            R = dec.tangent_part(tri, R)[0]
            assert metrics.fit_residual(tri, fields, R) < 0.05


def test_akvf_warns_when_the_best_field_lives_on_a_small_piece() -> None:
    """A bumpy shape with no symmetry (residual ~0.07) and a small sphere (4.8% of the area)
    of which only the ℓ = 1 harmonics are in the basis: its rotations look exactly Killing
    (residual ~1e-9: they only permute three functions), the ogre's pathology; the filter says
    that akvf_0 lives there and reports each field's piece."""
    import fvfviz

    v, f = shapes.icosphere(4)
    rng = np.random.default_rng(5)
    c = rng.standard_normal((12, 3))
    bump = sum(0.25 * np.exp(-12.0 * np.sum((v - ci / np.linalg.norm(ci)) ** 2, 1)) for ci in c)
    vs, fs = shapes.icosphere(3)
    mesh = _two_pieces(v * (1 + bump)[:, None], f, 0.25 * vs, fs, [4.0, 0.0, 0.0])
    with pytest.warns(fvfviz.AKVFQualityWarning, match="akvf_0 lives on a small piece"):
        out = mesh.fvf_akvf(4)
    small = _bridge.bridge(mesh).tri.face_components[-1]
    assert out.field_data["akvf_component"][0] == small
    assert out.field_data["akvf_component_area"][0] < 0.05

