"""Transport is Lemma 2.4's push-forward dT(V), for any smooth map (issue 28, part 1).

Truths are computed here without fvfviz: analytic maps T of real meshes (bends, twists,
anisotropic and non-linear stretches) with their exact Jacobians, applied to analytic tangent
fields (a rotation field, a gradient field); the target is T of a remeshed copy of the source
(pyvista's Loop subdivision + decimation: no vertex in common) and the map is the closest target
vertex of each T(x_i), as a scan correspondence would be. The truth on target face s is
``J(c_s) V(c_s)`` (``c_s`` its preimage's barycenter, known exactly), projected on the face.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
import pytest
from scipy.spatial import cKDTree

from fvfviz import _bridge, datasets
from fvfviz import core as fc
from fvfviz.core import TriMesh, dec, maps, shapes, validate_mesh

Map = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


# --------------------------------------------------------------------------------------------
# Independent geometry: meshes, analytic maps and their Jacobians, fields, scores


def _model(name: str) -> tuple[np.ndarray, np.ndarray]:
    """A shipped real mesh, centred, diagonal 1."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _bridge.MeshFixWarning)
        tri = _bridge.bridge(datasets.model(name)).tri
    v = tri.vertices - tri.vertices.mean(0)
    return v / np.linalg.norm(v.max(0) - v.min(0)), tri.faces.copy()


