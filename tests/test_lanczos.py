"""The block Lanczos eigen path (fvfviz.core.lanczos) against dense solvers and known spectra."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from fvfviz.core import dec, lanczos, shapes, validate_mesh
from fvfviz.core.lanczos import LanczosNoConvergence, smallest_eigenpairs_diagonal_mass


@pytest.fixture(scope="module")
def bumpy4():
    v, f = shapes.icosphere(4)
    v = v * (1 + 0.1 * np.sin(3 * v[:, 0]) * np.cos(2 * v[:, 1]))[:, None]
    m = validate_mesh(v, f)
    L, W = dec.cotan_laplacian(m), dec.hodge0(m)
    ref_vals, ref_vecs = sla.eigh(L.toarray(), W.toarray())
    return L, W.diagonal(), ref_vals, ref_vecs


@pytest.mark.parametrize("backend", ["cholmod", "superlu"])
def test_matches_dense_solver(bumpy4, backend, monkeypatch) -> None:
    """Eigenvalues to 1e-10 (relative to λ_k), the eigenspace to 1e-8, D-orthonormal to 1e-12;
    residuals ‖Lx − λWx‖/‖Lx‖ ≤ 1e-9 (Lanczos converges to 1e-12; the pencil residual is
    amplified by up to ~100× through the high frequencies)."""
    if backend == "superlu":
        monkeypatch.setattr(lanczos, "_cholespy_solver", lambda K: None)
    else:
        pytest.importorskip("cholespy")
    L, d, ref_vals, ref_vecs = bumpy4
    k = 40 + int(np.argmax(np.diff(ref_vals[39:71])))  # a size that ends at a clear gap
    ev, X, info = smallest_eigenpairs_diagonal_mass(L, d, k, sigma=-1.0)
    assert info["backend"] == backend
    assert np.abs(ev - ref_vals[:k]).max() < 1e-10 * ref_vals[k - 1]
    assert np.abs(X.T @ (d[:, None] * X) - np.eye(k)).max() < 1e-12
    assert ref_vals[k] - ref_vals[k - 1] > 1e-3 * ref_vals[k - 1]
    P = ref_vecs[:, :k].T @ (d[:, None] * X)
    assert np.abs(np.linalg.svd(P, compute_uv=False) - 1).max() < 1e-8
    res = np.linalg.norm(L @ X - d[:, None] * X * ev, axis=0)
    assert (res[1:] / np.linalg.norm(L @ X, axis=0)[1:]).max() < 1e-9


def test_given_solver_is_used(bumpy4) -> None:
    """A solver passed in replaces the factorization: the same pairs, backend "given"."""
    L, d, _, _ = bumpy4
    ev, X, _ = smallest_eigenpairs_diagonal_mass(L, d, 20, sigma=-1.0)
    solve, _ = lanczos.factorize_spd(L + sp.diags(d))
    calls = []

    def counted(B):
        calls.append(B.shape)
        return solve(B)

    ev2, X2, info2 = smallest_eigenpairs_diagonal_mass(L, d, 20, sigma=-1.0, solve=counted)
    assert info2["backend"] == "given" and len(calls) * lanczos.BLOCK == info2["solves"]
    assert np.abs(ev2 - ev).max() < 1e-12 * ev[-1] and np.abs(X2 - X).max() < 1e-8


def test_multiplicity_larger_than_block() -> None:
    """A 40-fold eigenvalue with blocks of 16 vectors: every copy is found (a block Krylov space
    holds at most 16 of them; the solver searches the complement when it sees such a cluster)."""
    n = 3000
    vals = np.concatenate([[0.0], np.full(40, 1.0), np.linspace(2.0, 500.0, n - 41)])
    rng = np.random.default_rng(1)
    d = rng.uniform(0.5, 2.0, n)
    # A = D^½ diag(vals) D^½ has the pencil eigenvalues vals (eigenvectors D^-½ e_i)
    A = sp.diags(np.sqrt(d) * vals * np.sqrt(d)).tocsc()
    ev, X, _ = smallest_eigenpairs_diagonal_mass(A, d, 45, sigma=-0.5)
    assert np.allclose(ev, vals[:45], rtol=0, atol=1e-10)
    assert np.abs(X.T @ (d[:, None] * X) - np.eye(45)).max() < 1e-12


def test_deterministic(bumpy4) -> None:
    L, d, *_ = bumpy4
    a = smallest_eigenpairs_diagonal_mass(L, d, 20, sigma=-1.0)
    b = smallest_eigenpairs_diagonal_mass(L, d, 20, sigma=-1.0)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_bad_input_and_no_convergence(bumpy4) -> None:
    L, d, *_ = bumpy4
    with pytest.raises(ValueError, match="sigma must be negative"):
        smallest_eigenpairs_diagonal_mass(L, d, 5, sigma=0.0)
    with pytest.raises(ValueError, match="positive"):
        smallest_eigenpairs_diagonal_mass(L, -d, 5, sigma=-1.0)
    with pytest.raises(ValueError, match="unknowns"):
        smallest_eigenpairs_diagonal_mass(L, d, 2000, sigma=-1.0)
    with pytest.raises(LanczosNoConvergence, match="converged"):
        smallest_eigenpairs_diagonal_mass(L, d, 200, sigma=-1.0, tol=1e-15, max_restarts=0)


def test_many_components_null_space() -> None:
    """20 separate spheres: the 20-dimensional null space and the next eigenvalue, found whole."""
    from fvfviz.core import smallest_eigenpairs

    v, f = shapes.icosphere(2)
    vs = np.vstack([v + np.array([3.0 * i, 0, 0]) for i in range(20)])
    fs = np.vstack([f + i * len(v) for i in range(20)])
    m = validate_mesh(vs, fs)
    L, W = dec.cotan_laplacian(m), dec.hodge0(m)
    ev, _ = smallest_eigenpairs(L, W, 25, sigma=-1.0)
    assert np.abs(ev[:20]).max() < 1e-10 and ev[20] > 1.0
    ref = sla.eigh(L.toarray(), W.toarray(), eigvals_only=True)[:25]
    assert np.allclose(ev, ref, atol=1e-9)


@pytest.mark.parametrize("floor, expect", [(0.25, 3), (2.0, 0)])
def test_floor_returns_only_pairs_above_it(floor: float, expect: int) -> None:
    """With a floor the iteration stops once the pairs above it are converged and returns just
    those: here the operator diag(1, 0.9, 0.8, 0.2, 0.2·0.99, ...) has three eigenvalues above
    0.25 and none above 2. (The complement search after a large cluster relies on this.)"""
    n = 2000
    vals = np.concatenate([[1.0, 0.9, 0.8], 0.2 * 0.99 ** np.arange(n - 3)])

    def apply(X: np.ndarray) -> np.ndarray:
        return vals[:, None] * X

    theta, Y, _ = lanczos._block_lanczos(apply, n, 16, k_accurate=16, block=16, tol=1e-12,
                                         max_restarts=50, seed=3, floor=floor)
    assert theta.shape == (expect,) and Y.shape == (n, expect)
    assert np.allclose(theta, vals[:expect], rtol=0, atol=1e-10)
    if expect:
        assert np.allclose(np.abs(Y[:expect, :]), np.eye(expect), atol=1e-6)


@pytest.mark.parametrize("backend", ["cholmod", "superlu"])
def test_indefinite_matrix_is_refused_by_both_backends(backend, monkeypatch) -> None:
    if backend == "superlu":
        monkeypatch.setattr(lanczos, "_cholespy_solver", lambda K: None)
    else:
        pytest.importorskip("cholespy")
    K = sp.diags([2.0, 1.0, -0.5, 3.0]).tocsc()
    with pytest.raises(lanczos.NotPositiveDefinite, match="not positive definite"):
        lanczos.factorize_spd(K)
    solve, _ = lanczos.factorize_spd(sp.diags([2.0, 1.0, 0.5, 3.0]).tocsc())
    np.testing.assert_allclose(solve(np.ones(4)), [0.5, 1.0, 2.0, 1 / 3])


def test_inertia_and_shift_below_spectrum() -> None:
    """Negative pivots count the negative eigenvalues (Sylvester), checked against eigvalsh on a
    random sparse symmetric matrix; the shift found lies below the smallest eigenvalue."""
    rng = np.random.default_rng(4)
    R = sp.random(60, 60, density=0.1, random_state=rng)
    A = (R + R.T + sp.diags(rng.uniform(-1, 4, 60))).tocsc()
    M = sp.diags(rng.uniform(0.5, 2.0, 60)).tocsc()
    lam = sla.eigh(A.toarray(), M.toarray(), eigvals_only=True)
    for s in (-1.0, 0.0, 1.5):
        expect = int(np.count_nonzero(lam < s))
        assert lanczos.n_negative_pivots(lanczos._symmetric_lu(A - s * M)) == expect
    sigma = lanczos.shift_below_spectrum(A, M, -0.01)
    assert sigma < lam[0] and sigma >= 4 * min(lam[0], -0.01)  # stopped at the first good one
    assert lanczos.shift_below_spectrum(A + 10 * M, M, -0.01) == -0.01  # already below
    with pytest.raises(ValueError, match="negative"):
        lanczos.shift_below_spectrum(A, M, 0.5)
