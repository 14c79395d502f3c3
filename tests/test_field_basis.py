"""Vector-field bases (gradient and Hodge): spans, orthonormality, boundaries, the lazy gradient basis."""

from __future__ import annotations

import numpy as np
import pytest

from fvfviz.core import (
    dec,
    shapes,
    validate_mesh,
    vector_field_basis,
)


@pytest.mark.parametrize("kind", ["gradient", "hodge"])
def test_vector_field_basis_torus(torus_mesh, kind) -> None:
    vb = vector_field_basis(torus_mesh, 10, basis=kind)
    assert vb.size == 10 and vb.n_harmonic == 2
    assert np.all(vb.evals[:2] == 0) and np.all(np.diff(vb.evals) >= -1e-9)
    n = dec.face_normals(torus_mesh)
    assert np.abs(np.einsum("kij,ij->ki", vb.fields, n)).max() < 1e-10 * np.abs(vb.fields).max()


def test_gradient_basis_orthonormal_closed(torus_mesh) -> None:
    vb = vector_field_basis(torus_mesh, 12, basis="gradient")
    assert np.abs(vb.gram(dec.face_areas(torus_mesh)) - np.eye(12)).max() < 1e-9


def test_bases_agree_on_sphere(sphere3) -> None:
    """Same eigenvalues on the exact part; the spans of the first 6 fields nearly coincide."""
    g = vector_field_basis(sphere3, 6, basis="gradient")
    h = vector_field_basis(sphere3, 6, basis="hodge")
    assert np.allclose(g.evals, 2.0, rtol=1e-4) and np.allclose(h.evals, 2.0, rtol=0.01)
    a = np.repeat(dec.face_areas(sphere3), 3)
    Q = (g.fields.reshape(6, -1) * a) @ h.fields.reshape(6, -1).T
    s = np.linalg.svd(Q, compute_uv=False)
    assert s.min() > 0.98


def test_gradient_basis_with_boundary(disk_mesh) -> None:
    vb = vector_field_basis(disk_mesh, 7)
    assert vb.n_harmonic == 0 and np.isfinite(vb.fields).all()


@pytest.mark.parametrize("shape", ["torus", "grid"])
def test_lazy_gradient_basis_matches_its_fields(shape) -> None:
    """Combinations, inner products and the Gram matrix from the eigenfunctions (sparse) equal
    those from the built fields, to round-off; harmonic fields (torus) and boundary (grid)."""
    m = validate_mesh(*{"torus": shapes.torus(32, 16), "grid": shapes.grid(16, 16)}[shape])
    vb = vector_field_basis(m, 20)
    assert vb.recipe is not None and "fields" not in vb.__dict__
    a = np.random.default_rng(3).standard_normal(20)
    V = np.random.default_rng(4).standard_normal((m.n_faces, 3))
    A = dec.face_areas(m)
    combo, inner, gram = vb.combine(a), vb.inner(V, A), vb.gram(A)
    F = vb.fields
    # the same products in batches of another size: equal to the last bits of BLAS (1e-15)
    assert np.abs(vb.fields_at(np.array([3, 1])) - F[[3, 1]]).max() < 1e-13 * np.abs(F).max()
    assert np.abs(combo - np.tensordot(a, F, 1)).max() < 1e-12 * np.abs(combo).max()
    assert np.abs(inner - np.einsum("kri,ri->k", F, A[:, None] * V)).max() < 1e-12 * np.abs(inner).max()
    ref = np.einsum("irx,jrx,r->ij", F, F, A)
    assert np.abs(gram - ref).max() < 1e-12 and np.abs(gram - np.eye(20)).max() < 1e-9
    t = vb.truncate(7)
    assert t.recipe is not None and np.abs(t.fields - F[:7]).max() < 1e-13 * np.abs(F).max()


@pytest.mark.parametrize("closed", [True, False])
def test_basis_at_faces_equals_the_built_fields(closed: bool) -> None:
    """Design constraints read the basis on a few faces: the lazy evaluation must equal the
    built N_D x m x 3 array there (gradients, rotated gradients, harmonic fields), without
    building it."""
    from fvfviz.core import vector_field_basis

    v, f = shapes.torus(24, 12) if closed else shapes.vase(nu=24, nz=13)
    m = validate_mesh(v, f)
    basis = vector_field_basis(m, 30)
    faces = np.array([0, 7, 7, m.n_faces - 1, m.n_faces // 2])
    lazy = basis.at_faces(faces)
    assert "fields" not in basis.__dict__  # not built
    np.testing.assert_allclose(lazy, basis.fields[:, faces], rtol=0, atol=1e-12)
    np.testing.assert_allclose(basis.at_faces(faces), lazy, rtol=0, atol=1e-12)  # built too

