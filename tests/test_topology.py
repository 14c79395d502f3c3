"""Topology of a field (#32): critical points, their kinds and separatrices, against closed forms.

The truths do not depend on the method: on the unit sphere f = xyz has its maxima at the four
points (±1, ±1, ±1)/√3 with xyz > 0, its minima at the four with xyz < 0 and saddles at the six
axis points; the flow of ∇f goes uphill (maxima are sinks, minima sources), N × ∇f turns round
the extrema (centers). A linear field V = J x on a flat disk has one critical point, at 0, with
the eigenvalues of J. Poincaré–Hopf: the indices sum to the Euler characteristic.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import Delaunay

from fvfviz.core import dec, shapes, validate_mesh
from fvfviz.core.mesh import TriMesh
from fvfviz.core.topology import END_KINDS, KINDS, topology

SOURCE, SINK, SADDLE, CENTER, SPIRAL_SOURCE, SPIRAL_SINK = range(6)
BOUNDARY = END_KINDS.index("boundary")


def _rotated_sphere(subdivisions: int) -> tuple[TriMesh, np.ndarray]:
    """An icosphere turned by a fixed random rotation Q (so that no critical point of xyz sits
    at a vertex or a face centre by symmetry), and Q."""
    v, f = shapes.icosphere(subdivisions)
    Q = shapes.random_rotation(7)
    return validate_mesh(v @ Q.T, f), Q


def _xyz_gradient(mesh: TriMesh, Q: np.ndarray) -> np.ndarray:
    """∇f of f = xyz in the unrotated frame (f(Qᵀ p))."""
    p = mesh.vertices @ Q
    return dec.gradient(mesh, p[:, 0] * p[:, 1] * p[:, 2])


def _analytic(Q: np.ndarray) -> dict[str, np.ndarray]:
    corners = np.array([[a, b, c] for a in (1, -1) for b in (1, -1) for c in (1, -1)], float)
    up = np.prod(corners, axis=1) > 0
    return {"maxima": corners[up] / np.sqrt(3) @ Q.T, "minima": corners[~up] / np.sqrt(3) @ Q.T,
            "saddles": np.vstack([np.eye(3), -np.eye(3)]) @ Q.T}


def _matched(found: np.ndarray, truth: np.ndarray, tol: float) -> bool:
    """Each true point has exactly one found point within ``tol``, and vice versa."""
    d = np.linalg.norm(found[:, None] - truth[None], axis=2)
    return (found.shape == truth.shape and bool(((d < tol).sum(axis=0) == 1).all())
            and bool(((d < tol).sum(axis=1) == 1).all()))


@pytest.fixture(scope="module")
def sphere():
    return _rotated_sphere(4)


def test_gradient_of_xyz_on_the_sphere(sphere) -> None:
    """∇(xyz): 4 sinks at the maxima, 4 sources at the minima, 6 saddles at the axis points,
    each within two edge lengths of its analytic point; indices +1 / -1 summing to χ = 2; the
    eigenvalues ±1 at the saddles (f ≈ xy there) and -2/√3 (twice) at the maxima."""
    mesh, Q = sphere
    t = topology(mesh, _xyz_gradient(mesh, Q))
    cp, h = t.critical, mesh.mean_edge_length
    truth = _analytic(Q)
    assert np.bincount(cp.kind, minlength=6).tolist() == [4, 4, 6, 0, 0, 0]
    assert _matched(cp.points[cp.kind == SINK], truth["maxima"], 2 * h)
    assert _matched(cp.points[cp.kind == SOURCE], truth["minima"], 2 * h)
    assert _matched(cp.points[cp.kind == SADDLE], truth["saddles"], 2 * h)
    assert (cp.index == np.where(cp.kind == SADDLE, -1, 1)).all()
    assert int(cp.index.sum()) == mesh.euler_characteristic == 2
    lam = cp.eigenvalues
    assert np.allclose(lam[cp.kind == SADDLE].real, [1.0, -1.0], atol=0.1)
    assert np.allclose(lam[cp.kind == SINK], -2 / np.sqrt(3), atol=0.15)
    assert np.allclose(lam[cp.kind == SOURCE], 2 / np.sqrt(3), atol=0.15)


def test_separatrices_of_the_gradient_run_from_saddles_to_extrema(sphere) -> None:
    """Four separatrices per saddle: the two unstable ones (forward) end at sinks (two different
    maxima), the two stable ones (backward) at sources (two different minima); each ends at its
    extremum and starts at its saddle, and is longer than the geodesic distance between them."""
    mesh, Q = sphere
    t = topology(mesh, _xyz_gradient(mesh, Q))
    cp, sx = t.critical, t.separatrices
    saddles = np.flatnonzero(cp.kind == SADDLE)
    assert sx.n_lines == 24
    assert np.bincount(sx.saddle, minlength=cp.n)[saddles].tolist() == [4] * 6
    for s in saddles:
        lines = np.flatnonzero(sx.saddle == s)
        fwd, bwd = lines[sx.direction[lines] == 1], lines[sx.direction[lines] == -1]
        assert fwd.size == bwd.size == 2
        assert (sx.end_kind[fwd] == SINK).all() and (sx.end_kind[bwd] == SOURCE).all()
        assert np.unique(sx.end_point[fwd]).size == 2 and np.unique(sx.end_point[bwd]).size == 2
        assert (cp.kind[sx.end_point[lines]] == sx.end_kind[lines]).all()
        for k in lines:
            line = sx.line(k)
            assert np.allclose(line[0], cp.points[s]) and np.allclose(line[-1],
                                                                      cp.points[sx.end_point[k]])
            chord = np.arccos(np.clip(cp.points[s] @ cp.points[sx.end_point[k]], -1, 1))
            assert chord * 0.98 < sx.length[k] < 1.5 * chord


def test_a_reversed_gradient_swaps_sources_and_sinks(sphere) -> None:
    """-∇(xyz): the maxima become sources (the sign is seen, not assumed)."""
    mesh, Q = sphere
    cp = topology(mesh, -_xyz_gradient(mesh, Q), with_separatrices=False).critical
    assert _matched(cp.points[cp.kind == SOURCE], _analytic(Q)["maxima"], 2 * mesh.mean_edge_length)


def test_rotated_gradient_of_xyz_has_centers_at_the_extrema(sphere) -> None:
    """N × ∇(xyz): 8 centers at the extrema, 6 saddles at the axis points; its separatrices
    (level lines of f = 0) join saddles to saddles."""
    mesh, Q = sphere
    t = topology(mesh, dec.rotate_field(mesh, _xyz_gradient(mesh, Q)))
    cp, h = t.critical, mesh.mean_edge_length
    truth = _analytic(Q)
    assert np.bincount(cp.kind, minlength=6).tolist() == [0, 0, 6, 8, 0, 0]
    assert _matched(cp.points[cp.kind == CENTER], np.vstack([truth["maxima"], truth["minima"]]),
                    2 * h)
    assert _matched(cp.points[cp.kind == SADDLE], truth["saddles"], 2 * h)
    assert int(cp.index.sum()) == 2
    assert (t.separatrices.end_kind == SADDLE).all() and t.separatrices.n_lines == 24


def _disk(rings: int = 10) -> TriMesh:
    """A flat unit disk: concentric rings of points (6k on ring k), Delaunay triangles."""
    pts = [np.zeros((1, 2))]
    for k in range(1, rings + 1):
        a = np.linspace(0, 2 * np.pi, 6 * k, endpoint=False) + 0.1 * k
        pts.append(k / rings * np.stack([np.cos(a), np.sin(a)], 1))
    p = np.vstack(pts)
    tri = Delaunay(p).simplices
    v = np.column_stack([p, np.zeros(len(p))])
    n = np.cross(v[tri[:, 1]] - v[tri[:, 0]], v[tri[:, 2]] - v[tri[:, 0]])[:, 2]
    tri[n < 0] = tri[n < 0][:, [0, 2, 1]]
    return validate_mesh(v, tri)


LINEAR = {
    "source": ([[1.0, 0.3], [0.0, 2.0]], SOURCE),
    "sink": ([[-1.0, 0.0], [0.5, -3.0]], SINK),
    "saddle": ([[1.0, 2.0], [0.0, -1.5]], SADDLE),
    "center": ([[0.0, -2.0], [2.0, 0.0]], CENTER),
    "spiral source": ([[0.5, -2.0], [2.0, 0.5]], SPIRAL_SOURCE),
    "spiral sink": ([[-0.4, -1.0], [1.0, -0.4]], SPIRAL_SINK),
}


@pytest.mark.parametrize("name", list(LINEAR))
def test_a_linear_field_on_a_flat_disk(name: str) -> None:
    """V = J (x, y): one critical point, at the origin, of J's kind, with J's eigenvalues."""
    J, kind = LINEAR[name]
    mesh = _disk()
    c = mesh.vertices[mesh.faces].mean(axis=1)
    V = np.column_stack([c[:, :2] @ np.asarray(J).T, np.zeros(len(c))])
    t = topology(mesh, V)
    cp = t.critical
    assert cp.n == 1 and KINDS[int(cp.kind[0])] == name and int(cp.kind[0]) == kind
    assert np.linalg.norm(cp.points[0]) < 1e-9
    want = np.sort_complex(np.linalg.eigvals(np.asarray(J)).astype(complex))
    got = np.sort_complex(cp.eigenvalues[0])
    assert np.allclose(got, want, atol=1e-8), (got, want)
    assert int(cp.index[0]) == (-1 if kind == SADDLE else 1)
    if kind == SADDLE:  # its separatrices leave the disk along J's eigenvectors
        sx = t.separatrices
        assert sx.n_lines == 4 and (sx.end_kind == BOUNDARY).all()
        w, U = np.linalg.eig(np.asarray(J))
        for k in range(4):
            end = sx.line(k)[-1, :2]
            assert np.linalg.norm(end) > 0.97  # on the boundary circle
            unstable = sx.direction[k] == 1  # forward along the eigenvector of λ > 0
            axis = U[:, int(np.argmax(w) if unstable else np.argmin(w))]
            assert abs(end @ axis) / np.linalg.norm(end) > 0.99


def test_poincare_hopf_on_a_torus() -> None:
    """The height x on a tilted torus of revolution: one minimum (source), one maximum (sink)
    and two saddles; the indices sum to χ = 0."""
    v, f = shapes.torus(64, 32)
    c, s = np.cos(0.3), np.sin(0.3)
    mesh = validate_mesh(v @ np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]).T, f)
    t = topology(mesh, dec.gradient(mesh, mesh.vertices[:, 0]), with_separatrices=False)
    cp = t.critical
    assert np.bincount(cp.kind, minlength=6).tolist() == [1, 1, 2, 0, 0, 0]
    assert int(cp.index.sum()) == mesh.euler_characteristic == 0
    assert cp.points[cp.kind == SINK][0, 0] == pytest.approx(mesh.vertices[:, 0].max(), abs=0.05)


def test_refusals() -> None:
    mesh = _disk(4)
    with pytest.raises(ValueError, match="zero everywhere"):
        topology(mesh, np.zeros((mesh.n_faces, 3)))
    V = np.column_stack([mesh.vertices[mesh.faces].mean(axis=1)[:, :2], np.zeros(mesh.n_faces)])
    with pytest.raises(ValueError, match="step must be a positive number"):
        topology(mesh, V, step=0.0)
    with pytest.raises(ValueError, match="center_tolerance must be a number >= 0"):
        topology(mesh, V, center_tolerance=-1.0)


def test_the_filter_and_the_cli_give_a_new_point_and_line_set(tmp_path) -> None:
    """fvf_topology returns a new PolyData (vertex cells = critical points, then one line per
    separatrix) whose arrays are the core's; fvfviz topology -o writes the same."""
    pv = pytest.importorskip("pyvista")
    import fvfviz
    from fvfviz.cli import main

    s = fvfviz.datasets.sphere(3)
    s.cell_data["g"] = s.fvf_gradient(np.prod(s.points, axis=1))["gradient"]
    out = s.fvf_topology("g")
    k = int(out.n_verts)
    assert (k, int(out.n_lines), out.n_cells) == (14, 24, 38)
    assert out.point_data["kind"][:k].tolist().count(SADDLE) == 6
    assert (out.point_data["kind"][k:] == -1).all()
    assert (out.cell_data["saddle"][:k] == -1).all()
    assert set(out.cell_data["end_kind"][k:].tolist()) == {SOURCE, SINK}
    assert list(out.field_data["kind_names"]) == list(END_KINDS)
    core = topology(fvfviz.core_mesh(s).tri, fvfviz.core_mesh(s).face_vectors(s.cell_data["g"]))
    assert np.allclose(out.points[:k], core.critical.points)
    assert np.allclose(out.points[k:], core.separatrices.points)
    s.save(tmp_path / "s.vtp")
    assert main(["-q", "topology", str(tmp_path / "s.vtp"), "--field", "g", "-o",
                 str(tmp_path / "t.vtp")]) == 0
    got = pv.read(tmp_path / "t.vtp")
    assert got.n_cells == out.n_cells and np.allclose(got.points, out.points)
    for name in ("kind", "index", "eigenvalues"):
        assert np.array_equal(got.point_data[name], out.point_data[name]), name
    for name in ("saddle", "direction", "end_kind", "end_point", "length"):
        assert np.array_equal(got.cell_data[name], out.cell_data[name]), name


