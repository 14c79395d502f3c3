"""The paper's applications against ground truths that do not depend on the method.

- Transport (Lemma 2.4): pick a smooth ``g`` on the target, pull it back exactly through the map
  (``f = g ∘ T``), transport ``∇f`` and ``N × ∇f``; the answer is ``∇g`` and ``N × ∇g``.
- Flow (Lemma 2.5): ``f ∘ Φ^t`` stays in ``[min f, max f]``; on the unit sphere the flow of
  ``∇z`` has the closed form ``z ∘ Φ^t = tanh(t + atanh z)``.
- Singularities: indices sum to the Euler characteristic (Poincaré–Hopf); fields of known index.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from fvfviz import _bridge
from fvfviz import core as fc
from fvfviz.core import dec, maps, shapes, validate_mesh
from fvfviz.io import read_mesh

from .conftest import SHARED_MESHES


def weighted_cos_and_ratio(mesh, V, truth) -> tuple[float, float]:
    """Area- and |truth|-weighted |cos| between V and truth, and ‖V‖ / ‖truth‖ (L2 on faces)."""
    a = dec.face_areas(mesh)
    nv, nt = np.linalg.norm(V, axis=1), np.linalg.norm(truth, axis=1)
    c = np.abs(np.einsum("ij,ij->i", V, truth)) / np.maximum(nv * nt, 1e-300)
    return (float((a * nt * c).sum() / (a * nt).sum()),
            float(np.sqrt((a * nv ** 2).sum() / (a * nt ** 2).sum())))


def signed_cos(mesh, V, truth) -> float:
    """The L2 cosine <V, truth> / (‖V‖ ‖truth‖): negative for a field of the wrong sign."""
    a = dec.face_areas(mesh)
    return float((a * np.einsum("ij,ij->i", V, truth)).sum()
                 / np.sqrt((a * np.einsum("ij,ij->i", V, V)).sum()
                           * (a * np.einsum("ij,ij->i", truth, truth)).sum()))


def _pair(src_name: str, tgt_name: str):
    """Two shipped models and their shipped point map (the same files as ../shared/meshes'
    OFF meshes and maps, bit for bit), as core meshes and a vertex map."""
    from fvfviz import datasets

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _bridge.MeshFixWarning)
        src = _bridge.bridge(datasets.model(src_name))
        tgt = _bridge.bridge(datasets.model(tgt_name))
    p2p_points = datasets.correspondence(src_name, tgt_name)
    p2p = tgt.point_to_vertex[p2p_points[src.vertex_to_point]]
    return src.tri, tgt.tri, p2p


def _smooth_functions(space: fc.FVFSpace) -> dict[str, np.ndarray]:
    """Coordinates, low eigenfunctions and products of them, on the target."""
    x = space.mesh.vertices
    x = (x - x.mean(0)) / np.abs(x - x.mean(0)).max()
    lam = space.lb.evals
    E = space.lb.evecs[:, lam > 1e-6 * lam[-1]]  # non-constant (the camel has a 4-face piece)
    return {"x": x[:, 0], "y": x[:, 1], "z": x[:, 2], "xy": x[:, 0] * x[:, 1],
            "phi1": E[:, 0], "phi3": E[:, 2], "phi6": E[:, 5], "phi1*phi2": E[:, 0] * E[:, 1]}


def _pullback_scores(m1, m2, p2p, nf, method="potentials"):
    s1 = fc.FVFSpace.build(m1, n_functions=nf, n_basis_fields=100)
    s2 = fc.FVFSpace.build(m2, n_functions=nf, n_basis_fields=100)
    n1, n2 = dec.face_normals(m1), dec.face_normals(m2)
    rows = {}
    for name, g in _smooth_functions(s2).items():
        gf, gg = dec.gradient(m1, g[p2p]), dec.gradient(m2, g)
        for rot in (False, True):
            V1, truth = (np.cross(n1, gf), np.cross(n2, gg)) if rot else (gf, gg)
            res = fc.transport(s1, s2, V1, p2p, method=method)
            rows[name + (" rotated" if rot else "")] = (
                *weighted_cos_and_ratio(m2, res.field, truth), signed_cos(m2, res.field, truth))
    return rows, res


def test_transport_camel_poses_pullback() -> None:
    """camel-03 -> camel-01 with the good map: every smooth g, gradient and rotated alike, within
    |cos| >= 0.9 and 20% in L2 (the old unregularized fit: |cos| ~ 0.3-0.9, 4-60x too large).
    N_f = 200: the camel's coordinates need it (their own projection on 100 eigenfunctions
    reaches only |cos| 0.8)."""
    m1, m2, p2p = _pair("camel-gallop-03", "camel-gallop-01")
    rows, res = _pullback_scores(m1, m2, p2p, 200)
    for name, (c, ratio, sc) in rows.items():
        assert c >= 0.9 and 0.8 <= ratio <= 1.2 and sc >= 0.85, (name, c, ratio, sc)
    assert res.quality.ok and res.quality.distortion < 2.0


def test_transport_lion_cat_no_regression() -> None:
    """lion -> cat (not isometric, the map reaches about half the cat's vertices): at least as
    good as the unregularized fit was (min |cos| 0.73, L2 ratio up to 6): |cos| >= 0.8 and the
    norm within 25%."""
    m1, m2, p2p = _pair("lion-00", "cat-00")
    rows, _ = _pullback_scores(m1, m2, p2p, 100)
    for name, (c, ratio, sc) in rows.items():
        assert c >= 0.8 and 0.75 <= ratio <= 1.25 and sc >= 0.7, (name, c, ratio, sc)


def test_transport_map_quality_flags_a_torn_map() -> None:
    """The map distortion is < 2 for a smooth map and above the warning level for one that tears (10% of the
    vertices sent to random places), and the filter warns for the latter."""
    import pyvista as pv

    import fvfviz

    a = pv.Sphere(theta_resolution=30, phi_resolution=30)
    b = pv.Sphere(theta_resolution=24, phi_resolution=36)
    from scipy.spatial import cKDTree

    corr = cKDTree(b.points).query(a.points)[1]
    a.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], a.cell_centers().points)
    with warnings.catch_warnings():
        warnings.simplefilter("error", fvfviz.TransportQualityWarning)
        good = a.fvf_transport(b, "rot", correspondence=corr, n_functions=60)
    assert good.field_data["transported_map_distortion"][0] < 2.0
    bad = corr.copy()
    rng = np.random.default_rng(0)
    sel = rng.random(bad.size) < 0.1
    bad[sel] = rng.integers(0, b.n_points, int(sel.sum()))
    with pytest.warns(fvfviz.TransportQualityWarning, match="tears"):
        out = a.fvf_transport(b, "rot", correspondence=bad, n_functions=60)
    assert out.field_data["transported_map_distortion"][0] > maps.MAP_DISTORTION_WARN
    with pytest.warns(fvfviz.TransportQualityWarning, match="collapses"):
        out = a.fvf_transport(b, "rot", correspondence=np.zeros_like(corr), n_functions=60)
    assert out.field_data["transported_map_coverage"][0] < 0.01


def _torus_harmonic(mesh, which: str) -> np.ndarray:
    """The harmonic fields of a torus of revolution about z (R = 1): ``e_θ / ρ`` and
    ``e_φ / ρ`` (ρ the distance to the axis; dθ and ⋆dθ are closed and co-closed)."""
    c = mesh.vertices[mesh.faces].mean(axis=1)
    rho = np.linalg.norm(c[:, :2], axis=1)
    e_theta = np.stack([-c[:, 1], c[:, 0], np.zeros(len(c))], 1) / rho[:, None]
    V = e_theta if which == "theta" else np.cross(dec.face_normals(mesh), e_theta)
    return dec.tangent_part(mesh, V / rho[:, None])[0]


def test_transport_torus_remeshed_keeps_harmonic_part() -> None:
    """Same torus, two meshings, the identity map (nearest vertex): each harmonic field (closed
    form above, not from the basis) arrives as the target's own, |cos| > 0.95 and L2 within 10%.
    Its Hodge potentials are ~0, so dropping the harmonic part would send it to ~0."""
    m1 = validate_mesh(*shapes.torus(48, 24))
    m2 = validate_mesh(*shapes.torus(40, 28))
    from scipy.spatial import cKDTree

    p2p = cKDTree(m2.vertices).query(m1.vertices)[1]
    s1 = fc.FVFSpace.build(m1, n_functions=60, n_basis_fields=60)
    s2 = fc.FVFSpace.build(m2, n_functions=60, n_basis_fields=60)
    for which in ("theta", "phi"):
        res = fc.transport(s1, s2, _torus_harmonic(m1, which), p2p)
        c, ratio = weighted_cos_and_ratio(m2, res.field, _torus_harmonic(m2, which))
        assert c > 0.95 and 0.9 < ratio < 1.1, (which, c, ratio)
        assert signed_cos(m2, res.field, _torus_harmonic(m2, which)) > 0.95


# --------------------------------------------------------------------------------------------
# Flow of functions (Lemma 2.5)


def _sphere_grad_z_error(sub: int, t: float) -> tuple[float, float]:
    m = validate_mesh(*shapes.icosphere(sub))
    z = m.vertices[:, 2]
    exact = np.tanh(t + np.arctanh(np.clip(z, -1 + 1e-15, 1 - 1e-15)))
    val, unfinished = fc.flow_trace(m, dec.gradient(m, z), z, t)
    assert unfinished == 0
    w = dec.vertex_areas(m)
    return (float(np.sqrt((w * (val - exact) ** 2).sum() / (w * exact ** 2).sum())),
            float(np.abs(val - exact).max()))


@pytest.mark.parametrize("t", [0.5, 1.0, 2.0, 3.0])
def test_flow_trace_sphere_closed_form(t) -> None:
    """z ∘ Φ^t = tanh(t + atanh z) for V = ∇z on the unit sphere (2.5k vertices): within 1% in
    relative L2 (measured 0.15-0.32%; the spectral default was 3.7% off at t = 2 and 13% at 3)
    and 0.1 pointwise (the poles, where the lines converge, carry the largest error)."""
    rel, worst = _sphere_grad_z_error(4, t)
    assert rel < 0.01 and worst < 0.1, (rel, worst)


def test_flow_trace_converges_under_refinement() -> None:
    """The error falls at least 2x per subdivision (h halves; measured about 3x)."""
    errs = [_sphere_grad_z_error(s, 2.0)[0] for s in (3, 4, 5)]
    assert errs[1] < errs[0] / 2 and errs[2] < errs[1] / 2, errs


def test_flow_trace_rotation_moves_values_by_the_angle(sphere4) -> None:
    """Under the rotation about z for angle θ, f ∘ Φ^θ(p) = f(R_θ p): x goes to x cos θ - y sin θ."""
    from .conftest import rotation_field

    x, y = sphere4.vertices[:, 0], sphere4.vertices[:, 1]
    V = rotation_field(sphere4, [0.0, 0.0, 1.0])
    for theta in (np.pi / 2, np.pi):
        val, _ = fc.flow_trace(sphere4, V, x, theta)
        exact = x * np.cos(theta) - y * np.sin(theta)
        assert np.sqrt(np.mean((val - exact) ** 2)) < 0.02
    back, _ = fc.flow_trace(sphere4, V, x, -np.pi / 2)  # backwards: +y
    assert np.sqrt(np.mean((back - y) ** 2)) < 0.02


#: the shipped models (no ../shared needed), then the shared meshes that are not among them
#: (the shipped camels, cat and lion are those OFF files; the bunny is decimated from its own)
SHIPPED_SOURCES = ("camel-gallop-01.off", "camel-gallop-03.off", "cat-00.off", "lion-00.off")
SHARED_NAMES = sorted(p.name for p in SHARED_MESHES.glob("*") if p.suffix in (".obj", ".off")
                      and p.name not in SHIPPED_SOURCES) if SHARED_MESHES.is_dir() else []


def _real_names() -> list[str]:
    from fvfviz.datasets import MODELS

    return [f"model:{n}" for n in MODELS] + SHARED_NAMES


def _real_mesh(name: str):
    """A shipped model (``model:<name>``) or a shared mesh file, as PyVista reads it."""
    if name.startswith("model:"):
        from fvfviz import datasets

        return datasets.model(name.removeprefix("model:"))
    return read_mesh(SHARED_MESHES / name)


@pytest.mark.parametrize("name", _real_names())
def test_flow_stays_in_range_on_real_meshes(name) -> None:
    """A flow only moves values. The tangent part of a constant direction (not Killing: sinks and
    sources everywhere), f = x, t up to 3 times the shape's size: the default flow stays inside
    [min f, max f] to round-off (the spectral and hat exponentials left it by 4% to 1e8 of its
    width on cat-00), and a second run is bitwise identical."""
    mesh = _real_mesh(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _bridge.MeshFixWarning)
        try:
            br = _bridge.bridge(mesh)
        except ValueError:
            br = _bridge.bridge(mesh.fvf_repair())
    m = br.tri
    size = float(np.abs(m.vertices - m.vertices.mean(0)).max())
    V = dec.tangent_part(m, np.tile([1.0, 0.3, 0.2], (m.n_faces, 1)))[0]
    f = m.vertices[:, 0]
    ts = [0.01 * size, 0.1 * size, size, 3 * size]
    vals, unfinished = fc.flow_trace(m, V, f, ts)
    assert unfinished == 0
    width = np.ptp(f)
    assert vals.max() <= f.max() + 1e-12 * width and vals.min() >= f.min() - 1e-12 * width
    assert np.ptp(vals[-1]) < width  # values moved (towards the sinks)
    again, _ = fc.flow_trace(m, V, f, ts)
    assert np.array_equal(vals, again)


def test_flow_filter_warns_for_unstable_exponentials() -> None:
    """The filter's default stays in range silently; the spectral exponential of a non-Killing
    field on a bumpy mesh leaves it and warns; times are validated."""
    import pyvista as pv

    import fvfviz

    v, f = shapes.icosphere(4)
    rng = np.random.default_rng(3)
    v = v * (1 + 0.15 * rng.random(len(v)))[:, None]
    s = pv.PolyData.from_regular_faces(v, f)
    s.cell_data["v"] = dec.tangent_part(_bridge.bridge(s).tri,
                                        np.tile([1.0, 0.3, 0.2], (s.n_cells, 1)))[0]
    s.point_data["x"] = s.points[:, 0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = s.fvf_flow("x", 2.0, field="v")
    assert np.ptp(out["fvf_flow"]) <= np.ptp(s["x"]) + 1e-12
    with pytest.warns(fvfviz.FlowAccuracyWarning, match="leaves the range"):
        s.fvf_flow("x", 5.0, field="v", method="spectral")
    with pytest.raises(ValueError, match="too large for the hat-basis"):
        s.fvf_flow("x", 1e9, field="v", method="hat")
    for bad, exc in ((True, TypeError), ("1.0", TypeError), ([1.0, "2"], TypeError),
                     (np.nan, ValueError), ([], ValueError)):
        with pytest.raises(exc):
            s.fvf_flow("x", bad, field="v")


# --------------------------------------------------------------------------------------------
# Singularities (Fig. 7)

from fvfviz.core.singularities import singularities  # noqa: E402


def _index_at(mesh, res, point) -> int:
    return int(res.index[int(np.argmin(np.linalg.norm(mesh.vertices - point, axis=1)))])


def test_index_of_known_fields_on_the_sphere(sphere4) -> None:
    """∇z: +1 at both poles (a source and a sink) and nowhere else; the rotation about z: +1 at
    both poles (vortices); ∇(x² - y²): saddles (-1) at the poles, +1 at the four extrema on the
    equator. -V and N × V have the same indices."""
    m = sphere4
    x, y, z = m.vertices.T
    poles = [(0, 0, 1), (0, 0, -1)]
    cases = {
        "grad z": (dec.gradient(m, z), {p: 1 for p in poles}),
        "rotation": (np.cross([0.0, 0, 1], m.vertices[m.faces].mean(1)), {p: 1 for p in poles}),
        "saddles": (dec.gradient(m, x * x - y * y),
                    {**{p: -1 for p in poles},
                     **{p: 1 for p in [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)]}}),
    }
    n = dec.face_normals(m)
    for name, (V, expected) in cases.items():
        V = dec.tangent_part(m, V)[0]
        for W in (V, -V, np.cross(n, V)):
            res = singularities(m, W)
            assert res.total == 2, name
            assert len(res.vertices) == len(expected), (name, res.vertices)
            for p, k in expected.items():
                assert _index_at(m, res, np.array(p, float)) == k, (name, p)


def test_index_of_a_planar_saddle_and_source(disk_mesh) -> None:
    """On a flat square: (x, -y) about the centre has index -1, (x, y) +1; the boundary has no
    index."""
    c = disk_mesh.vertices[disk_mesh.faces].mean(axis=1) - [0.5, 0.5, 0.0]
    centre = np.array([0.5, 0.5, 0.0])
    for sgn, k in ((-1.0, -1), (1.0, 1)):
        V = np.stack([c[:, 0], sgn * c[:, 1], np.zeros(len(c))], 1)
        res = singularities(disk_mesh, V)
        assert _index_at(disk_mesh, res, centre) == k
        assert res.vertices.size == 1
        assert not res.interior[np.unique(disk_mesh.edges[disk_mesh.boundary_edges])].any()


@pytest.mark.parametrize("name", _real_names())
def test_poincare_hopf_on_real_meshes(name) -> None:
    """Indices sum to the Euler characteristic on every closed shared mesh, for a random field
    and for the gradient of a coordinate; on meshes with boundary every boundary vertex is
    excluded."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _bridge.MeshFixWarning)
        mesh = _real_mesh(name)
        try:
            br = _bridge.bridge(mesh)
        except ValueError:
            br = _bridge.bridge(mesh.fvf_repair())
    m = br.tri
    rng = np.random.default_rng(0)
    for V in (rng.standard_normal((m.n_faces, 3)), dec.gradient(m, m.vertices[:, 1])):
        res = singularities(m, dec.tangent_part(m, V)[0])
        if m.boundary_edges.size == 0:
            assert res.total == m.euler_characteristic
        else:
            assert not res.interior[np.unique(m.edges[m.boundary_edges])].any()


def test_design_prescribes_singularities_of_stated_index() -> None:
    """Fig. 7's spheroid, four points: every combination's prescribed index is the index inside
    a disk around the point (radius 1.5x the imposed winding circle), and the total is 2. Zeros
    alone give winding 0 there (the issue's failure), so the test fails without the winding."""
    from fvfviz import datasets

    ell = datasets.ellipsoid(1.0, 0.7)
    pts = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]], float)

    def disk_sums(out, radius):
        s = out.fvf_singularities("design")
        d = np.linalg.norm(s.points[:, None, :] - pts[None], axis=2)
        return [int(s["singularity_index"][d[:, k] < radius].sum()) for k in range(4)], \
            int(s.field_data["singularity_index_total"][0])

    kw = {"n_functions": 80, "n_basis_fields": 80}
    from fvfviz.filters import default_cache

    space = default_cache.get(_bridge.bridge(ell).tri, n_functions=80, n_basis_fields=80,
                              basis="gradient")
    radius = 1.5 * fc.default_singularity_radius(space)
    for kinds in (("source", "sink", "vortex", "saddle"), ("source", "source", "saddle", "saddle"),
                  ("vortex", "clockwise vortex", "sink", "sink")):
        out = ell.fvf_design(singularities=list(zip(list(pts), kinds, strict=True)), **kw)
        sums, total = disk_sums(out, radius)
        assert sums == [1 if k != "saddle" else -1 for k in kinds], (kinds, sums)
        assert total == 2
    zeros_only = ell.fvf_design(zeros=list(pts), killing=0.05, **kw)
    assert disk_sums(zeros_only, radius)[0] != [1, 1, 1, -1]
    with pytest.raises(ValueError, match="singularity kind must be one of"):
        ell.fvf_design(singularities=[(pts[0], "spiral")], **kw)


