"""Operator algebra against closed forms: sphere, surfaces of revolution, torus (paper Figs. 3-4)."""

from __future__ import annotations

import numpy as np
import pytest

from fvfviz import core as fc
from fvfviz.core import dec, shapes, spectral_operator, validate_mesh
from fvfviz.core.mesh import TriMesh

from .conftest import rotation_field


def l2(m: TriMesh, V: np.ndarray) -> float:
    return float(np.sqrt(np.sum(dec.face_areas(m)[:, None] * V ** 2)))


def cos(m: TriMesh, V: np.ndarray, W: np.ndarray) -> float:
    return float(np.sum(dec.face_areas(m)[:, None] * V * W) / (l2(m, V) * l2(m, W)))


def fit_residual(m: TriMesh, fields: np.ndarray, V: np.ndarray) -> float:
    """Relative area-weighted residual of the least-squares fit of V in span(fields)."""
    w = np.sqrt(np.repeat(dec.face_areas(m), 3))
    F = fields.reshape(len(fields), -1).T * w[:, None]
    b = V.ravel() * w
    x, *_ = np.linalg.lstsq(F, b, rcond=None)
    return float(np.linalg.norm(F @ x - b) / np.linalg.norm(b))


@pytest.fixture(scope="module", params=[0, 1])
def rotated_sphere(request):
    """A level-4 icosphere in two arbitrary orientations, with its rotation matrix."""
    R = shapes.random_rotation(10 + request.param)
    v, f = shapes.icosphere(4)
    m = validate_mesh(v @ R.T, f)
    return m, fc.FVFSpace.build(m, n_functions=100, n_basis_fields=100)


def test_sphere_akvf_spans_rotations(rotated_sphere) -> None:
    m, S = rotated_sphere
    coeffs, res = fc.akvf(S, 4)
    fields = np.stack([S.field(c) for c in coeffs[:3]])
    for axis in np.eye(3):
        assert fit_residual(m, fields, rotation_field(m, axis)) < 0.05
    # the three Killing fields are separated from the rest
    assert res[:3].max() < 0.01 and res[3] > 10 * res[:3].max()
    assert np.allclose(np.diag(coeffs @ S.gram @ coeffs.T), 1.0)


def test_killing_energy_and_residuals(rotated_sphere) -> None:
    """The cached AKVF energy is ``CᵀC`` of the explicit commutator stack, and the residuals
    (from ``D_a`` alone) equal ``‖C a‖ / ‖D_a Λ‖`` to round-off; a second call reuses it."""
    _, S = rotated_sphere
    C = S.commutator_columns()
    E = S.killing_energy()
    assert np.abs(E - C.T @ C).max() < 1e-12 * np.abs(E).max()
    assert S.killing_energy() is E
    coeffs, res = fc.akvf(S, 5)
    lam = S.lb.evals / S.lb.evals[-1]
    for a, r in zip(coeffs, res, strict=True):
        ref = np.linalg.norm(C @ a) / np.linalg.norm(S.operator(a) * lam[None, :])
        assert abs(r - ref) < 1e-12 * max(ref, 1e-3)


def test_sphere_bracket_of_rotations(rotated_sphere) -> None:
    """[X_x, X_y] = -X_z for X_i = e_i × p (within 10% in L2, right sign)."""
    m, S = rotated_sphere
    X = [rotation_field(m, e) for e in np.eye(3)]
    a = [S.coefficients(V) for V in X]
    c, _ = fc.lie_bracket(S, a[0], a[1])
    B = S.field(c)
    assert l2(m, B + X[2]) < 0.10 * l2(m, X[2])
    assert cos(m, B, X[2]) < -0.99


