"""Field design against truths computed in the test itself (issue 28, parts 2 and 3): prescribed
singularities checked by an independent winding number, the zero-field refusal of
:func:`~fvfviz.core.singularities.singularities`, and the signed energies of the Killing
baseline."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from fvfviz import _bridge
from fvfviz import core as fc
from fvfviz.core import (
    FVFSpace,
    IndefiniteEnergyWarning,
    TriMesh,
    VanishingFieldWarning,
    dec,
    default_singularity_radius,
    design,
    killing_baseline,
    shapes,
    validate_mesh,
)
from fvfviz.core.singularities import singularities, singularity_directions, singularity_ring
from fvfviz.io import read_mesh
from tests._winding import (
    AXES,
    KINDS8,
    _check_kind,
    _far_from_boundary,
    _nearest,
    _score,
    _spread_vertices,
    smoothest_field,
)
from tests.conftest import real_mesh, real_mesh_names

# --------------------------------------------------------------------------------------------
# Part 3: the Ben-Chen baseline reports what it computed


def _shipped(name: str) -> TriMesh:
    pytest.importorskip("pyvista")
    from fvfviz import core_mesh, datasets

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return core_mesh(datasets.model(name)).tri


def test_killing_baseline_reports_the_signed_energy() -> None:
    """On the cat the discrete Killing energy is indefinite: the smallest Rayleigh quotient is
    negative (about -29) and is reported as such, with the warning naming it (the clamp made it
    exactly 0). On a torus the rotation about the axis has a small positive energy, far below
    the next field's."""
    cat = _shipped("cat-00")
    with pytest.warns(IndefiniteEnergyWarning, match="smallest eigenvalue -"):
        _, e = killing_baseline(cat, 2)
    assert e[0] < -1.0 and e[0] < e[1]
    torus = validate_mesh(*shapes.torus(48, 24))
    F, e = killing_baseline(torus, 2)
    assert 0 < e[0] < 0.01 * e[1]
    rot = dec.tangent_part(torus, np.cross([0.0, 0, 1], torus.vertices[torus.faces].mean(1)))[0]
    a = dec.face_areas(torus)
    cos = abs(np.sum(a[:, None] * F[0] * rot)) / math.sqrt(np.sum(a[:, None] * rot * rot))
    assert cos > 0.99  # the unit-L2 field is the rotation


# --------------------------------------------------------------------------------------------
# singularities() of zero and near-zero fields