# --------------------------------------------------------------------------------------------
# AKVF quality signals and small cases


def _poly(v, f):
    import pyvista as pv

    return pv.PolyData.from_regular_faces(np.asarray(v, float), np.asarray(f))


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


def _ascending(r) -> bool:
    """Residuals ascend, up to ties (equal to AKVF_DEGENERATE_RTOL), which come in the canonical
    order of their span's basis."""
    from fvfviz.core.algebra import AKVF_DEGENERATE_RTOL

    return bool(np.all(np.diff(r) >= -AKVF_DEGENERATE_RTOL * np.asarray(r)[1:]))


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


def fvfviz_core_cache():
    from fvfviz.filters import default_cache

    return default_cache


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


@pytest.mark.parametrize("call, exc, match", [
    (lambda s: s.fvf_design(directions=[(0, [1.0, 0, 0])], direction_weight=np.nan), ValueError,
     "direction_weight must be finite"),
    (lambda s: s.fvf_design(killing=-1.0), ValueError, "killing must be >= 0"),
    (lambda s: s.fvf_design(killing=np.nan), ValueError, "killing must be finite"),
    (lambda s: s.fvf_design(killing="1"), TypeError, "killing must be a real number"),
    (lambda s: s.fvf_design(directions=[(0, s.cell_normals[0])]), ValueError,
     "along the face's normal"),
    (lambda s: s.fvf_self_map(rotation_axis=[0, 0, 0]), ValueError, "rotation_axis is the zero"),
    (lambda s: s.fvf_self_map(reflection_normal=[0, 0, 0]), ValueError,
     "reflection_normal is the zero"),
    (lambda s: s.fvf_self_map(rotation_axis=[0, 0, 1], angle=np.inf), ValueError, "angle must be"),
    (lambda s: s.fvf_self_map(reflection_normal=[0, 0, 1], center=[0, np.nan, 0]), ValueError,
     "center must be finite"),
])
def test_design_and_self_map_bad_input(call, exc, match) -> None:
    s = _poly(*shapes.icosphere(2))
    with pytest.raises(exc, match=match):
        call(s)