def test_sphere_flow_rotates_function(rotated_sphere) -> None:
    m, S = rotated_sphere
    x, y = m.vertices[:, 0], m.vertices[:, 1]
    D = spectral_operator(m, S.lb, rotation_field(m, [0, 0, 1]))
    w = dec.vertex_areas(m)
    ft = fc.flow(S.lb, D, x, np.pi / 2)
    assert np.sqrt(np.sum(w * (ft + y) ** 2) / np.sum(w * y ** 2)) < 0.05
    # a list of times: one row per time; t = 0 is the projection of f itself
    seq = fc.flow(S.lb, D, x, [0.0, np.pi])
    assert seq.shape == (2, m.n_vertices)
    assert np.sqrt(np.sum(w * (seq[1] + x) ** 2) / np.sum(w * x ** 2)) < 0.05


def test_hat_flow_agrees_for_smooth_function(sphere4) -> None:
    m = sphere4
    V = rotation_field(m, [0, 0, 1])
    x, y = m.vertices[:, 0], m.vertices[:, 1]
    w = dec.vertex_areas(m)
    ft = fc.flow_hat(m, V, x, np.pi / 2)
    assert np.sqrt(np.sum(w * (ft + y) ** 2) / np.sum(w * y ** 2)) < 0.05


def test_sphere_covariant_derivative(rotated_sphere) -> None:
    """∇_{X_x} X_y = y (e_x - x p) on the unit sphere (tangential part of the ambient
    derivative e_y × X_x); 10% in L2."""
    m, S = rotated_sphere
    X = [rotation_field(m, e) for e in np.eye(3)]
    a = [S.coefficients(V) for V in X]
    N = S.field(fc.covariant_derivative(S, a[0], a[1]))
    p = m.vertices[m.faces].mean(axis=1)
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    ref = dec.tangent_part(m, p[:, 1:2] * (np.array([1.0, 0, 0]) - p[:, :1] * p))[0]
    assert l2(m, N - ref) < 0.10 * l2(m, ref)
    # metric compatibility: ∇_X X = 0 is false on the sphere but ∇_X X ⟂ X for Killing X
    n2 = S.field(fc.covariant_derivative(S, a[2], a[2]))
    assert abs(cos(m, n2, X[2])) < 0.05


def test_plane_covariant_derivative() -> None:
    """Unit square: ∇_X Y = (X·∇)Y. With X = ∇cos(πx) (a Neumann gradient) and
    Y = J∇(sin πx sin πy) (a rotated Dirichlet gradient):
    ∇_X Y = π³ sin πx (cos πx cos πy, sin πx sin πy)."""
    m = validate_mesh(*shapes.grid(40, 40))
    S = fc.FVFSpace.build(m, n_functions=120, n_basis_fields=120)
    x, y = m.vertices[m.faces].mean(axis=1)[:, :2].T
    z = 0 * x
    pi = np.pi
    X = np.stack([-pi * np.sin(pi * x), z, z], 1)
    Y = pi * np.stack([-np.sin(pi * x) * np.cos(pi * y), np.cos(pi * x) * np.sin(pi * y), z], 1)
    ref = pi ** 3 * np.sin(pi * x)[:, None] * np.stack(
        [np.cos(pi * x) * np.cos(pi * y), np.sin(pi * x) * np.sin(pi * y), z], 1)
    N = S.field(fc.covariant_derivative(S, S.coefficients(X), S.coefficients(Y)))
    assert l2(m, N - ref) < 0.10 * l2(m, ref)


def test_gradient_basis_complete_with_boundary() -> None:
    """Neumann gradients ⊕ rotated Dirichlet gradients represent a boundary-tangent rotational
    field J∇(sin πx sin πy). The remaining error is the O(h) error of P1 gradients: it halves
    with h (5.8%, 2.9% at 20, 40 cells a side)."""
    errs = []
    for n in (20, 40):
        m = validate_mesh(*shapes.grid(n, n))
        S = fc.FVFSpace.build(m, n_functions=60, n_basis_fields=60)
        x, y = m.vertices[m.faces].mean(axis=1)[:, :2].T
        V = np.stack([-np.pi * np.sin(np.pi * x) * np.cos(np.pi * y),
                      np.pi * np.cos(np.pi * x) * np.sin(np.pi * y), 0 * x], 1)
        errs.append(l2(m, S.field(S.coefficients(V)) - V) / l2(m, V))
    assert errs[1] < 0.035 and errs[0] / errs[1] > 1.8