def _remesh(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Another triangulation of about the same surface, with no vertex of the original."""
    import pyvista as pv

    pd = pv.PolyData.from_regular_faces(v, f).subdivide(1, "loop").decimate(0.75).clean()
    return np.asarray(pd.points, float), np.asarray(pd.regular_faces, np.int64)


def _normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def _areas(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    return 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)


def _tangent(v: np.ndarray, f: np.ndarray, W: np.ndarray) -> np.ndarray:
    n = _normals(v, f)
    return W - np.einsum("ij,ij->i", W, n)[:, None] * n


def _bend(R: float) -> Map:
    """Bend about the axis {x = 0, y = R} ∥ z: arc length along x kept on the line y = 0."""
    def T(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y, z = p.T
        th = x / R
        J = np.zeros((len(p), 3, 3))
        J[:, 0, 0], J[:, 0, 1] = (R - y) * np.cos(th) / R, -np.sin(th)
        J[:, 1, 0], J[:, 1, 1] = (R - y) * np.sin(th) / R, np.cos(th)
        J[:, 2, 2] = 1.0
        return np.stack([(R - y) * np.sin(th), R - (R - y) * np.cos(th), z], 1), J
    return T


def _twist(tau: float) -> Map:
    """Rotation about z by the angle tau * z."""
    def T(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y, z = p.T
        c, s = np.cos(tau * z), np.sin(tau * z)
        J = np.zeros((len(p), 3, 3))
        J[:, 0, 0], J[:, 0, 1], J[:, 0, 2] = c, -s, tau * (-s * x - c * y)
        J[:, 1, 0], J[:, 1, 1], J[:, 1, 2] = s, c, tau * (c * x - s * y)
        J[:, 2, 2] = 1.0
        return np.stack([c * x - s * y, s * x + c * y, z], 1), J
    return T


def _scale(d: tuple[float, float, float]) -> Map:
    def T(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return p * np.asarray(d), np.broadcast_to(np.diag(d), (len(p), 3, 3)).copy()
    return T


def _stretch(a: float, k: float) -> Map:
    """A non-linear stretch between 1 - a and 1 + a: x (1 + a sin ky), z (1 + a cos kx)."""
    def T(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y, z = p.T
        J = np.zeros((len(p), 3, 3))
        J[:, 0, 0], J[:, 0, 1] = 1 + a * np.sin(k * y), x * a * k * np.cos(k * y)
        J[:, 1, 1] = 1.0
        J[:, 2, 0], J[:, 2, 2] = -z * a * k * np.sin(k * x), 1 + a * np.cos(k * x)
        return np.stack([x * (1 + a * np.sin(k * y)), y, z * (1 + a * np.cos(k * x))], 1), J
    return T


def _compose(*Ts: Map) -> Map:
    def T(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        J = np.broadcast_to(np.eye(3), (len(p), 3, 3)).copy()
        for t in Ts:
            p, Jt = t(p)
            J = Jt @ J
        return p, J
    return T


MAPS: dict[str, Map] = {
    "bend": _compose(_scale((1.2, 1.0, 0.8)), _bend(0.6)),  # stretch 0.8-1.2, then bent
    "twist": _twist(2.5),
    "scale": _scale((1.25, 0.8, 1.0)),
    "stretch": _stretch(0.2, 6.0),
}


def test_jacobians_are_the_maps_derivatives() -> None:
    """The truths' Jacobians against central differences (a wrong entry would be O(1))."""
    p = np.random.default_rng(0).uniform(-0.5, 0.5, (50, 3))
    h = 1e-6
    for name, T in MAPS.items():
        num = np.stack([(T(p + h * e)[0] - T(p - h * e)[0]) / (2 * h) for e in np.eye(3)], 2)
        assert np.abs(T(p)[1] - num).max() < 1e-7, name


def _rotation(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    return _tangent(v, f, np.cross([0.3, 0.5, 0.8], v[f].mean(1)))


def _gradient(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Surface gradient of g = sin(3x)/3 + xy + 2yz + ... (tangent part of its ambient gradient)."""
    x, y, z = v[f].mean(1).T
    return _tangent(v, f, np.stack([np.cos(3 * x) + y, x + 2 * z, 2 * y + np.sin(2 * z)], 1))


FIELDS = {"rotation": _rotation, "gradient": _gradient}


def _pushed_truth(T: Map, v: np.ndarray, f: np.ndarray, V: np.ndarray) -> np.ndarray:
    """dT(V) on the faces of T(v, f), V given on the faces of (v, f)."""
    J = T(v[f].mean(1))[1]
    return _tangent(T(v)[0], f, np.einsum("rij,rj->ri", J, V))


def _scores(v: np.ndarray, f: np.ndarray, W: np.ndarray, truth: np.ndarray
            ) -> tuple[float, float, float]:
    """|cos| (area- and |truth|-weighted, pointwise), L2 norm ratio and the signed L2 cosine."""
    a = _areas(v, f)
    nw, nt = np.linalg.norm(W, axis=1), np.linalg.norm(truth, axis=1)
    dot = np.einsum("ij,ij->i", W, truth)
    c = np.abs(dot) / np.maximum(nw * nt, 1e-300)
    return (float((a * nt * c).sum() / (a * nt).sum()),
            float(np.sqrt((a * nw ** 2).sum() / (a * nt ** 2).sum())),
            float((a * dot).sum() / np.sqrt((a * nw ** 2).sum() * (a * nt ** 2).sum())))


def _space(mesh: TriMesh, nf: int) -> fc.FVFSpace:
    return fc.FVFSpace.build(mesh, n_functions=nf, n_basis_fields=10)


class _Case:
    """Source mesh M (real), its remeshed copy D and, per map, the target T(D) and the map."""

    def __init__(self, name: str) -> None:
        self.v, self.f = _model(name)
        self.vd, self.fd = _remesh(self.v, self.f)
        self.M = validate_mesh(self.v, self.f)
        self.S = _space(self.M, 100)  # the low-pass lives on the source's N_f = 100

    def target(self, T: Map, *, jitter: float = 0.0, outliers: float = 0.0, seed: int = 0
               ) -> tuple[TriMesh, np.ndarray]:
        vt = T(self.vd)[0]
        N = validate_mesh(vt, self.fd)
        rng = np.random.default_rng(seed)
        y = T(self.v)[0]
        y = y + rng.normal(scale=jitter * N.mean_edge_length / np.sqrt(3), size=y.shape)
        p2p = cKDTree(vt).query(y)[1]
        sel = rng.random(p2p.size) < outliers
        p2p[sel] = rng.integers(0, vt.shape[0], int(sel.sum()))
        return N, p2p

    def truth(self, T: Map, field: str) -> np.ndarray:
        fld = FIELDS[field]
        return _pushed_truth(T, self.vd, self.fd, fld(self.vd, self.fd))


@pytest.fixture(scope="module")
def spot() -> _Case:
    return _Case("spot")


@pytest.fixture(scope="module")
def camel() -> _Case:
    return _Case("camel-gallop-01")


# --------------------------------------------------------------------------------------------
# The default is the push-forward


@pytest.mark.parametrize("case", ["spot", "camel"])
def test_default_transport_is_the_jacobian_pushforward_on_remeshed_targets(case, request) -> None:
    """Smooth non-isometric maps of real meshes, remeshed targets, closest-vertex maps: the
    default transport is within |cos| >= 0.97 and 5% in L2 of dT(V) (measured: |cos| 0.984–0.992,
    ratio 0.97–1.02; the Hodge-potentials transport, the old default: |cos| 0.67–0.98, ratio
    0.74–1.78; the differential: |cos| 0.91–0.95, ratio 1.24–1.43), with the right sign.
    ``transport``'s default field is :func:`pushforward_field` (checked on one map; the others
    call it directly, which saves a target eigen-solve each)."""
    c: _Case = request.getfixturevalue(case)
    for mname, T in MAPS.items():
        N, p2p = c.target(T)
        for field, fld in FIELDS.items():
            V = fld(c.v, c.f)
            W = fc.pushforward_field(c.M, c.S.lb, N, V, p2p)
            if mname == "twist" and field == "rotation":
                np.testing.assert_allclose(fc.transport(c.S, _space(N, 20), V, p2p).field, W,
                                           rtol=0, atol=1e-12 * np.abs(W).max())
            cos, ratio, signed = _scores(N.vertices, N.faces, W, c.truth(T, field))
            assert cos >= 0.97 and 0.95 <= ratio <= 1.05 and signed >= 0.94, \
                (case, mname, field, cos, ratio, signed)


def test_exact_for_a_piecewise_linear_map_of_the_same_connectivity(spot) -> None:
    """Same faces, vertices moved by the twist: the vertex map is the identity and the map is
    piecewise linear, so its differential is known face by face (edge basis: V = a e1 + b e2 goes
    to a T(e1) + b T(e2)). With ``lowpass=None`` the push-forward equals it to round-off; with the
    default low-pass it is within |cos| 0.97 / 5% of the analytic dT(V)."""
    v, f = spot.v, spot.f
    T = MAPS["twist"]
    vt = T(v)[0]
    N = validate_mesh(vt, f)
    S2 = _space(N, 20)
    V = _rotation(v, f)
    e = v[f[:, 1:]] - v[f[:, :1]]
    ab = np.linalg.solve(np.einsum("rix,rjx->rij", e, e), np.einsum("rix,rx->ri", e, V)[..., None])
    ab = ab[..., 0]
    pl = np.einsum("ri,rix->rx", ab, vt[f[:, 1:]] - vt[f[:, :1]])
    ident = np.arange(v.shape[0])
    exact = fc.transport(spot.S, S2, V, ident, lowpass=None).field
    assert np.abs(exact - pl).max() <= 1e-6 * np.abs(pl).max()
    cos, ratio, signed = _scores(vt, f, fc.transport(spot.S, S2, V, ident).field,
                                 _pushed_truth(T, v, f, V))
    assert cos >= 0.97 and 0.95 <= ratio <= 1.05 and signed >= 0.95, (cos, ratio, signed)
    # the Hodge-potentials method is not the push-forward of a non-isometric map
    cos_p, ratio_p, _ = _scores(vt, f, fc.transport(spot.S, S2, V, ident,
                                                    method="potentials").field,
                                _pushed_truth(T, v, f, V))
    assert cos_p < 0.96 or abs(np.log(ratio_p)) > 0.05


@pytest.mark.parametrize(("jitter", "outliers"), [(3.0, 0.0), (0.0, 0.1)])
def test_better_than_the_differential_on_noisy_maps(spot, jitter, outliers) -> None:
    """The correspondence jittered by 3 target edge lengths, or 10% of it sent to random
    vertices: the push-forward of the low-passed map stays close to dT(V) (|cos| >= 0.9, norm
    within 15%) and strictly closer than the differential of the vertex map, in direction and
    in norm (measured, twist, |cos| / ratio: jitter 0.96–0.97 / 0.94–0.96 against 0.65 / 4.9;
    outliers 0.99 / 1.00–1.01 against 0.84–0.87 / 8.7–9.0)."""
    T = MAPS["twist"]
    N, p2p = spot.target(T, jitter=jitter, outliers=outliers, seed=1)
    S2 = _space(N, 20)
    for field, fld in FIELDS.items():
        V = fld(spot.v, spot.f)
        truth = spot.truth(T, field)
        c1, r1, s1 = _scores(N.vertices, N.faces, fc.transport(spot.S, S2, V, p2p).field, truth)
        c2, r2, s2 = _scores(N.vertices, N.faces, fc.differential_transport(spot.M, N, V, p2p),
                             truth)
        assert c1 >= 0.9 and 0.85 <= r1 <= 1.15 and s1 >= 0.85, (field, c1, r1, s1)
        assert c1 > c2 and abs(np.log(r1)) < abs(np.log(r2)) and s1 > s2, \
            (field, c1, r1, s1, c2, r2, s2)


def test_smoothing_ignores_outliers_and_keeps_affine_maps(spot) -> None:
    """The map's low-pass reproduces an affine map exactly (no truncation of x, y, z) and marks
    the vertices sent to random places as outliers, and only them (up to 2%)."""
    rng = np.random.default_rng(3)
    A = np.array([[1.2, 0.1, 0.0], [0.0, 0.8, 0.3], [0.1, 0.0, 1.1]])
    y = spot.v @ A.T + [0.2, -0.1, 0.4]
    smooth, inlier = maps.smooth_map_coordinates(spot.M, spot.S.lb, y)
    assert np.abs(smooth - y).max() < 1e-8 and inlier.all()
    bad = rng.random(y.shape[0]) < 0.1
    y2 = y.copy()
    y2[bad] = y[rng.integers(0, y.shape[0], int(bad.sum()))]
    far = np.linalg.norm(y2 - y, axis=1) > 0.05
    smooth, inlier = maps.smooth_map_coordinates(spot.M, spot.S.lb, y2,
                                                 outlier_floor=3 * spot.M.mean_edge_length)
    assert not inlier[far].any() and inlier[~bad].mean() > 0.98
    assert np.median(np.linalg.norm(smooth - y, axis=1)[bad]) < spot.M.mean_edge_length


# --------------------------------------------------------------------------------------------
# Map quality: poorly conditioned maps are flagged


def test_poorly_conditioned_map_is_flagged() -> None:
    """A map that folds half of a sphere onto the other half is continuous (distortion ~1.2) and
    reaches 45% of the target, so distortion and coverage pass it; its conditioning (0.006) does
    not, while a remeshing of the same sphere has 0.77. A conditioning of 0.06 is not ok (the
    value the issue found passing silently), and the filter warns."""
    import pyvista as pv

    import fvfviz

    a = pv.Sphere(theta_resolution=30, phi_resolution=30)
    b = pv.Sphere(theta_resolution=24, phi_resolution=36)
    a.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], a.cell_centers().points)
    good = cKDTree(b.points).query(a.points)[1]  # point indices, as the filter takes them
    pts = np.array(a.points)
    pts[:, 0] = np.abs(pts[:, 0])
    fold = cKDTree(b.points).query(pts)[1]
    ba, bb = _bridge.bridge(a), _bridge.bridge(b)
    sa, sb = (fc.FVFSpace.build(m.tri, n_functions=60, n_basis_fields=10) for m in (ba, bb))
    V = sa.field(np.eye(sa.n_basis_fields)[0])
    qg = fc.transport(sa, sb, V, ba.vertex_map(bb, good)).quality
    assert qg.ok and qg.conditioning > 0.5, qg
    q = fc.transport(sa, sb, V, ba.vertex_map(bb, fold)).quality
    assert q.distortion <= maps.MAP_DISTORTION_WARN and q.coverage >= maps.MAP_COVERAGE_WARN
    assert q.conditioning < 0.02 and not q.ok and "conditioned" in (q.problem or ""), q
    assert not maps.MapQuality(1.0, 0.06, 1.0).ok
    assert maps.MapQuality(1.0, float("nan"), 1.0).ok  # not measured: no verdict
    with pytest.warns(fvfviz.TransportQualityWarning):
        a.fvf_transport(b, "rot", correspondence=fold, n_functions=60)


def test_camel_poses_map_is_well_conditioned() -> None:
    """The shipped camel poses' map is a good one: the target's 4-face component (an
    eigenfunction on 0.02% of the area) no longer makes its conditioning 0.001."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _bridge.MeshFixWarning)
        src = _bridge.bridge(datasets.model("camel-gallop-03"))
        tgt = _bridge.bridge(datasets.model("camel-gallop-01"))
    p2p = src.vertex_map(tgt, datasets.correspondence("camel-gallop-03", "camel-gallop-01"))
    l1 = fc.laplacian_eigenbasis(src.tri, 60)
    l2 = fc.laplacian_eigenbasis(tgt.tri, 60)
    q = fc.map_quality(src.tri, l2, p2p, fmap=fc.fmap_from_p2p(l1, l2, p2p))
    assert q.ok and q.conditioning > 0.3, q


# --------------------------------------------------------------------------------------------
# Input checks


def test_bad_method_and_lowpass_are_refused(spot) -> None:
    V = _rotation(spot.v, spot.f)
    ident = np.arange(spot.v.shape[0])
    with pytest.raises(ValueError, match="'pushforward', 'potentials', 'operator'"):
        fc.transport(spot.S, spot.S, V, ident, method="push")
    with pytest.raises(ValueError, match=r"lowpass must be in 1\.\.100"):
        fc.transport(spot.S, spot.S, V, ident, lowpass=0)
    with pytest.raises(ValueError, match="'auto', None"):
        fc.transport(spot.S, spot.S, V, ident, lowpass="all")
    with pytest.raises(TypeError, match="lowpass"):
        fc.transport(spot.S, spot.S, V, ident, lowpass=2.5)
    with pytest.raises(ValueError, match="pushforward' only"):
        fc.transport(spot.S, spot.S, V, ident, method="potentials", lowpass=None)
    with pytest.raises(ValueError, match="points must be finite"):
        maps.smooth_map_coordinates(spot.M, spot.S.lb, np.zeros((3, 3)))


def weighted_cos_and_ratio(mesh, V, truth) -> tuple[float, float]:
    """Area- and |truth|-weighted |cos| between V and truth, and ‖V‖ / ‖truth‖ (L2 on faces)."""
    a = dec.face_areas(mesh)
    nv, nt = np.linalg.norm(V, axis=1), np.linalg.norm(truth, axis=1)
    c = np.abs(np.einsum("ij,ij->i", V, truth)) / np.maximum(nv * nt, 1e-300)
    return (float((a * nt * c).sum() / (a * nt).sum()),
            float(np.sqrt((a * nv ** 2).sum() / (a * nt ** 2).sum())))


def signed_cos(mesh, V, truth) -> float:
    """The L2 cosine <V, truth> / (‖V‖ ‖truth‖): negative for a field of the wrong sign."""
    a = dec.face_areas(mesh)
    return float((a * np.einsum("ij,ij->i", V, truth)).sum()
                 / np.sqrt((a * np.einsum("ij,ij->i", V, V)).sum()
                           * (a * np.einsum("ij,ij->i", truth, truth)).sum()))


def _pair(src_name: str, tgt_name: str):
    """Two shipped models and their shipped point map (the same files as ../shared/meshes'
    OFF meshes and maps, bit for bit), as core meshes and a vertex map."""
    from fvfviz import datasets

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _bridge.MeshFixWarning)
        src = _bridge.bridge(datasets.model(src_name))
        tgt = _bridge.bridge(datasets.model(tgt_name))
    p2p_points = datasets.correspondence(src_name, tgt_name)
    p2p = tgt.point_to_vertex[p2p_points[src.vertex_to_point]]
    return src.tri, tgt.tri, p2p


def _smooth_functions(space: fc.FVFSpace) -> dict[str, np.ndarray]:
    """Coordinates, low eigenfunctions and products of them, on the target."""
    x = space.mesh.vertices
    x = (x - x.mean(0)) / np.abs(x - x.mean(0)).max()
    lam = space.lb.evals
    E = space.lb.evecs[:, lam > 1e-6 * lam[-1]]  # non-constant (the camel has a 4-face piece)
    return {"x": x[:, 0], "y": x[:, 1], "z": x[:, 2], "xy": x[:, 0] * x[:, 1],
            "phi1": E[:, 0], "phi3": E[:, 2], "phi6": E[:, 5], "phi1*phi2": E[:, 0] * E[:, 1]}


def _pullback_scores(m1, m2, p2p, nf, method="potentials"):
    s1 = fc.FVFSpace.build(m1, n_functions=nf, n_basis_fields=100)
    s2 = fc.FVFSpace.build(m2, n_functions=nf, n_basis_fields=100)
    n1, n2 = dec.face_normals(m1), dec.face_normals(m2)
    rows = {}
    for name, g in _smooth_functions(s2).items():
        gf, gg = dec.gradient(m1, g[p2p]), dec.gradient(m2, g)
        for rot in (False, True):
            V1, truth = (np.cross(n1, gf), np.cross(n2, gg)) if rot else (gf, gg)
            res = fc.transport(s1, s2, V1, p2p, method=method)
            rows[name + (" rotated" if rot else "")] = (
                *weighted_cos_and_ratio(m2, res.field, truth), signed_cos(m2, res.field, truth))
    return rows, res


def _torus_harmonic(mesh, which: str) -> np.ndarray:
    """The harmonic fields of a torus of revolution about z (R = 1): ``e_θ / ρ`` and
    ``e_φ / ρ`` (ρ the distance to the axis; dθ and ⋆dθ are closed and co-closed)."""
    c = mesh.vertices[mesh.faces].mean(axis=1)
    rho = np.linalg.norm(c[:, :2], axis=1)
    e_theta = np.stack([-c[:, 1], c[:, 0], np.zeros(len(c))], 1) / rho[:, None]
    V = e_theta if which == "theta" else np.cross(dec.face_normals(mesh), e_theta)
    return dec.tangent_part(mesh, V / rho[:, None])[0]


def test_transport_camel_poses_pullback() -> None:
    """camel-03 -> camel-01 with the good map: every smooth g, gradient and rotated alike, within
    |cos| >= 0.9 and 20% in L2 (the old unregularized fit: |cos| ~ 0.3-0.9, 4-60x too large).
    N_f = 200: the camel's coordinates need it (their own projection on 100 eigenfunctions
    reaches only |cos| 0.8). The method is pinned to ``"potentials"``: these fields are sampled
    through the map and carry its snapping, which only a transport through the same map's
    functional map undoes (``test_fields_sampled_through_the_map_carry_its_noise``), and this map
    is not an isometry (``test_camel_poses_map_is_not_an_isometry``), so ∇g is not the
    push-forward's answer here (default: min |cos| 0.886, ratio 1.16–1.92; potentials 0.938,
    0.91–1.00). On an exact isometry with fields given on the source the default is the better
    one (``test_default_no_worse_than_potentials_on_an_exact_isometry``)."""
    m1, m2, p2p = _pair("camel-gallop-03", "camel-gallop-01")
    rows, res = _pullback_scores(m1, m2, p2p, 200)
    for name, (c, ratio, sc) in rows.items():
        assert c >= 0.9 and 0.8 <= ratio <= 1.2 and sc >= 0.85, (name, c, ratio, sc)
    assert res.quality.ok and res.quality.distortion < 2.0


def test_transport_lion_cat_no_regression() -> None:
    """lion -> cat (not isometric, the map reaches about half the cat's vertices): at least as
    good as the unregularized fit was (min |cos| 0.73, L2 ratio up to 6): |cos| >= 0.8 and the
    norm within 25%."""
    m1, m2, p2p = _pair("lion-00", "cat-00")
    rows, _ = _pullback_scores(m1, m2, p2p, 100)
    for name, (c, ratio, sc) in rows.items():
        assert c >= 0.8 and 0.75 <= ratio <= 1.25 and sc >= 0.7, (name, c, ratio, sc)


def test_transport_map_quality_flags_a_torn_map() -> None:
    """The map distortion is < 2 for a smooth map and above the warning level for one that tears (10% of the
    vertices sent to random places), and the filter warns for the latter."""
    import pyvista as pv

    import fvfviz

    a = pv.Sphere(theta_resolution=30, phi_resolution=30)
    b = pv.Sphere(theta_resolution=24, phi_resolution=36)
    from scipy.spatial import cKDTree

    corr = cKDTree(b.points).query(a.points)[1]
    a.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], a.cell_centers().points)
    with warnings.catch_warnings():
        warnings.simplefilter("error", fvfviz.TransportQualityWarning)
        good = a.fvf_transport(b, "rot", correspondence=corr, n_functions=60)
    assert good.field_data["transported_map_distortion"][0] < 2.0
    bad = corr.copy()
    rng = np.random.default_rng(0)
    sel = rng.random(bad.size) < 0.1
    bad[sel] = rng.integers(0, b.n_points, int(sel.sum()))
    with pytest.warns(fvfviz.TransportQualityWarning, match="tears"):
        out = a.fvf_transport(b, "rot", correspondence=bad, n_functions=60)
    assert out.field_data["transported_map_distortion"][0] > maps.MAP_DISTORTION_WARN
    with pytest.warns(fvfviz.TransportQualityWarning, match="collapses"):
        out = a.fvf_transport(b, "rot", correspondence=np.zeros_like(corr), n_functions=60)
    assert out.field_data["transported_map_coverage"][0] < 0.01


