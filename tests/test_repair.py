"""Repair steps on tiny exact cases, and property-based tests of the intake (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fvfviz.core import laplacian_eigenbasis, shapes, validate_mesh
from fvfviz.core.repair import repair_mesh

TET_V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
TET_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def test_repair_clean_mesh_is_identity() -> None:
    v, f, rep = repair_mesh(TET_V, TET_F)
    assert not rep.changed and np.array_equal(f, TET_F) and np.array_equal(v, TET_V)


def test_repair_bowtie() -> None:
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    v2, f2, rep = repair_mesh(v, [[0, 1, 2], [0, 3, 4]])
    assert rep.split_vertices == 1 and v2.shape[0] == 6
    validate_mesh(v2, f2)
    assert rep.vertex_to_input.tolist().count(0) == 2


def test_repair_duplicates_degenerates_orientation() -> None:
    f = np.concatenate([TET_F[:3], TET_F[3:, ::-1], TET_F[:1], [[0, 0, 1]]])
    v2, f2, rep = repair_mesh(TET_V, f)
    assert rep.duplicate_faces == 1 and rep.degenerate_faces == 1 and rep.flipped_faces == 1
    m = validate_mesh(v2, f2)
    assert m.euler_characteristic == 2
    x0, x1, x2 = (m.vertices[m.faces[:, k]] for k in range(3))
    assert np.einsum("ij,ij->i", x0, np.cross(x1, x2)).sum() > 0  # outward


def test_repair_nonmanifold_edge_and_merge() -> None:
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [1e-12, 0, 0]], float)
    f = np.array([[0, 1, 2], [1, 0, 3], [5, 1, 4]])
    v2, f2, rep = repair_mesh(v, f)
    assert rep.merged_vertices == 1 and rep.nonmanifold_edge_faces == 1
    validate_mesh(v2, f2)


def test_repair_rejects_moebius() -> None:
    n = 12
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = []
    for s in (-0.2, 0.2):
        ring.append(np.stack([(1 + s * np.cos(t / 2)) * np.cos(t), (1 + s * np.cos(t / 2)) *
                              np.sin(t), s * np.sin(t / 2)], 1))
    v = np.concatenate(ring)
    f = []
    for i in range(n):
        j = (i + 1) % n
        a, b = i, n + i
        c, d = (j, n + j) if j else (n + j, j)  # the half twist swaps the rails
        f += [[a, c, b], [b, c, d]]
    with pytest.raises(ValueError, match="not orientable"):
        repair_mesh(v, np.array(f))


SPHERE = shapes.icosphere(2)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, len(SPHERE[1]) - 1), st.integers(0, 2), st.integers(-50, 10**6))
def test_random_index_errors_are_clear(face, corner, value) -> None:
    v, f = SPHERE
    f = f.copy()
    if 0 <= value < len(v):
        value = len(v) + value  # out of range
    f[face, corner] = value
    with pytest.raises(ValueError, match="outside"):
        validate_mesh(v, f)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, len(SPHERE[0]) - 1), st.integers(0, 2),
       st.sampled_from([np.nan, np.inf, -np.inf]))
def test_random_nonfinite_coordinates(vertex, axis, value) -> None:
    v = SPHERE[0].copy()
    v[vertex, axis] = value
    with pytest.raises(ValueError, match="NaN or inf"):
        validate_mesh(v, SPHERE[1])


@settings(max_examples=20, deadline=None)
@given(st.lists(st.integers(0, len(SPHERE[1]) - 1), min_size=1, max_size=5, unique=True))
def test_random_duplicated_faces(rows) -> None:
    v, f = SPHERE
    f2 = np.concatenate([f, np.roll(f[rows], 1, axis=1)])
    with pytest.raises(ValueError, match=f"{len(rows)} duplicated face"):
        validate_mesh(v, f2)
    _, f3, rep = repair_mesh(v, f2)
    assert rep.duplicate_faces == len(rows) and len(f3) == len(f)


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_permutations_are_equivariant(seed) -> None:
    """Permuting vertices and faces permutes every result (eigenvalues are unchanged)."""
    from fvfviz import core as fc
    from fvfviz.core import dec

    v, f = shapes.ellipsoid(nu=24, nz=13)
    rng = np.random.default_rng(seed)
    pv_, pf = rng.permutation(len(v)), rng.permutation(len(f))
    inv_v = np.argsort(pv_)
    m1 = validate_mesh(v, f)
    m2 = validate_mesh(v[pv_], inv_v[f][pf])
    assert np.allclose(laplacian_eigenbasis(m1, 10).evals, laplacian_eigenbasis(m2, 10).evals,
                       rtol=1e-9, atol=1e-9)
    assert np.allclose(dec.vertex_areas(m2), dec.vertex_areas(m1)[pv_])
    s1 = fc.FVFSpace.build(m1, n_functions=25, n_basis_fields=20)
    s2 = fc.FVFSpace.build(m2, n_functions=25, n_basis_fields=20)
    a1, r1 = fc.akvf(s1, 1)
    a2, r2 = fc.akvf(s2, 1)
    V1, V2 = s1.field(a1[0]), s2.field(a2[0])
    # the operator tensor is float32 (its products, and its stored copy): another summation
    # order moves the residual by ~1e-6 relative (seed 0: 1.4e-6), far below what a permutation
    # bug would (the field itself is compared to 1e-6 below)
    assert np.isclose(r1[0], r2[0], rtol=1e-5)
    # the same field up to sign, on permuted faces
    c = np.sum(V1[pf] * V2) / np.sqrt(np.sum(V1 ** 2) * np.sum(V2 ** 2))
    assert abs(c) > 1 - 1e-6


@settings(max_examples=10, deadline=None)
@given(st.floats(0.05, 20.0), st.integers(0, 1000))
def test_scaling_and_rigid_motion(s, seed) -> None:
    """Eigenvalues scale as 1/s²; a rigid motion leaves them unchanged."""
    v, f = SPHERE
    R = shapes.random_rotation(seed)
    base = laplacian_eigenbasis(validate_mesh(v, f), 9).evals
    moved = laplacian_eigenbasis(validate_mesh(s * v @ R.T + [1.0, -2.0, 3.0], f), 9).evals
    assert np.allclose(moved * s ** 2, base, rtol=1e-8, atol=1e-10)


def test_bit_identical_runs() -> None:
    pv = pytest.importorskip("pyvista")

    v, f = shapes.vase(nu=32, nz=21)
    mesh = pv.PolyData.from_regular_faces(v, f)
    a = mesh.fvf_akvf(2, cache=None)
    b = mesh.fvf_akvf(2, cache=None)
    assert np.array_equal(a["akvf_0"], b["akvf_0"]) and np.array_equal(a["akvf_1"], b["akvf_1"])


def test_repair_cuts_sheets_touching_along_an_edge() -> None:
    """Two tetrahedra glued along one edge (four faces on it): repair cuts them apart by
    duplicating the edge's two vertices, dropping no face; two closed components result."""
    # a second tetrahedron on the edge (0,0,0)-(1,0,0) of the first: vertices 0 and 1 shared
    v = np.concatenate([TET_V, [[0.3, -1, 0], [0.3, -0.2, -1]]])
    fb = np.array([[0, 1, 4], [0, 4, 5], [0, 5, 1], [1, 5, 4]])
    # orient the second tetrahedron outwards
    x0, x1, x2 = (v[fb[:, k]] for k in range(3))
    c = v[[0, 1, 4, 5]].mean(axis=0)
    if np.einsum("ij,ij->i", x0 - c, np.cross(x1 - x0, x2 - x0)).sum() < 0:
        fb = fb[:, ::-1]
    f = np.concatenate([TET_F, fb])
    with pytest.raises(ValueError, match="non-manifold edge"):
        validate_mesh(v, f)
    v2, f2, rep = repair_mesh(v, f)
    assert rep.nonmanifold_edge_faces == 0 and rep.split_vertices == 2 and len(f2) == 8
    m = validate_mesh(v2, f2)
    assert m.n_components == 2 and list(m.euler_characteristics) == [2, 2] and m.is_closed