@pytest.mark.filterwarnings("ignore::fvfviz.core.SplitEigenspaceWarning")
@pytest.mark.parametrize("shape", ["ellipsoid", "vase", "torus"])
def test_revolution_first_akvf_is_axis_rotation(shape) -> None:
    R = shapes.random_rotation(5)
    v, f = {"ellipsoid": shapes.ellipsoid, "vase": shapes.vase,
            "torus": lambda: shapes.torus(64, 32)}[shape]()
    m = validate_mesh(v @ R.T, f)
    S = fc.FVFSpace.build(m)
    coeffs, res = fc.akvf(S, 2)
    assert abs(cos(m, S.field(coeffs[0]), rotation_field(m, R[:, 2]))) > 0.97
    assert res[1] > 5 * res[0]


def test_bumpy_shape_has_no_killing_field() -> None:
    """A sphere with six bumps (30%) has no symmetry: its best AKVF residual is several times
    that of a spheroid (measured 0.043 vs 0.0086)."""
    v, f = shapes.icosphere(3)
    centers = np.random.default_rng(1).standard_normal((6, 3))
    bump = sum(0.3 * np.exp(-4.0 * np.sum((v - c / np.linalg.norm(c)) ** 2, 1)) for c in centers)
    S_b = fc.FVFSpace.build(validate_mesh(v * (1 + bump)[:, None], f), n_functions=60,
                            n_basis_fields=60)
    S_e = fc.FVFSpace.build(validate_mesh(*shapes.ellipsoid(nu=48, nz=25)), n_functions=60,
                            n_basis_fields=60)
    assert fc.akvf(S_b, 1)[1][0] > 3 * fc.akvf(S_e, 1)[1][0]


def torus_fields(m: TriMesh, R: float = 1.0, r: float = 0.4):
    c = m.vertices[m.faces].mean(axis=1)
    u = np.arctan2(c[:, 1], c[:, 0])
    rho = np.hypot(c[:, 0], c[:, 1])
    w = np.arctan2(c[:, 2], rho - R)
    V1 = np.stack([-c[:, 1], c[:, 0], 0 * u], 1)  # toroidal rotation
    V2 = r * np.stack([-np.sin(w) * np.cos(u), -np.sin(w) * np.sin(u), np.cos(w)], 1)  # poloidal
    return dec.tangent_part(m, V1)[0], dec.tangent_part(m, V2)[0], u


def test_torus_commuting_fields_paper_fig3() -> None:
    """|[V1, V2]| / |[V1, s V2]| is 1.1% at 96×48 and 0.63% at 128×64 (it is the O(h) error of
    representing the smooth fields), so the 1% target is checked at 128×64."""
    m = validate_mesh(*shapes.torus(128, 64))
    S = fc.FVFSpace.build(m, n_functions=150, n_basis_fields=150)
    V1, V2, u = torus_fields(m)
    s = 1.0 + 0.5 * np.cos(u)
    a1, a2, a3 = S.coefficients(V1), S.coefficients(V2), S.coefficients(s[:, None] * V2)
    b12 = S.field(fc.lie_bracket(S, a1, a2)[0])
    b13 = S.field(fc.lie_bracket(S, a1, a3)[0])
    assert l2(m, b12) <= 0.01 * l2(m, b13)
    # [V1, s V2] = V1(s) V2 = -0.5 sin(u) V2: parallel to V2
    ref = (-0.5 * np.sin(u))[:, None] * V2
    assert cos(m, b13, ref) > 0.95


