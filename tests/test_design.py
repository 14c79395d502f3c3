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
from tests.conftest import real_mesh, real_mesh_names

# --------------------------------------------------------------------------------------------
# The independent winding number: the field's turning along a ring of graph distance k around
# a vertex, every face's vector rotated into the vertex's tangent plane by the minimal rotation
# of its normal onto the vertex normal (no edge-by-edge transport, no corner angles: nothing
# shared with core.singularities).


def graph_rings(mesh: TriMesh, vertex: int, k: int) -> np.ndarray:
    """Graph (edge-count) distance from ``vertex``, inf beyond ``k``."""
    nbrs: list[set[int]] = [set() for _ in range(mesh.n_vertices)]
    for a, b in mesh.edges:
        nbrs[int(a)].add(int(b))
        nbrs[int(b)].add(int(a))
    d = np.full(mesh.n_vertices, np.inf)
    d[vertex] = 0
    front = {vertex}
    for i in range(1, k + 1):
        front = {q for p in front for q in nbrs[p] if not np.isfinite(d[q])}
        d[list(front)] = i
    return d


def vertex_frame(mesh: TriMesh, vertex: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x, f = mesh.vertices, mesh.faces
    around = np.flatnonzero((f == vertex).any(axis=1))
    n = np.cross(x[f[around, 1]] - x[f[around, 0]], x[f[around, 2]] - x[f[around, 0]]).sum(0)
    n /= np.linalg.norm(n)
    e1 = np.cross(n, [1.0, 0, 0]) if abs(n[0]) < 0.9 else np.cross(n, [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    return n, e1, np.cross(n, e1)


def to_plane(vecs: np.ndarray, normals: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Rotate each vector by the minimal rotation taking its face normal onto ``n``."""
    c = normals @ n
    ax = np.cross(normals, n)
    return (c[:, None] * vecs + np.cross(ax, vecs)
            + (np.einsum("ij,ij->i", ax, vecs) / (1 + c))[:, None] * ax)


def winding(mesh: TriMesh, V: np.ndarray, vertex: int, k: int) -> tuple[float, float, float]:
    """(winding number, mean radial cosine, mean tangential sine) of ``V`` on the band of faces
    between graph rings k-1 and k around ``vertex``, ordered by polar angle."""
    d = graph_rings(mesh, vertex, k)[mesh.faces]
    band = np.flatnonzero(np.isfinite(d).all(axis=1) & (d.max(axis=1) == k)
                          & (d.min(axis=1) == k - 1))
    n, e1, e2 = vertex_frame(mesh, vertex)
    c = mesh.vertices[mesh.faces[band]].mean(axis=1) - mesh.vertices[vertex]
    c -= np.outer(c @ n, n)
    order = np.argsort(np.arctan2(c @ e2, c @ e1))
    band, c = band[order], c[order]
    normals = np.cross(*(mesh.vertices[mesh.faces[band, i]] - mesh.vertices[mesh.faces[band, 0]]
                         for i in (1, 2)))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    t = to_plane(V[band], normals, n)
    theta = np.arctan2(t @ e2, t @ e1)
    turn = (np.diff(np.r_[theta, theta[0]]) + math.pi) % (2 * math.pi) - math.pi
    rhat = c / np.linalg.norm(c, axis=1)[:, None]
    that = t / np.linalg.norm(t, axis=1)[:, None]
    return (float(turn.sum() / (2 * math.pi)), float(np.einsum("ij,ij->i", rhat, that).mean()),
            float((np.cross(rhat, that) @ n).mean()))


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


def _nearest(mesh: TriMesh, p: tuple[float, float, float]) -> int:
    return int(np.argmin(np.linalg.norm(mesh.vertices - np.asarray(p, float), axis=1)))


def _check_kind(mesh: TriMesh, V: np.ndarray, vertex: int, kind: str) -> None:
    """Index at the vertex (core) and, independently, the winding on rings 1-3 and the sense."""
    want = -1 if kind == "saddle" else 1
    assert singularities(mesh, V).index[vertex] == want, kind
    for k in (1, 2, 3):
        w, rad, tan = winding(mesh, V, vertex, k)
        assert round(w) == want, (kind, k, w)
        if kind == "source":
            assert rad > 0.9, (kind, k, rad)
        elif kind == "sink":
            assert rad < -0.9, (kind, k, rad)
        elif kind == "vortex":
            assert tan > 0.9 and abs(rad) < 0.2, (kind, k, rad, tan)
        elif kind == "clockwise vortex":
            assert tan < -0.9 and abs(rad) < 0.2, (kind, k, rad, tan)


@pytest.fixture(scope="module")
def ellipsoid_space() -> FVFSpace:
    return FVFSpace.build(validate_mesh(*shapes.ellipsoid(1.0, 0.7)), n_functions=80,
                          n_basis_fields=80)


@pytest.fixture(scope="module")
def torus_space() -> FVFSpace:
    return FVFSpace.build(validate_mesh(*shapes.torus(48, 24)), n_functions=80,
                          n_basis_fields=80)


AXES = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)]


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
# A peer to measure against: the smoothest per-face field (the face-based connection Laplacian
# of Directional / libigl, written here from scratch), with the same constraints as design():
# the model's unit directions on the same geodesic circle and a zero mean at the vertex.


def _face_frames(mesh: TriMesh) -> tuple[np.ndarray, np.ndarray]:
    x, f = mesh.vertices, mesh.faces
    n = dec.face_normals(mesh)
    e1 = x[f[:, 1]] - x[f[:, 0]]
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    return e1, np.cross(n, e1)


def smoothest_field(mesh: TriMesh, sings: list[tuple[int, str]], radius: float) -> np.ndarray:
    """Minimize ``Σ_e w_e |z_r - ρ_e z_s|²`` (``z`` the field in each face's frame, ``ρ_e`` the
    rotation that unfolds face s onto face r about their edge, ``w_e`` the dual-edge weight)
    plus the constraints' squared residuals; one sparse complex solve."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    e1, e2 = _face_frames(mesh)
    ef = mesh.edge_faces
    inner = np.flatnonzero((ef >= 0).all(axis=1))
    r, s = ef[inner, 0], ef[inner, 1]
    x = mesh.vertices
    d = x[mesh.edges[inner, 1]] - x[mesh.edges[inner, 0]]
    length2 = np.einsum("ij,ij->i", d, d)

    def angle(faces: np.ndarray) -> np.ndarray:
        return np.arctan2(np.einsum("ij,ij->i", d, e2[faces]), np.einsum("ij,ij->i", d, e1[faces]))

    rho = np.exp(1j * (angle(r) - angle(s)))
    area = dec.face_areas(mesh)
    w = 3 * length2 / (area[r] + area[s])
    m = mesh.n_faces
    L = sp.csr_matrix((np.r_[w, w, -w * rho, -w * np.conj(rho)],
                       (np.r_[r, s, r, s], np.r_[r, s, s, r])), shape=(m, m))
    ri: list[int] = []
    ci: list[int] = []
    vals: list[complex] = []
    rhs: list[complex] = []
    for v, kind in sings:
        for face, vec in singularity_directions(mesh, v, kind, radius=radius):
            ri.append(len(rhs))
            ci.append(face)
            vals.append(1.0)
            rhs.append(complex(vec @ e1[face], vec @ e2[face]))
        faces = np.asarray(mesh.vertex_faces[v])
        f0 = faces[0]  # the one-ring's vectors in the frame of its first face (by projection)
        turn = np.exp(1j * np.arctan2(e1[faces] @ e2[f0], e1[faces] @ e1[f0]))
        for face, wgt, t in zip(faces, area[faces] / area[faces].sum(), turn, strict=True):
            ri.append(len(rhs))
            ci.append(int(face))
            vals.append(10.0 * wgt * t)
        rhs.append(0.0)
    C = sp.csr_matrix((np.array(vals, complex), (ri, ci)), shape=(len(rhs), m))
    H = (L / L.diagonal().mean() + C.conj().T @ C).tocsc()
    z = spla.spsolve(H, C.conj().T @ np.array(rhs, complex))
    return z.real[:, None] * e1 + z.imag[:, None] * e2


KINDS8 = ["source", "sink", "vortex", "saddle", "source", "sink", "clockwise vortex", "saddle"]


def _spread_vertices(mesh: TriMesh, n: int, seed: int = 0) -> list[int]:
    """``n`` random interior vertices at least 0.15 × the diagonal apart."""
    rng = np.random.default_rng(seed)
    interior = np.ones(mesh.n_vertices, dtype=bool)
    if mesh.boundary_edges.size:
        interior[np.unique(mesh.edges[mesh.boundary_edges])] = False
    x, out = mesh.vertices, []
    for v in rng.permutation(mesh.n_vertices):
        far = all(np.linalg.norm(x[v] - x[u]) > 0.15 * mesh.bbox_diagonal for u in out)
        if interior[v] and far:
            out.append(int(v))
        if len(out) == n:
            break
    return out


def _flat_ring(mesh: TriMesh, vertex: int, k: int) -> bool:
    """Whether every face of the band of ring ``k`` is within 60° of the vertex's normal."""
    d = graph_rings(mesh, vertex, k)[mesh.faces]
    band = np.isfinite(d).all(axis=1) & (d.max(axis=1) == k) & (d.min(axis=1) == k - 1)
    n, _, _ = vertex_frame(mesh, vertex)
    return bool((dec.face_normals(mesh)[band] @ n).min() > 0.5)


def _score(mesh: TriMesh, V: np.ndarray, sings: list[tuple[int, str]]) -> dict[str, int]:
    """How many prescribed singularities have their index at the vertex (core and the
    independent winding on rings 1-3), how many their sense (ring 2), and the singular count."""
    res = singularities(mesh, V)
    at = sense = 0
    for v, kind in sings:
        want = -1 if kind == "saddle" else 1
        w = [winding(mesh, V, v, k) for k in (1, 2, 3)]
        # a ring whose faces turn away from the vertex's tangent plane (a coarse, curved
        # mesh) folds in the projection: its winding means nothing, it is not counted
        flat = [k == 1 or _flat_ring(mesh, v, k) for k in (1, 2, 3)]
        at += int(res.index[v] == want
                  and all(round(x[0]) == want for x, ok in zip(w, flat, strict=True) if ok))
        _, rad, tan = w[1]
        sense += int({"source": rad > 0.5, "sink": rad < -0.5, "vortex": tan > 0.5,
                      "clockwise vortex": tan < -0.5, "saddle": round(w[1][0]) == -1}[kind])
    return {"at_vertex": at, "sense": sense, "n_singular": int(res.vertices.size)}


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


@pytest.mark.xfail(strict=True, reason="issue 28.2 not met in the 100-field basis: on the cat "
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
# The connection method (core.connection): exactly the prescribed singularities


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


def _far_from_boundary(mesh: TriMesh, n: int) -> list[int]:
    """Like :func:`_spread_vertices` (random vertices 0.15 × the diagonal apart), among the
    vertices at least 4 rings from the boundary and 7 from each other: the independent
    winding needs closed rings 1-3 that hold one singularity each. Fewer than ``n`` on a
    mesh too small for them."""
    from scipy.sparse import csgraph, csr_matrix

    e = mesh.edges
    G = csr_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(mesh.n_vertices,) * 2)

    def hops(src: list[int]) -> np.ndarray:
        return csgraph.dijkstra(G, directed=False, indices=src, unweighted=True, min_only=True)

    ok = np.ones(mesh.n_vertices, dtype=bool)
    if mesh.boundary_edges.size:
        ok &= hops(np.unique(e[mesh.boundary_edges]).tolist()) >= 4
    rng = np.random.default_rng(0)
    x, out = mesh.vertices, []
    for v in rng.permutation(mesh.n_vertices):
        if not ok[v] or any(np.linalg.norm(x[v] - x[u]) <= 0.15 * mesh.bbox_diagonal
                            for u in out):
            continue
        out.append(int(v))
        ok &= hops([int(v)]) >= 7
        if len(out) == n:
            break
    return out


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
