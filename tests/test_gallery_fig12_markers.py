"""Fig. 12 draws M1's singular points on M2 as rings and a close-up of M2's head: the helpers
that place them (``rings``, ``ring_layers``, ``head_part``) put the rings around the right
vertices, on the surface, in the colour of their index's sign (the dots' colours), and keep each
head face's field value with that face."""

from __future__ import annotations

import numpy as np
import pytest
import pyvista as pv

from .test_gallery_claims import load


def test_rings_surround_their_vertices_on_the_surface() -> None:
    g = load("plot_fig12", "rings")
    sphere = pv.Icosphere(radius=1.0, nsub=4)
    ids = np.array([0, 17, 400])
    r = 0.08
    out = g.rings(sphere, ids, r)
    lines = np.asarray(out.lines).reshape(len(ids), 34)
    assert (lines[:, 0] == 33).all() and (lines[:, 1] == lines[:, -1]).all()  # closed loops
    pts = np.asarray(out.points).reshape(len(ids), 32, 3)
    centre = np.asarray(sphere.points)[ids]
    dist = np.linalg.norm(pts - centre[:, None], axis=2)
    assert np.allclose(dist, r, rtol=0.1), dist.min(axis=1)  # around its own vertex
    # on the surface (a chord of the unit sphere), lifted by a tenth of the radius
    assert np.allclose(np.linalg.norm(pts, axis=2), 1.0, atol=0.02)
    other = np.asarray(sphere.points)[[5, 90, 300]]
    assert np.linalg.norm(pts - other[:, None], axis=2).min() > 2 * r  # not somewhere else


def test_head_part_keeps_faces_with_their_values() -> None:
    g = load("plot_fig12", "head_part")
    mesh = pv.Icosphere(radius=1.0, nsub=3)
    faces = np.asarray(mesh.regular_faces)
    mesh.cell_data["design"] = np.arange(3 * mesh.n_cells, dtype=float).reshape(-1, 3)
    on = np.asarray(mesh.points)[:, 2] > 0.3
    part, verts = g.head_part(mesh, on)
    kept = on[faces].all(axis=1)
    assert part.n_cells == kept.sum() and 0 < part.n_cells < mesh.n_cells
    back = verts[np.asarray(part.regular_faces)]  # the part's faces in the mesh's vertex ids
    assert np.array_equal(back, faces[kept])
    assert np.array_equal(np.asarray(part.points), np.asarray(mesh.points)[verts])
    assert np.array_equal(np.asarray(part.cell_data["design"]), mesh.cell_data["design"][kept])


def test_ring_layers_colour_rings_by_the_sign_of_their_index() -> None:
    g = load("plot_fig12", "ring_layers", "rings", "dots")
    sphere = pv.Icosphere(radius=1.0, nsub=4)
    ids, idx = np.array([0, 17, 400, 90]), np.array([1, -1, 1, -2])
    layers = g.ring_layers(sphere, ids, idx, 0.08, width=5.0)
    assert [(c, w) for _, c, w in layers] == [("#ff2a00", 5.0), ("#00e5ff", 5.0)]
    dots = g.dots(sphere, ids, idx, np.zeros((0, 3)))  # the dots' colours for the same signs
    assert [d[1] for d in dots[1:]] == ["#ff2a00", "#00e5ff"]
    centre = np.asarray(sphere.points)
    for (lines, _, _), want in zip(layers, ([0, 400], [17, 90]), strict=True):
        pts = np.asarray(lines.points).reshape(len(want), 32, 3)  # 32 points per ring
        # each ring is around a vertex of its own sign, not one of the other sign
        nearest = np.argmin(np.linalg.norm(pts.mean(axis=1)[:, None] - centre[ids], axis=2), 1)
        assert sorted(ids[nearest].tolist()) == want


def test_ring_layers_skip_an_empty_sign_and_reject_mismatched_input() -> None:
    g = load("plot_fig12", "ring_layers", "rings")
    sphere = pv.Icosphere(radius=1.0, nsub=3)
    layers = g.ring_layers(sphere, np.array([3, 5]), np.array([1, 1]), 0.1)
    assert [c for _, c, _ in layers] == ["#ff2a00"] and layers[0][0].n_lines == 2
    assert g.ring_layers(sphere, np.array([], int), np.array([], int), 0.1) == []
    with pytest.raises(ValueError, match="one index per vertex"):
        g.ring_layers(sphere, np.array([3, 5]), np.array([1]), 0.1)


def test_constraint_lines_start_at_their_face_and_run_along_the_direction() -> None:
    g = load("plot_fig12", "constraint_lines")
    sphere = pv.Icosphere(radius=1.0, nsub=4)
    cells = np.array([10, 200])
    c = np.asarray(sphere.cell_centers().points)[cells]
    n = np.asarray(sphere.cell_normals)[cells]
    d = np.cross(n, [[0.0, 0.0, 1.0]])  # tangent at each face
    out = g.constraint_lines(sphere, cells, d, 0.3, steps=10)
    pts = np.asarray(out.points).reshape(2, 11, 3)
    assert out.n_lines == 2
    assert np.allclose(pts[:, 0], c + 0.006 * n, atol=1e-9)  # the tail at the face (the dot)
    assert np.allclose(np.linalg.norm(pts, axis=2), 1.0, atol=0.02)  # on the surface
    steps = np.diff(pts, axis=1)
    assert (np.einsum("ij,ij->i", steps[:, 0], d) > 0).all()  # downstream, not upstream
    arc = np.linalg.norm(steps, axis=2).sum(axis=1)
    assert np.allclose(arc, 0.3, rtol=0.1)
    # a great circle (the sphere's flow along d): the curve stays in the plane of c and d
    plane = np.cross(c, d)
    plane /= np.linalg.norm(plane, axis=1)[:, None]
    assert np.abs(np.einsum("ikj,ij->ik", pts, plane)).max() < 0.02
    with pytest.raises(ValueError, match="one direction per face"):
        g.constraint_lines(sphere, cells, d[:1], 0.3)
