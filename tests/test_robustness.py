"""Issue 29: inputs that used to hang or be used silently.

- a large piece beside thousands of 1-2-face pieces (a decimated scan) ran block Lanczos for
  over 300 s without a word: it is refused at once, naming the fix; a few large pieces (and a
  few stray triangles) still work.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from fvfviz.core import shapes, surface
from fvfviz.core.surface import surface_from_triangles


def _debris(n_small: int, *, big_subdivisions: int = 4, n_big: int = 1, seed: int = 0
            ) -> tuple[np.ndarray, np.ndarray]:
    """``n_big`` icospheres (apart, radius 1, 2, ...) and ``n_small`` pieces of one or two
    triangles (side 0.01) scattered beside them: points (n, 3) and faces (m, 3)."""
    rng = np.random.default_rng(seed)
    pts, faces, n = [], [], 0
    for b in range(n_big):
        v, f = shapes.icosphere(big_subdivisions, radius=1.0 + b)
        pts.append(v + np.array([6.0 * b, 0.0, 0.0]))
        faces.append(f + n)
        n += len(v)
    one = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    two = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.2]], float)
    for i in range(n_small):
        p, f = (one, [[0, 1, 2]]) if i % 2 else (two, [[0, 1, 2], [1, 3, 2]])
        pts.append(rng.uniform(2.0, 5.0, 3) + 0.01 * p)
        faces.append(np.asarray(f) + n)
        n += len(p)
    return np.vstack(pts), np.vstack(faces)


def _surface(points: np.ndarray, faces: np.ndarray) -> surface.Surface:
    return surface_from_triangles(points, faces, np.arange(len(faces)), n_cells=len(faces))[0]


@pytest.mark.parametrize("n_small", [surface.MAX_SMALL_PIECES + 1, 300, 5239])
def test_a_large_piece_among_many_tiny_ones_is_refused_at_once(n_small: int) -> None:
    """The scan's shape: one piece holding most faces (so the triangle-soup check, by the mean
    piece size, passes it) and many pieces of at most 2 faces. Before the fix 300 pieces spent
    46 s in block Lanczos and failed to converge; 5,239 ran for over 300 s."""
    points, faces = _debris(n_small, big_subdivisions=5 if n_small > 1000 else 4)
    assert len(faces) >= surface.SOUP_FACES_PER_PIECE * (n_small + 1)  # not a soup
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=rf"{n_small} of them of fewer than .*"
                                         r"mesh\.connectivity\('largest'\)"):
        _surface(points, faces)
    assert time.perf_counter() - t0 < 10.0


def test_the_filters_refuse_it_before_the_eigen_solve() -> None:
    pv = pytest.importorskip("pyvista")
    import fvfviz  # noqa: F401  (the accessors)

    points, faces = _debris(300)
    mesh = pv.PolyData.from_regular_faces(points, faces)
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match="300 of them"):
        mesh.fvf_akvf(n_functions=30, n_basis_fields=30)
    assert time.perf_counter() - t0 < 10.0
    # the fix the message names works
    largest = mesh.connectivity("largest")
    assert largest.n_cells == len(shapes.icosphere(4)[1])
    _ = largest.fvf_akvf(n_functions=20, n_basis_fields=20)


def test_a_few_large_pieces_and_a_few_stray_triangles_are_accepted() -> None:
    """Three spheres and MAX_SMALL_PIECES stray triangles: one surface of 3 + 10 pieces."""
    points, faces = _debris(surface.MAX_SMALL_PIECES, big_subdivisions=2, n_big=3)
    tri = _surface(points, faces).tri
    assert tri.n_components == 3 + surface.MAX_SMALL_PIECES


def test_the_rotations_of_two_spheres_are_found_beside_stray_triangles() -> None:
    """Two spheres (radius 1 and 2) and three stray triangles: the first AKVF is a rotation of
    one of the spheres (a fit to the three rotations of each piece leaves under 5%)."""
    pv = pytest.importorskip("pyvista")
    import fvfviz  # noqa: F401  (the accessors)

    points, faces = _debris(3, big_subdivisions=2, n_big=2)
    mesh = pv.PolyData.from_regular_faces(points, faces)
    out = mesh.fvf_akvf(n_functions=30, n_basis_fields=30)
    V = np.asarray(out.cell_data["akvf_0"])
    c = np.asarray(mesh.cell_centers().points)
    n_big = len(shapes.icosphere(2)[1])
    misfit = [V[2 * n_big:].ravel()]  # the stray triangles: no rotation of a sphere there
    for b in range(2):
        on = slice(b * n_big, (b + 1) * n_big)
        rel = c[on] - np.array([6.0 * b, 0.0, 0.0])
        A = np.zeros((len(rel), 3, 3))  # a × rel = A a
        A[:, 0, 1], A[:, 0, 2], A[:, 1, 2] = rel[:, 2], -rel[:, 1], rel[:, 0]
        A = (A - np.transpose(A, (0, 2, 1))).reshape(-1, 3)
        a, *_ = np.linalg.lstsq(A, V[on].ravel(), rcond=None)
        misfit.append(A @ a - V[on].ravel())
    assert np.linalg.norm(np.concatenate(misfit)) < 0.05 * np.linalg.norm(V)