@pytest.mark.filterwarnings("ignore::fvfviz.core.SplitEigenspaceWarning")
def test_truncation_trap_sphere() -> None:
    """Products of truncated operators are wrong in their high-frequency block.

    The plain projection of the whole commutator (``block=N_f``) is accurate when N_f ends at a
    complete eigenspace (N_f = 16: ℓ ≤ 3, 0.8% error) and fails when it cuts one (N_f = 13 cuts
    ℓ = 3: 74%); it also worsens as N_f grows (1.2% at 25, 2.3% at 49). The default, which
    compares only a leading block that ends at a spectral gap, stays below 1% for every N_f.
    """
    m = validate_mesh(*shapes.icosphere(4))
    X = [rotation_field(m, e) for e in np.eye(3)]
    full, default = {}, {}
    for nf in (13, 16, 25, 49):
        S = fc.FVFSpace.build(m, n_functions=nf, n_basis_fields=30)
        a0, a1 = S.coefficients(X[0]), S.coefficients(X[1])
        for store, blk in ((full, nf), (default, None)):
            c, _ = fc.lie_bracket(S, a0, a1, block=blk)
            store[nf] = l2(m, S.field(c) + X[2]) / l2(m, X[2])
    assert full[13] > 10 * full[16] and full[13] > 0.3
    assert full[49] > full[16]
    assert max(default.values()) < 0.01


def test_transport_between_different_connectivity() -> None:
    """M = icosphere, N = a rotated UV-sphere: T(p) = Q p; a rotation about k maps to one about Qk."""
    Q = shapes.random_rotation(7)
    m1 = validate_mesh(*shapes.icosphere(4))
    v2, f2 = shapes.ellipsoid(1.0, 1.0, nu=64, nz=40)
    m2 = validate_mesh(v2 @ Q.T, f2)
    S1 = fc.FVFSpace.build(m1, n_functions=60, n_basis_fields=60)
    S2 = fc.FVFSpace.build(m2, n_functions=60, n_basis_fields=60)
    from scipy.spatial import cKDTree

    _, p2p = cKDTree(m2.vertices).query(m1.vertices @ Q.T)
    k = np.array([0.3, -0.4, 0.87])
    a1 = S1.coefficients(rotation_field(m1, k))
    expected = rotation_field(m2, Q @ k)
    for method in ("potentials", "operator"):
        res = fc.transport(S1, S2, S1.field(a1), p2p, method=method)
        assert cos(m2, res.field, expected) > 0.95, method
        assert cos(m2, S2.field(res.coeffs), expected) > 0.95, method
    V3 = fc.differential_transport(m1, m2, rotation_field(m1, k), p2p)
    assert cos(m2, V3, expected) > 0.9


def test_design_zeros_and_killing_gives_rotation(sphere4) -> None:
    m = sphere4
    S = fc.FVFSpace.build(m, n_functions=49, n_basis_fields=60)
    top = int(np.argmax(m.vertices[:, 2]))
    bottom = int(np.argmin(m.vertices[:, 2]))
    a, _ = fc.design(S, zeros=[top, bottom], killing=1.0)
    assert abs(cos(m, S.field(a), rotation_field(m, [0, 0, 1]))) > 0.97


def test_design_direction_constraint(sphere4) -> None:
    """One direction v at a point p plus the Killing term: the least-norm Killing field with
    V(p) = v is the rotation about p × v (any rotation about k has V(p) = k × p)."""
    m = sphere4
    S = fc.FVFSpace.build(m, n_functions=49, n_basis_fields=60)
    face = 100
    p = m.vertices[m.faces[face]].mean(axis=0)
    target = rotation_field(m, [0, 0, 1])[face] * 2.0
    a, _ = fc.design(S, directions=[(face, target)], killing=1.0)
    V = S.field(a)
    assert np.dot(V[face], target) / (np.linalg.norm(V[face]) * np.linalg.norm(target)) > 0.99
    assert abs(cos(m, V, rotation_field(m, np.cross(p, target)))) > 0.97


