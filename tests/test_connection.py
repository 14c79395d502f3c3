"""The connection method of design (:mod:`fvfviz.core.connection`) against truths that do not
depend on it: the holonomy identity it rests on, closed forms on a spheroid (the meridian and
rotation fields), exact singularity sets checked by an independent winding number
(:mod:`tests._winding`) on a spheroid, a torus and a torus with a hole, and prescribed
directions. numpy and scipy only (core-only runs include it); the real meshes are in
``tests/test_design.py``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fvfviz import core as fc
from fvfviz.core import TriMesh, dec, shapes, validate_mesh
from fvfviz.core.singularities import singularities

from ._winding import AXES, _check_kind, _nearest, winding


def test_winding_checker_on_known_fields() -> None:
    """The checker itself: ∇z on a sphere winds +1 at the north pole pointing away (radial
    cosine ≈ -1 there: z decreases away from the pole, so -∇z is the source), the rotation
    about z is tangential, ∇(x² - y²) winds -1 at the pole."""
    m = validate_mesh(*shapes.icosphere(4))
    top = int(np.argmax(m.vertices[:, 2]))
    x, y, z = m.vertices.T
    grad_z = dec.tangent_part(m, dec.gradient(m, z))[0]
    for k in (1, 2, 3):
        w, rad, _ = winding(m, -grad_z, top, k)
        assert round(w) == 1 and rad > 0.9
        w, rad, _ = winding(m, grad_z, top, k)
        assert round(w) == 1 and rad < -0.9
        rot = np.cross([0.0, 0, 1], m.vertices[m.faces].mean(1))
        w, rad, tan = winding(m, dec.tangent_part(m, rot)[0], top, k)
        assert round(w) == 1 and abs(rad) < 0.1 and tan > 0.9
        w, _, _ = winding(m, dec.gradient(m, x * x - y * y), top, k)
        assert round(w) == -1


def test_transport_angles_close_up_to_the_angle_defect(bumpy_mesh) -> None:
    """The identity the method rests on: around every interior vertex the Levi-Civita
    transport angles (unfolding) sum to the angle defect modulo 2π (holonomy = enclosed
    curvature), to round-off (1e-12 rad: sums of ~6 arctangents). With the opposite sign
    convention the residual would be 2 K_v (up to 0.1 rad on this bumpy sphere)."""
    from fvfviz.core.connection import _dual, _vertex_loops

    d = _dual(bumpy_mesh)
    loops = _vertex_loops(bumpy_mesh, d) @ d.rho
    K = dec.angle_defects(bumpy_mesh)
    assert np.abs((loops - K + math.pi) % (2 * math.pi) - math.pi).max() < 1e-12
    assert np.abs((loops + K + math.pi) % (2 * math.pi) - math.pi).max() > 0.05


@pytest.fixture(scope="module")
def spheroid() -> TriMesh:
    return validate_mesh(*shapes.ellipsoid(1.0, 0.7, nu=64, nz=33))


def _meridian_cosines(mesh: TriMesh, V: np.ndarray, W: np.ndarray) -> np.ndarray:
    """|cos| of V against W on the faces with |z| < 0.5 (away from the poles)."""
    z = mesh.vertices[mesh.faces].mean(axis=1)[:, 2]
    sel = np.abs(z) < 0.5
    return np.einsum("ij,ij->i", V[sel], W[sel]) / (np.linalg.norm(V[sel], axis=1)
                                                    * np.linalg.norm(W[sel], axis=1))


def test_source_and_sink_at_the_poles_give_the_meridian_field(spheroid) -> None:
    """Closed form: on a spheroid, a source at the north pole and a sink at the south one give
    the meridian field -∇z (the smoothest field with those singularities, by the rotational
    symmetry); a ccw vortex at the north pole and a clockwise one at the south (seen from
    outside) the rotation about z. Cosines > 0.99 on every face with |z| < 0.5 (the mesh's
    faces are not exactly symmetric); swapping source and sink flips the sign."""
    m = spheroid
    north, south = int(np.argmax(m.vertices[:, 2])), int(np.argmin(m.vertices[:, 2]))
    grad = dec.tangent_part(m, dec.gradient(m, m.vertices[:, 2]))[0]
    rot = dec.tangent_part(m, np.cross([0.0, 0, 1], m.vertices[m.faces].mean(axis=1)))[0]
    out = fc.connection_design(m, singularities=[(north, "source"), (south, "sink")])
    assert _meridian_cosines(m, out.field, -grad).min() > 0.99
    assert out.forced.size == 0
    assert sorted(singularities(m, out.field).vertices.tolist()) == sorted([north, south])
    out = fc.connection_design(m, singularities=[(north, "sink"), (south, "source")])
    assert _meridian_cosines(m, out.field, grad).min() > 0.99
    out = fc.connection_design(m, singularities=[(north, "vortex"), (south, "clockwise vortex")])
    assert _meridian_cosines(m, out.field, rot).min() > 0.99


@pytest.mark.parametrize("kinds", [("source", "sink", "vortex", "saddle"),
                                   ("source", "source", "saddle", "saddle"),
                                   ("vortex", "clockwise vortex", "sink", "sink"),
                                   ("saddle", "saddle", "saddle", "saddle")])
def test_connection_has_exactly_the_prescribed_singularities(spheroid, kinds) -> None:
    """Four singularities on the equator: each has its index, kind and sense (core index,
    independent winding on rings 1-3), and the only other singular vertices are the forced
    ones (χ = 2 minus the prescribed sum, each ±1): 0, 2, 0 and 6 of them."""
    m = spheroid
    sings = [(_nearest(m, p), k) for p, k in zip(AXES, kinds, strict=True)]
    out = fc.connection_design(m, singularities=sings)
    for v, kind in sings:
        _check_kind(m, out.field, v, kind)
    res = singularities(m, out.field)
    total = sum(-1 if k == "saddle" else 1 for k in kinds)
    assert out.forced.size == abs(2 - total)
    assert sorted(res.vertices.tolist()) == sorted([v for v, _ in sings] + out.forced.tolist())
    assert np.array_equal(res.index, out.index)


@pytest.mark.parametrize("kinds", [(), ("source", "saddle"), ("vortex", "saddle"),
                                   ("source", "saddle", "sink", "saddle"), ("source",)])
def test_connection_on_a_torus(torus_mesh, kinds) -> None:
    """Genus 1 (the field must close up around both generators): no singularity at all when
    none is asked (χ = 0), else exactly the prescribed ones with their kind, plus one forced
    saddle for a lone source."""
    m = torus_mesh
    pts = [(1.4, 0, 0), (-1.4, 0, 0), (0, 1.4, 0), (0, -1.4, 0)]
    sings = [(_nearest(m, p), k) for p, k in zip(pts, kinds, strict=False)]
    out = fc.connection_design(m, singularities=sings)
    for v, kind in sings:
        _check_kind(m, out.field, v, kind)
    res = singularities(m, out.field)
    assert sorted(res.vertices.tolist()) == sorted([v for v, _ in sings] + out.forced.tolist())
    assert out.forced.size == abs(sum(-1 if k == "saddle" else 1 for k in kinds))


def test_connection_with_genus_and_a_hole(torus_mesh) -> None:
    """A torus with a hole cut (genus 1 and a boundary): no Poincaré–Hopf constraint, so no
    forced singularity; the two prescribed ones are the only singular vertices."""
    m = torus_mesh
    c = m.vertices[m.faces].mean(axis=1)
    keep = np.linalg.norm(c - [0.0, -1.4, 0.0], axis=1) > 0.25
    used = np.unique(m.faces[keep])
    remap = np.full(m.n_vertices, -1)
    remap[used] = np.arange(used.size)
    holed = validate_mesh(m.vertices[used], remap[m.faces[keep]])
    assert holed.genus == 1 and len(holed.boundary_loops) == 1
    sings = [(_nearest(holed, (1.4, 0, 0)), "source"), (_nearest(holed, (-1.4, 0, 0)), "vortex")]
    out = fc.connection_design(holed, singularities=sings)
    for v, kind in sings:
        _check_kind(holed, out.field, v, kind)
    assert out.forced.size == 0
    assert sorted(singularities(holed, out.field).vertices.tolist()) == sorted(v for v, _ in sings)


def test_connection_follows_directions(sphere4) -> None:
    """Directions alone on a sphere: the field points along each (the rotation is fixed
    there: to round-off), and Poincaré–Hopf's two +1 are the only singular points. A second
    run gives the same field (deterministic)."""
    m = sphere4
    normals = dec.face_normals(m)
    faces = [0, 500, 1500, 3000]
    rng = np.random.default_rng(3)
    dirs = []
    for f in faces:
        v = rng.normal(size=3)
        dirs.append((f, v - (v @ normals[f]) * normals[f]))
    out = fc.connection_design(m, directions=dirs)
    for f, v in dirs:
        cos = out.field[f] @ v / (np.linalg.norm(out.field[f]) * np.linalg.norm(v))
        assert cos > 1 - 1e-9
    assert out.direction_error < 1e-6 and out.forced.size == 2
    assert sorted(singularities(m, out.field).vertices.tolist()) == sorted(out.forced.tolist())
    assert np.array_equal(fc.connection_design(m, directions=dirs).field, out.field)


def test_connection_bad_input(sphere4, torus_mesh) -> None:
    """Clear errors: a kind that does not exist, a vertex out of range, a boundary vertex (no
    index there), two kinds at one vertex, a direction along the face's normal or at a face
    that does not exist."""
    m = sphere4
    n = dec.face_normals(m)
    with pytest.raises(ValueError, match="kind must be one of"):
        fc.connection_design(m, singularities=[(0, "spiral")])
    with pytest.raises(ValueError, match=r"vertices are 0\.\."):
        fc.connection_design(m, singularities=[(m.n_vertices, "source")])
    with pytest.raises(ValueError, match="same vertex"):
        fc.connection_design(m, singularities=[(3, "source"), (3, "sink")])
    with pytest.raises(ValueError, match="no tangential part"):
        fc.connection_design(m, directions=[(5, n[5])])
    with pytest.raises(ValueError, match=r"faces are 0\.\."):
        fc.connection_design(m, directions=[(m.n_faces, [1.0, 0, 0])])
    c = torus_mesh.vertices[torus_mesh.faces].mean(axis=1)
    keep = c[:, 0] > -0.5  # cut the torus open
    used = np.unique(torus_mesh.faces[keep])
    remap = np.full(torus_mesh.n_vertices, -1)
    remap[used] = np.arange(used.size)
    cut = validate_mesh(torus_mesh.vertices[used], remap[torus_mesh.faces[keep]])
    on_boundary = int(cut.edges[cut.boundary_edges[0], 0])
    with pytest.raises(ValueError, match="on the boundary"):
        fc.connection_design(cut, singularities=[(on_boundary, "source")])


def test_connection_names_the_constraints_a_coarse_mesh_cannot_meet(sphere4) -> None:
    """Opposite directions on two faces sharing an edge need a turn of π there: the error
    names the edge and the directions (not singularities, which were not given)."""
    m = sphere4
    normals = dec.face_normals(m)
    a, b = m.edges[0]  # the sphere is closed: every edge has two faces
    shared = [f for f in range(m.n_faces) if a in m.faces[f] and b in m.faces[f]]
    t = m.vertices[b] - m.vertices[a]
    dirs = [(shared[0], t - (t @ normals[shared[0]]) * normals[shared[0]]),
            (shared[1], -(t - (t @ normals[shared[1]]) * normals[shared[1]]))]
    with pytest.raises(ValueError, match=r"these directions turns by less than π across the edge"):
        fc.connection_design(m, directions=dirs)