def test_transport_torus_remeshed_keeps_harmonic_part() -> None:
    """Same torus, two meshings, the identity map (nearest vertex): each harmonic field (closed
    form above, not from the basis) arrives as the target's own, |cos| > 0.95 and L2 within 10%.
    Its Hodge potentials are ~0, so dropping the harmonic part would send it to ~0."""
    m1 = validate_mesh(*shapes.torus(48, 24))
    m2 = validate_mesh(*shapes.torus(40, 28))
    from scipy.spatial import cKDTree

    p2p = cKDTree(m2.vertices).query(m1.vertices)[1]
    s1 = fc.FVFSpace.build(m1, n_functions=60, n_basis_fields=60)
    s2 = fc.FVFSpace.build(m2, n_functions=60, n_basis_fields=60)
    for which in ("theta", "phi"):
        res = fc.transport(s1, s2, _torus_harmonic(m1, which), p2p)
        c, ratio = weighted_cos_and_ratio(m2, res.field, _torus_harmonic(m2, which))
        assert c > 0.95 and 0.9 < ratio < 1.1, (which, c, ratio)
        assert signed_cos(m2, res.field, _torus_harmonic(m2, which)) > 0.95



# --------------------------------------------------------------------------------------------
# Isometries: the default against the Hodge-potentials method, and what the camel-pose truth
# measures (issue 28, part 1: "no worse than today on the camel poses")


