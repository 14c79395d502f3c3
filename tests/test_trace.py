"""Exact flow lines on the surface (fvfviz.core.trace, through the streamlines): fields on
small pieces, very long times."""

from __future__ import annotations

import numpy as np
import pytest

from fvfviz import _bridge
from fvfviz.core import dec, shapes


def _poly(v, f):
    import pyvista as pv

    return pv.PolyData.from_regular_faces(np.asarray(v, float), np.asarray(f))


def _two_pieces(v1, f1, v2, f2, offset):
    return _poly(np.vstack([v1, v2 + offset]), np.vstack([f1, f2 + len(v1)]))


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


def test_streamlines_are_bounded_for_very_long_times() -> None:
    """A rotation for time 1e4: lines stop at the crossing bound with a warning instead of
    running for minutes."""
    s = _poly(*shapes.icosphere(3))
    s.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], s.cell_centers().points)
    with pytest.warns(UserWarning, match="stopped after 2000 face crossings"):
        lines = s.fvf_streamlines("rot", n_seeds=5, time=1e4)
    assert lines.n_lines == 10 and lines.n_points <= 10 * 2001



def test_locate_finds_surface_points_by_walking_and_by_centroids() -> None:
    """Points on the surface (random faces and weights) are found in their own face with their
    own weights, from a start face several rings away (the walk) and with no start (nearest
    centroids); points pushed 1% off the unit sphere land on the face their radial line crosses,
    at the distance the push left."""
    from fvfviz.core import trace, validate_mesh

    m = validate_mesh(*shapes.icosphere(3))
    rng = np.random.default_rng(7)
    faces = rng.integers(0, m.n_faces, 400)
    bary = rng.dirichlet([2.0, 2.0, 2.0], 400)
    p = np.einsum("kj,kjc->kc", bary, m.vertices[m.faces[faces]])
    # a start three edge steps away: the neighbour across edge 0, three times
    start = faces.copy()
    for _ in range(3):
        pair = m.edge_faces[m.face_edges[start, 0]]
        start = np.where(pair[:, 0] == start, pair[:, 1], pair[:, 0])
    assert (start != faces).all()
    for kw in ({"start": start}, {}):
        f, b, d = trace.locate(m, p, **kw)
        assert np.array_equal(f, faces)
        assert np.allclose(b, bary, atol=1e-9) and d.max() < 1e-12
    out = 1.01 * p
    f, b, d = trace.locate(m, out, start=start)
    assert np.array_equal(f, faces)
    n = np.cross(*(m.vertices[m.faces[faces, k]] - m.vertices[m.faces[faces, 0]] for k in (1, 2)))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    assert np.allclose(d, np.abs(np.einsum("kc,kc->k", out - p, n)), rtol=1e-6)
    with pytest.raises(ValueError, match=r"shape \(k, 3\)"):
        trace.locate(m, p[:, :2])
    with pytest.raises(ValueError, match="start faces"):
        trace.locate(m, p, start=np.full(400, m.n_faces))


def test_advected_counts_its_crossings_linearly() -> None:
    """advect_vertices counts the face crossings of all lines: for the rotation of the sphere they
    grow in proportion to the time (one and two half-turns: ratio 2 within 5%), and zero time
    crosses nothing."""
    from fvfviz.core import trace, validate_mesh

    m = validate_mesh(*shapes.icosphere(3))
    V = np.cross([0.0, 0.0, 1.0], m.vertices[m.faces].mean(axis=1))
    a0, a1, a2 = trace.advect_vertices(m, V, [0.0, np.pi / 2, np.pi])
    assert a0.crossings == 0 and a1.crossings > 10 * m.n_vertices
    assert abs(a2.crossings / a1.crossings - 2.0) < 0.1
