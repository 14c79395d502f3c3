"""Eigenbases: analytic spectra, convergence, orthonormality, determinism, harmonic fields."""

from __future__ import annotations

import numpy as np
import pytest

from fvfviz.core import (
    EigenSolverError,
    LBBasis,
    VectorFieldBasis,
    dec,
    eigsolve,
    harmonic,
    harmonic_forms,
    laplacian_eigenbasis,
    shapes,
    smallest_eigenpairs,
    validate_mesh,
    vector_field_basis,
)
from fvfviz.core.cache import SpaceCache


def test_sphere_eigenvalues_and_multiplicities(sphere4) -> None:
    """λ = ℓ(ℓ+1)/R² with multiplicity 2ℓ+1; R = 2 here. 1.5% tolerance at level 4 (2562 v):
    the cotan error is O(h²) ≈ 0.1% for ℓ = 1 growing to ~1% at ℓ = 4."""
    v, f = sphere4.vertices * 2.0, sphere4.faces
    lb = laplacian_eigenbasis(validate_mesh(v, f), 25)
    expected = np.concatenate([[l * (l + 1) / 4.0] * (2 * l + 1) for l in range(5)])
    assert lb.evals[0] == 0.0
    assert np.allclose(lb.evals[1:], expected[1:], rtol=0.015)
    # the multiplicities: gaps between eigenspaces are large, inside them small
    for l in range(1, 5):
        block = lb.evals[l * l:(l + 1) ** 2]
        assert np.ptp(block) < 0.01 * block.mean()


def test_eigenvalues_converge_under_refinement() -> None:
    errs = []
    for s in (2, 3, 4):
        lb = laplacian_eigenbasis(validate_mesh(*shapes.icosphere(s)), 9)
        errs.append(np.abs(lb.evals[4:9] - 6.0).max())
    # second order: each refinement halves h, the error drops by ~4 (assert >= 3)
    assert errs[0] / errs[1] > 3 and errs[1] / errs[2] > 3


def test_mass_orthonormal_and_canonical(bumpy_mesh) -> None:
    lb = laplacian_eigenbasis(bumpy_mesh, 30)
    G = lb.evecs.T @ (lb.mass[:, None] * lb.evecs)
    assert np.abs(G - np.eye(30)).max() < 1e-10
    idx = np.argmax(np.abs(lb.evecs), axis=0)
    assert np.all(lb.evecs[idx, np.arange(30)] > 0)
    assert not lb.evecs.flags.writeable


def test_deterministic(bumpy_mesh) -> None:
    a = laplacian_eigenbasis(bumpy_mesh, 20)
    b = laplacian_eigenbasis(bumpy_mesh, 20)
    assert np.array_equal(a.evecs, b.evecs) and np.array_equal(a.evals, b.evals)


def test_no_missed_multiple_eigenvalues() -> None:
    """Regression: plain eigsh with k = 49 on a level-4 icosphere missed one of the five-fold
    ℓ = 6 eigenvalues. Compare every eigenvalue with the dense solver (to 1e-9)."""
    import scipy.linalg as sla

    m = validate_mesh(*shapes.icosphere(4))
    ref = sla.eigh(dec.cotan_laplacian(m).toarray(), dec.hodge0(m).toarray(),
                   eigvals_only=True)
    for k in (49, 64):
        assert np.abs(laplacian_eigenbasis(m, k).evals - ref[:k]).max() < 1e-9


def test_split_eigenspace_warns(sphere3) -> None:
    from fvfviz.core import SplitEigenspaceWarning

    with pytest.warns(SplitEigenspaceWarning, match="cut inside"):
        laplacian_eigenbasis(sphere3, 3)  # ℓ = 1 has three functions: indices 1..3


def test_dense_and_sparse_paths_agree(sphere3) -> None:
    L, W = dec.cotan_laplacian(sphere3), dec.hodge0(sphere3)
    ev_s, _ = smallest_eigenpairs(L, W, 9, sigma=-0.01)
    import scipy.linalg as sla

    ev_d = sla.eigh(L.toarray(), W.toarray(), eigvals_only=True)[:9]
    assert np.allclose(ev_s, ev_d, atol=1e-10)