@pytest.fixture(scope="module")
def camel_isometry() -> tuple[fc.FVFSpace, fc.FVFSpace, np.ndarray]:
    """camel-gallop-01 and a remeshed copy of it (no vertex in common), the identity isometry as
    a closest-vertex map (snapping noise, as a scan correspondence has), N_f = 200 on both (the
    front ends' default, which the potentials method needs on the camel)."""
    v, f = _model("camel-gallop-01")
    vd, fd = _remesh(v, f)
    m1, m2 = validate_mesh(v, f), validate_mesh(vd, fd)
    p2p = cKDTree(vd).query(v)[1]
    return (fc.FVFSpace.build(m1, n_functions=200, n_basis_fields=10),
            fc.FVFSpace.build(m2, n_functions=200, n_basis_fields=10), p2p)


def _ambient_functions(x: np.ndarray) -> dict[str, np.ndarray]:
    """Smooth functions of the ambient position (the camel is centred with diagonal 1)."""
    x = 2.0 * x
    return {"x": x[:, 0], "z": x[:, 2], "xy": x[:, 0] * x[:, 1],
            "sin": np.sin(4 * x[:, 0]) * x[:, 2], "xyz": 4 * x[:, 0] * x[:, 1] * x[:, 2]}


def test_default_no_worse_than_potentials_on_an_exact_isometry(camel_isometry) -> None:
    """An exact isometry (the camel and its remeshing, closest-vertex map), fields given on the
    source (∇g and N × ∇g of smooth ambient g, the rotation and gradient fields), truth the same
    field on the target (the identity's push-forward): the default is within |cos| >= 0.97 and 5%
    in L2, with the right sign, and no worse than the Hodge-potentials method (the old default)
    in direction or in norm. Measured: default |cos| 0.982–0.990, ratio 0.993–1.025; potentials
    0.930–0.957, 0.899–1.031 (it smooths the field to N_f eigenfunctions). A default reverted to
    the potentials fails this test."""
    s1, s2, p2p = camel_isometry
    m1, m2 = s1.mesh, s2.mesh
    n1, n2 = dec.face_normals(m1), dec.face_normals(m2)
    pairs = {name: (fld(m1.vertices, m1.faces), fld(m2.vertices, m2.faces))
             for name, fld in FIELDS.items()}
    g1, g2 = _ambient_functions(m1.vertices), _ambient_functions(m2.vertices)
    for name in g1:
        a, b = dec.gradient(m1, g1[name]), dec.gradient(m2, g2[name])
        pairs[name] = (a, b)
        pairs[name + " rotated"] = (np.cross(n1, a), np.cross(n2, b))
    worst = {"pushforward": (1.0, 0.0), "potentials": (1.0, 0.0)}
    for name, (V, truth) in pairs.items():
        for method in worst:
            cos, ratio, signed = _scores(m2.vertices, m2.faces,
                                         fc.transport(s1, s2, V, p2p, method=method).field, truth)
            if method == "pushforward":
                assert cos >= 0.97 and 0.95 <= ratio <= 1.05 and signed >= 0.95, \
                    (name, cos, ratio, signed)
            worst[method] = (min(worst[method][0], cos), max(worst[method][1], abs(np.log(ratio))))
    assert worst["pushforward"][0] >= worst["potentials"][0], worst
    assert worst["pushforward"][1] <= worst["potentials"][1], worst