def test_design_symmetric_and_antisymmetric(sphere4) -> None:
    """Reflection x → -x: X_x is symmetric, X_y and X_z anti-symmetric."""
    m = sphere4
    S = fc.FVFSpace.build(m, n_functions=49, n_basis_fields=60)
    sm = fc.self_map(m, S.lb, reflection_normal=[1, 0, 0], center=[0, 0, 0])
    assert sm.mean_distance < 0.05 and sm.orthogonality_error < 0.05
    a, _ = fc.design(S, killing=1.0, symmetries=[(sm.fmap, 1.0)])
    assert fit_residual(m, rotation_field(m, [1, 0, 0])[None], S.field(a)) < 0.1
    a, _ = fc.design(S, killing=1.0, antisymmetries=[(sm.fmap, 1.0)])
    F = np.stack([rotation_field(m, [0, 1, 0]), rotation_field(m, [0, 0, 1])])
    assert fit_residual(m, F, S.field(a)) < 0.1


def test_joint_design_agrees_across_shapes_paper_fig12() -> None:
    """Conflicting direction constraints on two meshes of one sphere: designed separately the
    fields disagree (~57°); coupled by the functional map they agree within a few degrees."""
    m1 = validate_mesh(*shapes.icosphere(4))
    m2 = validate_mesh(*shapes.ellipsoid(1.0, 1.0, nu=64, nz=40))
    S1 = fc.FVFSpace.build(m1, n_functions=49, n_basis_fields=60)
    S2 = fc.FVFSpace.build(m2, n_functions=49, n_basis_fields=60)
    from scipy.spatial import cKDTree

    _, p2p_21 = cKDTree(m1.vertices).query(m2.vertices)
    _, p2p_12 = cKDTree(m2.vertices).query(m1.vertices)
    C12 = fc.fmap_from_p2p(S2.lb, S1.lb, p2p_21)  # coefficients on 1 -> on 2
    rng = np.random.default_rng(0)
    R1, R2 = rotation_field(m1, [1, 1, 0]), rotation_field(m2, [0, 1, 1])
    c1 = {"directions": [(i, R1[i]) for i in rng.choice(m1.n_faces, 4, replace=False)],
          "killing": 1.0}
    c2 = {"directions": [(i, R2[i]) for i in rng.choice(m2.n_faces, 4, replace=False)],
          "killing": 1.0}

    def mean_angle(a1, a2) -> float:
        V = fc.transport(S1, S2, S1.field(a1), p2p_12).field
        W = S2.field(a2)
        c = np.einsum("ij,ij->i", V, W) / np.linalg.norm(V, axis=1) / np.linalg.norm(W, axis=1)
        return float(np.degrees(np.arccos(np.clip(c, -1, 1))).mean())

    separate = mean_angle(fc.design(S1, **c1)[0], fc.design(S2, **c2)[0])
    (b1, b2), _ = fc.joint_design([S1, S2], [c1, c2], [(0, 1, C12, 1.0)])
    joint = mean_angle(b1, b2)
    assert separate > 30 and joint < 10 and joint < separate / 5


def test_symmetrize_is_flow_invariant() -> None:
    R = shapes.random_rotation(2)
    v, f = shapes.ellipsoid(nu=64, nz=33)
    m = validate_mesh(v @ R.T, f)
    S = fc.FVFSpace.build(m)
    a = fc.akvf(S, 1)[0][0]
    D = S.operator(a)
    f0 = (m.vertices @ R[:, 0] > 0.3).astype(float)  # an off-axis indicator
    fs, k = fc.symmetrize(S.lb, D, f0)
    assert 2 <= k < S.n_functions // 2
    w = dec.vertex_areas(m)
    for t in (0.5, 2.0):
        moved = fc.flow(S.lb, D, fs, t)
        assert np.sqrt(np.sum(w * (moved - fs) ** 2) / np.sum(w * fs ** 2)) < 0.02
    # the original indicator is not invariant
    moved = fc.flow(S.lb, D, f0, 2.0)
    proj = S.lb.reconstruct(S.lb.project(f0))
    assert np.sqrt(np.sum(w * (moved - proj) ** 2) / np.sum(w * proj ** 2)) > 0.3