def test_neumann_on_boundary() -> None:
    """Unit square: Neumann eigenvalues π²(a² + b²): 0, π², π², 2π², 4π², 4π²."""
    m = validate_mesh(*shapes.grid(40, 40))
    lb = laplacian_eigenbasis(m, 6)
    pi2 = np.pi ** 2
    assert np.allclose(lb.evals, [0, pi2, pi2, 2 * pi2, 4 * pi2, 4 * pi2], rtol=0.01, atol=1e-9)


def test_bad_requests(sphere3) -> None:
    with pytest.raises(ValueError, match="ask for 1"):
        laplacian_eigenbasis(sphere3, 0)
    with pytest.raises(TypeError, match="int"):
        laplacian_eigenbasis(sphere3, 5.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="basis"):
        vector_field_basis(sphere3, 4, basis="nope")
    L, W = dec.cotan_laplacian(sphere3), dec.hodge0(sphere3)
    with pytest.raises(ValueError, match="sigma must be negative"):
        smallest_eigenpairs(L, W, 5, sigma=0.0)


def test_inaccurate_eigenpairs_raise(sphere3) -> None:
    # M indefinite: the residual check must refuse the answer rather than return garbage
    L, W = dec.cotan_laplacian(sphere3), dec.hodge0(sphere3)
    bad = W.copy().tolil()
    bad[0, 0] = -1.0
    with pytest.raises((EigenSolverError, Exception)):
        smallest_eigenpairs(L, bad.tocsr(), 5, sigma=-0.01)


def test_save_load_roundtrip(tmp_path, sphere3) -> None:
    lb = laplacian_eigenbasis(sphere3, 5)
    lb.save(tmp_path / "lb.npz")
    lb2 = LBBasis.load(tmp_path / "lb.npz")
    assert np.array_equal(lb.evecs, lb2.evecs) and lb2.mesh_key == sphere3.key
    vb = vector_field_basis(sphere3, 4, lb=lb)
    vb.save(tmp_path / "vb.npz")
    vb2 = VectorFieldBasis.load(tmp_path / "vb.npz")
    assert np.array_equal(vb.fields, vb2.fields) and vb2.kind == "gradient"


def test_harmonic_forms_torus(torus_mesh) -> None:
    h = harmonic_forms(torus_mesh)
    assert h.shape == (torus_mesh.n_edges, 2)
    M1 = dec.whitney_mass(torus_mesh)
    assert np.abs(dec.d1(torus_mesh) @ h).max() < 1e-10
    assert np.abs(dec.d0(torus_mesh).T @ (M1 @ h)).max() < 1e-10
    assert np.abs(h.T @ (M1 @ h) - np.eye(2)).max() < 1e-10
    K, _ = dec.hodge_laplacian_1form(torus_mesh)
    assert np.abs(K @ h).max() < 1e-9


def test_harmonic_forms_reuse_the_lb_factor(torus_mesh, monkeypatch) -> None:
    """With the LB eigen-solve's factor kept, the Poisson solve is a preconditioned CG: the same
    forms as the direct solve to 1e-9 (both co-closed to ~1e-14; the generators' entries are
    O(1)), and a CG that stops short falls back to the direct solve."""
    lb = laplacian_eigenbasis(torus_mesh, 40, keep_factor=True)
    assert lb.shifted_solve is not None
    # the kept solver is (L - σW)⁻¹
    L, W = dec.cotan_laplacian(torus_mesh), dec.hodge0(torus_mesh)
    b = np.random.default_rng(0).standard_normal((torus_mesh.n_vertices, 2))
    x = lb.shifted_solve(b)
    assert np.abs((L - eigsolve.shift(torus_mesh) * W) @ x - b).max() < 1e-10 * np.abs(b).max()
    M1 = dec.whitney_mass(torus_mesh)
    direct = harmonic_forms(torus_mesh)
    reused = harmonic_forms(torus_mesh, lb=lb)
    assert np.abs(dec.d0(torus_mesh).T @ (M1 @ reused)).max() < 1e-12
    assert np.abs(dec.d1(torus_mesh) @ reused).max() < 1e-12
    assert np.abs(reused - direct).max() < 1e-9
    monkeypatch.setattr(harmonic, "POISSON_MAXITER", 0)
    assert harmonic._solve_poisson_reusing(L, dec.d0(torus_mesh).T @ (M1 @ direct), lb) is None
    assert np.abs(harmonic_forms(torus_mesh, lb=lb) - direct).max() < 1e-9


