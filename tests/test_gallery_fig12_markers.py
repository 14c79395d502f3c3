"""Fig. 12 draws M1's singular points on M2 as rings and a close-up of M2's head: the two helpers
that place them (``rings``, ``head_part``) put the rings around the right vertices, on the
surface, and keep each head face's field value with that face."""

from __future__ import annotations

import numpy as np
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
