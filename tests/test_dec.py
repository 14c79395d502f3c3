"""DEC operators: exact identities (to round-off) and the Hodge spectrum."""

from __future__ import annotations

import numpy as np
import pytest

from fvfviz.core import dec, shapes, smallest_eigenpairs, validate_mesh

from .conftest import random_tangent_field


@pytest.mark.parametrize("name", ["sphere3", "torus_mesh", "disk_mesh", "bumpy_mesh"])
def test_d1_d0_is_exactly_zero(name, request) -> None:
    m = request.getfixturevalue(name)
    P = dec.d1(m) @ dec.d0(m)
    P.eliminate_zeros()
    assert P.nnz == 0


def test_cotan_laplacian_identities(bumpy_mesh) -> None:
    m = bumpy_mesh
    L = dec.cotan_laplacian(m)
    assert abs(L - L.T).max() == 0.0
    assert np.abs(L @ np.ones(m.n_vertices)).max() < 1e-12 * abs(L).max()
    # P1 Galerkin: L = G^T diag(A) G and = d0^T M1 d0 (Whitney)
    G = dec.gradient_matrix(m)
    A = np.repeat(dec.face_areas(m), 3)
    assert abs(L - (G.T @ (G.multiply(A[:, None]))).tocsr()).max() < 1e-12 * abs(L).max()
    D0 = dec.d0(m)
    assert abs(L - D0.T @ dec.whitney_mass(m) @ D0).max() < 1e-12 * abs(L).max()


@pytest.mark.parametrize("name", ["bumpy_mesh", "disk_mesh"])
def test_face_stiffness_integrates_gradient_products(name, request) -> None:
    """``fᵀ S g`` per face is ``A ⟨∇f, ∇g⟩`` (``A ⟨∇f, N × ∇g⟩`` rotated); assembled they give
    the cotan Laplacian and the rotated stiffness ``K``, which is antisymmetric and, by Stokes,
    zero on a closed mesh (round-off only) and non-zero only at boundary edges otherwise."""
    m = request.getfixturevalue(name)
    rng = np.random.default_rng(5)
    f, g = rng.standard_normal((2, m.n_vertices))
    A = dec.face_areas(m)
    gf, gg = dec.gradient(m, f), dec.gradient(m, g)
    S, J = dec.face_stiffness(m), dec.face_stiffness(m, rotate=True)
    assert np.allclose(np.einsum("ra,rab,rb->r", f[m.faces], S, g[m.faces]),
                       A * np.sum(gf * gg, 1), rtol=1e-12, atol=1e-14)
    rot = A * np.sum(gf * dec.rotate_field(m, gg), 1)
    assert np.allclose(np.einsum("ra,rab,rb->r", f[m.faces], J, g[m.faces]), rot,
                       rtol=1e-12, atol=1e-14)
    assert np.allclose(np.abs(J[:, [0, 1, 2], [1, 2, 0]]), 0.5, rtol=1e-12)
    L, K = dec.cotan_laplacian(m), dec.rotated_stiffness(m)
    rows = np.repeat(m.faces, 3, axis=1).ravel()
    cols = np.tile(m.faces, 3).ravel()
    import scipy.sparse as sp
    LS = sp.csr_matrix((S.ravel(), (rows, cols)), shape=L.shape)
    assert abs(LS - L).max() < 1e-12 * abs(L).max()
    assert abs(K + K.T).max() == 0 and np.isclose(f @ (K @ g), rot.sum(), atol=1e-12)
    on_boundary = np.zeros(m.n_vertices, bool)
    on_boundary[m.edges[m.boundary_edges].ravel()] = True
    if name == "bumpy_mesh":
        assert K.nnz == 0
    else:
        Kc = K.tocoo()
        assert K.nnz == 2 * m.boundary_edges.size and on_boundary[Kc.row].all()
        assert on_boundary[Kc.col].all()


def test_whitney_mass_positive_definite_on_obtuse(disk_mesh) -> None:
    m = disk_mesh
    M1 = dec.whitney_mass(m).toarray()
    assert np.allclose(M1, M1.T, atol=0)
    assert np.linalg.eigvalsh(M1).min() > 0