def test_the_plugin_gives_the_filters_point_and_line_set() -> None:
    """FVF Topology's output is a new vtkPolyData: the filter's points, vertex cells, lines and
    arrays (the input surface is not passed through)."""
    import importlib.util
    from pathlib import Path

    pv = pytest.importorskip("pyvista")
    pytest.importorskip("vtkmodules")
    import fvfviz

    path = Path(__file__).resolve().parents[1] / "filters" / "fvfviz_paraview.py"
    spec = importlib.util.spec_from_file_location("fvfviz_paraview_topology", path)
    assert spec and spec.loader
    plugin = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(plugin)
    s = fvfviz.datasets.sphere(3)
    s.cell_data["g"] = s.fvf_gradient(np.prod(s.points, axis=1))["gradient"]
    alg = plugin.FVFTopology()
    alg.SetInputDataObject(0, s)
    alg.SetInputArrayToProcess(0, 0, 0, 1, "g")  # cell data
    assert alg.Update() is not False
    got = pv.wrap(alg.GetOutputDataObject(0))
    want = s.fvf_topology("g")
    assert (got.n_verts, got.n_lines, got.n_cells) == (14, 24, 38)
    assert np.array_equal(got.points, want.points)
    assert np.array_equal(got.lines, want.lines) and np.array_equal(got.verts, want.verts)
    assert "g" not in got.cell_data and got.n_points == want.n_points
    for data in ("point_data", "cell_data"):
        for name in getattr(want, data).keys():
            assert np.array_equal(getattr(got, data)[name], getattr(want, data)[name]), name
