"""Mesh intake: one test per validation error, and the topology facts."""

from __future__ import annotations

import numpy as np
import pytest

from fvfviz.core import shapes, validate_mesh

TET_V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
TET_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def test_tetrahedron_topology() -> None:
    m = validate_mesh(TET_V, TET_F)
    assert (m.n_vertices, m.n_edges, m.n_faces) == (4, 6, 4)
    assert m.euler_characteristic == 2 and m.genus == 0 and m.is_closed
    assert m.betti1 == 0 and m.n_components == 1
    assert np.all(m.edges[:, 0] < m.edges[:, 1])


def test_single_triangle() -> None:
    m = validate_mesh(np.eye(3), [[0, 1, 2]])
    assert len(m.boundary_loops) == 1 and sorted(m.boundary_loops[0].tolist()) == [0, 1, 2]
    assert m.euler_characteristic == 1 and m.genus == 0


def test_torus_genus_and_betti(torus_mesh) -> None:
    assert torus_mesh.euler_characteristic == 0
    assert torus_mesh.genus == 1 and torus_mesh.betti1 == 2


def test_grid_boundary_loop_order() -> None:
    v, f = shapes.grid(3, 2)
    m = validate_mesh(v, f)
    (loop,) = m.boundary_loops
    assert loop.size == 2 * (3 + 2)
    # consecutive loop vertices are joined by boundary edges
    be = {tuple(e) for e in m.edges[m.boundary_edges].tolist()}
    for a, b in zip(loop, np.roll(loop, -1), strict=True):
        assert (min(a, b), max(a, b)) in be


def test_two_components() -> None:
    v, f = shapes.icosphere(1)
    v2 = np.concatenate([v, v + 3.0])
    f2 = np.concatenate([f, f + len(v)])
    m = validate_mesh(v2, f2)
    assert m.n_components == 2
    assert list(m.euler_characteristics) == [2, 2] and m.genus == 0


def test_arrays_are_read_only_copies() -> None:
    v = TET_V.copy()
    m = validate_mesh(v, TET_F)
    v[0, 0] = 5.0
    assert m.vertices[0, 0] == 0.0
    with pytest.raises(ValueError):
        m.vertices[0, 0] = 1.0


@pytest.mark.parametrize(
    ("vertices", "faces", "exc", "fragment"),
    [
        (np.zeros((4, 2)), TET_F, ValueError, "vertices must have shape (n, 3)"),
        (np.array([["a"] * 3] * 4), TET_F, TypeError, "real numeric"),
        (np.where(np.arange(12).reshape(4, 3) == 4, np.nan, TET_V), TET_F, ValueError,
         "1 vertex with NaN or inf"),
        (TET_V, np.array([[0, 1, 2, 3]]), ValueError, "triangulate"),
        (TET_V, np.zeros((0, 3), int), ValueError, "no faces"),
        (TET_V, TET_F.astype(float) + 0.5, TypeError, "integer"),
        (TET_V, np.array([[0, 2, 1], [0, 1, 4]]), ValueError, "outside [0, 3]"),
        (TET_V, np.array([[0, 2, 1], [0, 1, 1]]), ValueError, "repeated vertex index"),
        (TET_V, np.concatenate([TET_F, TET_F[:1, [1, 2, 0]]]), ValueError, "1 duplicated face"),
        (np.concatenate([TET_V, [[5, 5, 5]]]), TET_F, ValueError, "1 unreferenced vertex"),
        (np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]], float),
         np.array([[0, 1, 2], [0, 1, 3]]), ValueError, "zero-area face"),
        (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], float),
         np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]]), ValueError, "non-manifold edge"),
        (TET_V, np.concatenate([TET_F[:3], TET_F[3:, ::-1]]), ValueError,
         "inconsistent face orientation"),
        (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float),
         np.array([[0, 1, 2], [0, 3, 4]]), ValueError, "non-manifold vertex"),
    ],
    ids=["shape", "dtype", "nan", "quad", "empty", "float-faces", "range", "repeated",
         "duplicate", "unreferenced", "zero-area", "nonmanifold-edge", "orientation",
         "bowtie"],
)
def test_bad_input(vertices, faces, exc, fragment) -> None:
    with pytest.raises(exc) as info:
        validate_mesh(vertices, faces)
    assert fragment in str(info.value)


def test_integral_float_faces_accepted() -> None:
    m = validate_mesh(TET_V, TET_F.astype(float))
    assert m.faces.dtype == np.int64


def test_key_changes_with_geometry() -> None:
    a = validate_mesh(TET_V, TET_F)
    b = validate_mesh(TET_V * 2, TET_F)
    assert a.key != b.key and a.key == validate_mesh(TET_V, TET_F).key


def test_unique_rows_is_numpys_unique_along_axis_0() -> None:
    """The lexsort path gives exactly np.unique(axis=0)'s rows, first indices, inverse and
    counts, on integer and float rows with many repeats, -0.0 against 0.0, and empty input."""
    from fvfviz.core.mesh import unique_rows

    rng = np.random.default_rng(0)
    for trial in range(200):
        n, k = int(rng.integers(0, 60)), int(rng.integers(1, 4))
        a = (rng.integers(0, 4, (n, k)) if trial % 2 else
             rng.choice([-1.0, -0.0, 0.0, 0.5, 2.0], (n, k)))
        got = unique_rows(a)
        want = np.unique(a, axis=0, return_index=True, return_inverse=True, return_counts=True)
        for g, w in zip(got, want, strict=True):
            assert np.array_equal(g, np.reshape(w, g.shape)), trial
    with pytest.raises(ValueError, match="2-D"):
        unique_rows(np.arange(4))