def test_killing_baseline_sphere_and_ellipsoid() -> None:
    m = validate_mesh(*shapes.icosphere(3))
    F, E = fc.killing_baseline(m, 4)
    for axis in np.eye(3):
        assert fit_residual(m, F[:3], rotation_field(m, axis)) < 0.05
    assert E[3] > 10 * abs(E[:3]).max()
    v, f = shapes.ellipsoid(nu=48, nz=25)
    me = validate_mesh(v, f)
    Fe, _ = fc.killing_baseline(me, 1)
    assert abs(cos(me, Fe[0], rotation_field(me, [0, 0, 1]))) > 0.97


def test_bad_arguments(sphere3) -> None:
    S = fc.FVFSpace.build(sphere3, n_functions=16, n_basis_fields=10)
    with pytest.raises(ValueError, match="coefficients"):
        S.operator(np.zeros(3))
    with pytest.raises(ValueError, match=r"1\.\.10"):
        fc.akvf(S, 11)
    with pytest.raises(ValueError, match="no constraints"):
        fc.design(S)
    with pytest.raises(ValueError, match="one target vertex index per source vertex"):
        fc.fmap_from_p2p(S.lb, S.lb, np.zeros(3, int))
    with pytest.raises(ValueError, match="exactly one"):
        fc.self_map(sphere3, S.lb)
    with pytest.raises(ValueError, match=r"\(16, 16\)"):
        fc.design(S, symmetries=[(np.eye(3), 1.0)])


@pytest.mark.filterwarnings("ignore::fvfviz.core.SplitEigenspaceWarning")
def test_product_block_ends_at_an_eigenspace(sphere3) -> None:
    """The default product block never cuts an eigenspace, even when [N_f/4, N_f/3] lies inside
    one (N_f = 25 on an icosphere: 6..8 are inside the five ℓ = 2 harmonics, indices 4..8)."""
    from fvfviz.core.eigsolve import DEGENERATE_RTOL

    for nf in (16, 25, 36, 49):
        S = fc.FVFSpace.build(sphere3, n_functions=nf, n_basis_fields=8)
        k, lam = S.product_block(), S.lb.evals
        assert lam[k] - lam[k - 1] > DEGENERATE_RTOL * lam[k], (nf, k)
    assert fc.FVFSpace.build(sphere3, n_functions=25, n_basis_fields=8).product_block() == 9


def test_killing_baseline_on_real_scans() -> None:
    """The bunny scan made CHOLMOD fail ("not positive definite") with the pointwise edge
    curvature; with the ratio of integrated defect to area its Killing energy is positive
    definite (smallest eigenvalue ~490 by a far-shifted eigsh), and the baseline runs quietly.
    The cat's slivers make even that energy indefinite: the shift moves below the spectrum and
    the user is told."""
    import warnings

    pytest.importorskip("pyvista")
    from fvfviz import core_mesh, datasets

    bunny = core_mesh(datasets.model("bunny")).tri
    with warnings.catch_warnings():
        warnings.simplefilter("error", fc.IndefiniteEnergyWarning)
        F, E = fc.killing_baseline(bunny, 2)
    assert np.isfinite(F).all() and (E > 0).all() and E[0] <= E[1]
    cat = core_mesh(datasets.model("cat-00")).tri
    with pytest.warns(fc.IndefiniteEnergyWarning, match="indefinite"):
        F, E = fc.killing_baseline(cat, 1)
    assert np.isfinite(F).all()


