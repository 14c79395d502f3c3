"""Singular points and their indices (fvfviz.core.singularities): fields of known index, and
Poincaré–Hopf (the indices sum to the Euler characteristic) on real meshes."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from fvfviz import _bridge
from fvfviz.core import dec
from fvfviz.core.singularities import singularities

from .conftest import real_mesh, real_mesh_names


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


@pytest.mark.parametrize("name", real_mesh_names())
def test_poincare_hopf_on_real_meshes(name) -> None:
    """Indices sum to the Euler characteristic on every closed shared mesh, for a random field
    and for the gradient of a coordinate; on meshes with boundary every boundary vertex is
    excluded."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _bridge.MeshFixWarning)
        mesh = real_mesh(name)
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



def test_singularities_mark_undefined_points_and_warn_at_the_callers_line() -> None:
    """A field that vanishes on most faces: ``singularity_index_defined`` is 1 exactly at the
    points all of whose faces carry a direction (counted here from the faces), and the
    VanishingFieldWarning names this file, not the operations layer."""
    import pyvista as pv

    from fvfviz import datasets
    from fvfviz.core import VanishingFieldWarning

    m = datasets.sphere(3)
    faces = m.regular_faces
    tri_normals = np.asarray(m.cell_normals)
    V = np.zeros((m.n_cells, 3))
    live = np.arange(0, m.n_cells, 2)[:200]
    V[live] = np.cross(tri_normals[live], [0.3, 0.5, 0.8])  # tangent, non-zero
    m.cell_data["V"] = V
    with pytest.warns(VanishingFieldWarning) as rec:
        out = m.fvf_singularities("V")
    assert any(r.filename == __file__ for r in rec if r.category is VanishingFieldWarning)
    alive = np.zeros(m.n_cells, dtype=bool)
    alive[live] = True
    want = np.ones(m.n_points, dtype=bool)
    for f, ok in zip(faces, alive, strict=True):
        if not ok:
            want[f] = False
    assert np.array_equal(np.asarray(out["singularity_index_defined"]).astype(bool), want)
    assert want.any() and not want.all()
    assert isinstance(out, pv.PolyData)