def test_factor_is_dropped(torus_mesh) -> None:
    """The factor is kept only when asked for, survives truncation, and is neither saved nor
    held by the cache or by a space (it is freed once the harmonic fields are built)."""
    assert laplacian_eigenbasis(torus_mesh, 12).shifted_solve is None
    lb = laplacian_eigenbasis(torus_mesh, 12, keep_factor=True)
    assert lb.truncate(5).shifted_solve is lb.shifted_solve
    bare = lb.without_factor()
    assert bare.shifted_solve is None and bare.without_factor() is bare
    assert np.array_equal(bare.evecs, lb.evecs) and bare.mesh_key == lb.mesh_key
    cache = SpaceCache()
    space = cache.get(torus_mesh, n_functions=12, n_basis_fields=10, basis="gradient")
    assert space.lb.shifted_solve is None
    assert cache.lb(torus_mesh, 12).shifted_solve is None


def test_harmonic_forms_genus2_and_annulus() -> None:
    # genus 2: two tori glued is awkward to build; use a double torus from two tori sharing
    # nothing -> betti1 = 4 (two components of genus 1)
    v, f = shapes.torus(24, 12)
    m = validate_mesh(np.concatenate([v, v + 5]), np.concatenate([f, f + len(v)]))
    assert harmonic_forms(m).shape[1] == 4 == m.betti1
    # annulus (b = 2): one harmonic field, tangent to the boundary
    g, gf = shapes.grid(24, 6)
    th, r = g[:, 0] * 2 * np.pi, 1 + g[:, 1]
    keep = g[:, 0] < 1 - 1e-9
    # wrap the grid into an annulus by identifying x = 0 and x = 1 columns
    idx = np.arange(len(g))
    n_row = 25
    right = np.isclose(g[:, 0], 1.0)
    idx[right] = idx[right] - 24
    av = np.stack([r * np.cos(th), r * np.sin(th), 0 * r], 1)
    remap = -np.ones(len(g), int)
    remap[keep] = np.arange(int(keep.sum()))
    am = validate_mesh(av[keep], remap[idx[gf]])
    assert n_row == 25 and len(am.boundary_loops) == 2 and am.betti1 == 1
    assert harmonic_forms(am).shape[1] == 1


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


def test_eigen_solve_reports_progress() -> None:
    """progress(converged, wanted): non-decreasing, ending complete, on the block Lanczos path
    (a 10k-vertex sphere) and once on the dense path (a small one)."""
    from fvfviz.core import laplacian_eigenbasis
    from fvfviz.core.eigsolve import DENSE_LIMIT

    for sub, lanczos_path in ((5, True), (1, False)):
        m = validate_mesh(*shapes.icosphere(sub))
        assert (m.n_vertices > DENSE_LIMIT) == lanczos_path
        calls: list[tuple[int, int]] = []
        lb = laplacian_eigenbasis(m, 30, progress=lambda d, t, c=calls: c.append((d, t)))
        assert calls and calls[-1][0] == calls[-1][1] >= lb.size
        done = [d for d, _ in calls]
        assert done == sorted(done) and len({t for _, t in calls}) == 1
        if not lanczos_path:
            assert len(calls) == 1  # dense: once, at the end