# --------------------------------------------------------------------------------------------
# Reliability: scale invariance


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


def test_flow_auto_picks_spectral_only_where_it_is_right() -> None:
    """The default flow: a rotation of the sphere (Killing) with a smooth f uses the spectral
    exponential (exact, cost independent of t); ∇z (not Killing) uses the characteristics; an
    indicator f under the rotation would ring beyond the range with the spectral exponential
    (Gibbs), so it falls back to the characteristics and stays in range."""
    s = _poly(*shapes.icosphere(4))
    m = _bridge.bridge(s).tri
    s.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], s.cell_centers().points)
    s.cell_data["grad z"] = dec.gradient(m, m.vertices[:, 2])
    x = s.points[:, 0]
    rot = s.fvf_flow(x, np.pi / 2, field="rot")
    assert rot.field_data["fvf_flow_method"][0] == "spectral"
    assert np.sqrt(np.mean((rot["fvf_flow"] + s.points[:, 1]) ** 2)) < 0.01
    assert s.fvf_flow(x, 1.0, field="grad z").field_data["fvf_flow_method"][0] == "trace"
    ind = (x > 0.3).astype(float)
    out = s.fvf_flow(ind, 1.0, field="rot")
    assert out.field_data["fvf_flow_method"][0] == "trace"
    assert out["fvf_flow"].min() >= -1e-12 and out["fvf_flow"].max() <= 1.0 + 1e-12