def test_whitney_mass_positive_with_negative_cotan() -> None:
    # a flat quad split along its long diagonal: both angles opposite the diagonal are obtuse
    v = np.array([[0, 0, 0], [2, -0.2, 0], [4, 0, 0], [2, 0.2, 0]], float)
    m = validate_mesh(v, [[0, 1, 2], [0, 2, 3]])
    assert dec.cotan_weights(m).min() < 0
    assert np.linalg.eigvalsh(dec.whitney_mass(m).toarray()).min() > 0
    with pytest.raises(ValueError, match="non-positive"):
        dec.hodge_laplacian_1form(m, mass1="diagonal")


def test_gradient_divergence_summation_by_parts(bumpy_mesh) -> None:
    m = bumpy_mesh
    rng = np.random.default_rng(3)
    f = rng.standard_normal(m.n_vertices)
    V = random_tangent_field(m)
    lhs = np.sum(dec.face_areas(m)[:, None] * dec.gradient(m, f) * V)
    rhs = -np.sum(dec.vertex_areas(m) * f * dec.divergence(m, V))
    assert abs(lhs - rhs) < 1e-12 * np.sum(np.abs(dec.face_areas(m)[:, None] * V))


def test_gradient_of_linear_function_is_exact_on_plane(disk_mesh) -> None:
    g = dec.gradient(disk_mesh, disk_mesh.vertices @ np.array([2.0, -1.0, 0.0]))
    assert np.abs(g - [2.0, -1.0, 0.0]).max() < 1e-12


def test_divergence_of_radial_field_on_plane() -> None:
    # V = x (the position) has divergence 2 in the plane; interior vertices of a regular grid
    v, f = shapes.grid(12, 12)
    m = validate_mesh(v, f)
    c = m.vertices[m.faces].mean(axis=1)
    div = dec.divergence(m, c)
    inner = (v[:, 0] > 0) & (v[:, 0] < 1) & (v[:, 1] > 0) & (v[:, 1] < 1)
    assert np.abs(div[inner] - 2.0).max() < 1e-10


def test_sharp_of_flat_is_identity_for_constant_plane_field(disk_mesh) -> None:
    V = np.tile([0.3, -0.7, 0.0], (disk_mesh.n_faces, 1))
    assert np.abs(dec.whitney_sharp(disk_mesh, dec.flat(disk_mesh, V)) - V).max() < 1e-12


def test_sharp_of_exact_form_is_gradient(bumpy_mesh) -> None:
    m = bumpy_mesh
    f = np.random.default_rng(4).standard_normal(m.n_vertices)
    assert np.allclose(dec.whitney_sharp(m, dec.d0(m) @ f), dec.gradient(m, f), atol=1e-12,
                       rtol=0)


def test_sharp_fields_are_tangent(bumpy_mesh) -> None:
    m = bumpy_mesh
    w = np.random.default_rng(5).standard_normal(m.n_edges)
    V = dec.whitney_sharp(m, w)
    assert np.abs(np.einsum("ij,ij->i", V, dec.face_normals(m))).max() < 1e-12 * np.abs(V).max()


@pytest.mark.parametrize("mass1", ["whitney", "diagonal"])
def test_lb_eigenvalues_reappear_in_hodge_spectrum(sphere3, mass1) -> None:
    """Every LB eigenpair (λ, φ) gives (λ, d0 φ) for the 1-form Hodge pencil, to round-off.

    Exact (dense) eigenpairs, so that the test is of the DEC identity and not of the iterative
    solver's tolerance (tested in test_lanczos.py)."""
    import scipy.linalg as sla

    m = sphere3
    K, M1 = dec.hodge_laplacian_1form(m, mass1=mass1)
    evals, evecs = sla.eigh(dec.cotan_laplacian(m).toarray(), dec.hodge0(m).toarray())
    x = dec.d0(m) @ evecs[:, 1:10]
    r = K @ x - (M1 @ x) * evals[1:10]
    assert np.abs(r).max() < 1e-11 * np.abs(K @ x).max()


def test_hodge_kernel_dimension_is_betti(torus_mesh) -> None:
    K, M1 = dec.hodge_laplacian_1form(torus_mesh)
    evals, _ = smallest_eigenpairs(K, M1, 4, sigma=-0.01)
    assert np.sum(np.abs(evals) < 1e-8) == 2 and evals[2] > 0.1