def _faces_moved_by_identity(m1: TriMesh, m2: TriMesh, V: np.ndarray) -> np.ndarray:
    """The exact push-forward of the identity map between two meshings of one surface: each
    source face's vector to the target face with the nearest barycenter (area-weighted mean
    where several land), the nearest source face's where none does, projected on the face."""
    b1, b2 = m1.vertices[m1.faces].mean(1), m2.vertices[m2.faces].mean(1)
    a1 = _areas(m1.vertices, m1.faces)
    near = cKDTree(b2).query(b1)[1]
    acc = np.zeros((m2.n_faces, 3))
    np.add.at(acc, near, a1[:, None] * V)
    wsum = np.bincount(near, weights=a1, minlength=m2.n_faces)
    hit = wsum > 0
    acc[hit] /= wsum[hit, None]
    acc[~hit] = V[cKDTree(b1).query(b2[~hit])[1]]
    return _tangent(m2.vertices, m2.faces, acc)


def test_fields_sampled_through_the_map_carry_its_noise(camel_isometry) -> None:
    """Why the camel-pose test (``test_transport_camel_poses_pullback``) pins
    ``method="potentials"``: its fields ``∇(g ∘ T)`` are sampled through the vertex map, so they
    carry the map's snapping. On an exact isometry with such a map, the exact push-forward of
    those fields (the identity's, computed here without fvfviz) is 16–32% longer than the truth
    ∇g that test uses (|cos| 0.87–0.91; the fields themselves are 19–42% longer), while the
    potentials method, which transports ``g ∘ T`` back through the functional map of the same
    map, undoes the snapping (|cos| 0.96–1.00, within 8%). So that criterion rewards inverting
    the map's own noise, not the push-forward: no push-forward of the given field meets it. (The
    default push-forward there: |cos| 0.89–0.91, ratio 1.33–1.54.)"""
    s1, s2, p2p = camel_isometry
    m1, m2 = s1.mesh, s2.mesh
    a1, a2 = _areas(m1.vertices, m1.faces), _areas(m2.vertices, m2.faces)
    for name, g in _smooth_functions(s2).items():
        V, truth = dec.gradient(m1, g[p2p]), dec.gradient(m2, g)
        inflation = np.sqrt((a1 * (V ** 2).sum(1)).sum() / (a2 * (truth ** 2).sum(1)).sum())
        _, exact_ratio = weighted_cos_and_ratio(m2, _faces_moved_by_identity(m1, m2, V), truth)
        assert inflation >= 1.1 and exact_ratio >= 1.1, (name, inflation, exact_ratio)
        if name in ("x", "phi1", "phi1*phi2"):
            cos, ratio = weighted_cos_and_ratio(
                m2, fc.transport(s1, s2, V, p2p, method="potentials").field, truth)
            assert cos >= 0.93 and 0.9 <= ratio <= 1.1, (name, cos, ratio)