def test_differential_transport_ignores_faces_the_map_collapses() -> None:
    """Identity map on a sphere, except that a tenth of the vertices go to a neighbour (as a
    vertex-to-vertex map between different meshes does): the faces it collapses have a singular
    differential and must push nothing. Truth: scrambling the field on exactly those faces
    leaves the result unchanged (it changes with ``min_area_ratio=0``), and the rotation is
    still carried to itself."""
    m = validate_mesh(*shapes.icosphere(4))
    rng = np.random.default_rng(2)
    p2p = np.arange(m.n_vertices)
    e = m.edges[rng.choice(len(m.edges), m.n_vertices // 10, replace=False)]
    p2p[e[:, 0]] = e[:, 1]
    f = p2p[m.faces]
    collapsed = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 0] == f[:, 2])
    assert collapsed.sum() > 100
    V = rotation_field(m, [0.3, -0.4, 0.87])
    W = V.copy()
    W[collapsed] = 1e3 * rng.standard_normal((collapsed.sum(), 3))
    W = dec.tangent_part(m, W)[0]  # scrambled, but tangent
    fair = fc.differential_transport(m, m, V, p2p)
    np.testing.assert_allclose(fc.differential_transport(m, m, W, p2p), fair, rtol=0, atol=1e-12)
    naive = fc.differential_transport(m, m, W, p2p, min_area_ratio=0.0)
    assert np.abs(naive - fair).max() > 1.0
    assert cos(m, fair, V) > 0.9
    with pytest.raises(ValueError, match="min_area_ratio"):
        fc.differential_transport(m, m, V, p2p, min_area_ratio=-1.0)


def test_degenerate_killing_space_comes_in_a_canonical_basis() -> None:
    """The sphere's three rotations tie in residual, so which basis of their span an eigensolver
    returns depends on round-off. akvf returns one fixed by the span and the mesh's placement:
    two computations that differ in basis size and precision give the same three fields (cos >
    0.999, where the raw eigenvectors agree only to cos 0.4-0.9), each unit and orthogonal."""
    v, f = shapes.icosphere(4)
    m = validate_mesh(v @ shapes.random_rotation(4).T, f)
    A = dec.face_areas(m)
    fields = []
    for nd, dtype in ((80, np.float32), (100, np.float64)):
        S = fc.FVFSpace.build(m, n_functions=100, n_basis_fields=nd, dtype=dtype)
        a, r = fc.akvf(S, 4)
        assert r[2] - r[0] < 1e-3 * r[0] < r[3] - r[2]  # three tied, the fourth apart
        assert np.allclose(a @ S.gram @ a.T, np.eye(4), atol=1e-8)
        fields.append(np.stack([S.field(x) for x in a]))
    F, G = fields
    cos = np.einsum("r,krc,krc->k", A, F, G)  # unit fields: the cosines
    assert np.all(cos > 0.999), cos


def test_the_cache_and_build_give_the_same_space() -> None:
    """One construction path: a space from SpaceCache.get (what the filters use) equals the one
    FVFSpace.build gives for the same parameters, to the last bit, on a mesh where the requested
    N_f cuts an eigenspace (both end at the same gap) and with harmonic fields (torus)."""
    from fvfviz.core.cache import SpaceCache

    m = validate_mesh(*shapes.torus(32, 16))
    a = fc.FVFSpace.build(m, n_functions=28, n_basis_fields=24)
    b = SpaceCache().get(m, n_functions=28, n_basis_fields=24, basis="gradient")
    assert a.n_functions == b.n_functions == 27  # 28 cuts a pair of eigenvalues of the torus
    assert np.array_equal(a.lb.evecs, b.lb.evecs) and np.array_equal(a.ops, b.ops)
    assert np.array_equal(a.gram, b.gram)


def test_akvf_residuals_are_the_commutator_residuals() -> None:
    """akvf reports r(V) from the quadratic forms (O(N_D^3)); it must equal the residual of the
    field's own operator, commutator_residual (formed entry by entry), to round-off."""
    m = validate_mesh(*shapes.ellipsoid(nu=32, nz=17))
    S = fc.FVFSpace.build(m, n_functions=40, n_basis_fields=30, dtype=np.float64)
    coeffs, res = fc.akvf(S, 8)
    direct = [fc.commutator_residual(S.lb, S.operator(a)) for a in coeffs]
    np.testing.assert_allclose(res, direct, rtol=1e-9)
