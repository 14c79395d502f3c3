"""Eigen-solves of the Laplace–Beltrami pencil: analytic spectra, convergence, orthonormality,
determinism, the checks of a request."""

from __future__ import annotations

import numpy as np
import pytest

from fvfviz.core import (
    EigenSolverError,
    dec,
    laplacian_eigenbasis,
    shapes,
    smallest_eigenpairs,
    validate_mesh,
    vector_field_basis,
)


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