def _graph_distance_stretch(m1: TriMesh, m2: TriMesh, p2p: np.ndarray) -> tuple[float, float]:
    """Mean and spread of log(d_N(T i, T j) / d_M(i, j)) over pairs 40–80 edges apart, d the
    edge-graph distance (Dijkstra from 40 random sources): 0 and the snapping's ~1% for an
    isometry."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import dijkstra

    def graph(m: TriMesh) -> sp.csr_matrix:
        e = m.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        a = sp.csr_matrix((np.linalg.norm(m.vertices[e[:, 0]] - m.vertices[e[:, 1]], axis=1),
                           (e[:, 0], e[:, 1])), shape=(m.n_vertices,) * 2)
        return a.maximum(a.T)

    src = np.random.default_rng(0).choice(m1.n_vertices, 40, replace=False)
    d1 = dijkstra(graph(m1), indices=src)
    d2 = dijkstra(graph(m2), indices=p2p[src])[:, p2p]
    h = m1.mean_edge_length
    sel = (d1 > 40 * h) & (d1 < 80 * h) & np.isfinite(d2)
    lr = np.log(d2[sel] / d1[sel])
    return float(lr.mean()), float(lr.std())


def test_camel_poses_map_is_not_an_isometry(camel_isometry) -> None:
    """The shipped camel-03 → camel-01 map stretches surface distances 40–80 edges long by 8% on
    average with a spread of 8% (measured: 0.082 ± 0.083 in log), where the exact isometry above
    reads 0.000 ± 0.012: so ∇g, the camel-pose test's truth for ``∇(g ∘ T)``, is the isometric
    answer, not the push-forward's (``dT(∇(g ∘ T)) = J Jᵀ ∇g``)."""
    s1, s2, p2p_iso = camel_isometry
    mean_iso, spread_iso = _graph_distance_stretch(s1.mesh, s2.mesh, p2p_iso)
    assert abs(mean_iso) < 0.01 and spread_iso < 0.03, (mean_iso, spread_iso)
    m1, m2, p2p = _pair("camel-gallop-03", "camel-gallop-01")
    mean, spread = _graph_distance_stretch(m1, m2, p2p)
    assert mean > 0.05 and spread > 0.05, (mean, spread)
