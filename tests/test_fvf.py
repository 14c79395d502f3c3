"""The FVF operator: Lemmas 4.1-4.3, analytic answers, convergence, the pyFM cross-check."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from fvfviz.core import (
    NonTangentFieldWarning,
    dec,
    face_operator,
    hat_operator,
    laplacian_eigenbasis,
    shapes,
    spectral_operator,
    spectral_operators,
    to_spectral,
    validate_mesh,
    vector_field_basis,
)

from .conftest import random_tangent_field, rotation_field


def test_rows_sum_to_zero(bumpy_mesh) -> None:
    D = hat_operator(bumpy_mesh, random_tangent_field(bumpy_mesh))
    assert np.abs(D @ np.ones(bumpy_mesh.n_vertices)).max() < 1e-13 * abs(D).max()


def test_matches_hat_basis_formula(bumpy_mesh) -> None:
    """D_V = W⁻¹ S with S_ij = (1/6)⟨N×E_j, V⟩ assembled edge by edge (the cotan-formula form of Eq. 10)."""
    m = bumpy_mesh
    V = random_tangent_field(m, 1)
    N = dec.face_normals(m)
    v, f = m.vertices, m.faces
    S = np.zeros((m.n_vertices, m.n_vertices))
    for r in range(m.n_faces):
        for j in range(3):
            E = v[f[r, (j + 2) % 3]] - v[f[r, (j + 1) % 3]]
            s = np.dot(np.cross(N[r], E), V[r]) / 6.0
            for i in range(3):
                if i != j:
                    S[f[r, i], f[r, j]] += s
    S -= np.diag(S.sum(axis=1))
    D = hat_operator(m, V).toarray()
    assert np.abs(D - S / dec.vertex_areas(m)[:, None]).max() < 1e-12 * np.abs(D).max()


def test_sphere_rotation_derivative_of_x_is_minus_y() -> None:
    """V = e_z × p: D_V x = -y and D_V z = 0. The discretization error (P averages faces to
    vertices) is 0.35% in relative weighted L2 at level 4 and falls by ≥ 2.5× per refinement
    (measured h^1.6)."""
    errs = []
    for s in (3, 4, 5):
        m = validate_mesh(*shapes.icosphere(s))
        D = hat_operator(m, rotation_field(m, [0, 0, 1]))
        w = dec.vertex_areas(m)
        x, y, z = m.vertices.T
        e = D @ x + y
        errs.append(np.sqrt(np.sum(w * e ** 2) / np.sum(w * y ** 2)))
        assert np.sqrt(np.sum(w * (D @ z) ** 2) / np.sum(w * z ** 2)) < 2 * errs[-1]
    assert errs[1] < 5e-3
    assert errs[0] / errs[1] > 2.5 and errs[1] / errs[2] > 2.5


def test_lemma_4_1_face_operator_determines_field(bumpy_mesh) -> None:
    """D^F_V determines V: recover V face by face from its two independent entries."""
    m = bumpy_mesh
    V = random_tangent_field(m, 2)
    DF = face_operator(m, V)
    g = dec.hat_gradients(m)
    vals = np.asarray(DF[np.repeat(np.arange(m.n_faces), 3), m.faces.ravel()]).reshape(-1, 3)
    # V lies in span(∇γ_1, ∇γ_2); solve the 2x2 Gram system per face
    B = g[:, 1:, :]
    G = np.einsum("rix,rjx->rij", B, B)
    coef = np.linalg.solve(G, vals[:, 1:, None])[..., 0]
    V_rec = np.einsum("ri,rix->rx", coef, B)
    assert np.abs(V_rec - V).max() < 1e-10 * np.abs(V).max()
    V2 = V.copy()
    V2[7] *= 1.5
    assert abs(face_operator(m, V2) - DF).max() > 1e-3


def test_lemma_4_2_metric_invariance(bumpy_mesh) -> None:
    """Same connectivity, new embedding, V2 = A_r V1 with A_r the per-triangle affine map."""
    m1 = bumpy_mesh
    rng = np.random.default_rng(7)
    v2 = m1.vertices * [1.0, 2.0, 0.5] + 0.05 * rng.standard_normal(m1.vertices.shape)
    m2 = validate_mesh(v2, m1.faces)
    V1 = random_tangent_field(m1, 3)
    e1 = m1.vertices[m1.faces[:, 1:]] - m1.vertices[m1.faces[:, :1]]  # (m, 2, 3)
    e2 = m2.vertices[m2.faces[:, 1:]] - m2.vertices[m2.faces[:, :1]]
    G = np.einsum("rix,rjx->rij", e1, e1)
    coef = np.linalg.solve(G, np.einsum("rix,rx->ri", e1, V1)[..., None])[..., 0]
    V2 = np.einsum("ri,rix->rx", coef, e2)
    D1, D2 = face_operator(m1, V1), face_operator(m2, V2)
    assert abs(D1 - D2).max() < 1e-10 * abs(D1).max()
    # ...while D_V = P D^F is not invariant (P depends on the areas)
    assert abs(hat_operator(m1, V1) - hat_operator(m2, V2)).max() > 1e-3


@pytest.mark.parametrize("name", ["bumpy_mesh", "disk_mesh", "torus_mesh"])
def test_lemma_4_3_integration_by_parts(name, request) -> None:
    """Σ w (D_V f) = -Σ w f div(V) to round-off (our div has the standard sign)."""
    m = request.getfixturevalue(name)
    V = random_tangent_field(m, 4)
    f = np.random.default_rng(5).standard_normal(m.n_vertices)
    w = dec.vertex_areas(m)
    lhs = np.sum(w * (hat_operator(m, V) @ f))
    rhs = -np.sum(w * f * dec.divergence(m, V))
    scale = np.sum(np.abs(w * (hat_operator(m, V) @ f)))
    assert abs(lhs - rhs) < 1e-12 * scale


def test_product_rule_error_converges() -> None:
    """Paper inset: e_h = D(fg) - (g Df + f Dg) falls under refinement; fit the log-log slope."""
    hs, errs = [], []
    for s in range(1, 6):
        m = validate_mesh(*shapes.icosphere(s))
        x = m.vertices
        f, g = x[:, 0] + x[:, 2] ** 2, np.sin(2 * x[:, 1]) + x[:, 0] * x[:, 2]
        c = m.vertices[m.faces].mean(axis=1)
        V = dec.tangent_part(m, np.cross([0.3, 1.0, 0.2], c) + np.array([1.0, 0.0, 0.5]))[0]
        D = hat_operator(m, V)
        e = D @ (f * g) - (g * (D @ f) + f * (D @ g))
        w = dec.vertex_areas(m)
        errs.append(np.sqrt(np.sum(w * e ** 2)))
        hs.append(np.linalg.norm(x[m.edges[:, 0]] - x[m.edges[:, 1]], axis=1).mean())
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert slope > 1.5, f"product-rule error slope {slope:.2f}"
    assert np.all(np.diff(errs) < 0)


def test_non_tangent_field_warns_and_projects(sphere3) -> None:
    V = rotation_field(sphere3, [0, 0, 1])
    Vn = V + 0.3 * np.abs(V).max() * dec.face_normals(sphere3)
    with pytest.warns(NonTangentFieldWarning, match="not tangent"):
        D = hat_operator(sphere3, Vn)
    assert abs(D - hat_operator(sphere3, V)).max() < 1e-12
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hat_operator(sphere3, V)
        # a smooth field sampled at centroids is O(h) off the faces: projected without a warning
        c = sphere3.vertices[sphere3.faces].mean(axis=1)
        hat_operator(sphere3, np.cross([0.0, 0.0, 1.0], c))


def test_field_shape_errors(sphere3) -> None:
    with pytest.raises(ValueError, match="per-vertex field"):
        hat_operator(sphere3, np.zeros((sphere3.n_vertices, 3)))
    with pytest.raises(ValueError, match="NaN"):
        hat_operator(sphere3, np.full((sphere3.n_faces, 3), np.nan))


def test_spectral_operator_paths_agree(bumpy_mesh) -> None:
    m = bumpy_mesh
    lb = laplacian_eigenbasis(m, 20)
    V = random_tangent_field(m, 6)
    a = to_spectral(lb, hat_operator(m, V))
    b = spectral_operator(m, lb, V)
    assert np.abs(a - b).max() < 1e-11 * np.abs(a).max()


def test_spectral_rotation_is_antisymmetric_on_sphere(sphere4) -> None:
    """A Killing field's operator is skew-adjoint: D^LB nearly anti-symmetric, and block diagonal
    on complete eigenspaces (it commutes with Δ)."""
    lb = laplacian_eigenbasis(sphere4, 16)
    D = spectral_operator(sphere4, lb, rotation_field(sphere4, [0.2, -0.5, 1.0]))
    assert np.abs(D + D.T).max() < 0.01 * np.abs(D).max()
    off = D.copy()
    for a, b in [(0, 1), (1, 4), (4, 9), (9, 16)]:
        off[a:b, a:b] = 0
    assert np.abs(off).max() < 0.01 * np.abs(D).max()


def test_project_operator_recovers_combination(torus_mesh) -> None:
    """The one operator-to-field projection (FVFSpace.project_operator) recovers a combination of
    the basis operators exactly, and its residual measures the part outside their span."""
    from fvfviz.core import FVFSpace

    space = FVFSpace.build(torus_mesh, n_functions=40, n_basis_fields=12)
    a = np.random.default_rng(8).standard_normal(12)
    D = space.operator(a)
    coeffs, rel = space.project_operator(D)
    assert np.allclose(coeffs, a, atol=1e-9) and rel < 1e-10
    assert np.allclose(space.field(coeffs), space.field(a))
    E = np.random.default_rng(9).standard_normal(D.shape)  # mostly outside the span
    _, rel_out = space.project_operator(D + E)
    assert rel_out > 0.5


def test_operator_basis_chunking_is_exact(bumpy_mesh) -> None:
    lb = laplacian_eigenbasis(bumpy_mesh, 10)
    vb = vector_field_basis(bumpy_mesh, 12, lb=lb)
    full = spectral_operators(bumpy_mesh, lb, vb)
    # chunks of 37 vertices (and a last, shorter one) change nothing but round-off
    assert np.allclose(spectral_operators(bumpy_mesh, lb, vb, chunk_vertices=37), full, atol=1e-13,
                       rtol=0)
    # the face-by-face formula of Eq. 12, summed directly
    grad = np.einsum("rjx,rjl->rxl", dec.hat_gradients(bumpy_mesh), lb.evecs[bumpy_mesh.faces])
    abar = (dec.face_areas(bumpy_mesh) / 3)[:, None] * lb.evecs[bumpy_mesh.faces].sum(axis=1)
    direct = np.einsum("rk,irx,rxl->ikl", abar, vb.fields, grad)
    assert np.allclose(full, direct, atol=1e-13 * np.abs(direct).max(), rtol=0)
    # few fields take the face-by-face path
    few = spectral_operators(bumpy_mesh, lb, vb.fields[:3])
    assert np.allclose(few, direct[:3], atol=1e-13 * np.abs(direct).max(), rtol=0)
    single = spectral_operators(bumpy_mesh, lb, vb, dtype=np.float32)
    assert np.abs(single - full).max() < 1e-5 * np.abs(full).max()


def test_matches_pyfm_orientation_op(bumpy_mesh) -> None:
    geometry = pytest.importorskip("pyFM.mesh.geometry")
    m = bumpy_mesh
    V = random_tangent_field(m, 9)
    ref = geometry.get_orientation_op(V, m.vertices, m.faces, dec.face_normals(m),
                                      dec.vertex_areas(m), rotated=True)
    D = hat_operator(m, V)
    assert abs(D - ref).max() < 1e-12 * abs(D).max()


@pytest.mark.filterwarnings("ignore::fvfviz.core.SplitEigenspaceWarning")
@pytest.mark.parametrize("shape", ["sphere", "torus", "grid"])
def test_ring_products_match_face_sum(shape) -> None:
    """The per-vertex ring products equal the plain face-by-face sum (an independent float64
    implementation of Eq. 12) to round-off, for all three kinds of fields: gradients and rotated
    gradients of LB columns ((anti)symmetric path), harmonic fields (torus: any per-face field),
    Dirichlet rotated gradients (grid: gradients of other vertex functions), and for a plain
    array of fields; in several chunks and in float32."""
    from fvfviz.core import LBBasis
    from fvfviz.core.fvf import _basis_parts, _lb_sources, _operator_basis_by_faces

    m = validate_mesh(*{"sphere": shapes.icosphere(3), "torus": shapes.torus(40, 20),
                        "grid": shapes.grid(20, 20)}[shape])
    lb = laplacian_eigenbasis(m, 40)
    vb = vector_field_basis(m, 30, lb=lb)
    assert _lb_sources(vb, lb) is not None
    parts = _basis_parts(vb, lb)
    kinds = {"sphere": (False, False), "torus": (False, True), "grid": (True, False)}[shape]
    assert (bool(parts.funcs), parts.face is not None) == kinds
    ref = _operator_basis_by_faces(m, lb, vb.fields)
    scale = np.abs(ref).max()
    assert np.abs(spectral_operators(m, lb, vb) - ref).max() < 1e-13 * scale
    assert np.abs(spectral_operators(m, lb, vb, chunk_vertices=37) - ref).max() < 1e-13 * scale
    assert np.abs(spectral_operators(m, lb, vb, dtype=np.float32) - ref).max() < 1e-5 * scale
    assert np.abs(spectral_operators(m, lb, np.asarray(vb.fields)) - ref).max() < 1e-13 * scale
    import fvfviz.core.fvf as fvf_mod

    fvf_mod.ROTATED_SIXTH = False  # the (m, l)-antisymmetric path only (restored below)
    try:
        assert np.abs(spectral_operators(m, lb, vb) - ref).max() < 1e-13 * scale
    finally:
        fvf_mod.ROTATED_SIXTH = True
    # another LB basis (a flipped column): the recorded sources do not apply (the fields are
    # taken as gradients of the recipe's functions instead) and the result is still exact
    evecs = lb.evecs.copy()
    evecs[:, 2] *= -1
    other = LBBasis(lb.evals, evecs, lb.mass, lb.mesh_key)
    assert _lb_sources(vb, other) is None and _basis_parts(vb, other).lb is None
    direct = _operator_basis_by_faces(m, other, vb.fields)
    assert np.abs(spectral_operators(m, other, vb) - direct).max() < 1e-13 * scale


def test_sources_survive_truncate_and_save(tmp_path, bumpy_mesh) -> None:
    from fvfviz.core import VectorFieldBasis

    lb = laplacian_eigenbasis(bumpy_mesh, 20)
    vb = vector_field_basis(bumpy_mesh, 12, lb=lb)
    vb.save(tmp_path / "vb.npz")
    back = VectorFieldBasis.load(tmp_path / "vb.npz")
    assert back.sources_key == vb.sources_key and np.array_equal(back.sources, vb.sources)
    t = vb.truncate(5)
    assert t.sources is not None and np.array_equal(t.sources, vb.sources[:5])


def _rotated_products(m, B: np.ndarray) -> np.ndarray:
    """``R[k, m, l] = Σ_r A_r φ̄_k(r) ⟨N × ∇φ_m, ∇φ_l⟩_r`` face by face, in float64, from the
    mesh's own geometry (not through fvfviz's forms)."""
    from fvfviz.core import dec

    v = m.vertices[m.faces]
    nrm = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    G = np.einsum("rjc,rjn->rnc", dec.hat_gradients(m), B[m.faces])  # (F, n, 3)
    return np.einsum("r,rk,rmc,rlc->kml", dec.face_areas(m), B[m.faces].mean(axis=1),
                     np.cross(nrm[:, None, :], G), G)


@pytest.mark.filterwarnings("ignore::fvfviz.core.SplitEigenspaceWarning")
@pytest.mark.parametrize("shape", ["sphere", "torus", "grid"])
def test_rotated_products_totally_antisymmetric_iff_closed(shape) -> None:
    """The identity behind the third of the rotated products (``_rotated_from_pairs``):
    on closed meshes ``∫ φ_k ⟨N × ∇φ_m, ∇φ_l⟩`` is antisymmetric in (m, l) and in (k, m) to
    round-off; with boundary (grid) only in (m, l), far from round-off in (k, m)."""
    m = validate_mesh(*{"sphere": shapes.icosphere(2), "torus": shapes.torus(16, 8),
                        "grid": shapes.grid(8, 8)}[shape])
    R = _rotated_products(m, laplacian_eigenbasis(m, 20).evecs)
    s = np.abs(R).max()
    assert np.abs(R + R.transpose(0, 2, 1)).max() < 1e-13 * s
    km = np.abs(R + R.transpose(1, 0, 2)).max()
    if m.is_closed:
        assert km < 1e-13 * s
    else:
        assert km > 0.1 * s


def test_rotated_from_pairs_rebuilds_the_tensor() -> None:
    """A random totally antisymmetric tensor is rebuilt exactly for the source rows m < s from
    its pairs within the sources (all rows) and its pairs within the others (source rows): a
    wrong sign or transposition in any of the three pieces would show."""
    from itertools import permutations

    from fvfviz.core.fvf import _rotated_from_pairs

    rng = np.random.default_rng(3)
    n, s = 9, 4
    A = np.zeros((n, n, n))
    base = rng.standard_normal((n, n, n))
    for p in permutations(range(3)):
        sign = np.linalg.det(np.eye(3)[list(p)])
        A += sign * base.transpose(p)
    R = _rotated_from_pairs(A[:, :s, :s].copy(), A[:s, s:, s:].copy())
    assert R.shape == (n, s, n)
    assert np.abs(R - A[:, :s, :]).max() < 1e-13
    # only totally antisymmetric tensors are determined by these pieces: a merely
    # (m, l)-antisymmetric one is not rebuilt
    B = base - base.transpose(0, 2, 1)
    assert np.abs(_rotated_from_pairs(B[:, :s, :s], B[:s, s:, s:]) - B[:, :s, :]).max() > 0.1