# --------------------------------------------------------------------------------------------
# Lossless fixes inside the filters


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


def test_flow_of_a_huge_field_is_the_rescaled_flow() -> None:
    """V x 1e300 for time t x 1e-300 is the flow of V for t (it overflowed to NaN); an overflowing
    product t |V| is refused."""
    s = _poly(*shapes.icosphere(3))
    s.cell_data["r"] = np.cross([0.0, 0.0, 1.0], s.cell_centers().points)
    x = s.points[:, 0]
    for method in ("trace", "spectral"):
        ref = s.fvf_flow(x, 1.0, field="r", method=method)["fvf_flow"]
        big = s.fvf_flow(x, 1e-300, field=np.asarray(s["r"]) * 1e300, method=method)["fvf_flow"]
        assert np.allclose(big, ref, atol=1e-12)
    with pytest.raises(ValueError, match="overflows"):
        s.fvf_flow(x, 1e300, field=np.asarray(s["r"]) * 1e300)


def _two_pieces(v1, f1, v2, f2, offset):
    return _poly(np.vstack([v1, v2 + offset]), np.vstack([f1, f2 + len(v1)]))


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


# --------------------------------------------------------------------------------------------
# Reliability: connectivity, strips, the user's own numbering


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


def test_streamlines_of_a_field_on_a_small_piece() -> None:
    """A field that lives on a small piece (zero elsewhere): the default time follows the speed
    where the field is (it reached 1e17 with the median over all faces) and the seeds go there,
    so lines are drawn."""
    v, f = shapes.icosphere(3)
    mesh = _two_pieces(v, f, 0.1 * v, f, [3.0, 0.0, 0.0])
    c = np.asarray(mesh.cell_centers().points)
    V = np.where((c[:, 0] > 2)[:, None], np.cross([0.0, 0.0, 1.0], c - [3.0, 0, 0]), 1e-18)
    mesh.cell_data["v"] = dec.tangent_part(_bridge.bridge(mesh).tri, V)[0]
    lines = mesh.fvf_streamlines("v", n_seeds=20)
    assert lines.n_lines > 10
    assert lines.field_data["time"][0] < 100
    assert (lines.points[:, 0] > 2).all()


def test_cache_computes_a_key_once_under_threads() -> None:
    """Two threads asking for the same space: it is computed once (the other thread waits),
    and both get the same object (the cache had no per-key lock: both computed it)."""
    import threading

    from fvfviz.core.cache import SpaceCache

    cache = SpaceCache()
    m = validate_mesh(*shapes.icosphere(3))
    got: list[object] = []

    def ask() -> None:
        got.append(cache.get(m, n_functions=40, n_basis_fields=40, basis="gradient"))

    threads = [threading.Thread(target=ask) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert got[0] is got[1]
    assert cache.builds == 2  # one LB basis and one space


def test_streamlines_are_bounded_for_very_long_times() -> None:
    """A rotation for time 1e4: lines stop at the crossing bound with a warning instead of
    running for minutes."""
    s = _poly(*shapes.icosphere(3))
    s.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], s.cell_centers().points)
    with pytest.warns(UserWarning, match="stopped after 2000 face crossings"):
        lines = s.fvf_streamlines("rot", n_seeds=5, time=1e4)
    assert lines.n_lines == 10 and lines.n_points <= 10 * 2001
