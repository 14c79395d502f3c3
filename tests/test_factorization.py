"""Which sparse factorization ran (#31.6): the eigen-solve's backend is carried by its solver, by
the space (FVFSpace.factorization) and by every space-using operation's field data
``fvf_factorization_backend``; with cholespy hidden it is SuperLU, with it CHOLMOD, bases read
from a cache directory say "cache", a mesh small enough for the dense solver "dense"."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import scipy.sparse as sp

from fvfviz import ops
from fvfviz.core import lanczos, shapes, validate_mesh
from fvfviz.core.cache import SpaceCache
from fvfviz.core.space import FVFSpace
from fvfviz.core.surface import surface_from_triangles


@pytest.fixture
def no_cholespy(monkeypatch: pytest.MonkeyPatch) -> None:
    """``import cholespy`` fails (a None entry in sys.modules raises ImportError), as in a
    Python without the wheel, e.g. ParaView's."""
    monkeypatch.setitem(sys.modules, "cholespy", None)


@pytest.fixture
def with_cholespy() -> None:
    pytest.importorskip("cholespy")


def _sphere(level: int = 3):
    """An icosphere with bumps (642 vertices at level 3: above the dense limit of 600)."""
    v, f = shapes.icosphere(level)
    return v * (1.0 + 0.1 * np.sin(3 * v[:, 0]) * np.cos(2 * v[:, 1]))[:, None], f


def _akvf_backend(cache: SpaceCache, level: int = 3) -> str:
    v, f = _sphere(level)
    s, _ = surface_from_triangles(v, f, np.arange(len(f)), n_cells=len(f))
    res = ops.run("akvf", s, {}, {"n_fields": 1, "n_functions": 20, "n_basis_fields": 16},
                  ops.Context(cache=cache))
    assert not isinstance(res, list)
    (backend,) = res.field_data[ops._common.FACTORIZATION_FIELD]
    return str(backend)


def test_factorize_spd_names_its_backend(no_cholespy) -> None:
    """Without cholespy the factor is SuperLU's, its solver says so, and it solves K x = b."""
    K = sp.diags([4.0, 5.0, 6.0]).tocsc() + sp.csc_matrix(np.full((3, 3), 0.5))
    solve, backend = lanczos.factorize_spd(K)
    assert backend == "superlu" and lanczos.factorization_backend(solve) == "superlu"
    b = np.array([1.0, 2.0, 3.0])
    assert np.allclose(K @ solve(b), b)
    assert lanczos.factorization_backend(None) == "dense"
    assert lanczos.factorization_backend(lambda B: B) == "given"
    with pytest.raises(ValueError, match="backend must be one of"):
        lanczos.FactoredSolve(lambda B: B, "mkl")


def test_factorize_spd_uses_cholmod_when_importable(with_cholespy) -> None:
    K = sp.diags([4.0, 5.0, 6.0]).tocsc()
    solve, backend = lanczos.factorize_spd(K)
    assert backend == "cholmod" and lanczos.factorization_backend(solve) == "cholmod"
    assert np.allclose(solve(np.ones(3)), [0.25, 0.2, 1 / 6])


def test_space_and_field_data_say_superlu_without_cholespy(no_cholespy) -> None:
    m = validate_mesh(*_sphere())
    assert FVFSpace.build(m, n_functions=20, n_basis_fields=16).factorization == "superlu"
    assert _akvf_backend(SpaceCache()) == "superlu"


def test_space_and_field_data_say_cholmod_with_cholespy(with_cholespy) -> None:
    m = validate_mesh(*_sphere())
    assert FVFSpace.build(m, n_functions=20, n_basis_fields=16).factorization == "cholmod"
    assert _akvf_backend(SpaceCache()) == "cholmod"


def test_a_small_mesh_is_solved_densely() -> None:
    """162 vertices: the dense solver, no sparse factor ("dense")."""
    assert _akvf_backend(SpaceCache(), level=2) == "dense"


def test_bases_from_the_cache_directory_say_cache(tmp_path, no_cholespy) -> None:
    """A first session solves (superlu here); a space of another N_D on the same LB basis in
    memory keeps saying what solved it; a new session on the same directory reads the basis and
    says "cache" (no eigen-solve ran); eigenpairs passed in without a factor are "unknown"."""
    first = SpaceCache(directory=tmp_path)
    assert _akvf_backend(first) == "superlu"
    m = validate_mesh(*_sphere())
    again = first.get(m, n_functions=20, n_basis_fields=12, basis="gradient")
    assert again.factorization == "superlu"
    assert _akvf_backend(SpaceCache(directory=tmp_path)) == "cache"
    lb = SpaceCache().lb(m, 20)
    assert FVFSpace.build(m, n_functions=20, n_basis_fields=16, lb=lb).factorization == "unknown"
    with pytest.raises(ValueError, match="factorization must be one of"):
        FVFSpace.from_bases(m, again.lb, again.basis, factorization="fast")


def test_the_eigen_solve_logs_its_backend(caplog, no_cholespy) -> None:
    """The LB eigen-solve names its factorization in the log (INFO), here SuperLU."""
    import logging

    with caplog.at_level(logging.INFO, logger="fvfviz.core"):
        FVFSpace.build(validate_mesh(*_sphere()), n_functions=20, n_basis_fields=16)
    assert any("block Lanczos on a superlu factor" in r.getMessage() for r in caplog.records)