def test_bases_on_disk(tmp_path, monkeypatch) -> None:
    """A SpaceCache with a directory keeps the LB basis across caches (a new session reads it,
    bit for bit, without solving); another mesh or N_f is another file; a damaged file is
    reported and recomputed; writes are atomic (no temporary file is left behind)."""
    import fvfviz.core.cache as cache_mod

    solves: list[int] = []
    real = cache_mod.laplacian_eigenbasis

    def counting(mesh, n, **kw):
        solves.append(n)
        return real(mesh, n, **kw)

    monkeypatch.setattr(cache_mod, "laplacian_eigenbasis", counting)
    m = validate_mesh(*shapes.icosphere(3))
    first = SpaceCache(directory=tmp_path).lb(m, 25)
    again = SpaceCache(directory=tmp_path).lb(m, 25)  # a new session: read from disk
    assert solves == [25]
    np.testing.assert_array_equal(again.evecs, first.evecs)
    np.testing.assert_array_equal(again.evals, first.evals)
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == [f"lb_{m.key}_nf25.npz"]  # nothing temporary left
    SpaceCache(directory=tmp_path).lb(m, 16)
    m2 = validate_mesh(m.vertices * 1.5, m.faces)
    SpaceCache(directory=tmp_path).lb(m2, 25)
    assert solves == [25, 16, 25] and len(list(tmp_path.iterdir())) == 3
    (tmp_path / files[0]).write_bytes(b"not an npz file")
    with pytest.warns(UserWarning, match="ignoring the cached basis"):
        fixed = SpaceCache(directory=tmp_path).lb(m, 25)
    np.testing.assert_array_equal(fixed.evecs, first.evecs)
    assert solves == [25, 16, 25, 25]
    SpaceCache(directory=tmp_path).lb(m, 25)  # rewritten whole: read again without a solve
    assert solves == [25, 16, 25, 25]
    with pytest.raises(ValueError, match="cache directory"):
        SpaceCache(directory=tmp_path / files[0] / "sub")  # a file is in the way


def test_bases_on_a_full_disk_still_compute(tmp_path, monkeypatch) -> None:
    import errno

    import fvfviz.core.cache as cache_mod

    def full(self, fh):  # the disk fills up in the middle of the write
        fh.write(b"PK\x03\x04 partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(cache_mod.LBBasis, "save", full)
    m = validate_mesh(*shapes.icosphere(3))
    with pytest.warns(UserWarning, match="could not keep the basis"):
        lb = SpaceCache(directory=tmp_path).lb(m, 9)
    assert lb.size == 9 and not list(tmp_path.iterdir())


def test_second_session_on_a_boundary_mesh_skips_every_eigen_solve(tmp_path, monkeypatch) -> None:
    """A mesh with boundary needs Dirichlet eigenpairs for its basis besides the LB ones: both
    are kept on disk, so a new session builds the same space without any eigen-solve (the
    solvers are made to fail); a damaged Dirichlet file is reported and recomputed; the basis
    solve reports its progress."""
    import fvfviz.core.cache as cache_mod
    import fvfviz.core.field_basis as fb

    m = validate_mesh(*shapes.grid(20, 20))
    seen: list[tuple[int, int]] = []
    first = SpaceCache(directory=tmp_path).get(m, n_functions=40, n_basis_fields=30,
                                               basis="gradient",
                                               basis_progress=lambda d, t: seen.append((d, t)))
    assert seen and seen[-1][0] == seen[-1][1]  # the Dirichlet solve reported to the end
    assert any(p.name.startswith("dirichlet_") for p in tmp_path.iterdir())

    def no_solve(*a, **k):
        raise AssertionError("an eigen-solve in the second session")

    monkeypatch.setattr(cache_mod, "laplacian_eigenbasis", no_solve)
    monkeypatch.setattr(cache_mod, "dirichlet_eigenpairs", no_solve)
    monkeypatch.setattr(fb, "smallest_eigenpairs", no_solve)
    again = SpaceCache(directory=tmp_path).get(m, n_functions=40, n_basis_fields=30,
                                               basis="gradient")
    np.testing.assert_array_equal(again.ops, first.ops)
    monkeypatch.undo()
    dfile = next(p for p in tmp_path.iterdir() if p.name.startswith("dirichlet_"))
    dfile.write_bytes(b"damaged")
    with pytest.warns(UserWarning, match="ignoring the cached dirichlet"):
        fixed = SpaceCache(directory=tmp_path).get(m, n_functions=40, n_basis_fields=30,
                                                   basis="gradient")
    np.testing.assert_allclose(fixed.ops, first.ops, atol=1e-8 * np.abs(first.ops).max())