def test_merge_finds_close_pairs_across_any_grid_cell() -> None:
    """Two copies of a vertex 0.4 tolerance apart are merged wherever they lie; snapping to a
    grid of the tolerance's size would keep them apart when a cell boundary falls between
    them (here at x = 0.5 tol, between 0.3 and 0.7 tol)."""
    diag = np.sqrt(2.0)  # of the unit square below
    tol = 1e-3
    h = tol * diag
    v = np.array([[0, 0, 0], [1, 0, 0], [0.3 * h, 1, 0],  # triangle 1
                  [0.7 * h, 1, 0], [1, 0, 0], [1, 1, 0]], float)  # triangle 2, copies of 1 and 2
    f = np.array([[0, 1, 2], [4, 5, 3]])
    v2, f2, rep = repair_mesh(v, f, merge_tolerance=tol)
    assert rep.merged_vertices == 2 and v2.shape[0] == 4
    assert np.array_equal(v2, v[[0, 1, 2, 5]])  # first copies kept, in order of appearance
    assert validate_mesh(v2, f2).n_edges == 5  # the two triangles share an edge
    # beyond the tolerance nothing merges
    _, _, rep = repair_mesh(v, f, merge_tolerance=0.3 * tol)
    assert rep.merged_vertices == 1  # only the exact copy of vertex 1


def test_repair_of_a_mesh_with_vertex_cells_keeps_their_numbering() -> None:
    """Vertex and line cells come first in a PolyData: repair ignores them and names each
    triangle's input cell in the mesh's own numbering (it used to fail on the cell count)."""
    pv = pytest.importorskip("pyvista")
    import fvfviz  # noqa: F401  (the filters)

    s = pv.Sphere(theta_resolution=8, phi_resolution=8)
    s.cell_data["id"] = np.arange(s.n_cells, dtype=float)
    m = s.copy()
    m.verts = np.array([1, 0])  # one vertex cell, numbered 0 before the polygons
    m.cell_data["id"] = np.concatenate([[-1.0], np.arange(s.n_cells, dtype=float)])
    out = m.fvf_repair()
    assert out.n_cells == s.n_cells
    np.testing.assert_array_equal(out["fvf_input_cell"], np.arange(1, s.n_cells + 1))
    np.testing.assert_array_equal(out["id"], np.arange(s.n_cells))