def test_singularities_refuse_a_zero_field_and_mark_vanishing_faces() -> None:
    """A zero field has no index anywhere (it gave 642 singular points): ValueError. A field
    that vanishes on some faces: those faces' vertices have no index (0, not defined), with a
    warning; the threshold is relative, so a field scaled by 1e-100 has the same indices."""
    m = validate_mesh(*shapes.icosphere(3))
    with pytest.raises(ValueError, match="zero on every face"):
        singularities(m, np.zeros((m.n_faces, 3)))
    with pytest.raises(ValueError, match="NaN or inf"):
        singularities(m, np.full((m.n_faces, 3), np.nan))
    rot = dec.tangent_part(m, np.cross([0.0, 0, 1], m.vertices[m.faces].mean(1)))[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error", VanishingFieldWarning)
        ref = singularities(m, rot)
        tiny = singularities(m, 1e-100 * rot)
    assert np.array_equal(ref.index, tiny.index) and ref.vertices.size == 2
    c = m.vertices[m.faces].mean(1)
    cut = rot * (c[:, 0] > 0.3)[:, None]  # zero on most faces
    with pytest.warns(VanishingFieldWarning, match="undefined"):
        res = singularities(m, cut)
    touching = np.unique(m.faces[c[:, 0] <= 0.3])
    assert res.defined is not None and not res.defined[touching].any()
    assert res.defined.sum() == m.n_vertices - touching.size
    assert (res.index[touching] == 0).all()
    assert res.vertices.size == 0


# --------------------------------------------------------------------------------------------
# The ring on which a singularity's winding is imposed: geodesic, so it works at thin parts


def test_singularity_ring_is_geodesic_and_works_at_thin_parts() -> None:
    """On the cat, the default radius raised "no faces at distance ..." at vertex 7190 (a thin
    part) and at others; the geodesic circle exists at every sampled vertex, its faces are
    those it crosses (one vertex nearer, one farther than the radius) and never across a leg
    (their Euclidean distance is at most the geodesic one)."""
    cat = _shipped("cat-00")
    S = FVFSpace.build(cat, n_functions=60, n_basis_fields=60)
    R = default_singularity_radius(S)
    rng = np.random.default_rng(0)
    for v in [7190, *rng.choice(cat.n_vertices, 30, replace=False).tolist()]:
        band, dist, rad = singularity_ring(cat, int(v), R)
        assert band.size >= 3 and 1.5 * cat.mean_edge_length <= rad <= R + 1e-12
        fd = dist[cat.faces[band]]
        assert np.all(fd.min(axis=1) <= rad) and np.all(fd.max(axis=1) > rad)
        eu = np.linalg.norm(cat.vertices[cat.faces[band]] - cat.vertices[v], axis=2)
        assert np.all(eu <= fd + 1e-9)
        dirs = singularity_directions(cat, int(v), "sink", radius=R)
        assert len(dirs) >= 4


# --------------------------------------------------------------------------------------------
# Part 2: prescribed singularities are there, with their index and kind, at the asked vertex


@pytest.fixture(scope="module")
def ellipsoid_space() -> FVFSpace:
    return FVFSpace.build(validate_mesh(*shapes.ellipsoid(1.0, 0.7)), n_functions=80,
                          n_basis_fields=80)


@pytest.fixture(scope="module")
def torus_space() -> FVFSpace:
    return FVFSpace.build(validate_mesh(*shapes.torus(48, 24)), n_functions=80,
                          n_basis_fields=80)


@pytest.mark.parametrize("kinds", [("source", "sink"), ("vortex", "clockwise vortex"),
                                   ("sink", "source")])
def test_two_singularities_summing_to_chi_are_the_only_ones(ellipsoid_space, kinds) -> None:
    """On a spheroid (χ = 2) a source and a sink (or two vortices) at opposite points: each has
    its index and sense at its vertex, and they are the field's only singular points. The old
    design (minimum-norm least squares) had more, and swapping source and sink must swap the
    radial cosines' signs (a sign error in the model would not)."""
    m = ellipsoid_space.mesh
    sings = [(_nearest(m, p), k) for p, k in zip(AXES[:2], kinds, strict=True)]
    a, _ = design(ellipsoid_space, singularities=sings)
    V = ellipsoid_space.field(a)
    for v, kind in sings:
        _check_kind(m, V, v, kind)
    res = singularities(m, V)
    assert sorted(res.vertices.tolist()) == sorted(v for v, _ in sings)
    assert res.total == 2


@pytest.mark.parametrize("kinds", [("source", "sink", "vortex", "saddle"),
                                   ("source", "source", "saddle", "saddle"),
                                   ("vortex", "clockwise vortex", "sink", "sink")])
def test_four_singularities_on_a_spheroid(ellipsoid_space, kinds) -> None:
    """Fig. 7's spheroid: every prescribed kind at its vertex (core index, independent winding
    on rings 1-3, sense), and at most 2 × 4 + 4 singular points in all."""
    m = ellipsoid_space.mesh
    sings = [(_nearest(m, p), k) for p, k in zip(AXES, kinds, strict=True)]
    a, _ = design(ellipsoid_space, singularities=sings)
    V = ellipsoid_space.field(a)
    for v, kind in sings:
        _check_kind(m, V, v, kind)
    res = singularities(m, V)
    assert res.total == 2 and res.vertices.size <= 2 * len(sings) + 4


@pytest.mark.parametrize("kinds", [("source", "saddle"), ("vortex", "saddle"),
                                   ("source", "saddle", "sink", "saddle")])
def test_singularities_on_a_torus(torus_space, kinds) -> None:
    """Torus (χ = 0): sources, sinks and vortices balanced by saddles, each at its vertex on the
    outer equator, at most 2 × prescribed + 4 singular points."""
    m = torus_space.mesh
    pts = [(1.4, 0, 0), (-1.4, 0, 0), (0, 1.4, 0), (0, -1.4, 0)]
    sings = [(_nearest(m, p), k) for p, k in zip(pts, kinds, strict=False)]
    a, _ = design(torus_space, singularities=sings)
    V = torus_space.field(a)
    for v, kind in sings:
        _check_kind(m, V, v, kind)
    res = singularities(m, V)
    assert res.total == 0 and res.vertices.size <= 2 * len(sings) + 4


# --------------------------------------------------------------------------------------------
# A peer to measure against (tests._winding.smoothest_field): the smoothest per-face field of
# the face-based connection Laplacian, with the same constraints as the basis design.


@pytest.fixture(scope="module")
def spot_space() -> FVFSpace:
    return FVFSpace.build(_shipped("spot"), n_functions=100, n_basis_fields=100)


def test_the_truths_hold_for_a_smoothest_field_peer_on_a_scan(spot_space) -> None:
    """The checks are attainable on a real mesh: the peer's face-based smoothest field puts all
    8 prescribed singularities (random interior vertices of the shipped cow) at their vertices
    with their sense, and at most 2 × 8 + 4 singular points (16 measured)."""
    m = spot_space.mesh
    sings = list(zip(_spread_vertices(m, 8), KINDS8, strict=True))
    score = _score(m, smoothest_field(m, sings, default_singularity_radius(spot_space)), sings)
    assert score["at_vertex"] == 8 and score["sense"] == 8 and score["n_singular"] <= 20, score


def test_design_on_a_scan_against_the_peer(spot_space) -> None:
    """The shipped cow, a source and a sink at random vertices: the design's field has both
    senses right and at most 2 × 2 + 4 singular points (6 measured; the peer 8; the old
    minimum-norm design 63, with neither sense right). Eight mixed ones: every sense right and
    at least 7 of 8 at their vertex (the peer 8; the old design 8 of 8 here but 38 singular
    points, this one 22)."""
    m = spot_space.mesh
    R = default_singularity_radius(spot_space)
    sings = list(zip(_spread_vertices(m, 2), ["source", "sink"], strict=True))
    a, _ = design(spot_space, singularities=sings)
    ours, peer = _score(m, spot_space.field(a), sings), _score(m, smoothest_field(m, sings, R), sings)
    assert ours["sense"] == 2 and ours["n_singular"] <= 8, (ours, peer)
    sings = list(zip(_spread_vertices(m, 8), KINDS8, strict=True))
    a, _ = design(spot_space, singularities=sings)
    ours = _score(m, spot_space.field(a), sings)
    assert ours["sense"] == 8 and ours["at_vertex"] >= 7 and ours["n_singular"] <= 30, ours


@pytest.mark.xfail(strict=True, reason="method='basis' (the paper's least squares in a 100-field "
                   "basis) does not meet issue 28.2 (the default, method='connection', does: "
                   "test_every_prescribed_singularity_is_there_on_every_real_mesh): on the cat "
                   "4 of 8 prescribed singularities are at their vertex (the peer's face-based "
                   "smoothest field: 7 of 8), 24 singular points for a limit of 20")
def test_every_prescribed_singularity_is_at_its_vertex_on_the_cat() -> None:
    """The issue's requirement on a scan with thin parts (vertex 7190 is on one): all 8 at
    their vertex with their sense, at most 2 × 8 + 4 singular points."""
    cat = _shipped("cat-00")
    S = FVFSpace.build(cat, n_functions=100, n_basis_fields=100)
    sings = list(zip(_spread_vertices(cat, 8), KINDS8, strict=True))
    assert 7190 in [v for v, _ in sings]
    a, _ = design(S, singularities=sings)
    score = _score(cat, S.field(a), sings)
    assert score["at_vertex"] == 8 and score["sense"] == 8 and score["n_singular"] <= 20, score


def _shared_names() -> list[str]:
    from tests.conftest import SHARED_MESHES

    if not SHARED_MESHES.is_dir():
        return []
    return sorted(p.name for p in SHARED_MESHES.glob("*") if p.suffix in (".obj", ".off"))


def _shared(name: str) -> TriMesh:
    pytest.importorskip("pyvista")
    from fvfviz import core_mesh
    from tests.conftest import SHARED_MESHES

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pm = read_mesh(SHARED_MESHES / name)
        try:
            return core_mesh(pm).tri
        except ValueError:
            return core_mesh(pm.fvf_repair()).tri


@pytest.mark.parametrize("name", ["model:bunny", "model:cat-00", "model:lion-00",
                                  "model:camel-gallop-01", "model:spot", *_shared_names()])
def test_default_radius_works_on_every_mesh(name) -> None:
    """With the default radius of a small basis (20 fields: a large radius), a singularity can
    be prescribed at any sampled interior vertex of every shipped and shared mesh (the old
    Euclidean ball raised "no faces at distance ..." on the cat and the lion), on a circle that
    stays on the surface."""
    mesh = _shipped(name[6:]) if name.startswith("model:") else _shared(name)
    S = FVFSpace.build(mesh, n_functions=20, n_basis_fields=20)
    R = default_singularity_radius(S)
    interior = np.ones(mesh.n_vertices, dtype=bool)
    if mesh.boundary_edges.size:
        interior[np.unique(mesh.edges[mesh.boundary_edges])] = False
    rng = np.random.default_rng(1)
    for v in rng.choice(np.flatnonzero(interior), 15, replace=False):
        band, dist, _ = singularity_ring(mesh, int(v), R)
        eu = np.linalg.norm(mesh.vertices[mesh.faces[band]] - mesh.vertices[v], axis=2)
        assert np.all(eu <= dist[mesh.faces[band]] + 1e-9)
        assert len(singularity_directions(mesh, int(v), "saddle", radius=R)) >= 3


def _poly(v, f):
    import pyvista as pv

    return pv.PolyData.from_regular_faces(np.asarray(v, float), np.asarray(f))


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
        for method in ("basis", "connection"):
            out = ell.fvf_design(singularities=list(zip(list(pts), kinds, strict=True)),
                                 method=method, **kw)
            assert out.field_data["design_method"][0] == method
            sums, total = disk_sums(out, radius)
            assert sums == [1 if k != "saddle" else -1 for k in kinds], (kinds, method, sums)
            assert total == 2
        # the connection's: exactly at the points (and the forced ones, reported)
        s = out.fvf_singularities("design")
        at = np.flatnonzero(s["singularity_index"])
        want = sorted(int(np.argmin(np.linalg.norm(ell.points - p, axis=1))) for p in pts)
        assert sorted(set(at) - set(out.field_data["design_forced_points"])) == want
    assert ell.fvf_design(singularities=[(pts[0], "source")], **kw).field_data[
        "design_method"][0] == "connection"
    assert ell.fvf_design(singularities=[(pts[0], "source")], killing=0.1, **kw).field_data[
        "design_method"][0] == "basis"
    with pytest.raises(ValueError, match="killing need method='basis'"):
        ell.fvf_design(singularities=[(pts[0], "source")], killing=0.1, method="connection")
    zeros_only = ell.fvf_design(zeros=list(pts), killing=0.05, **kw)
    assert disk_sums(zeros_only, radius)[0] != [1, 1, 1, -1]
    with pytest.raises(ValueError, match="singularity kind must be one of"):
        ell.fvf_design(singularities=[(pts[0], "spiral")], **kw)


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
# The connection method (core.connection) on every real mesh (its truths on synthetic shapes:
# tests/test_connection.py)


@pytest.mark.parametrize("name", real_mesh_names())
def test_every_prescribed_singularity_is_there_on_every_real_mesh(name) -> None:
    """Issue 28.2 on every shipped and shared mesh: 8 prescribed ±1 singularities (sources,
    sinks, vortices, saddles) at random interior vertices, the thin parts included (the cat's
    vertex 7190 is on one; on the two meshes of < 1000 vertices the 6 or 7 that fit 7 rings
    apart): each has its index at its vertex (core, and the independent
    winding on rings 1-3) and its sense; the singular vertices are exactly the prescribed and
    the forced ones, at most 2 × 8 + 4 in all (10 measured on closed meshes: χ = 2 and the 8
    sum to 0; 8 on meshes with boundary). The old basis design: 2-6 of 8 and 24-54."""
    pm = real_mesh(name)
    from fvfviz import core_mesh

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            mesh = core_mesh(pm).tri
        except ValueError:
            mesh = core_mesh(pm.fvf_repair()).tri
    sings = list(zip(_far_from_boundary(mesh, 8), KINDS8, strict=False))
    assert len(sings) >= 6 if mesh.n_vertices < 1000 else len(sings) == 8
    if name == "model:cat-00":
        assert 7190 in [v for v, _ in sings]
    out = fc.connection_design(mesh, singularities=sings)
    score = _score(mesh, out.field, sings)
    n = len(sings)
    assert score["at_vertex"] == n and score["sense"] == n, score
    assert score["n_singular"] <= 2 * n + 4, score
    res = singularities(mesh, out.field)
    assert sorted(res.vertices.tolist()) == sorted([v for v, _ in sings] + out.forced.tolist())
